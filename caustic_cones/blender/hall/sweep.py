"""One set-up of a study (``scene.sweep``): build the hall, place the lamps, render the lux map, its figures.

``run_setup(spec, threads)`` is the task a sweep's workers run. bpy is one Blender per process
and not thread-safe, and a Dask worker runs its tasks in a thread of its own, so the task runs
the set-up in a fresh Python process (``python -m caustic_cones.blender.hall.sweep SPEC OUT``):
the hall is built in a factory-fresh file every time, so a set-up's numbers depend on its spec
alone, not on which worker ran it or what that worker ran before. The child is tied to the
worker (Linux: it receives SIGKILL when the worker process dies), and its answer comes back
through a private temporary folder the task removes; a worker killed mid set-up leaves no
output anywhere, and the scheduler gives the task to another worker.

The answer: 'lux' and 'smoothed' (H, W) lx, 'rows' (``scene.compare.rows`` of label 'a': every bay,
bay group and the floor), 'groups' (the lamp groups and their profile bands), 'seconds' (wall,
of the child) and 'cpu_seconds' (the child's CPU time, render threads included).
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

PACKAGE_PARENT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def compute(spec, threads=0):
    """The set-up's answer (module docstring), in this process (which imports bpy)."""
    started, cpu_started = time.perf_counter(), time.process_time()
    from ...scene.compare import rows
    from ...scene.plan import plan_for_section
    from ...scene.setup import LampSetup
    from ...scene.sweep import region_cells
    from ...scene.uncertainty import LuxEnsemble, figures
    from ..headless import fresh_file
    from .build import build_mosque
    from .compare import place_setup
    from .lux_map import lux_map

    render = spec["render"]
    scene = fresh_file(register=True)
    build_mosque(scene, plan_for_section(**spec["hall"]))
    place_setup(scene, LampSetup.from_dict(spec["setup"]))
    result = lux_map(scene, plane_height=spec["plane_height"], samples=render["samples"],
                     pixel_size=render["pixel_size"], bounces=render["bounces"], threads=threads)
    cells = region_cells(result["lux"].shape, result["extent"], result["plan"])
    ensemble = LuxEnsemble(result["halves"], result["groups"], {name: mask for name, _, _, mask in cells},
                           smooth_px=result["smooth_m"] / result["pixel_size"])
    numbers = figures([ensemble], np.random.default_rng(spec["seed"]), count=render["draws"])
    table = rows(numbers, [(name, nave, bay) for name, nave, bay, _ in cells], labels=("a",))
    return {"lux": result["lux"], "smoothed": result["smoothed"], "rows": table, "groups": result["groups"],
            "seconds": time.perf_counter() - started, "cpu_seconds": time.process_time() - cpu_started}


def _die_with_parent():
    """In the child, before exec: SIGKILL when the parent (the worker) dies (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))
    except (OSError, AttributeError):
        pass                 # not Linux: the orphan finishes its set-up into a folder nobody reads


def run_setup(spec, threads=0):
    """Run one set-up in a fresh process; its answer (module docstring). A failed child raises RuntimeError."""
    folder = tempfile.mkdtemp(prefix="caustic-cones-setup-")
    try:
        spec_path, answer_path = os.path.join(folder, "spec.json"), os.path.join(folder, "answer.npz")
        with open(spec_path, "w", encoding="utf-8") as stream:
            json.dump({"spec": spec, "threads": threads}, stream)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [PACKAGE_PARENT, env.get("PYTHONPATH")]))
        child = subprocess.run([sys.executable, "-m", __name__, spec_path, answer_path], env=env,
                               capture_output=True, text=True, preexec_fn=_die_with_parent)
        if child.returncode != 0 or not os.path.isfile(answer_path):
            lines = [line for line in (child.stderr or "").splitlines() if line.strip()]
            raise RuntimeError(f"set-up failed (status {child.returncode}): {lines[-1] if lines else 'no message'}")
        with np.load(answer_path, allow_pickle=False) as data:
            answer = json.loads(str(data["meta"]))
            answer["lux"], answer["smoothed"] = data["lux"].copy(), data["smoothed"].copy()
        return answer
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main(argv):
    spec_path, answer_path = argv
    with open(spec_path, encoding="utf-8") as stream:
        order = json.load(stream)
    answer = compute(order["spec"], order["threads"])
    meta = json.dumps({k: v for k, v in answer.items() if k not in ("lux", "smoothed")})
    with open(answer_path + ".part", "wb") as stream:
        np.savez(stream, lux=answer["lux"], smoothed=answer["smoothed"], meta=np.array(meta))
    os.replace(answer_path + ".part", answer_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
