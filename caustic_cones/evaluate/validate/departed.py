"""Departed lamps (:mod:`caustic_cones.rig.departed`): how well a lamp that departs from its description is
predicted from its photographs, with the nominal description given to the fit.

Per lamp (``captures/departed/<lamp>/``: its captures, its references at 1 m and 2.5 m, and its fits made with
``fit --captures <lamp>/captures --apparatus captures/apparatus.toml --out <lamp>/fits``) and per target (each
captured height's ``floor.exr`` and each reference), the relative L2 of four predictions:

* description: the nominal description's own ray optics, no photograph (``<lamp>/fits/description``);
* nominal fit: the project's fit of the nominal captures (``captures/fits``), which never saw this lamp;
* fitted: the lamp's own fit (``<lamp>/fits``), what a user with these photographs gets;
* measurement: the photographs' floor map itself (captured heights only).

Targets: at every captured height the fitted cone within max(4 %, 1.5 x the measurement's error); far field
median <= 6 %, worst <= 10 %. Band coverage: the fit's uncertainty band (``intensity_low/high``, a 2 sigma band)
predicts a floor band [E_low, E_high]; coverage = the flux-weighted fraction (weights 2 pi r E_truth dr) of the
truth's one-pixel radial bins inside it, which the band claims to be ~95 %.
"""
import glob
import json
import math
import os
import statistics
import tomllib

import numpy as np

from ...core.errors import InputError

SECTION_TITLE = "## 8. Departed lamps: lamps that differ from their description"
CAPTURED_TARGET = 0.04
CAPTURED_FACTOR = 1.5
FAR_MEDIAN_TARGET = 0.06
FAR_WORST_TARGET = 0.10
CLAIMED_COVERAGE = 0.95
HEIGHTS = ("ground", "six_inch", "fifteen_inch")


def lamp_folders(root):
    return sorted(os.path.dirname(p) for p in glob.glob(os.path.join(root, "*", "departures.toml")))


def _band_profile(profile, which):
    from ...core.profile import CausticConeProfile

    values = profile.intensity_low if which == "low" else profile.intensity_high
    return CausticConeProfile(theta=profile.theta, intensity=values, apex_offset=profile.apex_offset,
                              source_radius=profile.source_radius, fixture=profile.fixture, fill=profile.fill,
                              provenance=profile.provenance)


def coverage(truth, low, high, extent):
    """Flux-weighted fraction of the truth's radial bins inside [low, high] (module docstring)."""
    from ..metrics import radial_mean

    r, t = radial_mean(truth, extent)
    _, lo = radial_mean(low, extent)
    _, hi = radial_mean(high, extent)
    ok = np.isfinite(t) & np.isfinite(lo) & np.isfinite(hi) & (t > 0)
    weight = r[ok] * t[ok]
    inside = (t[ok] >= lo[ok]) & (t[ok] <= hi[ok])
    return float(np.sum(weight * inside) / max(np.sum(weight), 1e-300))


