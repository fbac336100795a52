"""Vessels nobody photographed: the cone from the description's ray optics against the rig's Mitsuba trace.

For each drawn vessel of ``captures/vessels/vessels.toml`` (a tulip, a bell jar, a globe with
a neck, a beaker, a lamp with a stem) at three fills and three mounting heights:

* truth: the rig's light tracing of the description (:func:`caustic_cones.rig.references.render_reference`,
  Mitsuba 3 ``ptracer`` on the revolved meshes, two independent halves, 4x the map resolution,
  azimuthally averaged), cached in ``captures/vessels/<fixture>-<fill>-<height>/``;
* prediction: ``floor-map --apparatus captures/vessels/vessels.toml --fixture NAME --fill W --height H``
  (:func:`caustic_cones.fit.description.floor_map`: the numpy ray optics of the same description,
  no photograph);
* score: relative L2 of the prediction against the truth on the same map grid
  (:func:`caustic_cones.evaluate.metrics.relative_l2`), with the truth's own noise beside it.

    python -m caustic_cones.evaluate.vessels render [--budget 40]   # the Mitsuba traces (slow, cached)
    python -m caustic_cones.evaluate.vessels report                 # reports/validation/vessels.md + .json

Also measured here: the provisional uncertainty of a description-only cone (until the fitting
issue's departed-lamp study gives one): the relative L2 change of the predicted map when the
description is off by what a drawing of a museum lamp carries (see ``TOLERANCES``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VESSELS_FILE = os.path.join(ROOT, "captures", "vessels", "vessels.toml")
TRUTH_FOLDER = os.path.join(ROOT, "captures", "vessels")
REPORT_FOLDER = os.path.join(ROOT, "reports", "validation")
SHAPES = ("tulip", "bell", "globe_neck", "beaker", "stem")
FILLS = (0.0, 0.5, 0.9)
# (mounting height m, map extent m): the extent holds the caustic out to ~55 deg from the axis
HEIGHTS = ((0.1524, 1.2), (0.381, 1.2), (1.0, 3.0))
RESOLUTION = 128
TARGET_NOISE = 0.03
TARGET_REL_L2 = 0.05


def truth_id(fixture, fill, height):
    return f"{fixture}-{fill:g}-{height:g}"


def all_cases():
    """[(id, fixture, fill, height, extent)] of the study."""
    return [(truth_id(f, w, h), f, w, h, e) for f in SHAPES for w in FILLS for h, e in HEIGHTS]


def render(args):
    """Light-trace every missing truth (finished folders are kept), niced by the caller."""
    from ..core.apparatus import load_apparatus
    from ..rig.references import render_reference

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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="Mitsuba traces of the vessels (cached in captures/vessels/)")
    r.add_argument("--budget", type=float, default=40.0, help="light-tracing seconds per case (default 40)")
    r.add_argument("--only", default=None, help="render only ids containing this text")
    for p in (r,):
        p.add_argument("--apparatus", default=VESSELS_FILE)
        p.add_argument("--out", default=TRUTH_FOLDER)
    args = parser.parse_args(argv)
    return render(args)


if __name__ == "__main__":
    sys.exit(main())
