"""A study of many lamp set-ups of the hall (bpy-free): the study file, each set-up's key, the summary.

The study file (TOML) names the hall, the render, the set-up every point starts from and the
axes; the study is the product of the axes (every combination, in the file's order):

    [hall]                      # scene.plan.plan_for_section: section = full | maqsura | test,
    section = "test"            # optional naves = "A-B", bays, first_bay
    [render]                    # as the `compare` verb: samples (split over two renders), pixel_size (m),
    samples = 16                # bounces, draws (Monte Carlo draws of the uncertainty), plane_height (m)
    [setup]                     # scene.setup.LampSetup keys over the placement defaults
    poly = false
    [axes]                      # any LampSetup key, or plane_height (m, or "seated" 0.45 / "standing" 0.8)
    jar_fill = [0.0, 0.5, 1.0]
    jar_height = [2.5, 3.0, 3.5]
    [outputs]                   # per set-up, beside result.json (always: every figure with its uncertainty)
    lux_map = true              # lux.exr (lx) and lux.png (isolux bands)
    bays = true                 # bays.csv (every bay, the bay groups and the floor)

Each set-up's results go to ``setups/<axis values>-<key>/`` where the key is the first 12 hex
digits of SHA-256 over the canonical JSON of the hall, the render settings, the set-up, the
reading plane and the profiles' hash (SHA-256 of every data file a placed lamp's profile comes
from: ``data/apparatus.toml``, ``data/profiles/*.json``, ``data/ray_optics_fills.npz``).
``result.json`` is written last and alone (``core.atomic``): a set-up is done when its
``result.json`` exists and holds the same key; anything else in the folder is rewritten.

Figures per set-up (``scene.compare.single`` over the bays, the bay groups and the floor): the
mean illuminance (lx) and the share of each region at or above 5, 10 (readable) and 20 lx, with
their standard uncertainties (flame, profile, render noise), the combined one and the 95 %
interval (``scene.uncertainty``). Bay groups: ``axial`` (the axial nave's bays, under the
polycandela) and ``lateral`` (every other nave's bays, under the jar lamps); a group with no
bay in the section is left out.

The summary (``summary.csv``, ``summary.md``, ``plots/readable_<axis>.png``) is made from the
set-ups that are complete: one row per set-up, and for each axis the readable share (>= 10 lx)
of each bay group against the axis's values with its 95 % band.
"""
import hashlib
import itertools
import json
import math
import os
import re
from dataclasses import dataclass, field

from ..core.atomic import staged_files, write_text
from ..core.checks import load_toml
from ..core.errors import InputError
from .compare import FLOOR, csv_text
from .setup import LampSetup

READING_PRESETS = {"seated": 0.45, "standing": 0.8}      # m, reading-plane heights
AXIS_EXTRA = ("plane_height",)                           # axes that are not LampSetup keys
GROUPS = ("axial", "lateral")
RESULT = "result.json"
SETUPS = "setups"
LOCK = ".sweep.lock"
RENDER_DEFAULTS = {"samples": 16, "pixel_size": 0.25, "bounces": 4, "draws": 400, "plane_height": 0.8}
HALL_KEYS = ("section", "naves", "bays", "first_bay")
TABLES = ("hall", "render", "setup", "axes", "outputs")
OUTPUT_DEFAULTS = {"lux_map": True, "bays": True}
READABLE_LX = 10.0
SEED = 0                                                 # of the uncertainty draws, the same for every set-up


