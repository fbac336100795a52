"""`python -m caustic_cones.evaluate.validate.fill_grid_check`: is the shipped fill grid fine enough? -> reports/validation/fill_grid.md

For every shipped fixture and every ``--every``-th mid-grid fill m (halfway between two nodes of the shipped grid,
``data/ray_optics_fills.npz``, step h) the model engine's floor map (``evaluate.model_maps.profile_set_floor_map``: the fitted
profiles of captures/fits, the default "physical" fill prediction) with the ray optics interpolated in the grid
(:mod:`caustic_cones.lamp_profiles.fill_grid`) is scored against the same map with the ray optics traced at m
(``raytrace.prior``, the same rays and seed a prediction traced before the grid):

    rel. L2 = ||E_grid - E_traced|| / ||E_traced||     over 128 x 128 pixels,

on level floors at the capture heights (ground, 6 in, 15 in: 1.2 m maps) and at 1, 2 and 3 m (3, 5.5 and 8 m
maps, as the validation's far-field references). The same for the grid of step 2h made of every other node
(scored at the nodes in between, which are traced anyway), with the intensity interpolated by displacement
(the shipped grid interpolates I linearly: displacement did worse at every step measured). Beside them: the Monte Carlo noise of one trace (rel. L2 between the traces of
seeds ``SEED`` and ``SEED + 1`` at a few mid fills, / sqrt 2; a difference of two independent traces is
sqrt 2 noisier than one), and the model's error against the light-traced truth from
reports/validation/results.json (far field at the uncaptured fill 0.7; leave one fill out at the capture heights).
The traced priors come from ``--prior-cache`` (default captures/.cache/priors; traced there when missing).
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

from ...core.atomic import write_text
from ...core.errors import InputError
from .. import model_maps
from ...lamp_profiles import raytrace
from ...lamp_profiles.fill_grid import DEFAULT_INTENSITY_INTERPOLATION, FillGrid
from ...lamp_profiles.predict import PREDICT_RAYS, ProfileSet
from .. import ROOT
from ..floor_map import FITTED_FOLDERS
from ..metrics import relative_l2
from .compute import PRIOR_CACHE

REPORT = os.path.join(ROOT, "reports", "validation", "fill_grid.md")
RESULTS = os.path.join(ROOT, "reports", "validation", "results.json")
RES = 128
FAR_HEIGHTS = ((1.0, 3.0), (2.0, 5.5), (3.0, 8.0))        # (height m, map side m)
CAPTURE_EXTENT = 1.2
NOISE_FILLS = 2              # mid fills per fixture whose trace is repeated with another seed


def heights(profiles, fixture):
    """[(height m, map side m, group)] of the comparison: the fixture's capture heights, then the far ones."""
    captured = sorted({h for p in profiles.profiles[fixture].values() for h in p.provenance.get("heights_m", [])})
    return [(h, CAPTURE_EXTENT, "captured") for h in captured] + [(h, e, "far") for h, e in FAR_HEIGHTS]


def maps(profiles, fixture, fill, rows):
    return [model_maps.profile_set_floor_map(profiles, fixture, fill, h, 0.0, extent, RES)[0] for h, extent, _ in rows]


def traced_set(fitted, apparatus, cache, priors):
    """A ProfileSet that uses the given traced ``priors`` {(fixture, fill): Prior} (and traces any other)."""
    profiles = ProfileSet(list(fitted), apparatus, prior_cache=cache, fill_grid=False)
    for (fixture, fill), prior in priors.items():
        profiles.use_prior(fixture, fill, prior)
    return profiles


def compare(fitted, apparatus, fixture, fills, cache, variants, rows, progress):
    """{variant label: {fill: [rel. L2 per row]}} of grid interpolations against direct traces at ``fills``;
    ``variants`` = [(label, FillGrid, intensity interpolation)] (the traced maps are made once per fill)."""
    out = {label: {} for label, _, _ in variants}
    for fill in fills:
        traced = raytrace.prior(apparatus.configuration(fixture, float(fill), 0.0), PREDICT_RAYS, cache=cache)
        reference = maps(traced_set(fitted, apparatus, cache, {(fixture, fill): traced}), fixture, fill, rows)
        for label, grid, method in variants:
            interpolated = grid.prior(fixture, fill, method)
            mine = maps(traced_set(fitted, apparatus, cache, {(fixture, fill): interpolated}), fixture, fill, rows)
            out[label][float(fill)] = [relative_l2(x, y) for x, y in zip(mine, reference)]
            progress(f"{fixture} fill {fill:.4f} ({label}): "
                     + ", ".join(f"{100 * e:.2f}" for e in out[label][float(fill)]) + " %")
    return out


