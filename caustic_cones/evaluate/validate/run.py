"""`python -m caustic_cones validate`: fitted predictions against the captures' ground truth.

Reads the fits written by `python -m caustic_cones fit` (``captures/fits``) and the
ground-truth ``floor.exr`` of every capture, and writes ``reports/validation/``:
``README.md`` (tables, medians, worst cases, targets met or not), ``results.json``
(every number) and PNG figures. Sections:

1. Measurement: the photo-derived floor map (HDR + markers + calibration, no true
   pose) against ``floor.exr``; sRGB-linear merge against OpenCV Debevec on a subset.
2. Captured configurations: the cone of each fixture/fill (fitted to all its heights;
   the physical crossing cone of ``fit.cone.fit_physical`` unless the fit fell back to
   the free crossing cone) predicting each capture (``--engine model`` of floor-map),
   against the free crossing cone (``fits/crossing``) and the single-apex cone.
3. Ideal cone (point apex at the flame, fitted to one height) against the
   near-field cone, at every height: where each is valid.
4. Leave-one-out over fill: medium predicted from none + high, by the ray optics at
   the target fill with the neighbours' photo corrections (physical, the default),
   quantile displacement guided by the point-flame ray optics, plain quantile
   displacement, and a linear blend of I(theta).
5. Leave-one-out over height: fifteen_inch predicted from ground + six_inch.
6. Figures: I(theta) with uncertainty bands per fixture, photo | prediction |
   difference per fixture, radial profiles of the fill leave-one-out.
7. Far field: ``floor-map --engine model`` at 1 m and 3 m, fills 0.9 and 0.7, against
   the Mitsuba references of :mod:`caustic_cones.rig.references` (``--far-field-only``
   recomputes just this section of an existing report), and the same for the free
   crossing cone and the ideal cone fitted at fifteen_inch (where the error comes from).
   The references only score predictions; nothing is fitted to them.

Metrics are those of :mod:`.metrics` (relative L2, flux error, ring radius and
width error, SSIM) on 256 x 256 maps of 1.2 m.
"""
import glob
import json
import math
import os
import statistics

import numpy as np

from ...core.atomic import check_outputs, staged_files, write_text
from ...core.errors import InputError
from ...fit.pipeline import resolve_apparatus
from .. import ROOT
from .compute import (EXTENT, PRIOR_CACHE, _height_name, _load_inputs, far_field_alternatives,
                               far_field_results, fit_summary, hdr_comparison)
from .figures import make_figures
from .report import splice_far_field, write_report



def add_arguments(parser):
    parser.add_argument("--captures", default=os.path.join(ROOT, "captures"))
    parser.add_argument("--fits", default=None, help="fits folder (default <captures>/fits)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports", "validation"))
    parser.add_argument("--skip-hdr", action="store_true", help="skip the sRGB-vs-Debevec comparison (slow)")
    parser.add_argument("--reuse-hdr", action="store_true",
                        help="take the sRGB-vs-Debevec comparison from the existing report's results.json (it depends "
                             "on the photographs and the calibration only, not on the fit)")
    parser.add_argument("--references", default=os.path.join(ROOT, "captures", "references"),
                        help="far-field reference maps (caustic_cones.rig.references)")
    parser.add_argument("--far-field-only", action="store_true",
                        help="recompute only the far-field section of an existing report")
    parser.add_argument("--apparatus", default=None,
                        help="the lamp description the fits were made with (default: <captures>/apparatus.toml if "
                             "present, else the project's captures/apparatus.toml)")
    parser.add_argument("--departed", default=os.path.join(ROOT, "captures", "departed"),
                        help="departed lamps (caustic_cones.rig.departed) with their fits; '' to skip")
    parser.add_argument("--departed-only", action="store_true",
                        help="recompute only the departed-lamp section of an existing report")


