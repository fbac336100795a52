"""Departed lamps: real lamps never match their description; a test set that does not either.

Each departed lamp is the nominal description (``captures/apparatus.toml``) with several of
its numbers changed at once, by amounts drawn from a fixed seed (``SEED``) within the ranges
a maker's or a historian's measurement could miss by (``RANGES``)::

    glass index       n_glass + d_n,                 |d_n|  <= 0.03
    wall              glass thickness + d_w,         |d_w|  <= 1 mm (side wall and bottom)
    vessel size       every length of the vessel x s, |s - 1| <= 5 %
    flame radius      r_flame x f,                   |f - 1| <= 50 %
    flame height      centre above the oil + d_h,    |d_h|  <= 5 mm
    water level       water column x (1 + d_l),      |d_l|  <= 10 %  (through liquid.headroom,
                      so the photographer's note "fill 0.9" stays the nominal number)

Each departure's size is uniform in [50 %, 100 %] of its range with a random sign (a lamp that
departs by almost nothing tests nothing); a draw the apparatus parser rejects is drawn again.
Every lamp is photographed at one fill (``LAMPS``) at the three capture heights by the rig
(``python -m caustic_cones rig --apparatus <lamp>/apparatus.toml``), with far-field references
at 1 m and 2.5 m (``python -m caustic_cones.rig.references --apparatus ...``). Layout::

    captures/departed/<lamp>/apparatus.toml        what the rig traced (the truth; never given to the fit)
    captures/departed/<lamp>/departures.toml       nominal and true value of every departed number
    captures/departed/<lamp>/captures/<config>/    the rig's capture folders (photos, floor.exr, ...)
    captures/departed/<lamp>/references/<id>/      far-field floor.exr + reference.toml

    python -m caustic_cones.rig.departed [--out captures/departed] [--only LAMP] [--write-only]

Finished captures and references are skipped (the rig's and the references' own rule), so an
interrupted run continues where it stopped. ``--write-only`` writes the description files alone.
"""
from __future__ import annotations

import argparse
import copy
import os
import subprocess
import sys
import tomllib

import numpy as np

from ..core.apparatus import DEFAULT_PATH, HEIGHT_NAMES, parse_apparatus
from ..core.atomic import write_text
from ..core.errors import InputError

SEED = 1111
# (lamp name, fixture, fill name): each fixture at two fills, each fill on two fixtures
LAMPS = (("d1-round-high", "round", "high"), ("d2-round-none", "round", "none"),
         ("d3-cone-medium", "cone", "medium"), ("d4-cone-high", "cone", "high"),
         ("d5-flat-none", "flat", "none"), ("d6-flat-medium", "flat", "medium"))
RANGES = {"glass_ior": 0.03, "wall_m": 0.001, "size_scale": 0.05, "flame_radius_scale": 0.5,
          "flame_height_m": 0.005, "water_level": 0.10}
REFERENCE_HEIGHTS = ((1.0, 3.0), (2.5, 7.5))     # (height m, map extent m)
RIG_SEED_BASE = 3000
REFERENCE_SEED_BASE = 70
DEFAULT_FOLDER = os.path.join(os.path.dirname(DEFAULT_PATH), "departed")


def draw_departures(rng):
    """One lamp's departures: each uniform in [0.5, 1] x its range, random sign."""
    out = {}
    for key, span in RANGES.items():
        signed = rng.uniform(0.5, 1.0) * span * rng.choice((-1.0, 1.0))
        out[key] = float(1.0 + signed) if key.endswith("_scale") else float(signed)
    return out


def _glass_walls(fixture, p):
    """(side wall, bottom thickness) of a fixture's parameter table, m."""
    if fixture == "round":
        return p["outer_sphere_radius"] - p["inner_sphere_radius"], p["inner_bottom_z"]
    if fixture == "cone":
        return p["wall"], p["inner_bottom_z"]
    return p["outer_radius"] - p["inner_radius"], p["inner_bottom_z"]


def depart_fixture(fixture, params, size, dwall):
    """The vessel scaled by ``size`` (every length) with its glass ``dwall`` thicker (m)."""
    side, bottom = _glass_walls(fixture, params)
    side, bottom = side * size + dwall, bottom * size + dwall
    p = dict(params)
    if fixture == "round":
        outer = params["outer_sphere_radius"] * size
        p.update(outer_sphere_radius=outer, inner_sphere_radius=outer - side, sphere_center_z=outer,
                 inner_bottom_z=side, rim_z=params["rim_z"] * size)
    elif fixture == "cone":
        p.update(outer_bottom_radius=params["outer_bottom_radius"] * size,
                 outer_top_radius=params["outer_top_radius"] * size, rim_z=params["rim_z"] * size,
                 wall=side, inner_bottom_z=bottom)
    else:
        outer = params["outer_radius"] * size
        p.update(outer_radius=outer, inner_radius=outer - side, rim_z=params["rim_z"] * size, inner_bottom_z=bottom)
    return p


def departed_description(nominal, fixture, departures):
    """The nominal TOML dict with one lamp's departures applied to ``fixture`` (a new dict)."""
    data = copy.deepcopy(nominal)
    data["materials"]["glass_ior"] = nominal["materials"]["glass_ior"] + departures["glass_ior"]
    fixtures = data["fixtures"]
    fixtures[fixture] = {**fixtures[fixture], **depart_fixture(fixture, nominal["fixtures"][fixture],
                                                                departures["size_scale"], departures["wall_m"])}
    data["flame"]["radius"] = nominal["flame"]["radius"] * departures["flame_radius_scale"]
    data["flame"]["center_above_oil"] = nominal["flame"]["center_above_oil"] + departures["flame_height_m"]
    # water column = fill (depth - headroom): a column (1 + d) times the described one at every fill
    p = fixtures[fixture]
    depth = p["rim_z"] - p["inner_bottom_z"]
    headroom = nominal["liquid"]["headroom"]
    data["liquid"]["headroom"] = depth - (1.0 + departures["water_level"]) * (depth - headroom)
    return data