def noise(fitted, apparatus, fixture, fills, cache, rows, progress):
    """{fill: [rel. L2 between the maps of two seeds' traces / sqrt 2 per row]}."""
    out = {}
    for fill in fills:
        configuration = apparatus.configuration(fixture, float(fill), 0.0)
        one = raytrace.prior(configuration, PREDICT_RAYS, cache=cache)
        two = raytrace.prior(configuration, PREDICT_RAYS, seed=raytrace.SEED + 1, cache=cache)
        a = maps(traced_set(fitted, apparatus, cache, {(fixture, fill): one}), fixture, fill, rows)
        b = maps(traced_set(fitted, apparatus, cache, {(fixture, fill): two}), fixture, fill, rows)
        out[float(fill)] = [relative_l2(x, y) / math.sqrt(2) for x, y in zip(a, b)]
        progress(f"{fixture} fill {fill:.4f} (noise): " + ", ".join(f"{100 * e:.2f}" for e in out[float(fill)]) + " %")
    return out


def coarser(grid):
    """The grid of every other node (step 2h) and the fills between its nodes (the shipped odd nodes)."""
    keep = slice(0, None, 2)
    fixtures = {name: {k: (v if k == "key" else np.asarray(v)[keep]) for k, v in table.items()}
                for name, table in grid.fixtures.items()}
    return FillGrid(grid.fills[keep], grid.theta, grid.depth_theta, fixtures, grid.settings), grid.fills[1::2]


def model_error(results_path=RESULTS):
    """The model's error against truth (reports/validation/results.json): {"far": [...], "captured": [...]}."""
    with open(results_path, encoding="utf-8") as handle:
        results = json.load(handle)
    far = [row["rel_l2"] for key, row in results["far_field"].items() if abs(row["fill"] - 0.7) < 1e-9]
    loo = [row["physical"]["rel_l2"] for row in results["loo_fill"].values()]
    return {"far": far, "captured": loo}


def summarise(errors, rows, group):
    columns = [i for i, row in enumerate(rows) if row[2] == group]
    values = np.array([[e[i] for i in columns] for e in errors.values()])
    return float(np.median(values)), float(values.max()), float(np.percentile(values, 95))


def run(args, progress):
    from ...core.apparatus import load_apparatus
    from ...data import FILL_GRID

    apparatus = load_apparatus()
    fitted = ProfileSet.load(args.profiles or FITTED_FOLDERS, apparatus)
    grid = FillGrid.load(args.grid or FILL_GRID)
    coarse, coarse_fills = coarser(grid)
    steps = sorted({round(float(d), 6) for d in np.diff(grid.fills)})
    mid = 0.5 * (grid.fills[:-1] + grid.fills[1:])
    start = time.process_time()
    table = {}
    for fixture in sorted(grid.fixtures):
        if fixture not in fitted.profiles:
            continue
        rows = heights(fitted, fixture)
        profiles = fitted.profiles[fixture].values()
        entry = {"rows": rows}
        entry.update(compare(profiles, apparatus, fixture, mid[::args.every], args.prior_cache,
                             [("shipped", grid, DEFAULT_INTENSITY_INTERPOLATION)], rows, progress))
        entry.update(compare(profiles, apparatus, fixture, coarse_fills[::args.every], args.prior_cache,
                             [("coarse_displacement", coarse, "displacement"), ("coarse_linear", coarse, "linear")],
                             rows, progress))
        scored = mid[::args.every]
        noise_fills = scored[np.linspace(0, scored.size - 1, NOISE_FILLS + 2).round().astype(int)[1:-1]]
        entry["noise"] = noise(profiles, apparatus, fixture, noise_fills, args.prior_cache, rows, progress)
        table[fixture] = entry
    model = model_error()
    seconds = time.process_time() - start
    return {"steps": steps, "fills": grid.fills.size, "every": args.every, "fixtures": table, "model": model, "cpu_seconds": seconds,
            "grid_bytes": os.path.getsize(args.grid or FILL_GRID)}


