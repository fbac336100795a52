"""Vessels nobody photographed: the cone from the description's ray optics against the rig's Mitsuba trace.

For each drawn vessel of ``captures/vessels/vessels.toml`` (a tulip, a bell jar, a globe with
a neck, a beaker, a lamp with a stem) at three fills and three mounting heights:

* truth: the rig's light tracing of the description (:func:`caustic_cones.rig.references.render_reference`,
  Mitsuba 3 ``ptracer`` on the revolved meshes, two independent halves, 4x the map resolution,
  azimuthally averaged), cached in ``captures/vessels/<fixture>-<fill>-<height>/``;
* prediction: ``floor-map --apparatus captures/vessels/vessels.toml --fixture NAME --fill W --height H``
  (:func:`caustic_cones.lamp_profiles.description.apparatus_floor_map`: the numpy ray optics of the same description,
  no photograph);
* score: relative L2 of the prediction against the truth on the same map grid
  (:func:`caustic_cones.evaluate.metrics.relative_l2`), with the truth's own noise beside it.

    python -m caustic_cones.evaluate.validate.vessels render [--budget 40]   # the Mitsuba traces (slow, cached)
    python -m caustic_cones.evaluate.validate.vessels report                 # reports/validation/vessels.md + .json
    python -m caustic_cones.evaluate.validate.vessels time [--only tulip bell stem]   # the command as a process, 3 runs

Also measured here: how much a description-only cone changes when the description is off by what
a drawing of a museum lamp carries (see ``TOLERANCES``), the lower of the two uncertainties a
description-only cone carries (the other, how far a description alone is from a real lamp, is the
departed-lamp study's: ``lamp_profiles.description.DESCRIPTION_UNCERTAINTY``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from ...lamp_profiles.description import DESCRIPTION_UNCERTAINTY
from .. import ROOT

VESSELS_FILE = os.path.join(ROOT, "captures", "vessels", "vessels.toml")
TRUTH_FOLDER = os.path.join(ROOT, "captures", "vessels")
REPORT_FOLDER = os.path.join(ROOT, "reports", "validation")
SHAPES = ("tulip", "bell", "globe_neck", "beaker", "stem")
FILLS = (0.0, 0.5, 0.9)
# (mounting height m, map extent m): the extent holds the caustic out to ~55 deg from the axis
HEIGHTS = ((0.1524, 1.2), (0.381, 1.2), (1.0, 3.0))
RESOLUTION = 128
PROCESS_TIMED = ("tulip", "bell", "stem")      # vessels whose prediction is timed as a whole process, 3 runs each
TARGET_NOISE = 0.03
TARGET_REL_L2 = 0.05


def truth_id(fixture, fill, height):
    return f"{fixture}-{fill:g}-{height:g}"


def all_cases():
    """[(id, fixture, fill, height, extent)] of the study."""
    return [(truth_id(f, w, h), f, w, h, e) for f in SHAPES for w in FILLS for h, e in HEIGHTS]


def render(args):
    """Light-trace every missing truth (finished folders are kept), niced by the caller."""
    from ...core.apparatus import load_apparatus
    from ...rig.references import render_reference

    app = load_apparatus(args.apparatus)
    os.makedirs(args.out, exist_ok=True)
    for index, (ident, fixture, fill, height, extent) in enumerate(all_cases()):
        if args.only and args.only not in ident:
            continue
        if os.path.isfile(os.path.join(args.out, ident, "reference.toml")):
            continue
        s = render_reference(app, fixture, fill, height, extent, args.out, 1600 + index, budget_s=args.budget,
                             resolution=RESOLUTION, target_noise=TARGET_NOISE)
        print(f"{s['id']}\t{s['seconds']:.1f} s\t{s['passes']} passes\tnoise {100 * s['noise']:.2f} %\t"
              f"flux on map {s['flux']:.4f} W", flush=True)
    return 0


# a museum drawing's tolerances: (label, dotted key in the fixture table or the apparatus, change)
TOLERANCES = (
    ("glass index +0.02", "glass_ior", 0.02),
    ("vessel 2 % larger", "scale", 1.02),
    ("flame radius +1 mm", "flame.radius", 0.001),
    ("flame 2 mm higher", "flame.center_above_oil", 0.002),
    ("water 2 mm lower", "liquid.headroom", 0.002 / 0.5),
)
TOLERANCE_FILL, TOLERANCE_HEIGHT, TOLERANCE_EXTENT = 0.5, 0.381, 1.2


def _departed(app, fixture, key, change):
    """A copy of the apparatus with one tolerance applied to ``fixture``."""
    from ...core.apparatus import Apparatus, build_fixture

    d = app.to_dict()
    table = {**d["fixtures"][fixture]["params"], "description": d["fixtures"][fixture]["description"]}
    if key == "glass_ior":
        table["glass_ior"] = table.get("glass_ior", app.materials.glass_ior) + change
    elif key == "scale":
        table["outer"] = [[r * change, z * change] for r, z in table["outer"]]
        table["inner"] = [[r * change, z * change] for r, z in table["inner"]]
    else:
        section, name = key.split(".")
        d[section][name] += change
    d["fixtures"][fixture] = build_fixture(fixture, table, "tolerance").to_dict()
    return Apparatus.from_dict(d)


def tolerance_study(app):
    """[(fixture, tolerance label, rel L2 of the map change)] at fill 0.5, 0.381 m (same rays' seed)."""
    from ...lamp_profiles import description
    from ..metrics import relative_l2

    rows = []
    for fixture in SHAPES:
        nominal, _ = description.apparatus_floor_map(app, fixture, TOLERANCE_FILL, TOLERANCE_HEIGHT,
                                           extent=TOLERANCE_EXTENT, res=RESOLUTION)
        for label, key, change in TOLERANCES:
            moved, _ = description.apparatus_floor_map(_departed(app, fixture, key, change), fixture, TOLERANCE_FILL,
                                             TOLERANCE_HEIGHT, extent=TOLERANCE_EXTENT, res=RESOLUTION)
            rows.append((fixture, label, relative_l2(moved, nominal)))
    return rows


def _cpu_seconds():
    """CPU seconds of this process and of its finished worker processes."""
    import resource

    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timing(app, repeat=3):
    """[(fixture, median wall s, median CPU s, map noise)] of one prediction (fill 0.5, 2 m, 256^2 map)."""
    from ...lamp_profiles import description
    from ..metrics import relative_l2

    rows = []
    for fixture in SHAPES:
        wall, cpu, maps = [], [], []
        for k in range(repeat):
            w0, c0 = time.perf_counter(), _cpu_seconds()
            image, _ = description.apparatus_floor_map(app, fixture, 0.5, 2.0, extent=1.2, res=256, seed=description.SEED + k)
            wall.append(time.perf_counter() - w0)
            cpu.append(_cpu_seconds() - c0)
            maps.append(image)
        noise = float(np.median([relative_l2(maps[i], maps[j]) for i, j in ((0, 1), (0, 2), (1, 2))]) / np.sqrt(2))
        rows.append((fixture, float(np.median(wall)), float(np.median(cpu)), noise))
    return rows


def process_timing(fixtures, repeat=3, apparatus=VESSELS_FILE):
    """[(fixture, [(wall s, user + system CPU s, system CPU s) per run])] of the whole command as a fresh process:
    ``floor-map --apparatus FILE --fixture NAME --fill 0.5 --height 2`` (imports, the description, the workers, the
    map and the EXR included)."""
    import resource
    import subprocess
    import tempfile

    rows = []
    with tempfile.TemporaryDirectory(prefix="vessel-time-") as folder:
        for fixture in fixtures:
            runs = []
            for _ in range(repeat):
                command = [sys.executable, "-m", "caustic_cones", "floor-map", "--apparatus", apparatus,
                           "--fixture", fixture, "--fill", "0.5", "--height", "2", "--out",
                           os.path.join(folder, "map.exr")]
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                start = time.perf_counter()
                subprocess.run(command, cwd=ROOT, check=True, capture_output=True)
                wall = time.perf_counter() - start
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                system = after.ru_stime - before.ru_stime
                runs.append((wall, after.ru_utime - before.ru_utime + system, system))
            rows.append((fixture, runs))
    return rows


def process_timing_lines(rows):
    """Markdown table of :func:`process_timing`'s rows."""
    lines = ["| vessel | wall s (each run) | CPU s, user + system (each run) | of which system |", "|---|---|---|---|"]
    for fixture, runs in rows:
        lines.append(f"| {fixture} | {', '.join(f'{w:.2f}' for w, _, _ in runs)} | "
                     f"{', '.join(f'{c:.2f}' for _, c, _ in runs)} | {', '.join(f'{y:.2f}' for _, _, y in runs)} |")
    return lines


def evaluate(app, folder):
    """[dict] per case: prediction against the cached truth."""
    from ...lamp_profiles import description
    from ...rig.references import load_reference
    from ..metrics import flux_error, relative_l2

    rows = []
    for ident, fixture, fill, height, extent in all_cases():
        path = os.path.join(folder, ident)
        if not os.path.isfile(os.path.join(path, "reference.toml")):
            rows.append({"id": ident, "fixture": fixture, "fill": fill, "height": height, "missing": True})
            continue
        truth, settings = load_reference(path)
        image, _ = description.apparatus_floor_map(app, fixture, fill, height, extent=extent, res=truth.shape[0])
        rows.append({"id": ident, "fixture": fixture, "fill": fill, "height": height, "extent": extent,
                     "rel_l2": relative_l2(image, truth), "flux_error": flux_error(image, truth),
                     "truth_noise": float(settings["render"]["noise_reached"]),
                     "truth_seconds": float(settings["render"]["seconds"])})
    return rows


def write_report(rows, tolerances, times, out, process_times=()):
    """reports/validation/vessels.md and vessels.json (``process_times``: :func:`process_timing`'s rows)."""
    from ...lamp_profiles import description

    done = [r for r in rows if not r.get("missing")]
    per_shape = {}
    for fixture in SHAPES:
        values = [r["rel_l2"] for r in done if r["fixture"] == fixture]
        if values:
            per_shape[fixture] = {"median": float(np.median(values)), "worst": float(np.max(values)),
                                  "cases": len(values)}
    overall = float(np.median([r["rel_l2"] for r in done])) if done else float("nan")
    drawing_tolerance = float(np.median([t[2] for t in tolerances])) if tolerances else None
    summary = {"median_rel_l2": overall, "target": TARGET_REL_L2, "cases": len(done), "missing": len(rows) - len(done),
               "per_shape": per_shape, "rays": description.RAYS,
               "provisional_uncertainty_rel_l2": drawing_tolerance,
               "tolerances": [{"fixture": f, "tolerance": label, "rel_l2": v} for f, label, v in tolerances],
               "timing": [{"fixture": f, "wall_s": w, "cpu_s": c, "map_noise": n} for f, w, c, n in times],
               "process_timing": [{"fixture": f, "runs": [{"wall_s": w, "cpu_s": c, "system_s": y} for w, c, y in runs]}
                                  for f, runs in process_times],
               "cases_detail": rows}
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "vessels.json"), "w", encoding="utf-8") as handle:
        json.dump(summary, handle, indent=1)
    lines = [
        "# Vessels nobody photographed: the description's ray optics against the rig's light tracing",
        "",
        "Regenerate: `make vessels` (`python -m caustic_cones.evaluate.validate.vessels render`, then `... report`).",
        "Five drawn vessels of `captures/vessels/vessels.toml` (a tulip, a bell jar, a globe with a neck, a 9 cm",
        "beaker with its own glass index, a lamp with a solid stem) at fills 0, 0.5, 0.9 and mounting heights",
        "0.1524 m, 0.381 m (1.2 m map) and 1 m (3 m map), 128² maps. Prediction: `floor-map --apparatus",
        "captures/vessels/vessels.toml --fixture NAME --fill W --height H` (`caustic_cones.lamp_profiles.description`, "
        f"{description.RAYS} rays, numpy); truth: the rig's Mitsuba 3 light tracing of the same description",
        "(`caustic_cones.rig.references.render_reference`, two independent halves at 4x resolution, azimuthally",
        f"averaged, stopped at {100 * TARGET_NOISE:.0f} % relative noise or its time budget; cached in `captures/vessels/`).",
        "Both tracers read the same description, so this checks the prediction's physics and noise, not how far",
        "a description is from a real lamp (see *Uncertainty* below).",
        "",
        f"**Median relative L2 over {len(done)} cases: {100 * overall:.1f} %** (target ≤ {100 * TARGET_REL_L2:.0f} %: "
        f"{'met' if overall <= TARGET_REL_L2 else '**not met**'}).",
        "",
        "| vessel | cases | median rel. L2 | worst |",
        "|---|---|---|---|",
    ]
    for fixture, v in per_shape.items():
        lines.append(f"| {fixture} | {v['cases']} | {100 * v['median']:.1f} % | {100 * v['worst']:.1f} % |")
    lines += ["", "Every case (truth noise: the rig's relative RMS noise of its mean on pixels ≥ 5 % of the peak):", "",
              "| case | rel. L2 | flux error | truth noise | truth trace s |", "|---|---|---|---|---|"]
    for r in rows:
        if r.get("missing"):
            lines.append(f"| {r['id']} | not traced | | | |")
        else:
            lines.append(f"| {r['id']} | {100 * r['rel_l2']:.1f} % | {100 * r['flux_error']:+.1f} % | "
                         f"{100 * r['truth_noise']:.1f} % | {r['truth_seconds']:.0f} |")
    lines += ["", "## Time of one prediction", "",
              "`floor-map --apparatus captures/vessels/vessels.toml --fixture NAME --fill 0.5 --height 2` (the map step,",
              f"256², {description.RAYS} rays over {description.WORKERS} processes, median of 3 seeds; wall time on the "
              "shared 2-core machine while other jobs ran, and the CPU time of the process and its workers: on an idle",
              "machine the wall time is about half the CPU time). Map noise: relative L2 between two seeds / √2.", "",
              "| vessel | wall s | CPU s | map noise |", "|---|---|---|---|"]
    for f, w, c, n in times:
        lines.append(f"| {f} | {w:.2f} | {c:.2f} | {100 * n:.1f} % |")
    if process_times:
        lines += ["", "The whole command as a fresh process (`python -m caustic_cones.evaluate.validate.vessels time`: imports, the "
                  "description, the two workers, the map and the EXR; wall and the CPU of the process and its workers, "
                  f"1-minute load {os.getloadavg()[0]:.1f} at the end):", ""] + process_timing_lines(process_times)
    lines += ["", "## Uncertainty", "",
              "How far a description alone is from a real lamp is what the departed-lamp study measures "
              "([README.md](README.md) section 8: the description's cone against lamps that depart from it, "
              f"median relative L2 {100 * DESCRIPTION_UNCERTAINTY['relative_l2']:.1f} % in the far field, "
              f"{100 * DESCRIPTION_UNCERTAINTY['captured_heights_relative_l2']:.1f} % at the captured heights); a "
              "description-only "
              "cone carries it (`floor-map`'s JSON line, the profile's provenance, the panel). A lamp built within "
              "a museum drawing's tolerances is nearer: the median relative L2 change of the predicted map (fill "
              "0.5, 0.381 m) when the description is off by those tolerances is "
              + (f"**{100 * drawing_tolerance:.1f} %**" if drawing_tolerance is not None else "(not measured)") + ":", "",
              "| vessel | tolerance | map change (rel. L2) |", "|---|---|---|"]
    for f, label, v in tolerances:
        lines.append(f"| {f} | {label} | {100 * v:.1f} % |")
    lines.append("")
    with open(os.path.join(out, "vessels.md"), "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines))
    return summary


def report(args):
    from ...core.apparatus import load_apparatus

    app = load_apparatus(args.apparatus)
    rows = evaluate(app, args.out)
    tolerances = tolerance_study(app)
    times = timing(app)
    summary = write_report(rows, tolerances, times, args.report,
                           process_timing(PROCESS_TIMED, apparatus=args.apparatus))
    print(f"median rel L2 {100 * summary['median_rel_l2']:.2f} % over {summary['cases']} cases "
          f"({summary['missing']} not traced); drawing-tolerance uncertainty "
          f"{100 * summary['provisional_uncertainty_rel_l2']:.1f} %")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="Mitsuba traces of the vessels (cached in captures/vessels/)")
    r.add_argument("--budget", type=float, default=40.0, help="light-tracing seconds per case (default 40)")
    r.add_argument("--only", default=None, help="render only ids containing this text")
    rep = sub.add_parser("report", help="reports/validation/vessels.md from the cached traces")
    rep.add_argument("--report", default=REPORT_FOLDER)
    for p in (r, rep):
        p.add_argument("--apparatus", default=VESSELS_FILE)
        p.add_argument("--out", default=TRUTH_FOLDER, help="folder of the cached traces")
    t = sub.add_parser("time", help="the floor-map command of one prediction as a process (wall, CPU), 3 runs")
    t.add_argument("--only", nargs="*", default=list(PROCESS_TIMED), choices=SHAPES)
    t.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    if args.command == "time":
        print("\n".join(process_timing_lines(process_timing(args.only, args.repeat))))
        return 0
    return render(args) if args.command == "render" else report(args)


if __name__ == "__main__":
    sys.exit(main())
