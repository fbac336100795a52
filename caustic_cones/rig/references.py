"""Far-field and uncaptured-fill reference floor maps, light traced by the rig's Mitsuba tracer.

The captures stop at 0.381 m; the mosque's lamps hang at 1-4 m. These references are
ground truth made the same way as the captures' ``floor.exr`` (the rig's
:func:`caustic_cones.rig.captures.render_truth`: progressive two-halves light tracing at 4x
the map resolution, each half averaged over azimuth, relative RMS noise of the mean on
pixels >= 5 % of the peak), at mounting heights and fills no capture saw. They are used
only to score predictions (``reports/validation``), never to fit.

Output: ``captures/references/<fixture>-<fill>-<height>/floor.exr`` (E in W/m^2 per W of
flame flux, floor-map layout, float32) and ``reference.toml`` (settings, noise reached,
flux on the map, render time). ``<fill>`` and ``<height>`` are written as numbers
(``0.9``, ``3.0``). A finished folder is skipped; each is written atomically.

    python -m caustic_cones.rig.references [--out captures/references] [--budget 40]
        [--apparatus FILE] [--fixtures round,cone] [--fills 0.9,0.7] [--heights 1:3,3:8]

``--apparatus`` traces another lamp description (a departed lamp's own ``apparatus.toml``);
``--heights`` takes ``height:extent`` pairs in metres. The defaults give the project's set.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..core import checks
from ..core.atomic import redo_reason, replacing_folder
from ..core.errors import InputError

# (height m, map extent m): the extent holds the caustic out to ~55 deg from the axis
HEIGHTS = ((1.0, 3.0), (3.0, 8.0))
FILLS = (0.9, 0.7)
FIXTURES = ("round", "cone", "flat")
RESOLUTION = 128
TARGET_NOISE = 0.03
DEFAULT_FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                              "captures", "references")


def reference_id(fixture, fill, height):
    return f"{fixture}-{fill:g}-{height:g}"


def all_references(fixtures=FIXTURES, fills=FILLS, heights=HEIGHTS):
    """[(id, fixture, fill, height, extent)] of the reference set (default: the project's 12)."""
    return [(reference_id(f, w, h), f, w, h, e) for f in fixtures for w in fills for h, e in heights]


def _parse_list(text, option, convert):
    try:
        return tuple(convert(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise InputError(f"bad {option} {text!r}") from None


def _height_extent(item):
    height, extent = (float(v) for v in item.split(":"))
    if not (0 < height <= 10 and extent > 0):
        raise ValueError(item)
    return height, extent


def render_reference(app, fixture, fill, height, extent, out, seed, *, budget_s, resolution=RESOLUTION,
                     target_noise=TARGET_NOISE):
    """Render one reference into ``out/<id>`` atomically; return its summary dict."""
    from ..core.exr import write_exr
    from .captures import PASS_SPP, RENDER_FACTOR, render_truth, toml_dumps

    ident = reference_id(fixture, fill, height)
    configuration = app.configuration(fixture, fill, height)
    final = os.path.join(out, ident)
    with replacing_folder(final) as temporary:
        truth = render_truth(configuration, extent, resolution, seed, target_noise=target_noise, budget_s=budget_s,
                             pass_spp=PASS_SPP)
        mean = truth["mean"]
        write_exr(os.path.join(temporary, "floor.exr"), mean.astype(np.float32))
        doc = {
            "fixture": fixture, "fill": float(fill), "height_m": float(height),
            "extent_m": float(extent), "resolution": int(resolution),
            "units": "W/m^2 per W of flame flux; floor-map layout (row 0 at +y, column 0 at -x)",
            "render": {"engine": "mitsuba 3 scalar_rgb ptracer (caustic_cones.rig.captures.render_truth)",
                       "seed": int(seed), "render_resolution": RENDER_FACTOR * resolution,
                       "passes": truth["passes"], "spp_per_half": truth["spp_per_half"],
                       "seconds": round(truth["seconds"], 1), "budget_s": float(budget_s),
                       "target_noise": float(target_noise), "noise_reached": truth["noise_reached"],
                       "noise_definition": "sqrt(mean(((A-B)/2)^2 / mean^2)) over pixels >= 5% of the peak, "
                                           "A, B azimuthally averaged halves",
                       "raw_noise": truth["raw_noise"], "symmetry_chi2": truth["symmetry_chi2"]},
            "floor": {"flux_on_map_w": float(mean.sum() * (extent / resolution) ** 2),
                      "peak_w_m2": float(mean.max()),
                      "flame_center_m": [float(c) for c in configuration.flame_center]},
        }
        with open(os.path.join(temporary, "reference.toml"), "w", encoding="utf-8") as handle:
            handle.write(toml_dumps(doc))
    return {"id": ident, "seconds": truth["seconds"], "noise": truth["noise_reached"],
            "flux": doc["floor"]["flux_on_map_w"], "passes": truth["passes"]}


def load_reference(folder):
    """(E map, settings dict) of one reference folder; InputError naming the missing file."""
    from ..core.exr import read_exr

    exr, toml_path = os.path.join(folder, "floor.exr"), os.path.join(folder, "reference.toml")
    for path in (exr, toml_path):
        if not os.path.isfile(path):
            raise InputError(f"reference {os.path.basename(folder)}: missing {os.path.basename(path)}")
    settings = checks.load_toml(toml_path, "reference settings")
    return np.asarray(read_exr(exr), dtype=np.float64), settings


def main(argv=None):
    from ..core.apparatus import load_apparatus

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=DEFAULT_FOLDER)
    parser.add_argument("--budget", type=float, default=40.0, help="seconds per reference (default 40)")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--only", default=None, help="render only ids containing this text")
    parser.add_argument("--apparatus", default=None, help="lamp description (default captures/apparatus.toml)")
    parser.add_argument("--fixtures", default=",".join(FIXTURES), help="comma-separated fixture names")
    parser.add_argument("--fills", default=",".join(f"{w:g}" for w in FILLS), help="comma-separated fills in [0, 1]")
    parser.add_argument("--heights", default=",".join(f"{h:g}:{e:g}" for h, e in HEIGHTS),
                        help="comma-separated height:extent pairs in metres (default 1:3,3:8)")
    args = parser.parse_args(argv)
    try:
        app = load_apparatus(args.apparatus)
        fixtures = _parse_list(args.fixtures, "--fixtures", str)
        for fixture in fixtures:
            app.fixture(fixture)
        fills = _parse_list(args.fills, "--fills", float)
        for fill in fills:
            app.liquid.fill(fill)
        heights = _parse_list(args.heights, "--heights", _height_extent)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    for index, (ident, fixture, fill, height, extent) in enumerate(all_references(fixtures, fills, heights)):
        if args.only and args.only not in ident:
            continue
        reason = redo_reason(os.path.join(args.out, ident))
        if reason is None:
            continue
        if os.path.isdir(os.path.join(args.out, ident)):
            print(f"{ident}: redone ({reason})", file=sys.stderr, flush=True)
        s = render_reference(app, fixture, fill, height, extent, args.out, args.seed * 100 + index,
                             budget_s=args.budget)
        print(f"{s['id']}\t{s['seconds']:.1f} s\t{s['passes']} passes\tnoise {100 * s['noise']:.2f} %\t"
              f"flux on map {s['flux']:.4f} W", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