def departed_results(root, nominal_fits, apparatus, progress=print):
    """{lamp: {fixture, fill, departures, fit, targets: {target: {...}}}} for every fitted departed lamp."""
    from ...core.exr import read_exr
    from ...core.profile import CausticConeProfile
    from .. import model_maps
    from ...lamp_profiles import predict
    from ...rig.references import load_reference
    from ..metrics import relative_l2

    nominal = predict.ProfileSet.load(nominal_fits, apparatus)
    out = {}
    for folder in lamp_folders(root):
        lamp = os.path.basename(folder)
        with open(os.path.join(folder, "departures.toml"), "rb") as handle:
            doc = tomllib.load(handle)
        fixture, fill_name = doc["fixture"], doc["fill"]
        key = f"{fixture}-{fill_name}"
        fits = os.path.join(folder, "fits")
        if not os.path.isfile(os.path.join(fits, key + ".json")):
            progress(f"departed {lamp}: no fit in {fits} (run `make fit`)")
            continue
        if fixture not in nominal.profiles:
            # the nominal fit column needs the nominal fixture's fit; a fits folder of other fixtures has none
            progress(f"departed {lamp}: skipped, {nominal_fits} has no fit of fixture {fixture!r}")
            continue
        own = predict.ProfileSet.load(fits, apparatus)
        fitted = own.profiles[fixture][apparatus.liquid.fill(fill_name)]
        description = CausticConeProfile.load_json(os.path.join(fits, "description", key + ".json"))
        fill = apparatus.liquid.fill(fill_name)
        targets = []
        for height_name in HEIGHTS:
            config = f"{fixture}-{fill_name}-{height_name}"
            truth_path = os.path.join(folder, "captures", config, "floor.exr")
            if os.path.isfile(truth_path):
                measured = read_exr(os.path.join(fits, "measured", config + ".exr")).astype(np.float64)
                targets.append((height_name, read_exr(truth_path).astype(np.float64), apparatus.height(height_name),
                                1.2, np.where(measured < 0, np.nan, measured)))
        for ref in sorted(glob.glob(os.path.join(folder, "references", "*", "reference.toml"))):
            truth, settings = load_reference(os.path.dirname(ref))
            targets.append((f"{settings['height_m']:g} m", truth, settings["height_m"], settings["extent_m"], None))
        rows = {}
        for label, truth, height, extent, measured in targets:
            progress(f"departed {lamp} {label}")
            res = truth.shape[0]
            flame_z = apparatus.configuration(fixture, fill, height).flame_center[2]

            def predicted(profile):
                return model_maps.near_field_map(profile, max(flame_z - profile.apex_offset, predict.MIN_APEX_HEIGHT),
                                                 extent, res, 0.0, flame_z=flame_z)

            fit_map = predicted(fitted)
            row = {"height_m": float(height), "extent_m": float(extent), "captured": measured is not None,
                   "description": relative_l2(predicted(description), truth),
                   "nominal_fit": relative_l2(model_maps.profile_set_floor_map(nominal, fixture, fill, height, 0.0, extent, res)[0],
                                              truth),
                   "fitted": relative_l2(fit_map, truth),
                   "coverage": coverage(truth, predicted(_band_profile(fitted, "low")),
                                        predicted(_band_profile(fitted, "high")), extent)}
            if measured is not None:
                row["measurement"] = relative_l2(measured, truth)
                row["target"] = max(CAPTURED_TARGET, CAPTURED_FACTOR * row["measurement"])
                row["met"] = bool(row["fitted"] <= row["target"])
            rows[label] = row
        prov = fitted.provenance
        out[lamp] = {"fixture": fixture, "fill": fill_name, "departures": doc["departures"],
                     "model": (prov.get("model_choice") or {}).get("chosen", prov.get("model")),
                     "held_out": (prov.get("model_choice") or {}).get("held_out_rel_l2"),
                     "warp": (prov.get("ray_optics") or {}).get("warp"),
                     "fitted_departures": (prov.get("ray_optics") or {}).get("departures"),
                     "disagreement": (prov.get("description") or {}).get("disagreement"),
                     "uncertainty_parts": prov.get("uncertainty_parts"), "targets": rows}
    return out


def summary(results):
    captured = [r for lamp in results.values() for r in lamp["targets"].values() if r["captured"]]
    far = [r for lamp in results.values() for r in lamp["targets"].values() if not r["captured"]]
    out = {"captured_met": sum(r["met"] for r in captured), "captured_n": len(captured)}
    for name, rows in (("captured", captured), ("far", far)):
        for kind in ("description", "nominal_fit", "fitted"):
            values = [r[kind] for r in rows]
            out[f"{name}_{kind}_median"] = statistics.median(values) if values else math.nan
            out[f"{name}_{kind}_worst"] = max(values) if values else math.nan
        out[f"{name}_coverage_median"] = statistics.median([r["coverage"] for r in rows]) if rows else math.nan
    everything = captured + far
    out["coverage_mean"] = float(np.mean([r["coverage"] for r in everything])) if everything else math.nan
    return out


def _pct(value):
    return "n/a" if value is None or not math.isfinite(value) else f"{100 * value:.1f} %"


