"""How far EEVEE could follow the near field: the Near Surfaces table as EEVEE influence windows, on the 37 surfaces.

EEVEE has no light node trees, so the Near Surfaces light (``lamp_profiles.light_table``: I(theta, d), every level
floor exact) does not reach it. The one distance-dependent property of an EEVEE light is its influence window
w(d / R) (``core.spot_bundle.influence_window``): lights at the flame with M windows can give at most
I_M(theta, d) = I_far(theta) + sum_m w(d / R_m) C_m(theta) (``light_table.windowed_table``: the C_m exact per angle,
fitted to the table over 5 cm - 8 m; the reaches R_m log-spaced over 8 cm - 4 m, ``light_table.window_reaches``).
Each C_m would be a spot bundle of its own, so such a lamp is M + 1 bundles. This measures I_M, emulated in numpy
like ``near light`` in ``reports/validation/near_field.md`` (pixel averages of 2 x 2 points), against the same
light-traced references, beside the near light itself (M -> infinity) and EEVEE as the add-on makes it (its rendered
column in ``near_field.json``). It is the windows' best case for this fit's weighting (each C_m any function of
the angle; a fit weighted to the planes themselves could do somewhat better on them): the spots' fit and EEVEE's
rendering add their error on top (on the level floors the rendered EEVEE is 3-4 points above light_profile).
``window_spot_fits`` measures the first of those: each C_m made of spots as the add-on makes its bundles.

    python -m caustic_cones.evaluate.validate.eevee_windows [--references captures/references/planes]
        -> reports/validation/eevee_windows.md
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import numpy as np

from .near_field import EEVEE_TARGET, REPORT_FOLDER, ROOT, near_light, surface_groups

WINDOW_COUNTS = (1, 2, 3, 4, 6, 8, 12)
SPOT_FIT_WINDOWS = 8


def score(folders, profiles, apparatus, rendered, near_cache=None):
    """Rows: per reference the relative L2 of the near light, of I_M for each of WINDOW_COUNTS and of the rendered
    EEVEE (None when ``rendered`` has no row for it). ``near_cache``: ``near_field.near_light``'s cache."""
    from ...lamp_profiles.light_table import window_reaches, windowed_table
    from ...rig.plane_references import load_reference
    from ..metrics import relative_l2

    cache = {} if near_cache is None else near_cache
    windowed, rows = {}, []
    for folder in folders:
        truth, settings = load_reference(folder)
        fixture, fill, plane, res = settings["fixture"], settings["fill"], settings["plane"], truth.shape[0]
        profile, _ = profiles.profile(fixture, fill)
        _, table, _ = near_light(profile, cache)
        flame = (0.0, 0.0, float(apparatus.configuration(fixture, fill, settings["height_m"]).flame_center[2]))
        points = plane.grid(settings["extent_m"], 2 * res)

        def on_plane(near):
            image = near.irradiance_at(flame, points, np.array(plane.normal))
            return relative_l2(image.reshape(res, 2, res, 2).mean(axis=(1, 3)), truth)

        ident = os.path.basename(folder)
        tilt = float(np.degrees(np.arctan2(plane.normal[0], plane.normal[2])))
        row = {"id": ident, "surface": settings["surface"], "fixture": fixture, "height_m": settings["height_m"],
               "tilt_deg": round(tilt, 3), "near_light": on_plane(table),
               "eevee": rendered.get(ident, {}).get("eevee")}
        for count in WINDOW_COUNTS:
            key = (fixture, fill, count)
            if key not in windowed:
                windowed[key] = windowed_table(table, window_reaches(count))[0]
            row[f"windows_{count}"] = on_plane(windowed[key])
        rows.append(row)
        print(ident + "\t" + "\t".join(f"{k} {100 * v:.1f} %" for k, v in row.items()
                                       if k.startswith(("near", "windows")) and v is not None), flush=True)
    return rows


SPOT_TOLERANCE = 0.02          # the add-on's EEVEE Accuracy, here of the far field's norm
MAX_SPOTS = 12                 # the add-on's default EEVEE Spot Lights


class _Tabulated:
    """A signed intensity on the table's angles, as ``fit_spot_bundle`` reads a profile."""

    def __init__(self, theta, values):
        self.theta, self.values = theta, values

    def evaluate(self, theta):
        return np.interp(theta, self.theta, self.values)


