"""Departed lamps (:mod:`caustic_cones.rig.departed`, and outside the description's family
:mod:`caustic_cones.rig.drawn_departures`): how well a lamp that departs from its description is predicted from
its photographs, with the nominal description given to the fit (``departures.toml``'s ``described_by``, else
``captures/apparatus.toml``).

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
truth's one-pixel radial bins inside it, which the band claims to be ~95 %. The lamps are made by the
project's own rig, the same light-tracing family as the description's ray optics.
"""
import glob
import json
import math
import os
import statistics
import tomllib

import numpy as np

from ...core.apparatus import load_apparatus
from ...core.errors import InputError

SECTION_TITLE = "## 8. Departed lamps: lamps that differ from their description"
CAPTURED_TARGET = 0.04
CAPTURED_FACTOR = 1.5
FAR_MEDIAN_TARGET = 0.06
FAR_WORST_TARGET = 0.10
CLAIMED_COVERAGE = 0.95
HEIGHTS = ("ground", "six_inch", "fifteen_inch")
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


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
        described = (load_apparatus(os.path.join(ROOT, doc["described_by"]))
                     if "described_by" in doc else apparatus)
        fits = os.path.join(folder, "fits")
        if not os.path.isfile(os.path.join(fits, key + ".json")):
            progress(f"departed {lamp}: no fit in {fits} (run `make fit`)")
            continue
        own = predict.ProfileSet.load(fits, described)
        fitted = own.profiles[fixture][described.liquid.fill(fill_name)]
        description = CausticConeProfile.load_json(os.path.join(fits, "description", key + ".json"))
        fill = described.liquid.fill(fill_name)
        targets = []
        for height_name in HEIGHTS:
            config = f"{fixture}-{fill_name}-{height_name}"
            truth_path = os.path.join(folder, "captures", config, "floor.exr")
            if os.path.isfile(truth_path):
                measured = read_exr(os.path.join(fits, "measured", config + ".exr")).astype(np.float64)
                targets.append((height_name, read_exr(truth_path).astype(np.float64), described.height(height_name),
                                1.2, np.where(measured < 0, np.nan, measured)))
        for ref in sorted(glob.glob(os.path.join(folder, "references", "*", "reference.toml"))):
            truth, settings = load_reference(os.path.dirname(ref))
            targets.append((f"{settings['height_m']:g} m", truth, settings["height_m"], settings["extent_m"], None))
        rows = {}
        for label, truth, height, extent, measured in targets:
            progress(f"departed {lamp} {label}")
            res = truth.shape[0]
            flame_z = described.configuration(fixture, fill, height).flame_center[2]

            def predicted(profile):
                return model_maps.near_field_map(profile, max(flame_z - profile.apex_offset, predict.MIN_APEX_HEIGHT),
                                                 extent, res, 0.0, flame_z=flame_z)

            fit_map = predicted(fitted)
            row = {"height_m": float(height), "extent_m": float(extent), "captured": measured is not None,
                   "description": relative_l2(predicted(description), truth),
                   # the nominal fit of a drawn vessel: none (the project fits only the study's captures)
                   "nominal_fit": (relative_l2(model_maps.profile_set_floor_map(nominal, fixture, fill, height, 0.0,
                                                                                extent, res)[0], truth)
                                   if fixture in nominal.profiles else None),
                   "fitted": relative_l2(fit_map, truth),
                   "coverage": coverage(truth, predicted(_band_profile(fitted, "low")),
                                        predicted(_band_profile(fitted, "high")), extent)}
            if measured is not None:
                row["measurement"] = relative_l2(measured, truth)
                row["target"] = max(CAPTURED_TARGET, CAPTURED_FACTOR * row["measurement"])
                row["met"] = bool(row["fitted"] <= row["target"])
            rows[label] = row
        prov = fitted.provenance
        out[lamp] = {"fixture": fixture, "fill": fill_name, "departures": doc.get("departures"),
                     "family": doc.get("family", "inside"), "departs": doc.get("departs"),
                     "model": (prov.get("model_choice") or {}).get("chosen", prov.get("model")),
                     "held_out": (prov.get("model_choice") or {}).get("held_out_rel_l2"),
                     "warp": (prov.get("ray_optics") or {}).get("warp"),
                     "transport": (prov.get("ray_optics") or {}).get("transport"),
                     "disagreement": (prov.get("description") or {}).get("disagreement"),
                     "uncertainty_parts": prov.get("uncertainty_parts"), "targets": rows}
    return out