def report(result):
    steps = " and ".join(f"{s:g}" for s in result["steps"])
    model = result["model"]
    lines = [
        "# Any fill: the ray optics on a grid of fills (issue 17, item 3)",
        "",
        "Written by `python -m caustic_cones.evaluate.validate.fill_grid_check` (see its docstring for the method) from the "
        f"shipped grid `caustic_cones/data/ray_optics_fills.npz` ({result['fills']} fills, steps {steps}, "
        f"{result['grid_bytes'] / 1024:.0f} KiB; "
        "regenerate with `make fill-grid`) and the fits of captures/fits. "
        f"{int(result['cpu_seconds'])} CPU s.",
        "",
        "Rel. L2 of the model engine's floor map with the ray optics interpolated in the grid against the same map "
        "with the ray optics traced at that fill (200 000 rays), level floors, 128 x 128; median / 95th percentile / "
        f"worst over one mid-grid fill in {result['every']}; *captured* = the capture heights (ground, 6 in, 15 in; 1.2 m maps), "
        "*far* = 1, 2, 3 m (3, 5.5, 8 m maps). Noise = one trace's own Monte Carlo noise (two seeds, / sqrt 2): an "
        "interpolation between two traced nodes with no error at all would still differ from a trace by about "
        "1.2 x that (the trace's noise plus the interpolant's, 0.7 x at mid-grid): the nodes and the direct trace share "
        "the seed, but their random streams part at the first ray whose path differs (each bounce draws one number "
        "per live ray), so their noise is independent. Against the truth an interpolated prediction carries 0.7 x a "
        "trace's noise plus the interpolation's own error; a traced one carries 1 x the noise.",
        "",
        "| fixture | grid | intensity | fills | captured median / p95 / worst | far median / p95 / worst |",
        "|---|---|---|---|---|---|",
    ]
    for fixture, entry in result["fixtures"].items():
        rows = entry["rows"]
        for name, label, method in (("shipped", "shipped", DEFAULT_INTENSITY_INTERPOLATION),
                                    ("coarse_displacement", "every other node", "displacement"),
                                    ("coarse_linear", "every other node", "linear"),
                                    ("noise", "one trace's noise", "")):
            cells = []
            for group in ("captured", "far"):
                median, worst, p95 = summarise(entry[name], rows, group)
                cells.append(f"{100 * median:.2f} / {100 * p95:.2f} / {100 * worst:.2f} %")
            lines.append(f"| {fixture} | {label} | {method} | {len(entry[name])} | {cells[0]} | {cells[1]} |")
    far, captured = model["far"], model["captured"]
    lines += [
        "",
        "The model's own error against the light-traced truth (reports/validation/results.json, `make validate`): far "
        f"field at the uncaptured fill 0.7 (1 m and 3 m), median {100 * float(np.median(far)):.1f} %, range "
        f"{100 * min(far):.1f}-{100 * max(far):.1f} % ({len(far)} references); leave one fill out at the capture "
        f"heights (the ray optics at fill 0.5), median {100 * float(np.median(captured)):.1f} %, range "
        f"{100 * min(captured):.1f}-{100 * max(captured):.1f} % ({len(captured)} captures).",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None, help="fill grid .npz (default the shipped one)")
    parser.add_argument("--profiles", default=None, help="fitted profiles (default captures/fits)")
    parser.add_argument("--prior-cache", default=PRIOR_CACHE, help="folder of traced priors (default captures/.cache/priors)")
    parser.add_argument("--every", type=int, default=3, help="score every Nth mid-grid fill (default 3)")
    parser.add_argument("--report", default=REPORT, help="Markdown report (default reports/validation/fill_grid.md)")
    parser.add_argument("--from-json", default=None, help="rewrite the report from a previous run's JSON")
    args = parser.parse_args(argv)
    try:
        if args.from_json:
            with open(args.from_json, encoding="utf-8") as handle:
                result = json.load(handle)
        else:
            result = run(args, lambda line: print(line, file=sys.stderr))
    except (InputError, OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if not args.from_json:
        write_text(os.path.splitext(args.report)[0] + ".json", json.dumps(result, indent=1) + "\n")
    write_text(args.report, report(result))
    print(f"wrote {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