def lamp_table(nominal, seed=SEED):
    """[(lamp, fixture, fill, departures, description dict)]: deterministic for a seed."""
    rng = np.random.default_rng(seed)
    table = []
    for name, fixture, fill in LAMPS:
        for _attempt in range(100):
            departures = draw_departures(rng)
            description = departed_description(nominal, fixture, departures)
            try:
                parse_apparatus(description, name)
            except InputError:
                continue
            break
        else:
            raise RuntimeError(f"{name}: no valid departure in 100 draws")
        table.append((name, fixture, fill, departures, description))
    return table


def departures_doc(nominal, name, fixture, fill, departures, description):
    """What ``departures.toml`` says: the draw, and the nominal and true value of every changed number."""
    changed = {}
    for table in ("materials", "flame", "liquid"):
        for key, value in description[table].items():
            if isinstance(value, float) and value != nominal[table][key]:
                changed[f"{table}.{key}"] = [nominal[table][key], value]
    for key, value in description["fixtures"][fixture].items():
        if isinstance(value, float) and value != nominal["fixtures"][fixture][key]:
            changed[f"fixtures.{fixture}.{key}"] = [nominal["fixtures"][fixture][key], value]
    return {"lamp": name, "fixture": fixture, "fill": fill, "seed": SEED,
            "note": "drawn by caustic_cones.rig.departed; each changed value as [nominal, true]",
            "departures": departures, "changed": changed}


def write_descriptions(out, nominal, only=None):
    """Write every lamp's apparatus.toml and departures.toml; return the table."""
    from .captures import toml_dumps
    table = lamp_table(nominal)
    for name, fixture, fill, departures, description in table:
        if only and only != name:
            continue
        folder = os.path.join(out, name)
        header = (f"# Departed lamp {name} ({fixture}, fill {fill}): the nominal description with the departures of\n"
                  "# departures.toml (caustic_cones.rig.departed, fixed seed). The rig traced this file; the fit is\n"
                  "# given the nominal captures/apparatus.toml.\n")
        for file_name, text in (("apparatus.toml", header + toml_dumps(description)),
                                ("departures.toml", toml_dumps(departures_doc(nominal, name, fixture, fill,
                                                                             departures, description)))):
            write_text(os.path.join(folder, file_name), text)
    return table


def capture_ids(fixture, fill):
    return [f"{fixture}-{fill}-{height}" for height in HEIGHT_NAMES]


def lamp_set_arguments(description, example, argv):
    """The flags of a departed-lamp set's command (this one's, ``rig.drawn_departures``'), parsed from ``argv``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", default=DEFAULT_FOLDER)
    parser.add_argument("--only", default=None, help=f"only this lamp (e.g. {example})")
    parser.add_argument("--write-only", action="store_true", help="write the description files, render nothing")
    parser.add_argument("--budget", type=float, default=120.0, help="light-tracing seconds per capture (default 120)")
    parser.add_argument("--reference-budget", type=float, default=40.0, help="seconds per reference (default 40)")
    return parser.parse_args(argv)


def main(argv=None):
    args = lamp_set_arguments(__doc__.splitlines()[0], "d1-round-high", argv)
    with open(DEFAULT_PATH, "rb") as handle:
        nominal = tomllib.load(handle)
    names = [lamp[0] for lamp in LAMPS]
    if args.only and args.only not in names:
        print(f"error: --only {args.only!r}: no such lamp; choose from {', '.join(names)}", file=sys.stderr)
        return 2
    table = write_descriptions(args.out, nominal, args.only)
    if args.write_only:
        return 0
    for index, (name, fixture, fill, _departures, _description) in enumerate(table):
        if args.only and args.only != name:
            continue
        folder = os.path.join(args.out, name)
        photograph_lamp(folder, fixture, fill, nominal["liquid"]["levels"][fill], RIG_SEED_BASE + index,
                        REFERENCE_SEED_BASE + index, args.budget, args.reference_budget)
    return 0


def photograph_lamp(folder, fixture, fill, fill_value, rig_seed, reference_seed, budget, reference_budget):
    """Photograph ``folder``/apparatus.toml at the three capture heights (``rig``) and trace its far-field
    references (``rig.references``) into ``folder``/captures and ``folder``/references."""
    python = sys.executable
    description_file = os.path.join(folder, "apparatus.toml")
    rig = [python, "-m", "caustic_cones", "rig", "--apparatus", description_file,
           "--out", os.path.join(folder, "captures"), "--seed", str(rig_seed), "--budget", str(budget)]
    for config_id in capture_ids(fixture, fill):
        rig += ["--config", config_id]
    print(" ".join(rig), flush=True)
    subprocess.run(rig, check=True)
    references = [python, "-m", "caustic_cones.rig.references", "--apparatus", description_file,
                  "--out", os.path.join(folder, "references"), "--fixtures", fixture,
                  "--fills", f"{fill_value:g}", "--heights", ",".join(f"{h:g}:{e:g}" for h, e in REFERENCE_HEIGHTS),
                  "--seed", str(reference_seed), "--budget", str(reference_budget)]
    print(" ".join(references), flush=True)
    subprocess.run(references, check=True)


if __name__ == "__main__":
    sys.exit(main())
