"""The seed paper's comparison: fixture x fill x height, as numbers and on shared colour scales.

    python -m caustic_cones.evaluate.fixtures [--out reports/fixtures] [--lumens 10]

For every fixture (round, cone, flat), fill (none 0.0, medium 0.5, high 0.9) and height
(the capture heights ground, 6 in, 15 in, and the hanging heights 2, 3, 4 m) the fitted
Caustic Cone (:class:`caustic_cones.lamp_profiles.predict.ProfileSet`, the photographs' fit; its
accuracy is in reports/validation) gives:

* the flux sent downward, Phi_down = 2 pi int_0^{pi/2} I sin(theta) dtheta, and within
  30 deg of straight down, Phi_30 (W per W of flame; from the profile's directions, so
  independent of height: every downward ray reaches an unbounded floor);
* on the receiving plane (the floor for the capture heights; a reading desk 0.8 m above the
  floor for the hanging heights, i.e. the floor of a lamp hung 0.8 m lower): the azimuthal mean
  E(r) in one-pixel bins (``metrics.radial_mean``), its peak and the radius of the peak, the
  ring radius (the brightest annulus of 2 pi r E(r), ``metrics.ring``), the illuminance under
  the lamp (mean over r <= 5 cm) and beside it (E at r = 0.5 m), in lux for a flame of
  ``--lumens`` lm: E [lx] = 683 lm/W * E [W/m^2 per W] * lumens / 683 lm/W = E * lumens.

Figures: one per height, the nine fixture x fill maps in lux on one colour scale shared by the
nine, so a dim lamp looks dim beside a bright one (``fixtures_<height>.png``). The report
(``README.md``) checks the paper's qualitative claims one by one against these numbers, and
``fixtures.csv`` holds every row.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from ..core.apparatus import FILL_NAMES, FIXTURE_NAMES, HEIGHT_NAMES
from ..core.atomic import check_outputs, check_replaceable, replacing_folder
from .model_maps import profile_set_floor_map
from . import metrics

READING_PLANE_M = 0.8          # a desk or a book held in the lap of a seated reader
READABLE_LUX = 10.0            # the readable threshold the project's lux maps use
UNDER_RADIUS_M = 0.05          # "under the lamp": the mean over this disc
BESIDE_RADIUS_M = 0.5          # "beside the lamp": a reader seated half a metre off the axis
HANGING_HEIGHTS_M = (2.0, 3.0, 4.0)
RESOLUTION = 256
DEFAULT_OUT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                           "reports", "fixtures")


def heights(apparatus):
    """[(label, lamp height above the floor m, lamp height above the receiving plane m, plane)]."""
    rows = [(name, apparatus.height(name), apparatus.height(name), "floor") for name in HEIGHT_NAMES]
    rows += [(f"{h:g} m", h, h - READING_PLANE_M, f"desk at {READING_PLANE_M:g} m") for h in HANGING_HEIGHTS_M]
    return rows


def map_extent(height_above_plane):
    """A square wide enough for the caustic out to ~60 deg (2 h tan 60 deg ~ 3.5 h), at least 1.2 m."""
    return max(1.2, 4.0 * height_above_plane)


def directional_flux(profile, theta_max):
    """2 pi int_0^theta_max I sin(theta) dtheta (W per W of flame), exact for the piecewise-linear I."""
    from ..lamp_profiles.predict import cdf
    fraction, total = cdf(profile, np.array([theta_max]))
    return float(fraction[0] * total)


def plane_numbers(image, extent, lumens):
    """Peak, ring and the illuminance under and beside the lamp on one receiving plane."""
    radius, mean = metrics.radial_mean(image, extent)
    finite = np.isfinite(mean)
    radius, mean = radius[finite], mean[finite]
    peak_index = int(np.argmax(mean))
    under = float(np.mean(mean[radius <= max(UNDER_RADIUS_M, radius[0])]))
    beside = float(np.interp(BESIDE_RADIUS_M, radius, mean))
    return {"peak_lux": lumens * float(mean[peak_index]), "peak_radius_m": float(radius[peak_index]),
            "ring_radius_m": metrics.ring(image, extent)[0],
            "under_lux": lumens * under, "beside_lux": lumens * beside}


def compute(profiles, lumens):
    """Every row of the table and every map (in lux), keyed by height label."""
    app = profiles.apparatus
    rows, maps = [], {}
    for label, height, above_plane, plane in heights(app):
        extent = map_extent(above_plane)
        for fixture in FIXTURE_NAMES:
            for fill_name in FILL_NAMES:
                fill = app.liquid.fill(fill_name)
                profile, _ = profiles.profile(fixture, fill)
                image, extrapolated, _ = profile_set_floor_map(profiles, fixture, fill, above_plane, extent=extent, res=RESOLUTION)
                maps[(label, fixture, fill_name)] = (lumens * image, extent)
                rows.append({"height": label, "height_m": height, "plane": plane, "fixture": fixture,
                             "fill": fill_name, "fill_value": fill,
                             "flux_down": directional_flux(profile, math.pi / 2),
                             "flux_30deg": directional_flux(profile, math.radians(30.0)),
                             **plane_numbers(image, extent, lumens), "extrapolated": bool(extrapolated)})
    return rows, maps


def write_csv(path, rows):
    import csv
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def figure_name(label):
    return "fixtures_" + label.replace(" ", "").replace(".", "_") + ".png"


def write_figures(folder, maps, lumens):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for label in dict.fromkeys(key[0] for key in maps):
        panels = {(f, w): maps[(label, f, w)] for f in FIXTURE_NAMES for w in FILL_NAMES}
        # one scale for the nine: the 99.5th percentile of all their pixels, so one hot pixel doesn't set it
        top = float(np.percentile(np.concatenate([image.ravel() for image, _ in panels.values()]), 99.5))
        fig, axes = plt.subplots(len(FIXTURE_NAMES), len(FILL_NAMES), figsize=(9, 9.4), constrained_layout=True)
        for i, fixture in enumerate(FIXTURE_NAMES):
            for j, fill in enumerate(FILL_NAMES):
                image, extent = panels[(fixture, fill)]
                shown = axes[i, j].imshow(image, cmap="inferno", vmin=0.0, vmax=top,
                                          extent=(-extent / 2, extent / 2, -extent / 2, extent / 2))
                axes[i, j].set_title(f"{fixture}, fill {fill}", fontsize=9)
                axes[i, j].tick_params(labelsize=7)
        fig.colorbar(shown, ax=axes, shrink=0.6, label=f"illuminance, lx (flame {lumens:g} lm)")
        fig.suptitle(f"lamp at {label}: every panel on the same scale (metres on the axes)")
        fig.savefig(os.path.join(folder, figure_name(label)), dpi=80)
        plt.close(fig)


def _row(rows, **keys):
    return next(r for r in rows if all(r[k] == v for k, v in keys.items()))


def claims(rows, lumens):
    """The paper's qualitative claims, each checked against the rows; [(claim, verdict, evidence lines)]."""
    out = []
    # 1. without water little light goes downward
    lines, true_for = [], []
    for fixture in FIXTURE_NAMES:
        dry = _row(rows, fixture=fixture, fill="none", height=HEIGHT_NAMES[0])
        wet = [_row(rows, fixture=fixture, fill=w, height=HEIGHT_NAMES[0]) for w in FILL_NAMES[1:]]
        ratios = [dry["flux_30deg"] / w["flux_30deg"] for w in wet]
        if max(ratios) < 0.5:
            true_for.append(fixture)
        lines.append(f"{fixture}: within 30 deg of straight down the empty lamp sends {dry['flux_30deg']:.4f} W/W, "
                     + ", ".join(f"fill {w['fill']} {w['flux_30deg']:.4f} W/W (empty/filled {r:.2f})"
                                 for w, r in zip(wet, ratios)))
    verdict = (f"true for {', '.join(true_for)}" if true_for else "not true for any fixture") + \
        " (\"little\" read as: at most half of what a filled lamp sends within 30 deg)"
    out.append(("When no water filled the fixture, little light is cast downward.", verdict, lines))
    # 2. the water focuses the light into a bright caustic under the lamp
    lines, focused = [], 0
    for label in dict.fromkeys(r["height"] for r in rows):
        for fixture in FIXTURE_NAMES:
            dry = _row(rows, fixture=fixture, fill="none", height=label)
            wet = max((_row(rows, fixture=fixture, fill=w, height=label) for w in FILL_NAMES[1:]),
                      key=lambda r: r["peak_lux"])
            gain = wet["peak_lux"] / dry["peak_lux"]
            focused += gain > 1.5
            lines.append(f"{label}, {fixture}: peak {dry['peak_lux']:.3g} lx empty at r = {dry['peak_radius_m']:.2f} m; "
                         f"{wet['peak_lux']:.3g} lx at fill {wet['fill']} at r = {wet['peak_radius_m']:.2f} m "
                         f"(x{gain:.2f})")
    total = len(lines)
    out.append(("The water and glass focus the flame's light into a bright downward caustic.",
                f"the brightest filled lamp's peak is more than 1.5x the empty lamp's in {focused} of {total} "
                f"fixture-height cases", lines))
    # 3. reading under the lamp: on the axis, and at the brightest spot of the pool of light below it
    lines, readable = [], 0
    hanging = [r for r in rows if r["plane"] != "floor"]
    for r in hanging:
        readable += r["peak_lux"] >= READABLE_LUX
        axis = (f"{r['under_lux']:.2f} lx on the axis" if r["under_lux"] >= 0.01 * r["peak_lux"]
                else f"{r['under_lux']:.3f} lx on the axis (the wick holder's shadow)")
        lines.append(f"{r['height']}, {r['fixture']}, fill {r['fill']}: {axis}, brightest {r['peak_lux']:.2f} lx at "
                     f"r = {r['peak_radius_m']:.2f} m, {r['beside_lux']:.2f} lx at {BESIDE_RADIUS_M:g} m; a "
                     f"{READABLE_LUX / r['peak_lux'] * lumens:.0f} lm flame would give {READABLE_LUX:g} lx there")
    out.append((f"The caustic made reading possible under the lamp ({READABLE_LUX:g} lx on a desk at "
                f"{READING_PLANE_M:g} m, one {lumens:g} lm flame).",
                f"{readable} of {len(hanging)} hanging cases reach {READABLE_LUX:g} lx anywhere under a single lamp; "
                "the flame a reader would need is listed", lines))
    # 4. the fill places the caustic
    lines = []
    for fixture in FIXTURE_NAMES:
        for label in (HEIGHT_NAMES[-1], f"{HANGING_HEIGHTS_M[0]:g} m"):
            radii = [_row(rows, fixture=fixture, fill=w, height=label)["ring_radius_m"] for w in FILL_NAMES]
            lines.append(f"{label}, {fixture}: ring radius " +
                         ", ".join(f"fill {w} {r:.3f} m" for w, r in zip(FILL_NAMES, radii)))
    out.append(("The fill level changes where the caustic falls.", "see the ring radii per fill", lines))
    return out