def run_validation(captures, fits, out, skip_hdr=False, progress=print, references=None, apparatus=None,
                   departed=None, reuse_hdr=False):
    from .. import model_maps
    from ...lamp_profiles import predict
    from .. import metrics

    apparatus = apparatus or resolve_apparatus(captures)
    profiles, truth, measured = _load_inputs(captures, fits)
    profile_set = predict.ProfileSet(list(profiles.values()), apparatus, prior_cache=PRIOR_CACHE)
    results = {"measurement": {}, "captured": {}, "single_apex": {}, "free_crossing": {}, "ideal_vs_near": {},
               "loo_fill": {},
               "loo_height": {}, "hdr": {}, "fits": {}, "bare_flame": {}}
    predictions = {}

    def predict_map(profile, fixture, fill, height):
        apex, flame_z = profile_set.apex_height(profile, fixture, fill, height)
        return model_maps.near_field_map(profile, apex, EXTENT, truth_res, 0.0, flame_z=flame_z)

    truth_res = next(iter(truth.values())).shape[0]
    for key, profile in sorted(profiles.items()):
        fixture = profile.fixture
        results["fits"][key] = fit_summary(profile)
        results["fits"][key]["correction"] = (profile.provenance.get("ray_optics") or {}).get("correction")
        results["fits"][key]["disagreement"] = (profile.provenance.get("description") or {}).get("disagreement")
        results["fits"][key]["uncertainty_parts"] = profile.provenance.get("uncertainty_parts")
        results["fits"][key]["total_flux"] = profile.total_flux()
        for name in profile.provenance["captures"]:
            progress(f"validate {name}")
            height = apparatus.height(_height_name(name))
            results["measurement"][name] = metrics.compare(measured[name], truth[name], EXTENT)
            image = predict_map(profile, fixture, profile.fill, height)
            predictions[name] = image
            results["captured"][name] = metrics.compare(image, truth[name], EXTENT)
            near_path = os.path.join(fits, "near_field", key + ".json")
            if os.path.exists(near_path):
                from ...core.profile import CausticConeProfile

                single = CausticConeProfile.load_json(near_path)
                results["single_apex"][name] = metrics.compare(predict_map(single, fixture, profile.fill, height),
                                                               truth[name], EXTENT)
            free_path = os.path.join(fits, "crossing", key + ".json")
            if os.path.exists(free_path):
                from ...core.profile import CausticConeProfile

                free = CausticConeProfile.load_json(free_path)
                results["free_crossing"][name] = metrics.compare(predict_map(free, fixture, profile.fill, height),
                                                                 truth[name], EXTENT)

    # absolute cross-check: no-water captures, directions that leave above the oil (glass wall only)
    import types

    from ...fit import calibrate, cone

    for key, profile in sorted(profiles.items()):
        if profile.fill != 0.0:
            continue
        for name in profile.provenance["captures"]:
            configuration = apparatus.configuration(profile.fixture, 0.0, apparatus.height(_height_name(name)))
            theta_liquid, _ = cone.geometric_angles(configuration)
            image = measured[name]
            band = (theta_liquid + math.radians(3.0), math.radians(89.0))
            view = types.SimpleNamespace(irradiance=image, extent=EXTENT, saturated=np.zeros(image.shape, bool))
            ratio, spread = calibrate.bare_flame_ratio(view, configuration.flame_center[2], band)
            results["bare_flame"][name] = {"ratio": ratio, "spread": spread,
                                           "band_deg": [math.degrees(b) for b in band],
                                           "expected_glass_slab": cone.slab_transmittance(
                                               apparatus.materials.glass_ior)}

    # the ideal cone fitted at one height predicting every height (after all captured maps exist)
    from ...core.profile import CausticConeProfile

    for key, profile in sorted(profiles.items()):
        for name in profile.provenance["captures"]:
            ideal_path = os.path.join(fits, "ideal", name + ".json")
            if not os.path.exists(ideal_path):
                continue
            ideal = CausticConeProfile.load_json(ideal_path)
            row = {}
            for other in profile.provenance["captures"]:
                other_height = apparatus.height(_height_name(other))
                row[_height_name(other)] = {
                    "ideal": metrics.relative_l2(predict_map(ideal, profile.fixture, profile.fill, other_height),
                                                 truth[other]),
                    "single_apex": results["single_apex"].get(other, {}).get("rel_l2"),
                    "near_field": results["captured"].get(other, {}).get("rel_l2")}
            results["ideal_vs_near"][name] = row

    # leave one fill out: medium from none + high
    loo_fill_profiles = {}
    for fixture in sorted({p.fixture for p in profiles.values()}):
        none, medium, high = (profiles.get(f"{fixture}-{f}") for f in ("none", "medium", "high"))
        if none is None or medium is None or high is None:
            continue
        reduced = predict.ProfileSet([none, high], apparatus, prior_cache=PRIOR_CACHE)
        for method in predict.INTERPOLATIONS:
            candidate, _ = reduced.profile(fixture, medium.fill, method)
            loo_fill_profiles[(fixture, method)] = candidate
            for name in medium.provenance["captures"]:
                height = apparatus.height(_height_name(name))
                image = predict_map(candidate, fixture, medium.fill, height)
                results["loo_fill"].setdefault(name, {})[method] = metrics.compare(image, truth[name], EXTENT)
                predictions[(name, method)] = image

    # leave one height out: fifteen_inch from ground + six_inch
    from ...core.profile import CausticConeProfile

    for path in sorted(glob.glob(os.path.join(fits, "loo_height", "*.json"))):
        loo = CausticConeProfile.load_json(path)
        key = os.path.basename(path)[:-5]
        target = f"{key}-fifteen_inch"
        if target in truth:
            image = predict_map(loo, loo.fixture, loo.fill, apparatus.height("fifteen_inch"))
            results["loo_height"][target] = metrics.compare(image, truth[target], EXTENT)

    if references:
        results["far_field"] = far_field_results(references, profile_set, progress)
        results["far_field_cause"] = far_field_alternatives(references, captures, fits, progress, apparatus)
    if departed:
        from .departed import departed_results
        from .departed import summary as departed_summary

        results["departed"] = departed_results(departed, fits, apparatus, progress)
        results["departed_summary"] = departed_summary(results["departed"]) if results["departed"] else {}

    if reuse_hdr:
        previous = os.path.join(out, "results.json")
        if not os.path.isfile(previous):
            raise InputError(f"--reuse-hdr: {previous} missing (run the full validation first)")
        with open(previous, encoding="utf-8") as handle:
            results["hdr"] = json.load(handle).get("hdr") or {}
    elif not skip_hdr:
        results["hdr"] = hdr_comparison(captures, apparatus, truth, progress)

    # the figures, README and results.json replace the previous report together (an interrupt keeps it whole)
    with staged_files(out) as (staging,):
        figures = make_figures(staging, profiles, truth, measured, predictions, loo_fill_profiles, results, apparatus)
        write_report(staging, results, figures)
    return results


