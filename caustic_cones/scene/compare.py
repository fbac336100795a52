"""Two lamp set-ups of one hall, compared with uncertainty (bpy-free): tables, difference map, files.

Inputs are two lux-map results of the same hall and grid (``blender.hall.lux_map``: the map,
its per-group half-sample maps and each group's profile band). For every bay and for the
whole floor: the mean illuminance of A and B and B - A, and the share of the floor at or
above 5, 10 (readable) and 20 lx, each with its standard uncertainties (flame, profile,
render noise), the combined one and a 95 % interval (``scene.uncertainty``).

Files (``write_comparison``, one folder written at once through ``core.atomic``):
``a_lux.exr``, ``b_lux.exr``, ``difference.exr`` (lx, B - A; row 0 at +y of the hall),
``a_lux.png``, ``b_lux.png`` (isolux bands, ``scene.lux``), ``difference.png`` (diverging
colours: blue darker in B, red brighter, white unchanged; black lines between the bands
of ``DIFFERENCE_LEVELS``; legend strip; smoothed over ``DIFFERENCE_SMOOTH_M``), ``bays.csv`` (per bay and for the floor),
``summary.json`` and ``summary.md`` (the answer in a table a historian reads).
"""
import json
import os

import numpy as np

from ..core.atomic import replacing_folder, write_text
from ..core.exr import write_exr
from .lux import band_picture, false_colour, gaussian_blur, pixel_centres, write_png
from .uncertainty import TERMS, THRESHOLDS_LX, LuxEnsemble, figures

DIFFERENCE_LEVELS = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0)      # lx, symmetric band edges of the difference map
DIFFERENCE_SMOOTH_M = 0.75     # the difference map's picture is smoothed over this (m): a difference of two
                               # noisy maps has twice their noise, and its bands would be speckle
FLOOR = "floor"


def regions(shape, extent, plan):
    """[(name, nave, bay, mask)] of every bay cell of the map, and the whole floor (their union) last."""
    xs, ys = pixel_centres(shape, extent)
    out = []
    floor = np.zeros(shape, dtype=bool)
    for nave, bay, (cx0, cx1, cy0, cy1) in plan.bay_cells():
        mask = ((ys >= cy0) & (ys < cy1))[:, None] & ((xs >= cx0) & (xs < cx1))[None, :]
        if mask.any():
            out.append((f"{nave}.{bay}", nave, bay, mask))
            floor |= mask
    out.append((FLOOR, None, None, floor))
    return out


def ensemble(result, cells):
    return LuxEnsemble(result["halves"], result["groups"], {name: mask for name, _, _, mask in cells},
                       smooth_px=result["smooth_m"] / result["pixel_size"])


def _check_same_grid(a, b):
    if a["lux"].shape != b["lux"].shape or not np.allclose(a["extent"], b["extent"]):
        raise ValueError(f"compare: the two lux maps cover different grids ({a['lux'].shape} over {a['extent']} "
                         f"and {b['lux'].shape} over {b['extent']})")


def compare(result_a, result_b, draws=400, seed=0, flame_range=None):
    """The comparison: {'regions', 'figures' (scene.uncertainty.figures), 'difference' map, 'smoothed', 'seconds'}."""
    import time

    started = time.perf_counter()
    _check_same_grid(result_a, result_b)
    cells = regions(result_a["lux"].shape, result_a["extent"], result_a["plan"])
    ensembles = [ensemble(result_a, cells), ensemble(result_b, cells)]
    rng = np.random.default_rng(seed)
    numbers = figures(ensembles, rng, count=draws, flame_range=flame_range)
    difference = ensembles[1].lux - ensembles[0].lux
    return {"regions": [(name, nave, bay) for name, nave, bay, _ in cells], "figures": numbers,
            "difference": difference.astype(np.float32),
            "difference_smoothed": gaussian_blur(
                difference, max(result_a["smooth_m"], DIFFERENCE_SMOOTH_M) / result_a["pixel_size"]),
            "groups": {"a": result_a["groups"], "b": result_b["groups"]}, "seconds": time.perf_counter() - started}


def single(result, draws=400, seed=0, flame_range=None):
    """The figures of one lux map with their uncertainties ('a' of ``scene.uncertainty.figures``) and its regions."""
    cells = regions(result["lux"].shape, result["extent"], result["plan"])
    numbers = figures([ensemble(result, cells)], np.random.default_rng(seed), count=draws, flame_range=flame_range)
    return {"regions": [(name, nave, bay) for name, nave, bay, _ in cells], "figures": numbers}