def departed_lines(results):
    """Markdown lines of the departed-lamp section."""
    if not results:
        return []
    s = summary(results)
    far_met = s["far_fitted_median"] <= FAR_MEDIAN_TARGET and s["far_fitted_worst"] <= FAR_WORST_TARGET
    lines = [SECTION_TITLE, "",
             "Six lamps that depart from `captures/apparatus.toml` in several ways at once (glass index, wall, vessel "
             "size, flame radius and height, water level: `caustic_cones/rig/departed.py`, fixed seed, each lamp's "
             "`departures.toml`), photographed by the rig at the three heights (`make departed`), fitted with the "
             "NOMINAL description (`make fit`: `fit --captures captures/departed/<lamp>/captures --apparatus "
             "captures/apparatus.toml --out captures/departed/<lamp>/fits`). Rel. L2 against each lamp's own "
             "`floor.exr` (captured heights) and its Mitsuba references at 1 m and 2.5 m (traced from the lamp's own "
             "description; used only to score). Description = the nominal description's ray optics alone; nominal "
             "fit = the project's fit of the nominal captures; fitted = this lamp's fit from its photographs; "
             f"coverage = flux-weighted fraction of the truth's radial bins inside the fit's band (claims "
             f"~{100 * CLAIMED_COVERAGE:.0f} %). Target at a captured height: max(4 %, 1.5 x measurement).", "",
             f"- Captured heights within target: {s['captured_met']} of {s['captured_n']}; fitted median "
             f"{_pct(s['captured_fitted_median'])}, worst {_pct(s['captured_fitted_worst'])} (description "
             f"{_pct(s['captured_description_median'])}, nominal fit {_pct(s['captured_nominal_fit_median'])}).",
             f"- Far field: fitted median {_pct(s['far_fitted_median'])}, worst {_pct(s['far_fitted_worst'])} "
             f"(target ≤ 6 % / ≤ 10 %: {'met' if far_met else 'NOT met'}); description median "
             f"{_pct(s['far_description_median'])}, nominal fit median {_pct(s['far_nominal_fit_median'])}.",
             f"- Band coverage: mean {_pct(s['coverage_mean'])} over all targets (claimed ~{100 * CLAIMED_COVERAGE:.0f} %; "
             f"median captured {_pct(s['captured_coverage_median'])}, far field {_pct(s['far_coverage_median'])}).",
             "", "| lamp | target | description | nominal fit | fitted | measurement | target met | band coverage |",
             "|---|---|---|---|---|---|---|---|"]
    for lamp, entry in sorted(results.items()):
        for label, r in entry["targets"].items():
            met = ("yes" if r["met"] else f"no (≤ {_pct(r['target'])})") if r["captured"] else ""
            lines.append(f"| {lamp} | {label} | {_pct(r['description'])} | {_pct(r['nominal_fit'])} | "
                         f"{_pct(r['fitted'])} | {_pct(r.get('measurement'))} | {met} | {_pct(r['coverage'])} |")
    lines += ["", "What each lamp departs by, what the fit chose (held-out error at 15 in of each model fitted to "
              "ground + 6 in) and how far the photographs say the description is off (the description's ray optics "
              "against each height's photographs; the departures the re-traced model found; the fit's warp):", "",
              "| lamp | departures | model (held-out 15 in) | description vs photos (ground / 6 in / 15 in) | "
              "departures found (traced) | warp |",
              "|---|---|---|---|---|---|"]

    def departures_text(d):
        return (f"n {d['glass_ior']:+.3f}, wall {1000 * d['wall_m']:+.1f} mm, size x{d['size_scale']:.3f}, "
                f"flame r x{d['flame_radius_scale']:.2f}, flame {1000 * d['flame_height_m']:+.1f} mm, "
                f"water {100 * d['water_level']:+.0f} %")

    for lamp, e in sorted(results.items()):
        dep = departures_text(e["departures"])
        found = departures_text(e["fitted_departures"]) if e.get("fitted_departures") else "n/a"
        held = ", ".join(f"{m} {_pct(v)}" for m, v in (e["held_out"] or {}).items())
        dis = " / ".join(_pct(row["description_rel_l2"]) + (" ⚠" if row["warning"] else "")
                         for _, row in sorted((e["disagreement"] or {}).items(),
                                              key=lambda kv: HEIGHTS.index(kv[0].split("-")[-1])))
        w = e["warp"]
        warp = (f"shift {1000 * w['shift_m']:+.1f} mm, spread x{w['spread']:.2f}, blur {1000 * w['source_radius_m']:.1f} mm"
                if w else "n/a")
        lines.append(f"| {lamp} | {dep} | {e['model']} ({held}) | {dis} | {found} | {warp} |")
    lines += ["", "⚠ = the fit warned that the description is clearly wrong for that capture.", "",
              "Why this model. A lamp that departs from its description moves its caustics in two ways. A flame "
              "higher or lower, or larger, moves and widens them along the same lines: the photograph-led warp (one "
              "shift of every apex line, one scale of the apex spread, a source blur, a free factor c(θ) on 2° "
              "knots) follows that. A lens that differs (glass index, wall, vessel size, water level) bends the "
              "light into other directions, and neither a shift of the lines nor a re-weighting c(θ) can move a "
              "caustic to another angle: on d6-flat-medium the description's ring at 15 in and in the far field "
              "lies inside the lamp's, the photograph-led fit could not follow it (21 % from its own photographs, "
              "55 % held out) and the description's own fit was kept (33-43 % from the truth). So where the "
              "photographs say the description is clearly wrong (the median over heights of the description's "
              "distance to them above 12 %; the 27 nominal captures, traced from the description itself, reach at "
              "most 10.4 %, so they keep their fits exactly), the fit also re-traces the description with the six "
              "numbers a lamp departs by (`fit.retrace`: 32 quasi-random candidates within the ranges above, then "
              "Levenberg-Marquardt up to 1.5 x them, 20 000 rays each with one seed), and fits the "
              "photograph-led cone on the best trace (100 000 rays): a fit guided by the description's physics, "
              "which extrapolates physically beyond the photographed heights and angles. The departures it finds "
              "(table above) say what to re-measure, as a hint rather than a measurement: a flame lower and a "
              "water level lower move the same caustic, and the flame radius trades against the blur. The model "
              "is still chosen on held-out height (each fitted to ground + 6 in and scored on 15 in, the "
              "re-trace's search redone on the two lower heights), and c's smoothness by leaving each height out "
              "in turn. What is left is mostly the crossing cone itself: fitted with the lamp's own (true) "
              "description (`fit --captures captures/departed/d6-flat-medium/captures --apparatus "
              "captures/departed/d6-flat-medium/apparatus.toml`) it is still 5.9 / 4.2 / 5.1 % from that lamp's "
              "photographs (ground / 6 in / 15 in), so a 4 % target at the captured heights is below what "
              "equal-flux apex quantiles of a trace reach even with a perfect description (on the ground the floor "
              "cuts the near field); the rest is a search that ends in another valley of the six numbers (the numbers "
              "found above are not the lamps' own), and one held-out height that cannot always tell two models "
              "apart (d4-cone-high: photograph-led 15.9 % against re-traced 16.1 % held out; the photograph-led "
              "cone kept, and with it 13-17 % in the far field).", ""]
    return lines