def summary(results):
    """Medians and worsts of every lamp's targets, all lamps and per family ("inside": some setting of the
    description's numbers; "outside": no setting draws the lamp), and each model's median held-out error."""
    out = {}
    for family in (None, "inside", "outside"):
        lamps = [lamp for lamp in results.values() if family is None or lamp.get("family", "inside") == family]
        prefix = "" if family is None else family + "_"
        captured = [r for lamp in lamps for r in lamp["targets"].values() if r["captured"]]
        far = [r for lamp in lamps for r in lamp["targets"].values() if not r["captured"]]
        out[prefix + "lamps"] = len(lamps)
        out[prefix + "captured_met"] = sum(r["met"] for r in captured)
        out[prefix + "captured_n"] = len(captured)
        for name, rows in (("captured", captured), ("far", far)):
            for kind in ("description", "nominal_fit", "fitted"):
                values = [r[kind] for r in rows if r[kind] is not None]
                out[f"{prefix}{name}_{kind}_median"] = statistics.median(values) if values else math.nan
                out[f"{prefix}{name}_{kind}_worst"] = max(values) if values else math.nan
            out[f"{prefix}{name}_coverage_median"] = (statistics.median([r["coverage"] for r in rows]) if rows
                                                      else math.nan)
        everything = captured + far
        out[prefix + "coverage_mean"] = float(np.mean([r["coverage"] for r in everything])) if everything else math.nan
    held = {}
    for lamp in results.values():
        for model, value in (lamp.get("held_out") or {}).items():
            held.setdefault(model, []).append(value)
    out["held_out_median"] = {model: statistics.median(values) for model, values in held.items()}
    out["held_out_lamps"] = {model: len(values) for model, values in held.items()}
    return out


def _pct(value):
    return "n/a" if value is None or not math.isfinite(value) else f"{100 * value:.1f} %"


def _stats_line(s, prefix, label):
    far_met = s[prefix + "far_fitted_median"] <= FAR_MEDIAN_TARGET and s[prefix + "far_fitted_worst"] <= FAR_WORST_TARGET
    return (f"- {label} ({s[prefix + 'lamps']} lamps): captured heights within target {s[prefix + 'captured_met']} of "
            f"{s[prefix + 'captured_n']}, fitted median {_pct(s[prefix + 'captured_fitted_median'])}, worst "
            f"{_pct(s[prefix + 'captured_fitted_worst'])} (description {_pct(s[prefix + 'captured_description_median'])}); "
            f"far field median {_pct(s[prefix + 'far_fitted_median'])}, worst {_pct(s[prefix + 'far_fitted_worst'])} "
            f"(≤ 6 % / ≤ 10 %: {'met' if far_met else 'NOT met'}; description median "
            f"{_pct(s[prefix + 'far_description_median'])}); band coverage mean {_pct(s[prefix + 'coverage_mean'])} "
            f"(claimed ~{100 * CLAIMED_COVERAGE:.0f} %).")