def rows(numbers, region_names, labels=("a", "b", "difference")):
    """One dict per region: for each label, mean and share at each threshold with u per term, u, low, high."""
    out = []
    for index, (name, nave, bay) in enumerate(region_names):
        row = {"region": name, "nave": "" if nave is None else nave, "bay": "" if bay is None else bay}
        for label in labels:
            if label not in numbers:
                continue
            mean, share = numbers[label]["mean"], numbers[label]["share"]
            for key in ("value", "u", *(f"u_{t}" for t in TERMS), "low", "high", "low_at_flame", "high_at_flame"):
                row[f"{label}_mean_{key}"] = float(mean[key][index])
            for t_index, level in enumerate(THRESHOLDS_LX):
                for key in ("value", "u", *(f"u_{t}" for t in TERMS), "low", "high", "low_at_flame", "high_at_flame"):
                    row[f"{label}_share{level:g}_{key}"] = float(share[key][index, t_index])
        out.append(row)
    return out


def csv_text(table):
    columns = list(table[0])
    lines = [",".join(columns)]
    for row in table:
        lines.append(",".join(str(row[c]) if isinstance(row[c], (int, str)) else f"{row[c]:.5g}" for c in columns))
    return "\n".join(lines) + "\n"


def difference_colour(difference, scale=2):
    """RGB uint8: diverging bands of ``DIFFERENCE_LEVELS`` (blue < 0 < red), black band edges, legend strip."""
    edges = np.r_[-np.array(DIFFERENCE_LEVELS[::-1]), np.array(DIFFERENCE_LEVELS)]
    bands = np.digitize(difference, edges)                    # 0 .. 2 * len(levels)
    count = len(DIFFERENCE_LEVELS)
    strength = np.abs(np.arange(2 * count + 1) - count) / count    # 0 at the middle band, 1 at either end
    palette = np.empty((2 * count + 1, 3))
    for index in range(2 * count + 1):
        s = strength[index]
        palette[index] = (1 - s, 1 - 0.8 * s, 1.0) if index < count else (1.0, 1 - 0.8 * s, 1 - s)
    palette = (255 * np.clip(palette, 0, 1)).astype(np.uint8)
    return band_picture(bands, palette, scale)


def _interval(row, prefix, digits=2, percent=False):
    factor, unit = (100.0, " %") if percent else (1.0, "")
    value, low, high = (factor * row[f"{prefix}_{k}"] for k in ("value", "low", "high"))
    u = factor * row[f"{prefix}_u"]
    return f"{value:.{digits}f} ± {u:.{digits}f} ({low:.{digits}f} to {high:.{digits}f}){unit}"