def summary_rows(s):
    """The validation summary table's rows for the departed lamps (``summary`` of the results)."""
    far_ok = s["far_fitted_median"] <= FAR_MEDIAN_TARGET and s["far_fitted_worst"] <= FAR_WORST_TARGET
    return [f"| departed lamps (section 8): fitted rel. L2 at the captured heights | {_pct(s['captured_fitted_median'])} | "
            f"{_pct(s['captured_fitted_worst'])} | max(4 %, 1.5 x measurement) each | "
            f"{s['captured_met']} of {s['captured_n']} met |",
            f"| departed lamps: far field 1 m / 2.5 m | {_pct(s['far_fitted_median'])} | {_pct(s['far_fitted_worst'])} | "
            f"≤ 6 % median, ≤ 10 % worst | {'met' if far_ok else 'NOT met'} |",
            f"| departed lamps: band coverage (claims ~{100 * CLAIMED_COVERAGE:.0f} %) | {_pct(s['coverage_mean'])} (mean) "
            "| | | |"]


def splice(readme, lines, rows=()):
    """README text with the departed section replaced (or inserted before the known limits) and the summary
    table's departed rows replaced (or added after its last row)."""
    text = [line for line in readme.split("\n") if not line.startswith("| departed lamps")]
    if rows:
        end = next((i for i, line in enumerate(text) if line.startswith("| rel. L2 of the photo measurement itself")),
                   None)
        if end is not None:
            text[end + 1:end + 1] = list(rows)
    if SECTION_TITLE in text:
        start = text.index(SECTION_TITLE)
        end = next((i for i in range(start + 1, len(text)) if text[i].startswith("## ")), len(text))
        del text[start:end]
    else:
        start = next((i for i, line in enumerate(text) if line.startswith("## Known limits")), len(text))
    text[start:start] = lines
    return "\n".join(text)


def update_departed(root, fits, out, apparatus, progress=print):
    """Recompute only the departed-lamp section of an existing report (README.md + results.json)."""
    from ...core.atomic import write_text

    readme_path, json_path = os.path.join(out, "README.md"), os.path.join(out, "results.json")
    for path in (readme_path, json_path):
        if not os.path.isfile(path):
            raise InputError(f"--departed-only: {path} missing (run the full validation first)")
    results = departed_results(root, fits, apparatus, progress)
    if not results:
        raise InputError(f"--departed-only: no fitted departed lamps in {root} (run `make departed` and `make fit`)")
    with open(readme_path, encoding="utf-8") as handle:
        readme = handle.read()
    with open(json_path, encoding="utf-8") as handle:
        everything = json.load(handle)
    everything["departed"] = results
    everything["departed_summary"] = summary(results)
    write_text(readme_path, splice(readme, departed_lines(results), summary_rows(summary(results))))
    write_text(json_path, json.dumps(everything, indent=1, default=float) + "\n")
    return results