def write_report(folder, rows, lumens, seconds):
    lines = ["# The fixtures compared: fixture x fill x height", "",
             "Regenerate: `make fixtures` (`python -m caustic_cones.evaluate.fixtures`; "
             f"{seconds:.0f} s on 2 cores). Every number comes from the fitted Caustic Cones "
             "(`captures/fits`, the photographs' fit; their error against light-traced truth is in "
             "[../validation/README.md](../validation/README.md)).", "",
             f"Flame: {lumens:g} lm (the lux scale with it). Receiving plane: the floor for the capture heights, "
             f"a desk {READING_PLANE_M:g} m above the floor for the hanging heights. Under the lamp: mean over "
             f"r <= {UNDER_RADIUS_M * 100:g} cm; beside it: r = {BESIDE_RADIUS_M:g} m. Flux: W per W of flame, "
             "downward (theta < 90 deg) and within 30 deg of straight down. Peak: of the azimuthal mean E(r). "
             "Ring: the brightest annulus of 2 pi r E(r).", "",
             "## The paper's claims, checked", ""]
    for claim, verdict, evidence in claims(rows, lumens):
        lines += [f"**{claim}** — {verdict}.", ""] + [f"- {e}" for e in evidence] + [""]
    lines += ["## Figures (one colour scale per height)", ""]
    for label in dict.fromkeys(r["height"] for r in rows):
        lines.append(f"![lamp at {label}]({figure_name(label)})")
    lines += ["", "## Every row", "",
              "| height | plane | fixture | fill | flux down | flux < 30 deg | peak lx | peak at m | ring m | "
              "under lx | beside lx | extrapolated |", "|" + "---|" * 12]
    for r in rows:
        lines.append(f"| {r['height']} | {r['plane']} | {r['fixture']} | {r['fill']} | {r['flux_down']:.4f} | "
                     f"{r['flux_30deg']:.4f} | {r['peak_lux']:.3g} | {r['peak_radius_m']:.3f} | "
                     f"{r['ring_radius_m']:.3f} | {r['under_lux']:.3g} | {r['beside_lux']:.3g} | "
                     f"{'yes' if r['extrapolated'] else 'no'} |")
    with open(os.path.join(folder, "README.md"), "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")


def main(argv=None):
    from ..core import checks
    from ..core.errors import InputError
    from ..lamp_profiles.predict import ProfileSet

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=DEFAULT_OUT, help="report folder (default reports/fixtures)")
    parser.add_argument("--lumens", type=float, default=10.0, help="flame output in lumens (default 10)")
    parser.add_argument("--fits", default=None, help="fitted profiles folder (default captures/fits)")
    args = parser.parse_args(argv)
    try:
        checks.positive("--lumens", args.lumens)
        check_outputs({"--out": args.out}, {"--fits": args.fits})
        check_replaceable(args.out)     # refused now, not after the maps
        start = time.perf_counter()
        rows, maps = compute(ProfileSet.load(args.fits), args.lumens)
        seconds = time.perf_counter() - start
        with replacing_folder(args.out) as folder:
            write_csv(os.path.join(folder, "fixtures.csv"), rows)
            write_figures(folder, maps, args.lumens)
            write_report(folder, rows, args.lumens, seconds)
    except (InputError, ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.out} ({len(rows)} rows, {seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