def summary_markdown(comparison, setups, labels, settings, table, command=None, seconds=None):
    """The Markdown answer: set-ups, whole floor, terms, per bay."""
    numbers = comparison["figures"]
    floor = table[-1]
    a_label, b_label = labels
    lines = [f"# {a_label} against {b_label}", ""]
    lines += [f"* **A, {a_label}:** {setups[0].describe()}", f"* **B, {b_label}:** {setups[1].describe()}"]
    differs = setups[0].differences(setups[1])
    if differs:
        lines.append("* **What differs:** " + ", ".join(f"{k} {a} → {b}" for k, (a, b) in differs.items()))
    lines += ["", f"Horizontal illuminance on a plane {settings['plane_height']:g} m above the floor, "
              f"{settings['pixel_size']:g} m pixels, {settings['samples']} samples per pixel in two renders of half "
              f"each (different seeds), {settings['bounces']} light bounces; shares read on the map smoothed over "
              f"{settings['smooth_m']:g} m.", ""]
    if command:
        lines += ["    " + command, ""]
    if seconds is not None:
        stages = settings.get("stage_seconds") or {}
        detail = "; ".join(f"{name} {value:.1f} s" for name, value in stages.items())
        lines += [f"The comparison took {seconds:.1f} s wall ({settings.get('cpu_seconds', float('nan')):.1f} s CPU "
                  f"of this process and its render threads) on this machine" + (f" ({detail})" if detail else "")
                  + ".", ""]
    lines += ["## The whole floor", "",
              "Value ± combined standard uncertainty (95 % interval). The flame's output (5–13 lm for a 10 lm "
              "flame, a rectangular range, the same for every flame) is in every interval; the last column "
              "gives the 95 % interval if the flames gave exactly their nominal lumens.", "",
              "| figure | A | B | B − A | B − A at the nominal flame |", "|---|---|---|---|---|"]
    lines.append(f"| mean lx | {_interval(floor, 'a_mean')} | {_interval(floor, 'b_mean')} | "
                 f"{_interval(floor, 'difference_mean')} | {floor['difference_mean_low_at_flame']:.2f} to "
                 f"{floor['difference_mean_high_at_flame']:.2f} |")
    for level in THRESHOLDS_LX:
        p = f"share{level:g}"
        lines.append(f"| floor ≥ {level:g} lx | {_interval(floor, 'a_' + p, 1, True)} | "
                     f"{_interval(floor, 'b_' + p, 1, True)} | {_interval(floor, 'difference_' + p, 1, True)} | "
                     f"{100 * floor['difference_' + p + '_low_at_flame']:.1f} to "
                     f"{100 * floor['difference_' + p + '_high_at_flame']:.1f} % |")
    lines += ["", "## Which uncertainty dominates", "",
              "Standard uncertainty of each term on the whole floor (one term at a time):", "",
              "| figure | flame | fitted profile | render noise | dominant on the floor | dominant in the median bay |",
              "|---|---|---|---|---|---|"]
    for label, name in (("a", "A"), ("b", "B"), ("difference", "B − A")):
        for kind, prefix, scale, unit in (("mean", f"{label}_mean", 1.0, " lx"),
                                          ("share", f"{label}_share10", 100.0, " %")):
            what = f"{name} mean lx" if kind == "mean" else f"{name} floor ≥ 10 lx"
            on_floor = max(TERMS, key=lambda t: floor[f"{prefix}_u_{t}"])
            lines.append(f"| {what} | " + " | ".join(f"{scale * floor[f'{prefix}_u_{t}']:.3g}{unit}" for t in TERMS)
                         + f" | {on_floor} | {numbers[label][kind]['dominant']} |")
    lines += ["", "Profile bands of the lamp groups (relative standard uncertainty of the downward flux):", ""]
    for key, label in (("a", "A"), ("b", "B")):
        for group in comparison["groups"][key]:
            sigma = "no band" if group["sigma"] is None else f"{100 * group['sigma']:.2f} %"
            lines.append(f"* {label}: {group['label']}, {group['lights']} lights: {sigma}")
    lines += ["", "## Per bay", "",
              "Mean lx, value ± u (95 % interval); share of the bay ≥ 10 lx, value (95 % interval). "
              "Bays are nave.bay (nave 5 is the axial nave, bay 0 at the qibla wall).", "",
              "| bay | A mean lx | B mean lx | B − A lx | A ≥ 10 lx | B ≥ 10 lx | B − A ≥ 10 lx |",
              "|---|---|---|---|---|---|---|"]
    for row in table[:-1]:
        shares = []
        for label in ("a", "b", "difference"):
            p = f"{label}_share10"
            shares.append(f"{100 * row[p + '_value']:.1f} ({100 * row[p + '_low']:.1f} to {100 * row[p + '_high']:.1f}) %")
        lines.append(f"| {row['region']} | {_interval(row, 'a_mean')} | {_interval(row, 'b_mean')} | "
                     f"{_interval(row, 'difference_mean')} | " + " | ".join(shares) + " |")
    lines += ["", "Files: `a_lux.exr`, `b_lux.exr`, `difference.exr` (lx), `a_lux.png`, `b_lux.png` (isolux bands "
              f"1/5/10/20/50/100 lx), `difference.png` (B − A smoothed over {DIFFERENCE_SMOOTH_M:g} m: blue darker, "
              "red brighter, band edges at ±"
              + "/".join(f"{v:g}" for v in DIFFERENCE_LEVELS) + " lx), `bays.csv` (every figure with each term), "
              "`summary.json`.", ""]
    return "\n".join(lines)


def write_comparison(folder, result_a, result_b, comparison, setups, labels, settings, command=None, seconds=None,
                     extra=None):
    """Write every file of the comparison into ``folder`` at once; returns {kind: path} and the table."""
    table = rows(comparison["figures"], comparison["regions"])
    names = {"a_exr": "a_lux.exr", "b_exr": "b_lux.exr", "difference_exr": "difference.exr", "a_png": "a_lux.png",
             "b_png": "b_lux.png", "difference_png": "difference.png", "csv": "bays.csv", "json": "summary.json",
             "markdown": "summary.md"}
    with replacing_folder(folder) as temporary:
        path = {kind: os.path.join(temporary, name) for kind, name in names.items()}
        write_exr(path["a_exr"], result_a["lux"])
        write_exr(path["b_exr"], result_b["lux"])
        write_exr(path["difference_exr"], comparison["difference"])
        write_png(path["a_png"], false_colour(result_a["smoothed"], scale=2))
        write_png(path["b_png"], false_colour(result_b["smoothed"], scale=2))
        write_png(path["difference_png"], difference_colour(comparison["difference_smoothed"], scale=2))
        write_text(path["csv"], csv_text(table))
        data = {"labels": list(labels), "setups": [s.to_dict() for s in setups], "settings": settings,
                "groups": comparison["groups"], "seconds": seconds, "command": command,
                "dominant": {label: {kind: comparison["figures"][label][kind]["dominant"] for kind in ("mean", "share")}
                             for label in ("a", "b", "difference")},
                "floor": table[-1]}
        write_text(path["json"], json.dumps(data, indent=1) + "\n")
        write_text(path["markdown"], summary_markdown(comparison, setups, labels, settings, table, command, seconds))
        if extra is not None:
            extra(temporary)
    return {kind: os.path.join(folder, name) for kind, name in names.items()}, table
