"""Alt+D and Shift+D of a Caustic Cone: no traceback, no crash, and the duplicate lights in both engines.

The duplicates run in a child process (this file run as a script), so a segfault fails the test instead of
ending pytest. Each run is a factory-fresh file: a cone, a duplicate of it and a duplicate of the duplicate
(``bpy.ops.object.duplicate``: what Alt+D / Shift+D do before the move), each checked for its own complete
bundle and, for Shift+D, a light and a Cycles tree of its own. The last run renders the floor under the cone
(x = -1 m) and its duplicate (x = +1 m) in Cycles and in EEVEE: two equal lamps, so the two halves of the
floor get equal light in each engine.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
RUNS = 20
HEIGHT, EXTENT, RES = 0.4, 4.0, 32


def _child(mode, runs):
    """Run ``runs`` duplications (``mode`` 'linked' = Alt+D, 'full' = Shift+D); print a JSON summary."""
    import math

    import bpy
    import numpy as np

    from caustic_cones.blender.headless import fresh_file
    from caustic_cones.blender.light import eevee, lights
    from caustic_cones.blender.measure.floor_render import configure_render, render_to_array, setup_floor_scene

    linked = mode == "linked"
    summary = {"runs": 0, "problems": [], "halves": {}}

    def duplicate(source):
        for obj in bpy.context.view_layer.objects:
            obj.select_set(False)
        source.select_set(True)
        bpy.context.view_layer.objects.active = source
        if bpy.ops.object.duplicate(linked=linked) != {"FINISHED"}:
            summary["problems"].append(f"duplicate of {source.name} did not finish")
        copy = bpy.context.view_layer.objects.active
        copy.location.x += 2.0
        bpy.context.view_layer.update()
        return copy

    def check(original, copy):
        settings = copy.data.caustic_cone
        children = eevee.bundle_children(copy)
        if copy == original or len(children) != settings.bundle_size or not children:
            summary["problems"].append(f"{copy.name}: {len(children)} bundle lights, expected {settings.bundle_size}")
        if len(eevee.bundle_children(original)) != original.data.caustic_cone.bundle_size:
            summary["problems"].append(f"{original.name} lost bundle lights")
        if (copy.data == original.data) != linked:
            summary["problems"].append(f"{copy.name}: shares its light: {copy.data == original.data}")
        tree_driver = copy.data.node_tree.animation_data.drivers[0].driver.variables[0].targets[0].id
        child_drivers = {child.data.animation_data.drivers[0].driver.variables[0].targets[0].id for child in children}
        if tree_driver != copy.data or child_drivers != {copy.data}:
            summary["problems"].append(f"{copy.name}: its drivers read another light")
        if "Caustic Cone Profile" not in copy.data.node_tree.nodes:
            summary["problems"].append(f"{copy.name}: no Cycles profile node")

    for run in range(runs):
        scene = fresh_file(register=True)
        if run == runs - 1:
            setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=2)
        cone = lights.add_caustic_cone(scene, "test_ring", location=(-1.0, 0.0, HEIGHT))
        copy = duplicate(cone)
        check(cone, copy)
        third = duplicate(copy)
        check(copy, third)
        summary["runs"] += 1
    bpy.data.objects.remove(third, do_unlink=True)      # as Delete does; its bundle goes with it
    bpy.context.view_layer.update()
    if any(eevee.BUNDLE_KEY in obj.keys() and obj.parent is None for obj in bpy.data.objects):
        summary["problems"].append("the deleted duplicate left bundle lights behind")
    for engine in ("cycles", "eevee"):
        configure_render(scene, res=RES, engine=engine, samples=2 if engine == "cycles" else 4)
        pixels, _ = render_to_array(scene)
        summary["halves"][engine] = [float(math.pi * np.sum(pixels[:, :RES // 2])),
                                     float(math.pi * np.sum(pixels[:, RES // 2:]))]
    print("SUMMARY " + json.dumps(summary), flush=True)


def _run(mode):
    return subprocess.run([sys.executable, __file__, mode, str(RUNS)], cwd=ROOT, capture_output=True, text=True,
                          timeout=900)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["linked", "full"])
def test_duplicates_have_bundles_and_light_in_both_engines(mode):
    result = _run(mode)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    assert not re.search(r"^\w+(Error|Exception): ", result.stderr, re.MULTILINE), result.stderr[-3000:]
    line = [line for line in result.stdout.splitlines() if line.startswith("SUMMARY ")][-1]
    summary = json.loads(line[len("SUMMARY "):])
    assert summary["runs"] == RUNS and summary["problems"] == []
    for engine, (left, right) in summary["halves"].items():
        assert left > 0 and right == pytest.approx(left, rel=0.05), engine


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    _child(sys.argv[1], int(sys.argv[2]))