@dataclass
class Point:
    """One set-up of the study: the lamps, the reading plane, and the axis values that made it."""
    setup: LampSetup
    plane_height: float
    values: dict = field(default_factory=dict)

    def spec(self, study, profiles):
        """Everything the result depends on, as plain data (the worker's input, hashed into the key)."""
        return {"hall": study.hall, "render": {k: v for k, v in study.render.items() if k != "plane_height"},
                "setup": self.setup.to_dict(), "plane_height": self.plane_height, "seed": SEED,
                "profiles": profiles}

    def key(self, study, profiles):
        text = json.dumps(self.spec(study, profiles), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def folder_name(self, study, profiles):
        label = ",".join(f"{name}={_text(value)}" for name, value in self.values.items())
        return re.sub(r"[^A-Za-z0-9=.,_+-]", "_", label)[:120] + "-" + self.key(study, profiles)


@dataclass
class Study:
    path: str
    hall: dict
    render: dict
    base: dict
    axes: dict                 # {axis: [values]} in the file's order
    outputs: dict
    points: list


def _text(value):
    return f"{value:g}" if isinstance(value, float) else str(value).lower() if isinstance(value, bool) else str(value)


def _described(values):
    return ", ".join(f"{k}={_text(v)}" for k, v in values.items())


def load_study(path):
    """Read and check a study file; every bad entry is an InputError naming the file and the cause."""
    def fail(cause):
        raise InputError(f"{path}: {cause}")

    data = load_toml(path, "study file")
    unknown = sorted(set(data) - set(TABLES))
    if unknown:
        fail(f"unknown table {unknown[0]!r} (known: {', '.join(TABLES)})")
    for name in TABLES:
        if not isinstance(data.get(name, {}), dict):
            fail(f"[{name}] must be a table")
    hall = dict(data.get("hall", {"section": "full"}))
    for key in sorted(set(hall) - set(HALL_KEYS)):
        fail(f"[hall] unknown key {key!r} (known: {', '.join(HALL_KEYS)})")
    hall.setdefault("section", "full")
    from .plan import plan_for_section

    try:
        plan = plan_for_section(**hall)
    except (ValueError, TypeError) as error:
        fail(f"[hall] {error}")
    render = dict(RENDER_DEFAULTS)
    for key, value in data.get("render", {}).items():
        if key not in RENDER_DEFAULTS:
            fail(f"[render] unknown key {key!r} (known: {', '.join(RENDER_DEFAULTS)})")
        render[key] = value
    _check_render(render, fail)
    render["plane_height"] = _plane_height(render["plane_height"], plan, "[render] plane_height", fail)
    outputs = dict(OUTPUT_DEFAULTS)
    for key, value in data.get("outputs", {}).items():
        if key not in OUTPUT_DEFAULTS:
            fail(f"[outputs] unknown key {key!r} (known: {', '.join(OUTPUT_DEFAULTS)}; result.json is always written)")
        if not isinstance(value, bool):
            fail(f"[outputs] {key} must be true or false, got {value!r}")
        outputs[key] = value
    base = dict(data.get("setup", {}))
    known = set(LampSetup().to_dict())
    for key in base:
        if key not in known:
            fail(f"[setup] unknown key {key!r} (known: {', '.join(sorted(known))})")
    axes = data.get("axes", {})
    if not axes:
        fail("[axes] names no axis (give at least one, e.g. jar_fill = [0.0, 0.5])")
    for name, values in axes.items():
        if name not in known and name not in AXIS_EXTRA:
            fail(f"unknown axis {name!r} (axes: {', '.join(sorted(known | set(AXIS_EXTRA)))})")
        if not isinstance(values, list):
            fail(f"axis {name!r} must be a list of values, got {values!r}")
        if not values:
            fail(f"axis {name!r} is empty")
        if len(set(map(repr, values))) != len(values):
            fail(f"axis {name!r} repeats a value")
    points = []
    for combination in itertools.product(*axes.values()):
        values = dict(zip(axes, combination))
        described = _described(values)
        setup_data = dict(base)
        setup_data.update({k: v for k, v in values.items() if k in known})
        try:
            setup = LampSetup.from_dict(setup_data)
        except (ValueError, TypeError) as error:
            fail(f"set-up {described}: {error}")
        height = render["plane_height"]
        if "plane_height" in values:
            height = _plane_height(values["plane_height"], plan, f"set-up {described}: plane_height", fail)
        points.append(Point(setup, height, values))
    seen = {}
    for point in points:       # e.g. plane_height = ["standing", 0.8]: one set-up twice, under one key
        same = json.dumps([point.setup.to_dict(), point.plane_height], sort_keys=True)
        if same in seen:
            fail(f"set-ups {_described(seen[same].values)} and {_described(point.values)} are the same set-up")
        seen[same] = point
    return Study(path, hall, render, base, dict(axes), outputs, points)


def _check_render(render, fail):
    def number(key, low, high, whole=False):
        value = render[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (whole and not isinstance(value, int)):
            fail(f"[render] {key} must be a {'whole number' if whole else 'number'}, got {value!r}")
        if not (math.isfinite(value) and low <= value <= high):
            fail(f"[render] {key} must be in [{low}, {high}], got {value!r}")

    number("samples", 2, 1 << 16, whole=True)
    number("pixel_size", 0.005, 5.0)
    number("bounces", 0, 1024, whole=True)
    number("draws", 20, 100000, whole=True)
    render["pixel_size"] = float(render["pixel_size"])


def _plane_height(value, plan, what, fail):
    if isinstance(value, str):
        if value not in READING_PRESETS:
            fail(f"{what} must be metres or one of {', '.join(READING_PRESETS)}, got {value!r}")
        value = READING_PRESETS[value]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and 0.0 < value < plan.column_height):
        fail(f"{what} must be in (0, {plan.column_height}) m, got {value!r}")
    return float(value)


def profiles_hash():
    """SHA-256 (hex) of every data file a placed lamp's profile is made from (module docstring)."""
    from ..data import APPARATUS, FILL_GRID, PROFILES

    digest = hashlib.sha256()
    files = [APPARATUS, FILL_GRID] + sorted(os.path.join(PROFILES, name) for name in os.listdir(PROFILES)
                                            if name.endswith(".json") and not name.startswith("."))
    for path in files:
        digest.update(os.path.basename(path).encode() + b"\0")
        with open(path, "rb") as stream:
            digest.update(hashlib.sha256(stream.read()).digest())
    return digest.hexdigest()


def region_cells(shape, extent, plan):
    """[(name, nave, bay, mask)]: every bay, the bay groups (axial, lateral) that hold a bay, the floor last."""
    from .compare import regions

    cells = regions(shape, extent, plan)
    bays, floor = cells[:-1], cells[-1]
    groups = []
    for group in GROUPS:
        members = [mask for _, nave, _, mask in bays if (nave == plan.axial_nave) == (group == "axial")]
        if members:
            union = members[0].copy()
            for mask in members[1:]:
                union |= mask
            groups.append((group, None, None, union))
    return bays + groups + [floor]


def completed(folder, key):
    """The set-up's result (dict) if ``folder`` holds a complete one of this key, else None."""
    try:
        with open(os.path.join(folder, RESULT), encoding="utf-8") as stream:
            result = json.load(stream)
    except (OSError, ValueError):
        return None
    return result if isinstance(result, dict) and result.get("key") == key else None


def write_setup(folder, key, point, answer, outputs):
    """Write one set-up's files (``answer`` from the worker) into ``folder``; ``result.json`` last, alone."""
    from ..core.exr import write_exr
    from .lux import false_colour, write_png

    os.makedirs(folder, exist_ok=True)
    files = [RESULT]
    if outputs.get("lux_map"):
        write_exr(os.path.join(folder, "lux.exr"), answer["lux"])
        write_png(os.path.join(folder, "lux.png"), false_colour(answer["smoothed"], scale=2))
        files += ["lux.exr", "lux.png"]
    if outputs.get("bays"):
        write_text(os.path.join(folder, "bays.csv"), csv_text(answer["rows"]))
        files.append("bays.csv")
    result = {"key": key, "values": point.values, "setup": point.setup.to_dict(), "plane_height": point.plane_height,
              "description": point.setup.describe(), "regions": {row["region"]: row for row in answer["rows"]},
              "groups": answer["groups"], "seconds": answer["seconds"], "cpu_seconds": answer["cpu_seconds"],
              "files": files}
    # the marker of a complete set-up: written after every other file, in one replace
    write_text(os.path.join(folder, RESULT), json.dumps(result, indent=1) + "\n")
    return result


def summary_rows(study, results):
    """One dict per complete set-up (in the study's order): axis values, then per region kind the readable share
    and the mean lx with their uncertainty and 95 % interval."""
    table = []
    for point, result in zip(study.points, results):
        if result is None:
            continue
        row = {name: _text(value) for name, value in point.values.items()}
        for region in (*GROUPS, FLOOR):
            figures = result["regions"].get(region)
            for what, prefix in (("readable", f"a_share{READABLE_LX:g}"), ("mean_lx", "a_mean")):
                for key in ("value", "u", "low", "high"):
                    row[f"{region}_{what}_{key}"] = figures[f"{prefix}_{key}"] if figures else float("nan")
        row["seconds"] = result["seconds"]
        table.append(row)
    return table


def _plot(axis, study, results, path):
    """Readable share against ``axis``: one panel per bay group, a line (and 95 % band) per combination of the
    other axes' values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    others = [name for name in study.axes if name != axis]
    values = study.axes[axis]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    xs = values if numeric else list(range(len(values)))
    regions = [r for r in (*GROUPS, FLOOR) if any(res and r in res["regions"] for res in results)]
    figure, panels = plt.subplots(1, len(regions), figsize=(4.2 * len(regions), 3.4), squeeze=False, sharey=True)
    lines = {}
    for point, result in zip(study.points, results):
        if result is None:
            continue
        label = ", ".join(f"{k}={_text(point.values[k])}" for k in others) or "the study"
        lines.setdefault(label, {})[values.index(point.values[axis])] = result
    for panel, region in zip(panels[0], regions):
        prefix = f"a_share{READABLE_LX:g}"
        for label, points in lines.items():
            at = sorted(points)
            x = [xs[i] for i in at]
            figures = [points[i]["regions"][region] for i in at]
            y = [100 * f[f"{prefix}_value"] for f in figures]
            line, = panel.plot(x, y, marker="o", label=label)
            panel.fill_between(x, [100 * f[f"{prefix}_low"] for f in figures],
                               [100 * f[f"{prefix}_high"] for f in figures], color=line.get_color(), alpha=0.2)
        panel.set_title(f"{region} bays" if region != FLOOR else "whole floor")
        panel.set_xlabel(axis)
        if not numeric:
            panel.set_xticks(xs, [_text(v) for v in values])
        panel.grid(alpha=0.3)
    panels[0][0].set_ylabel(f"share >= {READABLE_LX:g} lx (%)")
    if len(lines) > 1:
        panels[0][-1].legend(fontsize=6, loc="best")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def write_summary(out, study, results, command=None):
    """``summary.csv``, ``summary.md`` and ``plots/readable_<axis>.png`` from the complete set-ups, moved into
    ``out`` together (the set-up folders are left as they are)."""
    table = summary_rows(study, results)
    done = len(table)
    with staged_files(out) as (stage,):
        if table:
            write_text(os.path.join(stage, "summary.csv"), csv_text(table))
        os.makedirs(os.path.join(stage, "plots"), exist_ok=True)
        plots = []
        if table:
            for axis in study.axes:
                name = f"plots/readable_{axis}.png"
                _plot(axis, study, results, os.path.join(stage, name))
                plots.append((axis, name))
        lines = [f"# Study {os.path.basename(study.path)}", "",
                 f"{done} of {len(study.points)} set-ups complete. Hall: "
                 + ", ".join(f"{k} {v}" for k, v in study.hall.items())
                 + f"; {study.render['samples']} samples per pixel, {study.render['pixel_size']:g} m pixels, "
                 f"{study.render['bounces']} bounces, {study.render['draws']} uncertainty draws.", ""]
        if command:
            lines += ["    " + command, ""]
        lines += ["Axes: " + "; ".join(f"{k} = {', '.join(_text(v) for v in vs)}" for k, vs in study.axes.items()),
                  "", f"Readable share: the part of each bay group at or above {READABLE_LX:g} lx (on the map smoothed "
                  "over 0.25 m), value ± combined standard uncertainty (95 % interval: flame, fitted profile, render "
                  "noise; scene.uncertainty).", ""]
        if table:
            axes = list(study.axes)
            regions = [r for r in (*GROUPS, FLOOR) if not all(math.isnan(row[f"{r}_readable_value"]) for row in table)]
            lines += ["| " + " | ".join(axes + [f"{r} readable" for r in regions]) + " |",
                      "|" + "---|" * (len(axes) + len(regions))]
            for row in table:
                cells = [row[a] for a in axes] + [
                    f"{100 * row[f'{r}_readable_value']:.1f} ± {100 * row[f'{r}_readable_u']:.1f} "
                    f"({100 * row[f'{r}_readable_low']:.1f} to {100 * row[f'{r}_readable_high']:.1f}) %"
                    for r in regions]
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
            for axis, name in plots:
                lines += [f"## Readable share against {axis}", "", f"![readable share against {axis}]({name})", ""]
        lines += ["Per set-up: `setups/<axis values>-<key>/result.json` (every figure of every bay, group and the "
                  "floor)" + (", `lux.exr`, `lux.png`" if study.outputs["lux_map"] else "")
                  + (", `bays.csv`" if study.outputs["bays"] else "") + ".", ""]
        write_text(os.path.join(stage, "summary.md"), "\n".join(lines))
    return table
