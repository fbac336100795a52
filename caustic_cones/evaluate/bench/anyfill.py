"""The bench's any-fill rows: `floor-map --engine model` as a process at fills no capture saw.

Each case runs ``python -m caustic_cones floor-map --engine model --fixture round --fill F --height H --tilt T``
(256 x 256, the contract's default) as a fresh process, ``repeats`` times, and records its wall time and its
process time (user + system CPU of the child, ``resource.getrusage(RUSAGE_CHILDREN)``), median of the repeats.
The round globe is the fixture whose ray optics costs most to trace (200 000 rays a fill); with
the shipped fill grid (:mod:`caustic_cones.lamp_profiles.fill_grid`) nothing is traced. Target: ≤ 1 s of
process time at any fill, height and tilt.

The package is timed as installed: before the cases, ``python -m compileall -q caustic_cones`` writes its
bytecode into the usual ``__pycache__`` folders (compileall writes even under PYTHONDONTWRITEBYTECODE=1, which
only stops the import system from writing, not from reading), as pip does at install and Python itself does at
a package's first import wherever that variable is unset. Without it, an environment that sets the variable
(this one does) recompiles the package's modules in every process, CPU that an installed add-on never pays.

And the lamp a user places: :mod:`caustic_cones.blender.bench.predicted_lamp` (a fresh process making one
Caustic Cone predicted for the fixture, a fill and a 3 m hanging height, as the Light panel and the placement
operators do) at the captured fill 0.5 and at the fills 0.25 and 0.7: wall and process time of the lamp (the
prediction and the light), median of the repeats. Target: a new fill as fast as a captured one.
"""
import os
import resource
from statistics import median
import subprocess
import sys
import tempfile
import time

from ...core.errors import InputError
from .. import ROOT

FIXTURE = "round"
CASES = [(fill, height, tilt) for fill in (0.25, 0.7) for height in (0.381, 2.0) for tilt in (0.0, 30.0)]
QUICK_CASES = CASES[:1]
LAMP_FILLS = (0.5, 0.25, 0.7)
QUICK_LAMP_FILLS = (0.7,)
LAMP_HEIGHT = 3.0


def _failed(what, done):
    """A child's one-line refusal (exit 2: a full disk, a bad file) is the bench's; anything else is a bug."""
    lines = done.stderr.strip().splitlines()
    if done.returncode == 2 and lines and lines[-1].startswith("error: "):
        raise InputError(f"{what}, run by the bench: {lines[-1][len('error: '):]}")
    raise RuntimeError(f"{what} failed ({done.returncode}): {lines[-1:]}")


def run_case(fill, height, tilt, folder):
    """(wall s, process CPU s) of one floor-map process."""
    out = os.path.join(folder, "map.exr")
    command = [sys.executable, "-m", "caustic_cones", "floor-map", "--engine", "model", "--fixture", FIXTURE,
               "--fill", str(fill), "--height", str(height), "--tilt", str(tilt), "--out", out]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        _failed("floor-map", done)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run_lamp(fill):
    """The JSON of one :mod:`caustic_cones.blender.bench.predicted_lamp` process."""
    import json

    command = [sys.executable, "-m", "caustic_cones.blender.bench.predicted_lamp", "--fixture", FIXTURE,
               "--fill", str(fill), "--height", str(LAMP_HEIGHT)]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        _failed("predicted_lamp", done)
    return json.loads(done.stdout.strip().splitlines()[-1])


def compile_package(folder=os.path.join(ROOT, "caustic_cones")):
    """Byte-compile the package into its ``__pycache__`` folders (module docstring: timed as installed)."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", folder], check=True, capture_output=True)


def rows(repeats, quick=False, lamps=True):
    """Bench rows (bench.CSV_FIELDS) of the any-fill cases (and, with ``lamps`` and bpy, of the placed lamps),
    the package byte-compiled first."""
    compile_package()
    out = []
    with tempfile.TemporaryDirectory(prefix="bench-anyfill-") as folder:
        for fill, height, tilt in QUICK_CASES if quick else CASES:
            walls, cpus = [], []
            for _ in range(repeats):
                wall, cpu = run_case(fill, height, tilt, folder)
                walls.append(wall)
                cpus.append(cpu)
            out.append({"method": "floor-map process, any fill", "variant": "model engine, fill grid",
                        "engine": "numpy", "param": f"{FIXTURE} fill {fill:g}, {height:g} m, tilt {tilt:g}°",
                        "value": "", "res": 256, "lamps": 1, "repeats": repeats, "seconds_median": median(walls),
                        "seconds_min": min(walls), "seconds_max": max(walls), "load1": os.getloadavg()[0],
                        "note": f"process CPU {median(cpus):.2f} s (user + system, package byte-compiled; "
                                "target ≤ 1 s)"})
    import importlib.util

    if not lamps or importlib.util.find_spec("bpy") is None:
        return out
    for fill in QUICK_LAMP_FILLS if quick else LAMP_FILLS:
        runs = [run_lamp(fill) for _ in range(repeats)]
        walls = [r["lamp_wall_s"] for r in runs]
        out.append({"method": "Caustic Cone lamp predicted at a fill (Blender)",
                    "variant": "lights.load_profile PREDICTED + add_caustic_cone", "engine": "bpy",
                    "param": f"{FIXTURE} fill {fill:g}{' (captured)' if fill == 0.5 else ''}, {LAMP_HEIGHT:g} m",
                    "value": "", "res": "", "lamps": 1, "repeats": repeats, "seconds_median": median(walls),
                    "seconds_min": min(walls), "seconds_max": max(walls), "load1": os.getloadavg()[0],
                    "note": f"process CPU {median([r['lamp_cpu_s'] for r in runs]):.2f} s, of which the "
                            f"prediction {median([r['predict_cpu_s'] for r in runs]):.2f} s"})
    return out


def main(argv=None):
    """``python -m caustic_cones.evaluate.bench.anyfill [--repeats N] [--quick] [--no-lamps]``: the any-fill rows
    alone, as a Markdown table on stdout (writes no report; ``make bench`` writes them into reports/bench). It
    byte-compiles the package first (``python -m compileall -q caustic_cones``, the module docstring says why)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m caustic_cones.evaluate.bench.anyfill", description=main.__doc__)
    parser.add_argument("--repeats", type=int, default=3, help="processes per case, median taken (default 3)")
    parser.add_argument("--quick", action="store_true", help="one case only")
    parser.add_argument("--no-lamps", action="store_true", help="leave out the Blender lamp rows")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats} must be >= 1")
    table = rows(args.repeats, args.quick, lamps=not args.no_lamps)
    print("| case | wall s (median, min-max) | note |\n|---|---|---|")
    for row in table:
        print(f"| {row['method']}: {row['param']} | {row['seconds_median']:.3f} ({row['seconds_min']:.3f}-"
              f"{row['seconds_max']:.3f}) | {row['note']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