def window_spot_fits(table, count):
    """Per window of ``count``: (spots, error) of the spot bundle ``fit_spot_bundle`` makes of its C_m(theta) within
    SPOT_TOLERANCE of the far field's norm (weight |cos|^3 sin over the lower hemisphere), at most MAX_SPOTS; the
    error as a fraction of that norm."""
    from ...core.spot_bundle import fit_spot_bundle
    from ...lamp_profiles.light_table import window_reaches, windowed_table

    theta = table.theta
    weight = np.abs(np.cos(theta)) ** 3 * np.sin(theta) * (theta < np.pi / 2)
    far_norm = float(np.sqrt((weight * (table.relative[-1] * table.peak) ** 2).sum()))
    fits = []
    for term in windowed_table(table, window_reaches(count))[1]:
        norm = float(np.sqrt((weight * term ** 2).sum()))
        bundle = fit_spot_bundle(_Tabulated(theta, term), min(SPOT_TOLERANCE * far_norm / max(norm, 1e-300), 0.5),
                                 MAX_SPOTS)
        fits.append((len(bundle.lights), bundle.error_down * norm / far_norm))
    return fits


def write_report(rows, path, references, spot_fits=None):
    from ...core.atomic import write_text
    from ...lamp_profiles.light_table import window_reaches

    columns = [("near light (M -> inf)", "near_light")] + [(f"M = {m}", f"windows_{m}") for m in WINDOW_COUNTS] \
        + [("EEVEE today (rendered)", "eevee")]
    lines = ["# What EEVEE could carry of the near field: influence windows (issue 17)", "",
             "Written by `python -m caustic_cones.evaluate.validate.eevee_windows` (module docstring: the construction and why "
             "it is the windows' best case); references `" + os.path.relpath(references, ROOT) + "`, the 37 surfaces of "
             "`reports/validation/near_field.md`. Per group: the median and largest relative L2 and "
             f"how many are within EEVEE's target of {100 * EEVEE_TARGET:.0f} %. M windows: reaches "
             + "; ".join(f"M = {m}: " + ", ".join(f"{r:.3g}" for r in window_reaches(m)) + " m" for m in (1, 3, 12))
             + " (and so on, log-spaced over 8 cm - 4 m).", ""]
    for title, group in surface_groups(rows):
        if not group:
            continue
        lines += [f"{title}, {len(group)} surfaces:", "", "| construction | median | max | within 12 % |",
                  "|---|---|---|---|"]
        for label, key in columns:
            values = np.array([r[key] for r in group if r[key] is not None])
            if values.size == 0:
                continue
            lines.append(f"| {label} | {100 * np.median(values):.1f} % | {100 * values.max():.1f} % | "
                         f"{int(np.sum(values <= EEVEE_TARGET))} of {values.size} |")
        lines.append("")
    if spot_fits:
        lines += [f"Each C_m as spots (`window_spot_fits`: `fit_spot_bundle` within {100 * SPOT_TOLERANCE:.0f} % of the "
                  f"far field's norm, at most {MAX_SPOTS} spots), M = {SPOT_FIT_WINDOWS}: spots per window, and each "
                  "window's remaining error as a share of the far field's norm:", "",
                  "| fixture | spots | error per window | spots of the lamp (far bundle + windows) |", "|---|---|---|---|"]
        for fixture, (far_spots, fits) in sorted(spot_fits.items()):
            lines.append(f"| {fixture} | {', '.join(str(n) for n, _ in fits)} | "
                         f"{', '.join(f'{100 * e:.1f} %' for _, e in fits)} | {far_spots + sum(n for n, _ in fits)} |")
        lines.append("")
    write_text(path, "\n".join(lines) + "\n")


def main(argv=None):
    from ...core.apparatus import load_apparatus
    from ...core.errors import InputError
    from ...core.spot_bundle import fit_spot_bundle
    from ...lamp_profiles.predict import ProfileSet
    from ...rig.plane_references import DEFAULT_FOLDER
    from ..floor_map import FITTED_FOLDERS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--references", default=DEFAULT_FOLDER)
    parser.add_argument("--out", default=os.path.join(REPORT_FOLDER, "eevee_windows.md"))
    args = parser.parse_args(argv)
    folders = sorted(f for f in glob.glob(os.path.join(args.references, "*"))
                     if os.path.isfile(os.path.join(f, "reference.toml")))
    if not folders:
        print(f"error: {args.references}: no plane references (run `make plane-references`)", file=sys.stderr)
        return 2
    rendered = {}
    rendered_path = os.path.join(REPORT_FOLDER, "near_field.json")
    if os.path.isfile(rendered_path):
        with open(rendered_path, encoding="utf-8") as handle:
            rendered = {row["id"]: row for row in json.load(handle)["rows"]}
    try:
        apparatus = load_apparatus()
        profiles, near_cache = ProfileSet.load(FITTED_FOLDERS, apparatus), {}
        rows = score(folders, profiles, apparatus, rendered, near_cache)
        spot_fits = {}
        for (fixture, _), (at_flame, table, _) in near_cache.items():
            far_spots = len(fit_spot_bundle(at_flame, SPOT_TOLERANCE, MAX_SPOTS).lights)
            spot_fits[fixture] = (far_spots, window_spot_fits(table, SPOT_FIT_WINDOWS))
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    write_report(rows, args.out, args.references, spot_fits)
    return 0


if __name__ == "__main__":
    sys.exit(main())
