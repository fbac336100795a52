"""Departed lamps outside the description's family: vessels the description's numbers cannot draw.

:mod:`.departed` changes the description's own numbers (glass index, wall, size, flame, water level): any
such lamp is some setting of those numbers. A hand-blown lamp departs in ways no setting reproduces; each
lamp here is the nominal vessel redrawn in the any-vessel format (``outer``/``inner`` point lists of
:mod:`caustic_cones.core.vessel`), one fill, photographed by the rig at the three capture heights with
far-field references at 1 m and 2.5 m (the layout and commands of :mod:`.departed`)::

    flattened / stretched globe  outer meridian an ellipse r = a sin(phi), z = b (1 - cos(phi)), a != b
    graded wall                  inner surface = outer surface moved inwards along its normal by
                                 t(z) = t_bottom + (t_rim - t_bottom) z / z_rim (thicker at the foot)
    rippled glass                both surfaces moved outwards by A sin(2 pi z / P) sin(phi_w) (phi_w: the
                                 outer normal's angle from down, so the ripple vanishes on the bottom)
    a drawn vessel departing     a vessel of captures/vessels/vessels.toml, its radii x s above the foot,
                                 its wall graded

Every lamp is photographed from its own drawing; the fit is given the nominal description
(``captures/apparatus.toml``, or ``captures/vessels/vessels.toml`` for the drawn vessel). These lamps are made
by the project's own rig, the same light-tracing family as the description's ray optics: a fit tuned to its
generator's family learns the generator, and these lamps only test the departures drawn here.

    python -m caustic_cones.rig.drawn_departures [--out captures/departed] [--only LAMP] [--write-only]
"""
from __future__ import annotations

import copy
import math
import os
import sys
import tomllib

import numpy as np

from ..core.apparatus import DEFAULT_PATH, parse_apparatus
from .departed import lamp_set_arguments, photograph_lamp

VESSELS_PATH = os.path.join(os.path.dirname(DEFAULT_PATH), "vessels", "vessels.toml")
MERIDIAN_POINTS = 25
WALL_POINTS = 13
RIG_SEED_BASE = 3500
REFERENCE_SEED_BASE = 170


def offset_wall(outer, thickness, ripple=(0.0, 1.0)):
    """(outer, inner) point lists: ``outer`` [(r, z)] from the axis up, the inner surface the outer one moved
    inwards along its normal by ``thickness(z)`` (m), both rippled by ``ripple`` = (amplitude m, period m)."""
    outer = np.asarray(outer, dtype=np.float64)
    tangent = np.gradient(outer, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)         # outwards: (dz, -dr)
    amplitude, period = ripple
    wave = amplitude * np.sin(2 * math.pi * outer[:, 1] / period) * np.clip(normal[:, 0], 0.0, 1.0)
    drawn = outer + np.stack([wave, np.zeros_like(wave)], axis=1)
    inner = drawn - thickness(outer[:, 1])[:, None] * normal
    drawn[0, 0] = inner[0, 0] = 0.0
    return [[float(r), float(z)] for r, z in drawn], [[float(r), float(z)] for r, z in inner]


def ellipse_globe(a, b, rim_z, t_bottom, t_rim, ripple=(0.0, 1.0)):
    """A globe whose outer meridian is the ellipse of semi-axes a (across) and b (up), cut at ``rim_z``."""
    phi_rim = math.acos(1.0 - rim_z / b)
    phi = np.linspace(0.0, phi_rim, MERIDIAN_POINTS)
    outer = np.stack([a * np.sin(phi), b * (1.0 - np.cos(phi))], axis=1)
    return offset_wall(outer, lambda z: t_bottom + (t_rim - t_bottom) * z / rim_z, ripple)


def walled(foot, top, rim_z, t_bottom, t_rim, ripple=(0.0, 1.0), bottom=None):
    """A flat-footed vessel whose outer wall runs straight from (``foot``, 0) to (``top``, ``rim_z``): the foot
    drawn as a disk, the wall sampled on ``WALL_POINTS`` heights (a ripple needs them)."""
    z = np.linspace(0.0, rim_z, WALL_POINTS)
    wall = np.stack([foot + (top - foot) * z / rim_z, z], axis=1)
    thickness = lambda h: t_bottom + (t_rim - t_bottom) * h / rim_z
    _, inner_wall = offset_wall(np.vstack([[0.0, 0.0], wall]), thickness, ripple)
    amplitude, period = ripple
    outer = [[0.0, 0.0]] + [[float(r + amplitude * math.sin(2 * math.pi * h / period)), float(h)] for r, h in wall]
    floor = bottom if bottom is not None else t_bottom
    inner_r = [r for r, h in inner_wall[1:]]
    inner = [[0.0, floor], [float(inner_r[1]), floor]] + [[float(r), float(h)] for r, h in
                                                          zip(inner_r[1:], z[1:])]
    return outer, inner


