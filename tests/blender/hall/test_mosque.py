"""The Córdoba hall builder and the lamp placement operators."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.scene.plan import plan_for_section
from caustic_cones.scene.tray_occlusion import ring_layout
from caustic_cones.core.errors import InputError
from tests.conftest import datablock_counts

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


# --- the builder in Blender ----------------------------------------------------------------------

def _tagged(bpy, role):
    return [obj for obj in bpy.data.objects if obj.get("cc_role") == role]


def test_build_test_section_makes_shared_units_and_rebuilds_in_place(addon):
    bpy = addon
    from caustic_cones.blender.hall.build import build_mosque
    from caustic_cones.blender.tags import stored_plan

    scene = bpy.context.scene
    plan = plan_for_section("test")
    stats = build_mosque(scene, plan)
    # arcades on the interior boundaries 5, 6, 7 of naves 5-6; 2 bays + 1 terminal column each
    assert stats["arcade_units"] == 3 * 3
    units = [obj for obj in _tagged(bpy, "mosque") if obj.name.startswith("Cordoba arcade")]
    assert len(units) == 9
    assert len({obj.data.name for obj in units}) < len(units)            # linked duplicates share meshes
    root = bpy.data.objects["Cordoba"]
    assert_allclose(math.degrees(root.rotation_euler.z), 180.0 - 150.0)
    assert all(obj.parent == root for obj in _tagged(bpy, "mosque") if obj is not root)
    assert stored_plan(scene) == plan
    user = bpy.data.objects.new("user empty", None)
    scene.collection.objects.link(user)
    counts = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.materials))
    build_mosque(scene, plan)
    assert (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.materials)) == counts
    assert bpy.data.objects.get("user empty") is not None


def test_operator_refuses_a_bad_section_and_leaves_nothing(addon):
    bpy = addon
    before = len(bpy.data.objects)
    with pytest.raises(RuntimeError, match="naves"):
        bpy.ops.caustic_cones.build_mosque(section="test", naves="9-3")
    assert len(bpy.data.objects) == before
    assert bpy.ops.caustic_cones.build_mosque(section="test") == {"FINISHED"}
    assert bpy.data.objects.get("Cordoba") is not None


def test_lamp_operators_replace_only_their_own_lamps(addon):
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place

    scene = bpy.context.scene
    assert not bpy.ops.caustic_cones.place_jar_lamps.poll()              # no hall yet
    bpy.ops.caustic_cones.build_mosque(section="test")
    user_light = bpy.data.objects.new("user lamp", bpy.data.lights.new("user lamp", "POINT"))
    scene.collection.objects.link(user_light)
    assert bpy.ops.caustic_cones.place_jar_lamps(spacing=3.1, height=3.0, lumens=10.0) == {"FINISHED"}
    jar = [obj for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT"]
    assert len(jar) == 4                     # nave 6 (6.7 m) x 2 bays (3.1 m): a 2 x 1 grid per bay
    assert all(obj.data.caustic_cone.is_caustic_cone for obj in jar)
    assert_allclose(jar[0].data.caustic_cone.power, 10.0 / 683.0)
    bundle = len(jar[0].children)
    assert bundle >= 1 and all(len(obj.children) == bundle for obj in jar)
    assert bpy.ops.caustic_cones.place_polycandela(large=0) == {"FINISHED"}
    cups = [obj for obj in _tagged(bpy, "polycandelon") if obj.type == "LIGHT"]
    per_tray = sum(len(r) for r in ring_layout(lamps_place.TRAY_TYPES["standard"], lamps_place.CUP_SPACING))
    assert len(cups) == 2 * per_tray
    counts = (len(bpy.data.objects), len(bpy.data.lights), len(bpy.data.meshes))
    # re-run both: same counts, no orphans, the other role and the user's light untouched
    bpy.ops.caustic_cones.place_jar_lamps(spacing=3.1, height=3.0)
    bpy.ops.caustic_cones.place_polycandela(large=0)
    assert (len(bpy.data.objects), len(bpy.data.lights), len(bpy.data.meshes)) == counts
    bpy.ops.caustic_cones.place_jar_lamps(spacing=1.6, height=2.5)
    assert len([o for o in _tagged(bpy, "jar_lamp") if o.type == "LIGHT"]) == 4 * 2 * 2
    assert len([o for o in _tagged(bpy, "polycandelon") if o.type == "LIGHT"]) == 2 * per_tray
    assert bpy.data.objects.get("user lamp") is not None
    # the cone's light data is shared, and apex heights follow the hanging height
    assert len({obj.data.name for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT"}) == 1
    apex = {round(obj.location.z, 6) for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT"}
    assert len(apex) == 1 and 2.5 < apex.pop() < 2.5 + 0.16


def test_lamp_models_are_seen_but_cast_no_shadow(addon):
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place

    bpy.ops.caustic_cones.build_mosque(section="test")
    lamps_place.place_jar_lamps(bpy.context.scene, spacing=6.0)
    models = [obj for obj in _tagged(bpy, "jar_lamp") if obj.type == "MESH"]
    assert models
    for obj in models:
        # seen through the glass and in reflections; never in shadow or diffuse paths (tests/blender/lamps/test_models.py)
        assert obj.visible_camera and obj.visible_glossy and obj.visible_transmission
        assert not (obj.visible_shadow or obj.visible_diffuse)


def test_placed_lamps_get_the_eevee_influence_distance_of_their_threshold(addon):
    bpy = addon
    from caustic_cones.blender.light import eevee
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.core.spot_bundle import fit_spot_bundle

    bpy.ops.caustic_cones.build_mosque(section="test")
    scene = bpy.context.scene
    lamps_place.place_jar_lamps(scene, spacing=6.0, lumens=10.0, eevee_threshold_lux=0.02)
    cones = [obj for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT" and eevee.BUNDLE_KEY not in obj.keys()]
    settings = cones[0].data.caustic_cone
    # independently: R^2 = (4/3) sqrt(2/3) I_peak P / E_t, I_peak from the bundle on a fine grid, E_t = 0.02 lx
    bundle = fit_spot_bundle(lamps_place.predicted_profile("round", 0.5, 3.0), settings.eevee_tolerance,
                             settings.eevee_max_spots)
    peak = np.abs(bundle.evaluate(np.linspace(0.0, math.pi, 100001))).max()
    expected = math.sqrt(4 / 3 * math.sqrt(2 / 3) * peak * (10.0 / 683.0) / (0.02 / 683.0))
    assert_allclose(settings.eevee_cutoff_distance, expected, rtol=1e-4)
    children = [obj for obj in bpy.data.objects if eevee.BUNDLE_KEY in obj.keys()]
    assert len(children) == len(cones) * settings.bundle_size
    for child in children:       # every spot of every bundle cuts off at the same distance
        assert child.data.use_custom_distance
        assert_allclose(child.data.cutoff_distance, expected, rtol=1e-4)
    # the lights without shadows are the weakest, together within SHADOW_LEAK_FRACTION of the peak
    index = {child["caustic_cone_bundle_index"]: child.data.use_shadow for child in children}
    leak = sum(abs(bundle.lights[i].intensity) for i, shadow in index.items() if not shadow)
    assert leak <= eevee.SHADOW_LEAK_FRACTION * peak
    weakest_shadowed = min(abs(bundle.lights[i].intensity) for i, shadow in index.items() if shadow)
    assert leak + weakest_shadowed > eevee.SHADOW_LEAK_FRACTION * peak
    assert bpy.ops.caustic_cones.place_jar_lamps(spacing=6.0, eevee_threshold=0.0) == {"FINISHED"}   # 0: none
    cone = next(obj for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT" and eevee.BUNDLE_KEY not in obj.keys())
    assert_allclose(cone.data.caustic_cone.eevee_cutoff_distance, 100.0)    # the light's default
    # EEVEE Shadows off: no bundle light of any placed lamp casts a shadow; on again: the pattern above
    assert bpy.ops.caustic_cones.place_jar_lamps(spacing=6.0, eevee_shadows=False) == {"FINISHED"}
    children = [obj for obj in bpy.data.objects if eevee.BUNDLE_KEY in obj.keys()]
    assert children and not any(child.data.use_shadow for child in children)
    cone = next(obj for obj in _tagged(bpy, "jar_lamp") if obj.type == "LIGHT" and eevee.BUNDLE_KEY not in obj.keys())
    cone.data.caustic_cone.eevee_shadows = True
    assert {child["caustic_cone_bundle_index"]: child.data.use_shadow
            for child in eevee.bundle_children(cone)} == index


@pytest.mark.parametrize("kwargs, word", [({"height": 5.0}, "hanging height"), ({"fixture": "bowl"}, "fixture"),
                                          ({"fill": 1.5}, "fill"), ({"lumens": -1.0}, "lumens"),
                                          ({"naves": [2]}, "outside"), ({"eevee_threshold_lux": 0.0}, "EEVEE threshold")])
def test_bad_lamp_settings_are_refused_before_anything_changes(addon, kwargs, word):
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place

    bpy.ops.caustic_cones.build_mosque(section="test")
    lamps_place.place_jar_lamps(bpy.context.scene, spacing=6.0)
    names = sorted(obj.name for obj in bpy.data.objects)
    with pytest.raises(InputError, match=word):
        lamps_place.place_jar_lamps(bpy.context.scene, **kwargs)
    assert sorted(obj.name for obj in bpy.data.objects) == names


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "caustic_cones", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("args", [["--out", "x.txt"], ["--naves", "7-2"], ["--roof-height", "20"],
                                  ["--section", "nowhere"], ["--bays", "abc"]])
def test_mosque_verb_exits_2_on_bad_arguments(tmp_path, args):
    if "--out" not in args:
        args = ["--out", str(tmp_path / "m.blend"), *args]
    result = _cli("mosque", *args)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith(("error:", "usage:")) or "error" in result.stderr
    assert not (tmp_path / "m.blend").exists()


def test_mosque_verb_builds_a_file_with_lamps(tmp_path):
    out = tmp_path / "hall.blend"
    result = _cli("mosque", "--out", str(out), "--section", "test", "--jar-lamps", "--lamp-spacing", "6", "--bake")
    assert result.returncode == 0, result.stderr
    import json
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["jar_lamps"] == 2 and report["baked"]["drivers"] > 0
    assert out.is_file() and not (tmp_path / "hall.blend.tmp.blend").exists()


def test_lamp_operators_report_errors_and_cancel(addon):
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test", naves="5-5")          # the axial nave only
    names = sorted(obj.name for obj in bpy.data.objects)
    with pytest.raises(RuntimeError, match="no lateral bay"):
        bpy.ops.caustic_cones.place_jar_lamps()
    assert sorted(obj.name for obj in bpy.data.objects) == names
    assert bpy.ops.caustic_cones.place_polycandela(large=0) == {"FINISHED"}


def test_cordoba_panel_offers_every_step_and_counts_the_lamps(addon):
    import types

    from recording_layout import RecordingLayout

    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.blender.hall.operators import VIEW3D_PT_caustic_cones_cordoba

    bpy.ops.caustic_cones.build_mosque(section="test")
    lamps_place.place_jar_lamps(bpy.context.scene, spacing=6.0)
    layout = RecordingLayout()
    panel = types.SimpleNamespace(layout=layout)
    VIEW3D_PT_caustic_cones_cordoba.draw(panel, types.SimpleNamespace(scene=bpy.context.scene))
    ops = layout.operators()
    for idname in ("caustic_cones.build_mosque", "caustic_cones.place_jar_lamps", "caustic_cones.place_polycandela",
                   "caustic_cones.lux_map", "caustic_cones.bake_lights"):
        assert idname in ops
        assert getattr(bpy.ops.caustic_cones, idname.split(".")[1]).idname()
    assert "2 jar lamps, 0 cups" in layout.labels()


def test_bake_turns_an_animated_flame_power_into_energy_keyframes(addon):
    bpy = addon
    from caustic_cones.blender.light import bake as lamps_bake
    from caustic_cones.blender.lamps import place as lamps_place

    scene = bpy.context.scene
    bpy.ops.caustic_cones.build_mosque(section="test")
    lamps_place.place_jar_lamps(scene, spacing=6.0, share=False)
    cone = next(o for o in scene.objects if o.get("cc_role") == "jar_lamp" and o.type == "LIGHT")
    child = cone.children[0]
    settings = cone.data.caustic_cone
    scene.frame_start, scene.frame_end = 1, 3
    for frame, power in ((1, 0.01), (3, 0.03)):
        settings.power = power
        cone.data.keyframe_insert("caustic_cone.power", frame=frame)
    driven = {}
    for frame in (1, 2, 3):
        scene.frame_set(frame)
        driven[frame] = child.data.energy
    assert driven[3] == pytest.approx(3 * driven[1], rel=1e-5)
    stats = lamps_bake.bake_scene(scene)
    assert stats["frames"] == 3
    assert not any(lamps_bake._reads_caustic_cone(fc) for fc in (child.data.animation_data.drivers or []))
    for frame in (1, 2, 3):
        scene.frame_set(frame)
        assert child.data.energy == pytest.approx(driven[frame], rel=1e-6)


def test_full_hall_with_over_300_cones_renders_in_cycles(addon):
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.blender.measure.floor_render import render_to_array

    scene = bpy.context.scene
    bpy.ops.caustic_cones.build_mosque(section="full")
    stats = lamps_place.place_polycandela(scene, models=False)
    assert stats["cones"] >= 300
    scene.render.resolution_x, scene.render.resolution_y = 16, 9
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.cycles.samples = 1
    image, _ = render_to_array(scene)
    assert np.isfinite(image).all() and image.max() > 0


@pytest.mark.parametrize("operator, settings", [
    ("place_jar_lamps", {"height": 1.0}), ("place_jar_lamps", {"height": 4.5}), ("place_jar_lamps", {"spacing": 0.2}),
    ("place_polycandela", {"height": 7.0}), ("place_polycandela", {"height": 1.5}),
])
def test_a_lamp_setting_past_its_limits_is_refused_not_clamped(addon, operator, settings):
    """Blender clamps a value at a property's hard limit without a word (a 1 m jar lamp hung at 2 m): the limits
    are soft, and the placement refuses what lies past them."""
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test")
    before = datablock_counts(bpy)
    with pytest.raises(RuntimeError, match=r"must be a finite number in \[") as error:
        getattr(bpy.ops.caustic_cones, operator)(**settings)
    assert "\n" not in str(error.value).strip().split("Error: ", 1)[-1]
    assert datablock_counts(bpy) == before


def test_a_compared_setup_past_its_limits_is_refused(addon):
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test")
    settings = bpy.context.scene.caustic_cones_lux
    settings.a_jar_height = 1.0
    assert settings.a_jar_height == pytest.approx(1.0)          # kept as typed, not clamped to 2 m
    before = datablock_counts(bpy)
    with pytest.raises(RuntimeError, match=r"jar_height must be a finite number in \[2, 4\], got 1.0"):
        bpy.ops.caustic_cones.compare_setups()
    assert datablock_counts(bpy) == before