def departed_lines(results):
    """Markdown lines of the departed-lamp section."""
    if not results:
        return []
    s = summary(results)
    lines = [SECTION_TITLE, "",
             "Lamps that depart from their description, photographed by the rig at the three heights and fitted "
             "with the NOMINAL description (`fit --captures captures/departed/<lamp>/captures --apparatus <the "
             "description> --out captures/departed/<lamp>/fits`). Inside the description's family "
             "(`caustic_cones/rig/departed.py`, `make departed`): the nominal description with its own numbers "
             "changed at once (glass index, wall, vessel size, flame radius and height, water level; fixed seed). "
             "Outside it (`caustic_cones/rig/drawn_departures.py`): vessels redrawn in the any-vessel format "
             "(`outer`/`inner` point lists) that no setting of the description's numbers draws: a globe flattened "
             "or stretched, a wall whose thickness changes with height, rippled glass, a drawn vessel of "
             "`captures/vessels/vessels.toml` departing from its drawing. Every test lamp is made by the project's "
             "own rig, the same light-tracing family as the description's ray optics: a fit tuned to its "
             "generator's family learns the generator, and none of these lamps is a real lamp. No lamp here breaks "
             "the radial symmetry (a vessel hanging off vertical, a flame off the axis): what the symmetric cone "
             "costs there is not measured yet.", "",
             "Rel. L2 against each lamp's own `floor.exr` (captured heights) and its Mitsuba references at 1 m and "
             "2.5 m (traced from the lamp's own drawing; used only to score). Description = the nominal "
             "description's ray optics alone; nominal fit = the project's fit of the nominal captures (none for a "
             "drawn vessel); fitted = this lamp's fit from its photographs; coverage = flux-weighted fraction of "
             f"the truth's radial bins inside the fit's band (claims ~{100 * CLAIMED_COVERAGE:.0f} %). Target at a "
             "captured height: max(4 %, 1.5 x measurement).", "",
             _stats_line(s, "", "All")]
    for family, label in (("inside", "Inside the family"), ("outside", "Outside the family")):
        if s[family + "_lamps"]:
            lines.append(_stats_line(s, family + "_", label))
    held = s["held_out_median"]
    if held:
        lines.append("- Each model fitted to ground + 6 in and scored on 15 in, median over the lamps where it "
                     "ran: " + ", ".join(f"{model} {_pct(value)} ({s['held_out_lamps'][model]} lamps)"
                                         for model, value in sorted(held.items(), key=lambda kv: kv[1])) + ".")
    from ...fit.pipeline import MODELS

    stale = sorted(lamp for lamp, e in results.items() if e["model"] not in MODELS)
    if stale:
        lines.append(f"- Fitted by an earlier fit whose model is gone ({', '.join(stale)}: "
                     f"{', '.join(sorted({results[lamp]['model'] for lamp in stale}))}); their rows are that fit's "
                     "until `make fit-departed` refits them.")
    lines += ["", "| lamp | target | description | nominal fit | fitted | measurement | target met | band coverage |",
              "|---|---|---|---|---|---|---|---|"]
    for lamp, entry in sorted(results.items()):
        for label, r in entry["targets"].items():
            met = ("yes" if r["met"] else f"no (≤ {_pct(r['target'])})") if r["captured"] else ""
            lines.append(f"| {lamp} | {label} | {_pct(r['description'])} | {_pct(r['nominal_fit'])} | "
                         f"{_pct(r['fitted'])} | {_pct(r.get('measurement'))} | {met} | {_pct(r['coverage'])} |")
    lines += ["", "What each lamp departs by, what the fit chose (held-out error at 15 in of each model fitted to "
              "ground + 6 in), how far the photographs say the description is off (its ray optics against each "
              "height's photographs) and what the kept fit moved (transport: the largest apex rise |d(θ)| and the "
              "range of the spread α(θ); warp: the one shift and spread it starts from):", "",
              "| lamp | departs by | model (held-out 15 in) | description vs photos (ground / 6 in / 15 in) | "
              "transport | warp |",
              "|---|---|---|---|---|---|"]

    def departures_text(e):
        if e.get("departs"):
            return e["departs"]
        d = e["departures"]
        return (f"n {d['glass_ior']:+.3f}, wall {1000 * d['wall_m']:+.1f} mm, size x{d['size_scale']:.3f}, "
                f"flame r x{d['flame_radius_scale']:.2f}, flame {1000 * d['flame_height_m']:+.1f} mm, "
                f"water {100 * d['water_level']:+.0f} %")

    for lamp, e in sorted(results.items()):
        held_text = ", ".join(f"{m} {_pct(v)}" for m, v in (e["held_out"] or {}).items())
        dis = " / ".join(_pct(row["description_rel_l2"]) + (" ⚠" if row["warning"] else "")
                         for _, row in sorted((e["disagreement"] or {}).items(),
                                              key=lambda kv: HEIGHTS.index(kv[0].split("-")[-1])))
        t = e.get("transport")
        moved = (f"rise ≤ {1000 * max(abs(v) for v in t['apex_rise_m']):.1f} mm, spread x{min(t['spread']):.2f}"
                 f"-{max(t['spread']):.2f}" if t else "n/a")
        w = e["warp"]
        warp = (f"shift {1000 * w['shift_m']:+.1f} mm, spread x{w['spread']:.2f}, blur {1000 * w['source_radius_m']:.1f} mm"
                if w else "n/a")
        lines.append(f"| {lamp} | {departures_text(e)} | {e['model']} ({held_text}) | {dis} | {moved} | {warp} |")
    lines += ["", "⚠ = the fit warned that the description is clearly wrong for that capture.", "",
              "Why this model. Where the photographs say the description is clearly wrong (the median over heights "
              "of the description's distance to them above 12 %; the 27 nominal captures, traced from the "
              "description itself, reach at most 10.4 %, so they keep their fits exactly), the fit also takes the "
              "cone from the photographed floors themselves, with no list of the ways a lamp may depart "
              "(`caustic_cones/fit/transport.py`; `fit` imports nothing of the rig, a test says so). Two inverses of "
              "the radially symmetric transport were tried. Matched flux quantiles (model `quantile`): the radii "
              "holding the same flux on the three floors lie on one line per flux level, its direction and "
              "flame-plane offset the cone's; a fold of the caustics (rays of two directions crossing before a "
              "floor) breaks the matched order, and the held-out numbers above show what that costs. The transport "
              "cone (model `transport`): the description's crossing cone moved per direction (an apex rise d(θ) "
              "on 3° knots, a spread α(θ) on 20° knots, one blur, c(θ) solved inside) by Levenberg-Marquardt on "
              "all heights at once, the description entering only as the start and through weak smoothness and "
              "pull priors, and past the photographed angles. The earlier re-trace of the description's own six "
              "numbers (`fit/retrace.py`, searched within the very ranges the rig departed its lamps in) is gone: it "
              "had learned the generator. Neither new model is preferred by hand: all five are fitted to ground + 6 "
              "in and the one that best predicts 15 in is kept, per lamp; the medians above are the evidence, and "
              "where the new models lose (a lamp whose caustics move by more than a per-direction apex rise and a "
              "re-weighting follow from the description's start) the free crossing cone or the photograph-led "
              "warp is kept, and the lamp misses its targets.",
              ""]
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