def run(args):
    fits = args.fits or os.path.join(args.captures, "fits")
    check_outputs({"--out": args.out}, {"--captures": args.captures, "--fits": fits, "--references": args.references,
                                        "--departed": args.departed, "--apparatus": args.apparatus})
    apparatus = resolve_apparatus(args.captures, args.apparatus)
    if args.departed_only:
        from .departed import update_departed

        rows = update_departed(args.departed, fits, args.out, apparatus)
        print(f"departed lamps: {len(rows)}, report {os.path.join(args.out, 'README.md')}")
        return 0
    if args.far_field_only:
        rows = update_far_field(args.references, fits, args.out, args.captures, apparatus=apparatus)
        l2 = [m["rel_l2"] for m in rows.values()]
        print(f"far field: {len(rows)} references, median rel L2 {100 * statistics.median(l2):.1f} %, "
              f"worst {100 * max(l2):.1f} %, report {os.path.join(args.out, 'README.md')}")
        return 0
    results = run_validation(args.captures, fits, args.out, args.skip_hdr, references=args.references,
                             apparatus=apparatus, departed=args.departed or None, reuse_hdr=args.reuse_hdr)
    s = results["summary"]
    print(f"captured median rel L2 {100 * s['captured_rel_l2']['median']:.1f} %, "
          f"leave-one-out median {100 * s['loo_rel_l2']['median']:.1f} %, "
          + (f"far field median {100 * s['far_field_rel_l2']['median']:.1f} %, " if "far_field_rel_l2" in s else "")
          + f"report {os.path.join(args.out, 'README.md')}")
    return 0


def update_far_field(references, fits, out, captures=None, progress=print, apparatus=None):
    """Recompute only the far-field section of an existing report (README.md + results.json)."""
    from ...lamp_profiles import predict

    readme_path, json_path = os.path.join(out, "README.md"), os.path.join(out, "results.json")
    for path in (readme_path, json_path):
        if not os.path.isfile(path):
            raise InputError(f"--far-field-only: {path} missing (run the full validation first)")
    rows = far_field_results(references, predict.ProfileSet.load(fits, apparatus), progress)
    if not rows:
        raise InputError(f"--far-field-only: no references in {references} (run `make references`)")
    with open(readme_path, encoding="utf-8") as handle:
        readme = handle.read()
    try:
        with open(json_path, encoding="utf-8") as handle:
            results = json.load(handle)
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{json_path}: not valid JSON ({error}); run the full validation") from None
    if not isinstance(results, dict):
        raise InputError(f"{json_path}: expected a JSON object, got {type(results).__name__}; run the full validation")
    alternatives = far_field_alternatives(references, captures, fits, progress, apparatus) if captures else {}
    results["far_field"] = rows
    results["far_field_cause"] = alternatives
    with staged_files(out) as (staging,):
        write_text(os.path.join(staging, "README.md"), splice_far_field(readme, rows, alternatives))
        write_text(os.path.join(staging, "results.json"), json.dumps(results, indent=1, default=float) + "\n")
    return rows
