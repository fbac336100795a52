"""Near a lamp, on every surface: the model and the lights against light-traced references.

Truth: the rig's plane references (:mod:`caustic_cones.rig.plane_references`: tilted floors 0-80
degrees at 10 cm to 4 m, walls 10 and 30 cm from the axis, the three pieces of a step; Mitsuba
``ptracer``, used only to score). Predictions, each on the reference's own plane and map grid, from the
fitted cone of the configuration (``predict.ProfileSet``, the project's fits):

* ``model``: the crossing cone itself on the plane (``lamp_profiles.near_field.splat.plane_map``; what
  ``floor-map --engine model`` now answers on a tilted floor);
* ``mean apex``: the same I(theta) from one apex at the flux-weighted mean depth, blurred (what
  ``floor-map --engine model`` answered on a tilted floor before);
* ``K lights``: a candidate construction for the Blender light, coaxial point lights
  (``near_field.coaxial.coaxial_lights`` with the mounting height: the flame centre above the floor z = 0, or
  above the lower tread), evaluated as point lights (``near_field.coaxial.lights_plane_map``, no render noise).
  The add-on does not use it: it is worse than ``light_profile`` on level floors and costs Cycles
  about 5 % per extra light;
* ``light_profile``: the single Blender light the add-on makes, ``predict.light_profile`` at the same
  mounting height;
* ``near light``: the Near Surfaces light (``lamp_profiles.light_table``: one light at the flame looking
  I(theta, d) up), its lookup emulated in numpy (``NearTable.irradiance_at``, pixel averages of 2 x 2 points);
* ``near Cycles``: the same light rendered by Cycles (``blender.measure.floor_render.render_floor_map`` with
  ``near_surfaces``: the add-on's light and packed table, the reference's plane as a tilted floor with the light
  moved to keep its place; ``CYCLES_SUPERSAMPLE`` x the map's resolution at ``CYCLES_SAMPLES`` spp, averaged
  back to the map's pixels);
* ``EEVEE``: the lamp as the add-on makes it, rendered by EEVEE: its spot bundle, fitted to ``light_profile`` at the
  mounting height (EEVEE has no light node trees, so Near Surfaces does not reach it); ``EEVEE_SUPERSAMPLE`` x the
  map's resolution at the renderer's default samples, averaged back.

``near vs model`` (not a score, a measurement): the near light's map against the crossing cone's own on the same
plane. Both have the same level-floor irradiance at every point, so what is left is the incidence cosine of
the true rays (from their apexes) against the ray from the light origin, and the table's interpolation.

Score: relative L2 on the map (``evaluate.metrics.relative_l2``), with the reference's noise beside it.
Targets: tilted floors 0-60 degrees at 10-40 cm <= 8 % (model and Cycles), <= 12 % (EEVEE).

    python -m caustic_cones.evaluate.validate.near_field [--references captures/references/planes]
        -> reports/validation/near_field.md and near_field.json
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import numpy as np

from .. import ROOT

REPORT_FOLDER = os.path.join(ROOT, "reports", "validation")
TARGET = 0.08
EEVEE_TARGET = 0.12
COLUMNS = ("model", "mean_apex", "k_lights", "light_profile", "near_light", "near_cycles", "eevee")
LABELS = ("model", "mean apex", "K lights", "light_profile", "near light", "near Cycles", "EEVEE")
CYCLES_SUPERSAMPLE = 4
CYCLES_SAMPLES = 4
EEVEE_SUPERSAMPLE = 2


def near_light(profile, cache):
    """(light profile at the flame, its NearTable, seconds to make it) of a crossing cone, cached by fixture and fill
    (the table does not depend on the height: the light sits at the flame)."""
    from ...lamp_profiles.light_table import near_table

    key = (profile.fixture, profile.fill)
    if key not in cache:
        at_flame = type(profile).from_dict({**profile.to_dict(), "apex_offset": 0.0})
        start = time.perf_counter()
        cache[key] = (at_flame, near_table(at_flame, 0.0), time.perf_counter() - start)
    return cache[key]


def render_on_plane(profile, flame_z, plane, extent, res, supersample, **settings):
    """(map of a Caustic Cone of ``profile`` at the flame on ``plane``, rendered by Blender, seconds): the plane as
    the render's tilted floor through its own origin, the light moved with it; ``supersample`` x the map's
    resolution, averaged back; ``settings`` for ``render_floor_map`` (engine, samples, near_surfaces)."""
    from ...blender.measure.floor_render import render_floor_map

    origin = np.asarray(plane.origin)
    tilt = float(np.arctan2(plane.normal[0], plane.normal[2]))
    image, seconds = render_floor_map(profile, apex_height=flame_z - origin[2], tilt_rad=tilt, extent=extent,
                                      res=res * supersample, offset=(-origin[0], -origin[1]), **settings)
    return image.reshape(res, supersample, res, supersample).mean(axis=(1, 3)), seconds


def score_reference(folder, profiles, apparatus, lights_cache, near_cache):
    """Row dict of one reference folder."""
    from ...lamp_profiles.near_field import splat
    from ...lamp_profiles.near_field.coaxial import CoaxialLight, coaxial_lights, lights_plane_map
    from ...lamp_profiles.predict import light_profile
    from ...rig.plane_references import load_reference
    from ..metrics import relative_l2

    truth, settings = load_reference(folder)
    fixture, fill, height = settings["fixture"], settings["fill"], settings["height_m"]
    plane, extent, res = settings["plane"], settings["extent_m"], truth.shape[0]
    profile, _ = profiles.profile(fixture, fill)
    flame_z = float(apparatus.configuration(fixture, fill, height).flame_center[2])
    # the mounting height: the flame above the floor z = 0 (tilted floors pass through the origin; a step's lower
    # tread is z = 0 too)
    key = (fixture, fill, round(flame_z, 6))
    if key not in lights_cache:
        start = time.perf_counter()
        lights_cache[key] = (coaxial_lights(profile, flame_z), time.perf_counter() - start)
    lights, lights_seconds = lights_cache[key]
    start = time.perf_counter()
    maps = {"model": splat.plane_map(profile, flame_z, plane, extent, res)}
    model_seconds = time.perf_counter() - start
    single = type(profile).from_dict({**profile.to_dict(), "apex_offset": 0.0})
    maps["mean_apex"] = lights_plane_map([CoaxialLight(profile.apex_offset, single)], flame_z, plane, extent, res)
    maps["k_lights"] = lights_plane_map(lights, flame_z, plane, extent, res)
    mounted = light_profile(profile, flame_z)
    maps["light_profile"] = lights_plane_map([CoaxialLight(0.0, mounted)], flame_z, plane, extent, res)
    at_flame, table, table_seconds = near_light(profile, near_cache)
    points = plane.grid(extent, 2 * res)
    near = table.irradiance_at((0.0, 0.0, flame_z), points, np.array(plane.normal))
    maps["near_light"] = near.reshape(res, 2, res, 2).mean(axis=(1, 3))
    maps["near_cycles"], cycles_seconds = render_on_plane(at_flame, flame_z, plane, extent, res, CYCLES_SUPERSAMPLE,
                                                          samples=CYCLES_SAMPLES, near_surfaces=True)
    maps["eevee"], eevee_seconds = render_on_plane(mounted, flame_z, plane, extent, res, EEVEE_SUPERSAMPLE,
                                                   engine="eevee")
    row = {"id": os.path.basename(folder), "surface": settings["surface"], "fixture": fixture, "fill": fill,
           "height_m": height, "flame_z_m": flame_z, "extent_m": extent, "res": res,
           "noise": settings["render"]["noise_reached"], "budget_s": settings["render"]["budget_s"], "k": len(lights),
           "offsets_m": [light.offset_m for light in lights], "model_seconds": model_seconds,
           "lights_seconds": lights_seconds, "table_seconds": table_seconds, "cycles_seconds": cycles_seconds,
           "eevee_seconds": eevee_seconds,
           "near_vs_model": relative_l2(maps["near_light"], maps["model"])}
    tilt = float(np.degrees(np.arctan2(plane.normal[0], plane.normal[2])))
    row["tilt_deg"] = round(tilt, 3)
    row["label"] = {"tilt": f"tilt {tilt:g}°", "wall": f"wall {plane.origin[0]:g} m from the axis"}.get(
        settings["surface"], settings["surface"])
    for column in COLUMNS:
        row[column] = relative_l2(maps[column], truth)
    return row


def _median(rows, column="near_vs_model"):
    return f"{100 * np.median([r[column] for r in rows]):.1f} %" if rows else "(none)"


def surface_groups(rows):
    """(title, rows) of the report's four groups of surfaces."""
    return [("Tilted floors 0-60° at 10-40 cm",
             [r for r in rows if r["surface"] == "tilt" and r["tilt_deg"] <= 60 and r["height_m"] <= 0.4]),
            ("Level floors at 10-40 cm", [r for r in rows if r["surface"] == "tilt" and r["tilt_deg"] == 0]),
            ("Further: tilted 80° at 40 cm, 30° at 1 m, 60° at 4 m",
             [r for r in rows if r["surface"] == "tilt" and (r["tilt_deg"] > 60 or r["height_m"] > 0.4)]),
            ("Walls and the step", [r for r in rows if r["surface"] != "tilt"])]