def scaled_drawing(table, scale, foot_z, t_bottom, t_rim):
    """A drawn vessel's outer profile with its radii x ``scale`` above ``foot_z`` (blended in over the foot),
    its inner one at the drawing's inner heights, ``t(z)`` (graded) inside the outer wall across."""
    outer = np.asarray(table["outer"], dtype=np.float64)
    blend = np.clip(outer[:, 1] / foot_z, 0.0, 1.0)
    outer = np.stack([outer[:, 0] * (1.0 + (scale - 1.0) * blend), outer[:, 1]], axis=1)
    rim_z = float(outer[-1, 1])
    wall = outer[np.flatnonzero(np.isclose(outer[:, 1], 0.0))[-1]:]
    inner_z = np.asarray(table["inner"], dtype=np.float64)[1:, 1]
    inner_z[0] = t_bottom
    inner_r = np.interp(inner_z, wall[:, 1], wall[:, 0]) - (t_bottom + (t_rim - t_bottom) * inner_z / rim_z)
    inner = [[0.0, t_bottom]] + [[float(r), float(z)] for r, z in zip(inner_r, inner_z)]
    inner[-1][1] = rim_z
    return [[float(r), float(z)] for r, z in outer], inner


# (lamp, fixture, fill, description file the fit is given, what departs, vessel builder)
LAMPS = (
    ("o1-round-flattened", "round", "high", DEFAULT_PATH,
     "globe flattened (8.6 cm across, 7.2 cm up: an ellipse), wall 4.5 mm at the foot to 2 mm at the rim",
     lambda data: ellipse_globe(0.086, 0.072, 0.131, 0.0045, 0.002)),
    ("o2-round-stretched", "round", "none", DEFAULT_PATH,
     "globe stretched (7.5 cm across, 8.8 cm up), rippled glass (0.8 mm, 25 mm period), wall 3 mm",
     lambda data: ellipse_globe(0.075, 0.088, 0.160, 0.003, 0.003, ripple=(0.0008, 0.025))),
    ("o3-cone-graded", "cone", "medium", DEFAULT_PATH,
     "cone whose wall thins from 5 mm at the foot to 1.5 mm at the rim (bottom 5 mm)",
     lambda data: walled(0.020, 0.070, 0.160, 0.005, 0.0015)),
    ("o4-flat-rippled", "flat", "high", DEFAULT_PATH,
     "jar with rippled glass (0.7 mm, 20 mm period), wall 3 mm, bottom 5 mm",
     lambda data: walled(0.055, 0.055, 0.150, 0.003, 0.003, ripple=(0.0007, 0.020), bottom=0.005)),
    ("o5-tulip-departed", "tulip", "medium", VESSELS_PATH,
     "the drawn tulip of vessels.toml 6 % wider above its foot, wall 4 mm at the foot to 2 mm at the rim",
     lambda data: scaled_drawing(data["fixtures"]["tulip"], 1.06, 0.018, 0.004, 0.002)),
)


def lamp_description(nominal, fixture, build):
    """The nominal TOML dict with ``fixture`` redrawn by ``build`` (a new dict, parsed to check it)."""
    data = copy.deepcopy(nominal)
    outer, inner = build(nominal)
    kept = {k: v for k, v in nominal["fixtures"][fixture].items() if k == "description"}
    data["fixtures"][fixture] = {**kept, "outer": outer, "inner": inner}
    parse_apparatus(data, fixture)
    return data


def write_descriptions(out, only=None):
    """Write every lamp's apparatus.toml and departures.toml; return [(lamp, fixture, fill, nominal dict, file)]."""
    from .captures import toml_dumps
    table = []
    for name, fixture, fill, nominal_path, what, build in LAMPS:
        if only and only != name:
            continue
        with open(nominal_path, "rb") as handle:
            nominal = tomllib.load(handle)
        description = lamp_description(nominal, fixture, build)
        folder = os.path.join(out, name)
        os.makedirs(folder, exist_ok=True)
        header = (f"# Departed lamp {name} ({fixture}, fill {fill}) outside the description's family: {what}.\n"
                  "# Redrawn by caustic_cones.rig.drawn_departures; the rig traced this file; the fit is given\n"
                  f"# {os.path.relpath(nominal_path, os.path.dirname(DEFAULT_PATH))}.\n")
        doc = {"lamp": name, "fixture": fixture, "fill": fill, "family": "outside",
               "described_by": os.path.relpath(nominal_path, os.path.dirname(os.path.dirname(DEFAULT_PATH))),
               "departs": what, "note": "drawn by caustic_cones.rig.drawn_departures (no setting of the "
                                        "description's numbers draws this vessel)"}
        for file_name, text in (("apparatus.toml", header + toml_dumps(description)), ("departures.toml", toml_dumps(doc))):
            path = os.path.join(folder, file_name)
            with open(path + ".tmp", "w", encoding="utf-8") as handle:
                handle.write(text)
            os.replace(path + ".tmp", path)
        table.append((name, fixture, fill, nominal, os.path.join(folder, "apparatus.toml")))
    return table


def main(argv=None):
    args = lamp_set_arguments(__doc__.splitlines()[0], "o1-round-flattened", argv)
    names = [lamp[0] for lamp in LAMPS]
    if args.only and args.only not in names:
        print(f"error: --only {args.only!r}: no such lamp; choose from {', '.join(names)}", file=sys.stderr)
        return 2
    table = write_descriptions(args.out, args.only)
    if args.write_only:
        return 0
    for name, fixture, fill, nominal, description_file in table:
        index = names.index(name)
        photograph_lamp(os.path.dirname(description_file), fixture, fill, nominal["liquid"]["levels"][fill],
                        RIG_SEED_BASE + index, REFERENCE_SEED_BASE + index, args.budget, args.reference_budget)
    return 0


if __name__ == "__main__":
    sys.exit(main())
