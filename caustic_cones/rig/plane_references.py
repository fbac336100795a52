"""Reference irradiance on the surfaces a hall has near its lamps: tilted floors, walls, a step (light traced).

No capture saw anything but a level floor; these references are ground truth made by the rig's
Mitsuba light tracer (``scalar_rgb`` ``ptracer``, :func:`caustic_cones.rig.tracer.build_plane_scene`:
the thin Lambertian sheet on the plane, seen from behind, E = pi L) for the lamp of the
apparatus description, used only to score predictions (``caustic_cones.evaluate.validate.near_field``), never
to fit. Each surface is a square map of one plane (``core.planes.Plane``; layout of APPARATUS.md:
column 0 at -u, row 0 at +v, pixel centres):

Round and cone (fill 0.9) get every surface below, flat only the 30-degree floors at 10-40 cm (each
traced for ``BUDGET_S`` seconds):

* ``tilt``: the APPARATUS.md tilted floor through the origin (rotated about y), the lamp's lowest
  point ``height`` above the origin;
* ``wall``: the vertical plane x = ``distance`` facing the lamp (normal -x, u = up, v = y), centred
  at the lamp's height;
* ``step``: a step of two treads and a riser, the lamp ``height`` above the lower tread: the lower
  tread z = 0 for x <= 0.1 m, the riser x = 0.1 m facing the lamp for 0 <= z <= 0.15 m, the upper
  tread z = 0.15 m for x >= 0.1 m, each its own square map covering only that piece (no piece
  shades another's lit part: the lamp's rays reach each from the axis side).

Progressive two-halves tracing at 2x the map resolution, each half averaged with its mirror image
v -> -v (the lamp and every plane here are symmetric about the xz plane), until the relative RMS
noise of the mean on pixels >= 5 % of the peak is below ``TARGET_NOISE`` or the budget is spent.

Output: ``captures/references/planes/<id>/floor.exr`` (E in W/m^2 per W of flame flux, float32) and
``reference.toml`` (the plane, settings, noise reached, render time); a finished folder is skipped,
each is written atomically.

    python -m caustic_cones.rig.plane_references [--out captures/references/planes] [--budget 15]
        [--only TEXT] [--list]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from ..core.atomic import redo_reason, replacing_folder
from ..core.planes import Plane

FILL = 0.9
FIXTURES = ("round", "cone", "flat")
FULL_SET = ("round", "cone")      # every surface; the others only the 30-degree floors at 10-40 cm (the time budget)
RESOLUTION = 32
RENDER_FACTOR = 2
PASS_SPP = 4
TARGET_NOISE = 0.03
BUDGET_S = 25.0
STEP_X, STEP_RISE = 0.1, 0.15
DEFAULT_FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                              "captures", "references", "planes")


def _extent(flame_z):
    return max(0.5, round(2.5 * flame_z, 1))


def surfaces(app, fixtures=FIXTURES, fill=FILL):
    """[(id, fixture, fill, height, kind, plane, extent)] of the reference set (module docstring)."""
    out = []
    for fixture in fixtures:
        full = fixture in FULL_SET
        tilts = [(t, h) for t in (0.0, 30.0, 60.0) for h in (0.1, 0.2, 0.4)] + [(80.0, 0.4), (30.0, 1.0), (60.0, 4.0)]
        for tilt, height in tilts if full else [(30.0, h) for h in (0.1, 0.2, 0.4)]:
            flame_z = app.configuration(fixture, fill, height).flame_center[2]
            out.append((f"{fixture}-{fill:g}-{height:g}-tilt{tilt:g}", fixture, fill, height, "tilt",
                        Plane.tilted(math.radians(tilt)), _extent(flame_z)))
        if not full:
            continue
        for distance in (0.1, 0.3):
            flame_z = app.configuration(fixture, fill, 0.2).flame_center[2]
            out.append((f"{fixture}-{fill:g}-0.2-wall{distance:g}", fixture, fill, 0.2, "wall",
                        Plane.tilted(-math.pi / 2, (distance, 0.0, flame_z)), 0.6))
        half = 0.25
        for piece, plane, extent in (
                ("lower", Plane.tilted(0.0, (STEP_X - half, 0.0, 0.0)), 2 * half),
                ("riser", Plane.tilted(-math.pi / 2, (STEP_X, 0.0, STEP_RISE / 2)), STEP_RISE),
                ("upper", Plane.tilted(0.0, (STEP_X + half, 0.0, STEP_RISE)), 2 * half)):
            out.append((f"{fixture}-{fill:g}-0.3-step-{piece}", fixture, fill, 0.3, f"step {piece}", plane, extent))
    return out


def render_surface(app, fixture, fill, height, plane, extent, seed, *, budget_s=BUDGET_S, resolution=RESOLUTION,
                   target_noise=TARGET_NOISE):
    """(mean map, noise reached, passes, seconds) of one surface (module docstring)."""
    from . import tracer

    start = time.perf_counter()
    configuration = app.configuration(fixture, fill, height)
    hires = RENDER_FACTOR * resolution
    scene = tracer.build_plane_scene(configuration, plane, extent, hires, PASS_SPP, seed)
    sums, counts, index = [np.zeros((hires, hires)), np.zeros((hires, hires))], [0, 0], 0
    while True:
        sums[index % 2] += tracer.render_irradiance(scene, seed * 1000 + index)
        counts[index % 2] += 1
        index += 1
        if index % 2 == 0:
            halves = []
            for total, count in zip(sums, counts):
                image = (total / count).reshape(resolution, RENDER_FACTOR, resolution, RENDER_FACTOR).mean(axis=(1, 3))
                halves.append(0.5 * (image + image[::-1, :]))
            reached = tracer.relative_noise(*halves)
            if reached <= target_noise or time.perf_counter() - start >= budget_s:
                break
    return 0.5 * (halves[0] + halves[1]), reached, index, time.perf_counter() - start


def write_reference(folder, ident, fixture, fill, height, kind, plane, extent, image, noise, passes, seconds, seed,
                    budget_s, configuration):
    from ..core.exr import write_exr
    from .captures import toml_dumps

    with replacing_folder(os.path.join(folder, ident)) as temporary:
        write_exr(os.path.join(temporary, "floor.exr"), image.astype(np.float32))
        doc = {
            "fixture": fixture, "fill": float(fill), "height_m": float(height), "surface": kind,
            "plane": plane.to_dict(), "extent_m": float(extent), "resolution": int(image.shape[0]),
            "units": "W/m^2 per W of flame flux; the plane's map layout (row 0 at +v, column 0 at -u)",
            "render": {"engine": "mitsuba 3 scalar_rgb ptracer (caustic_cones.rig.plane_references)",
                       "seed": int(seed), "render_resolution": RENDER_FACTOR * int(image.shape[0]),
                       "passes": int(passes), "spp_per_half": passes // 2 * PASS_SPP, "seconds": round(seconds, 1),
                       "budget_s": float(budget_s), "target_noise": TARGET_NOISE, "noise_reached": float(noise),
                       "noise_definition": "sqrt(mean(((A-B)/2)^2 / mean^2)) over pixels >= 5% of the peak, "
                                           "A, B halves averaged with their mirror image v -> -v"},
            "floor": {"flux_on_map_w": float(image.sum() * (extent / image.shape[0]) ** 2),
                      "peak_w_m2": float(image.max()),
                      "flame_center_m": [float(c) for c in configuration.flame_center]},
        }
        with open(os.path.join(temporary, "reference.toml"), "w", encoding="utf-8") as handle:
            handle.write(toml_dumps(doc))


def load_reference(folder):
    """(E map, settings dict with ``plane`` a :class:`Plane`) of one plane reference folder."""
    from .references import load_reference as load_level

    image, settings = load_level(folder)
    settings = dict(settings, plane=Plane.from_dict(settings["plane"]))
    return image, settings


def main(argv=None):
    from ..core.apparatus import load_apparatus

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=DEFAULT_FOLDER)
    parser.add_argument("--budget", type=float, default=BUDGET_S, help=f"seconds per surface (default {BUDGET_S:g})")
    parser.add_argument("--seed", type=int, default=17)
    parser.add_argument("--only", default=None, help="render only ids containing this text")
    parser.add_argument("--list", action="store_true", help="print the ids and exit")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.budget) and args.budget > 0):
        print(f"error: --budget {args.budget} must be a positive number of seconds", file=sys.stderr)
        return 2
    app = load_apparatus()
    from .tracer import lamp_clear_of

    for index, (ident, fixture, fill, height, kind, plane, extent) in enumerate(surfaces(app)):
        if args.only and args.only not in ident:
            continue
        configuration = app.configuration(fixture, fill, height)
        if lamp_clear_of(configuration, plane) <= 0:
            print(f"{ident}\tskipped: the plane cuts through the lamp", flush=True)
            continue
        if args.list:
            print(ident)
            continue
        reason = redo_reason(os.path.join(args.out, ident))
        if reason is None:
            continue
        if os.path.isdir(os.path.join(args.out, ident)):
            print(f"{ident}: redone ({reason})", file=sys.stderr, flush=True)
        seed = args.seed * 1000 + index
        image, noise, passes, seconds = render_surface(app, fixture, fill, height, plane, extent, seed,
                                                       budget_s=args.budget)
        write_reference(args.out, ident, fixture, fill, height, kind, plane, extent, image, noise, passes, seconds,
                        seed, args.budget, configuration)
        print(f"{ident}\t{seconds:.1f} s\t{passes} passes\tnoise {100 * noise:.2f} %", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