def write_report(rows, folder, references):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "near_field.json"), "w", encoding="utf-8") as handle:
        json.dump({"rows": rows, "target": TARGET}, handle, indent=1)
    notes = (f" (the issue's target: <= {100 * TARGET:.0f} %)",
             " (tilt 0°; each the lamp's mounting floor, where light_profile is exact by construction apart from the "
             "fit)", "", "")
    groups = [(title + note, group) for (title, group), note in zip(surface_groups(rows), notes)]
    lines = ["# Near a lamp: tilted floors, walls and a step (issue 17)", "",
             "Written by `make near-field` (`python -m caustic_cones.evaluate.validate.near_field`); references by "
             "`make plane-references` (`python -m caustic_cones.rig.plane_references`, Mitsuba `ptracer`, "
             f"{len(rows)} surfaces in `{os.path.relpath(references, ROOT)}`). Relative L2 of each prediction "
             "against the light-traced reference on the reference's own map; `noise` is the reference's own "
             "(relative RMS of the mean of two halves on pixels >= 5 % of the peak).", "",
             "- **model**: the crossing cone on the plane (`lamp_profiles.near_field.splat.plane_map`), what "
             "`floor-map --engine model --tilt T` answers now;",
             "- **mean apex**: one apex at the flux-weighted mean depth (what it answered before);",
             "- **K lights**: the coaxial point lights of `near_field.coaxial.coaxial_lights(profile, flame_z)` (K and their "
             "offsets below the flame in the table), a candidate for the Blender light evaluated as point-light sums "
             "(no render noise); the add-on does not use it (worse than `light_profile` on level floors, and each "
             "extra light costs Cycles about 5 %);",
             "- **light_profile**: the single Blender light the add-on makes (`predict.light_profile` at the mounting "
             "height);",
             "- **near light**: the Near Surfaces light (`lamp_profiles.light_table`, Light ▸ Caustic Cone ▸ Near "
             "Surfaces): one light at the flame whose intensity I(theta, d) depends on the distance too, made so "
             "that every level floor is exact; its lookup emulated in numpy;",
             f"- **near Cycles**: that light rendered by Cycles (the add-on's light and packed table; "
             f"{CYCLES_SUPERSAMPLE} x the map's resolution at {CYCLES_SAMPLES} spp, averaged to the map's pixels);",
             "- **EEVEE**: the lamp as the add-on makes it rendered by EEVEE (its spot bundle, fitted to light_profile "
             "at the mounting height: EEVEE has no light node trees, so Near Surfaces does not reach it; "
             f"{EEVEE_SUPERSAMPLE} x the map's resolution, averaged). Its target is <= {100 * EEVEE_TARGET:.0f} % "
             f"(the others' {100 * TARGET:.0f} %): the column `within` counts against each one's own target.",
             "",
             "Height: the lamp's lowest point above the floor z = 0 (a tilted floor passes through the origin; walls "
             "and the step stand on z = 0). Fill 0.9 everywhere (the fitted `high` cones).", ""]
    lines += ["## Summary", ""]
    for title, group in groups:
        if not group:
            continue
        lines += [f"{title}, {len(group)} surfaces:", "",
                  "| prediction | median | max | within (8 %; EEVEE 12 %) |", "|---|---|---|---|"]
        for column, label in zip(COLUMNS, LABELS):
            values = np.array([r[column] for r in group])
            target = EEVEE_TARGET if column == "eevee" else TARGET
            lines.append(f"| {label} | {100 * np.median(values):.1f} % | {100 * values.max():.1f} % | "
                         f"{int(np.sum(values <= target))} of {values.size} |")
        lines.append("")
    lines += ["Why the K lights fall short near the lamp: a point light on the axis at offset o sends the rays of an "
              "apex at depth a with the right direction but from the wrong point, so on every surface they land "
              "shifted by about |a - o| tan(theta) (split between two neighbouring lights, a blur); the fitted "
              "offsets are centimetres apart, which is small against the caustic at a metre and as wide as its rings "
              "at 10-20 cm; and the skew part of the spread (rays that pass the axis at b, up to a few cm for the "
              "cone) has no point on the axis at all. Keeping the far field exact forbids bending the angles to "
              "make up for it (that is what light_profile does, exactly on its one floor and wrongly elsewhere).",
              "",
              "What the near light leaves: at a point X it gives the level floor through X exactly, so on a surface of "
              "normal n it is off by the ratio of incidence cosines (n . w0) / (z . w0) against (n . w) / (z . w), w0 "
              "the direction from the light to X and w the true rays' from their apexes (an angle of about "
              "a sin(theta) / d). Measured as the near light's map against the crossing cone's on the same planes "
              f"(`near vs model`, median): {_median(rows)} on all {len(rows)} surfaces, {_median(groups[0][1])} on the "
              f"tilted floors 0-60° at 10-40 cm, {_median(groups[1][1])} on the level ones (no cosine there: the table's "
              "interpolation and the two level-floor models, radial binning in the table and splatting in the plane "
              f"map), {_median(groups[3][1])} on the walls and the step. It is largest where the apexes' spread is "
              "large against the distance and the plane is steep: 60° floors at 10-20 cm, the flat vessel (apexes "
              "10-15 cm either side of the flame) at 10-20 cm, the 80° floor and the wall 10 cm from the axis, whose "
              "grazing directions past 80° get the far field (the level floor through such a point passes through the "
              "lamp; making it exact there would multiply the light on the wall by the ratio of the cosines, several "
              "times over).", ""]
    lines += ["## Every surface", "",
              "| surface | fixture | height m | flame m | extent m | noise | model | mean apex | K lights (K) | "
              "light_profile | near light | near Cycles | EEVEE | near vs model |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['fixture']} | {r['height_m']:g} | {r['flame_z_m']:.3f} | {r['extent_m']:g} "
                     f"| {100 * r['noise']:.1f} % | {100 * r['model']:.1f} % | {100 * r['mean_apex']:.1f} % | "
                     f"{100 * r['k_lights']:.1f} % ({r['k']}) | {100 * r['light_profile']:.1f} % | "
                     f"{100 * r['near_light']:.1f} % | {100 * r['near_cycles']:.1f} % | {100 * r['eevee']:.1f} % | "
                     f"{100 * r['near_vs_model']:.1f} % |")
    lines += ["", "Offsets of the K lights (m below the flame centre, per fixture and mounting height): "
              + "; ".join(sorted({f"{r['fixture']} at {r['flame_z_m']:.3f} m: "
                                  + ", ".join(f"{o:+.3f}" for o in r["offsets_m"]) for r in rows})) + ".", ""]
    from ...rig.plane_references import BUDGET_S

    longer = [f"{r['id']} ({r['budget_s']:g} s)" for r in rows if r["budget_s"] != BUDGET_S]
    if longer:
        lines += [f"Traced with a longer budget than the set's {BUDGET_S:g} s (a first trace held a firefly, one "
                  "mirrored pair of pixels 2.6 x their neighbours carrying 92 % of the squared error of every "
                  "prediction; the folder was removed and traced again with "
                  "`python -m caustic_cones.rig.plane_references --only ID --budget 100`): " + ", ".join(longer) + ".", ""]
    seconds = [r["model_seconds"] for r in rows]
    tables = {(r["fixture"], r["fill"]): r["table_seconds"] for r in rows}
    lines += [f"Time: the model's plane map took {np.median(seconds):.1f} s median ({max(seconds):.1f} s max) per "
              f"surface on this machine (shared, niced); `coaxial_lights` {np.median([r['lights_seconds'] for r in rows]):.1f} s "
              "median per configuration; the near light's table "
              f"{np.median(list(tables.values())):.0f} s per fixture and fill ({len(tables)} tables, made once), each "
              f"Cycles render {np.median([r['cycles_seconds'] for r in rows]):.1f} s median "
              f"({sum(r['cycles_seconds'] for r in rows) / 60:.1f} min in all, wall clock of the render call), each EEVEE "
              f"render {np.median([r['eevee_seconds'] for r in rows]):.1f} s median "
              f"({sum(r['eevee_seconds'] for r in rows) / 60:.1f} min in all).", ""]
    with open(os.path.join(folder, "near_field.md"), "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines))


def main(argv=None):
    from ...core.apparatus import load_apparatus
    from ...core.errors import InputError
    from ...lamp_profiles.predict import ProfileSet
    from ...rig.plane_references import DEFAULT_FOLDER
    from ..floor_map import FITTED_FOLDERS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--references", default=DEFAULT_FOLDER)
    parser.add_argument("--out", default=REPORT_FOLDER)
    parser.add_argument("--from-json", action="store_true",
                        help="rewrite the Markdown from the --out folder's near_field.json (no evaluation)")
    args = parser.parse_args(argv)
    if args.from_json:
        path = os.path.join(args.out, "near_field.json")
        if not os.path.isfile(path):
            print(f"error: {path}: no such file (run without --from-json first)", file=sys.stderr)
            return 2
        with open(path, encoding="utf-8") as handle:
            write_report(json.load(handle)["rows"], args.out, args.references)
        return 0
    folders = sorted(f for f in glob.glob(os.path.join(args.references, "*"))
                     if os.path.isfile(os.path.join(f, "reference.toml")))
    if not folders:
        print(f"error: {args.references}: no plane references (run `make plane-references`)", file=sys.stderr)
        return 2
    try:
        apparatus = load_apparatus()
        profiles = ProfileSet.load(FITTED_FOLDERS, apparatus)
        rows, cache, near_cache = [], {}, {}
        for folder in folders:
            row = score_reference(folder, profiles, apparatus, cache, near_cache)
            rows.append(row)
            print(f"{row['id']}\t" + "\t".join(f"{c} {100 * row[c]:.1f} %" for c in COLUMNS) + f"\tK {row['k']}",
                  flush=True)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    write_report(rows, args.out, args.references)
    return 0


if __name__ == "__main__":
    sys.exit(main())
