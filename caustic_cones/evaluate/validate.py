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

from ..core.atomic import write_text
from ..core.errors import InputError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXTENT = 1.2
PRIOR_CACHE = os.path.join(ROOT, "captures", ".cache", "priors")   # the ray optics at uncaptured fills, kept
TARGETS = {"captured_rel_l2": 0.10, "loo_rel_l2": 0.20, "ring_radius_m": 0.01}
HDR_SUBSET_HEIGHTS = ("ground", "fifteen_inch")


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


def resolve_apparatus(captures, path=None):
    """``--apparatus`` (must exist), else the captures folder's own apparatus.toml, else the project's."""
    from ..core.apparatus import load_apparatus

    if path is not None:
        if not os.path.isfile(path):
            raise InputError(f"--apparatus {path}: no such file")
        return load_apparatus(path)
    own = os.path.join(captures, "apparatus.toml")
    return load_apparatus(own if os.path.isfile(own) else None)


def _height_name(name):
    for height in ("fifteen_inch", "six_inch", "ground"):
        if name.endswith(height):
            return height
    raise InputError(f"{name}: capture name does not end in a height")


def _load_inputs(captures, fits):
    from ..core.exr import read_exr
    from ..core.profile import CausticConeProfile

    profiles = {}
    for path in sorted(glob.glob(os.path.join(fits, "*.json"))):
        profile = CausticConeProfile.load_json(path)
        if profile.provenance.get("kind") == "fitted":
            profiles[os.path.basename(path)[:-5]] = profile
    if not profiles:
        raise InputError(f"{fits}: no fitted profiles (run `python -m caustic_cones fit` first)")
    truth, measured = {}, {}
    for profile in profiles.values():
        for name in profile.provenance["captures"]:
            truth_path = os.path.join(captures, name, "floor.exr")
            truth[name] = read_exr(truth_path)
            measured_path = os.path.join(fits, "measured", name + ".exr")
            image = read_exr(measured_path).astype(np.float64)
            measured[name] = np.where(image < 0, np.nan, image)
    return profiles, truth, measured


def _summary(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return {"median": float("nan"), "worst": float("nan"), "n": 0}
    return {"median": float(statistics.median(values)), "worst": float(max(values, key=abs)), "n": len(values)}


def _fmt(value, percent=False, mm=False):
    if value is None or not math.isfinite(value):
        return "n/a"
    if percent:
        return f"{100 * value:.1f} %"
    if mm:
        return f"{1000 * value:+.1f} mm"
    return f"{value:.3f}"


def _row(name, m):
    return (f"| {name} | {_fmt(m['rel_l2'], True)} | {_fmt(m['flux_error'], True)} | "
            f"{_fmt(m['ring_radius_error'], mm=True)} | {_fmt(m['ring_width_error'], mm=True)} | "
            f"{_fmt(m['ssim'])} |")


TABLE_HEAD = ("| configuration | rel. L2 | flux error | ring radius error | ring width error | SSIM |\n"
              "|---|---|---|---|---|---|")


def run_validation(captures, fits, out, skip_hdr=False, progress=print, references=None, apparatus=None,
                   departed=None, reuse_hdr=False):
    from ..fit import floor_maps
    from ..lamp_profiles import predict
    from . import metrics

    apparatus = apparatus or resolve_apparatus(captures)
    profiles, truth, measured = _load_inputs(captures, fits)
    profile_set = predict.ProfileSet(list(profiles.values()), apparatus, prior_cache=PRIOR_CACHE)
    results = {"measurement": {}, "captured": {}, "single_apex": {}, "free_crossing": {}, "ideal_vs_near": {},
               "loo_fill": {},
               "loo_height": {}, "hdr": {}, "fits": {}, "bare_flame": {}}
    predictions = {}

    def predict_map(profile, fixture, fill, height):
        apex, flame_z = profile_set.apex_height(profile, fixture, fill, height)
        return floor_maps.near_field_map(profile, apex, EXTENT, truth_res, 0.0, flame_z=flame_z)

    truth_res = next(iter(truth.values())).shape[0]
    for key, profile in sorted(profiles.items()):
        fixture = profile.fixture
        results["fits"][key] = {k: profile.provenance.get(k) for k in
                                ("apex_offset_m", "source_radius_m", "residual_rel_l2", "smoothness",
                                 "measured_theta_max_deg", "model_choice")}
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
                from ..core.profile import CausticConeProfile

                single = CausticConeProfile.load_json(near_path)
                results["single_apex"][name] = metrics.compare(predict_map(single, fixture, profile.fill, height),
                                                               truth[name], EXTENT)
            free_path = os.path.join(fits, "crossing", key + ".json")
            if os.path.exists(free_path):
                from ..core.profile import CausticConeProfile

                free = CausticConeProfile.load_json(free_path)
                results["free_crossing"][name] = metrics.compare(predict_map(free, fixture, profile.fill, height),
                                                                 truth[name], EXTENT)

    # absolute cross-check: no-water captures, directions that leave above the oil (glass wall only)
    import types

    from ..fit import calibrate, cone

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
    from ..core.profile import CausticConeProfile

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
    from ..core.profile import CausticConeProfile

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

        results["departed"] = departed_results(departed, fits, apparatus, progress)
        from .departed import summary as departed_summary

        results["departed_summary"] = departed_summary(results["departed"]) if results["departed"] else {}

    if reuse_hdr:
        previous = os.path.join(out, "results.json")
        if not os.path.isfile(previous):
            raise InputError(f"--reuse-hdr: {previous} missing (run the full validation first)")
        with open(previous, encoding="utf-8") as handle:
            results["hdr"] = json.load(handle).get("hdr") or {}
    elif not skip_hdr:
        results["hdr"] = hdr_comparison(captures, apparatus, truth, progress)

    figures = make_figures(out, profiles, truth, measured, predictions, loo_fill_profiles, results, apparatus)
    write_report(out, results, figures)
    return results


def hdr_comparison(captures, apparatus, truth, progress=print):
    """Measured map (sRGB merge vs Debevec) against floor.exr on the ground and fifteen_inch captures."""
    from ..fit import calibrate, photos
    from . import metrics

    rows = {}
    for name in sorted(truth):
        if _height_name(name) not in HDR_SUBSET_HEIGHTS or "-medium-" in name:
            continue
        progress(f"hdr comparison {name}")
        capture = photos.load_capture(os.path.join(captures, name))
        res = truth[name].shape[0]
        row = {}
        for method in calibrate.HDR_METHODS:
            m = calibrate.measure_floor(capture, apparatus.photo_rig, EXTENT, res, method)
            image = m.irradiance
            valid = np.isfinite(image)
            scale = float(np.sum(image[valid] * truth[name][valid]) / np.sum(image[valid] ** 2))
            row[method] = {"rel_l2": metrics.relative_l2(image, truth[name]),
                           "rel_l2_best_scale": metrics.relative_l2(scale * image, truth[name]),
                           "scale_error": 1 / scale - 1, "marker_residual_px": m.marker_residual_px}
        rows[name] = row
    return rows


def _save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return name


def make_figures(out, profiles, truth, measured, predictions, loo_fill_profiles, results, apparatus):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import metrics

    os.makedirs(out, exist_ok=True)
    figures = {}
    fixtures = sorted({p.fixture for p in profiles.values()})
    # I(theta) with bands
    fig, axes = plt.subplots(1, len(fixtures), figsize=(5 * len(fixtures), 4), squeeze=False)
    for ax, fixture in zip(axes[0], fixtures):
        for fill in ("none", "medium", "high"):
            p = profiles.get(f"{fixture}-{fill}")
            if p is None:
                continue
            deg = np.degrees(p.theta)
            line, = ax.semilogy(deg, np.maximum(p.intensity, 1e-5), label=f"fill {fill}")
            if p.intensity_low is not None:
                ax.fill_between(deg, np.maximum(p.intensity_low, 1e-5), np.maximum(p.intensity_high, 1e-5),
                                color=line.get_color(), alpha=0.25)
            ax.axvline(p.provenance.get("measured_theta_max_deg", 90), color=line.get_color(), ls=":", lw=0.8)
        ax.axhline(1 / (4 * math.pi), color="k", lw=0.6, ls="--", label="bare flame 1/(4π)")
        ax.set(title=f"{fixture}: fitted I(θ) (band: 2σ)", xlabel="θ from straight down (deg)",
               ylabel="W/sr per W", xlim=(0, 180), ylim=(1e-4, None))
        ax.legend(fontsize=7)
    figures["intensity"] = _save(fig, out, "intensity_curves.png")

    # photo | prediction | difference, per fixture: one row per capture of that fixture
    for fixture in fixtures:
        names = [n for n in sorted(truth) if n.startswith(fixture + "-")]
        if not names:
            continue
        fig, axes = plt.subplots(len(names), 4, figsize=(13, 3.1 * len(names)), squeeze=False)
        for row, name in zip(axes, names):
            t = truth[name]
            vmax = float(np.percentile(t, 99.5)) or 1.0
            panels = ((measured[name], "photo (measured)"), (predictions[name], "prediction"), (t, "ground truth"))
            for ax, (image, title) in zip(row[:3], panels):
                ax.imshow(np.nan_to_num(image), vmin=0, vmax=vmax, cmap="inferno",
                          extent=(-EXTENT / 2, EXTENT / 2, -EXTENT / 2, EXTENT / 2))
                ax.set_title(f"{name}\n{title}" if title == "photo (measured)" else title, fontsize=8)
                ax.set_xticks([])
                ax.set_yticks([])
            diff = predictions[name] - t
            im = row[3].imshow(diff, cmap="RdBu_r", vmin=-vmax / 2, vmax=vmax / 2,
                               extent=(-EXTENT / 2, EXTENT / 2, -EXTENT / 2, EXTENT / 2))
            row[3].set_title(f"prediction - truth (rel L2 {100 * results['captured'][name]['rel_l2']:.1f} %)",
                             fontsize=8)
            row[3].set_xticks([])
            row[3].set_yticks([])
            fig.colorbar(im, ax=row[3], fraction=0.046)
        figures[f"side_by_side_{fixture}"] = _save(fig, out, f"side_by_side_{fixture}.png")

    # fill leave-one-out radial profiles
    loo_names = sorted(results["loo_fill"])
    if loo_names:
        fig, axes = plt.subplots(1, len(loo_names), figsize=(4 * len(loo_names), 3.5), squeeze=False)
        for ax, name in zip(axes[0], loo_names):
            r, t = metrics.radial_mean(truth[name], EXTENT)
            ax.plot(r, 2 * math.pi * r * t, "k", lw=2, label="truth")
            for method, style in (("physical", "-"), ("guided", ":"), ("displacement", "-."), ("linear", "--")):
                if (name, method) in predictions:
                    rr, p = metrics.radial_mean(predictions[(name, method)], EXTENT)
                    l2 = results["loo_fill"][name][method]["rel_l2"]
                    ax.plot(rr, 2 * math.pi * rr * p, style, label=f"{method} ({100 * l2:.0f} %)")
            ax.set(title=f"{name}\nfrom none + high", xlabel="r (m)", ylabel="2πr E(r) (W/m per W)")
            ax.legend(fontsize=7)
        figures["loo_fill"] = _save(fig, out, "loo_fill_profiles.png")

    # ideal vs near field: rel L2 by height
    if results["ideal_vs_near"]:
        fig, ax = plt.subplots(figsize=(6, 4))
        for source, row in sorted(results["ideal_vs_near"].items()):
            if not source.endswith("fifteen_inch"):
                continue
            heights = [h for h in ("ground", "six_inch", "fifteen_inch") if h in row]
            xs = [apparatus.height(h) for h in heights]
            line, = ax.plot(xs, [row[h]["ideal"] for h in heights], "o--", label=f"ideal ({source[:-13]})")
            ax.plot(xs, [row[h]["near_field"] for h in heights], "s-", color=line.get_color())
        ax.set(xlabel="mounting height (m)", ylabel="relative L2", yscale="log",
               title="ideal cone fitted at 15 in (dashed) vs near-field (solid)")
        ax.legend(fontsize=6)
        figures["ideal_vs_near"] = _save(fig, out, "ideal_vs_near_field.png")
    return figures


def write_report(out, results, figures):
    os.makedirs(out, exist_ok=True)
    captured = results["captured"]
    from ..lamp_profiles.predict import DEFAULT_INTERPOLATION, PREDICT_RAYS as predict_rays

    loo_fill_disp = {n: r[DEFAULT_INTERPOLATION] for n, r in results["loo_fill"].items()}
    loo_fill_plain = {n: r["displacement"] for n, r in results["loo_fill"].items()}
    loo_fill_physical = {n: r["physical"] for n, r in results["loo_fill"].items()}
    loo_fill_guided = {n: r["guided"] for n, r in results["loo_fill"].items()}
    loo_fill_lin = {n: r["linear"] for n, r in results["loo_fill"].items()}
    loo_height = results["loo_height"]
    summary = {
        "captured_rel_l2": _summary([m["rel_l2"] for m in captured.values()]),
        "captured_ring_radius_error": _summary([m["ring_radius_error"] for m in captured.values()]),
        "captured_flux_error": _summary([m["flux_error"] for m in captured.values()]),
        "captured_ssim": _summary([m["ssim"] for m in captured.values()]),
        "measurement_rel_l2": _summary([m["rel_l2"] for m in results["measurement"].values()]),
        "loo_fill_default_method": DEFAULT_INTERPOLATION,
        "loo_fill_physical_rel_l2": _summary([m["rel_l2"] for m in loo_fill_physical.values()]),
        "loo_fill_guided_rel_l2": _summary([m["rel_l2"] for m in loo_fill_guided.values()]),
        "loo_fill_displacement_rel_l2": _summary([m["rel_l2"] for m in loo_fill_plain.values()]),
        "loo_fill_linear_rel_l2": _summary([m["rel_l2"] for m in loo_fill_lin.values()]),
        "loo_height_rel_l2": _summary([m["rel_l2"] for m in loo_height.values()]),
        "loo_ring_radius_error": _summary([m["ring_radius_error"] for m in
                                           list(loo_fill_disp.values()) + list(loo_height.values())]),
        "free_crossing_rel_l2": _summary([m["rel_l2"] for m in results["free_crossing"].values()]),
    }
    far = results.get("far_field") or {}
    if far:
        summary["far_field_rel_l2"] = _summary([m["rel_l2"] for m in far.values()])
        summary["far_field_ring_radius_error"] = _summary([m["ring_radius_error"] for m in far.values()])
    loo_all = [m["rel_l2"] for m in list(loo_fill_disp.values()) + list(loo_height.values())]
    summary["loo_rel_l2"] = _summary(loo_all)
    results["summary"] = summary

    def worst(table, key="rel_l2"):
        if not table:
            return "n/a"
        name = max(table, key=lambda n: abs(table[n][key]))
        percent = key in ("rel_l2", "flux_error")
        return f"{name} ({_fmt(table[name][key], percent=percent, mm=not percent)})"

    def met(value, target):
        return "met" if math.isfinite(value) and abs(value) <= target else "NOT met"

    lines = ["# Validation: fitted Caustic Cones against the ground truth", "",
             "Written by `python -m caustic_cones validate` (`make validate`) from the fits of "
             "`python -m caustic_cones fit` (`make fit`). Every prediction comes from the photographs and "
             "the apparatus description (`captures/apparatus.toml`; no true pose, no ground truth); `floor.exr` "
             "is used here to score them. Maps: 256 x 256 px over "
             "1.2 m; metrics in `caustic_cones/evaluate/metrics.py` (ring = brightest annulus of 2πr E(r)).", "",
             "## Summary", "",
             "| quantity | median | worst | target | |", "|---|---|---|---|---|"]
    s = summary
    lines.append(f"| rel. L2, captured configurations | {_fmt(s['captured_rel_l2']['median'], True)} | "
                 f"{worst(captured)} | ≤ 10 % median | {met(s['captured_rel_l2']['median'], 0.10)} |")
    lines.append(f"| rel. L2, leave-one-out (fill, {s['loo_fill_default_method']}; + height) | {_fmt(s['loo_rel_l2']['median'], True)} | "
                 f"{_fmt(s['loo_rel_l2']['worst'], True)} | ≤ 20 % median | {met(s['loo_rel_l2']['median'], 0.20)} |")
    lines.append(f"| ring radius error, captured | {_fmt(s['captured_ring_radius_error']['median'], mm=True)} | "
                 f"{worst(captured, 'ring_radius_error')} | within 1 cm | "
                 f"{met(s['captured_ring_radius_error']['worst'], 0.01)} (worst) |")
    lines.append(f"| ring radius error, leave-one-out | {_fmt(s['loo_ring_radius_error']['median'], mm=True)} | "
                 f"{_fmt(s['loo_ring_radius_error']['worst'], mm=True)} | within 1 cm | "
                 f"{met(s['loo_ring_radius_error']['worst'], 0.01)} (worst) |")
    if far:
        lines.append(f"| rel. L2, far field 1 m / 3 m vs Mitsuba references | "
                     f"{_fmt(s['far_field_rel_l2']['median'], True)} | {worst(far)} | | |")
        lines.append(f"| ring radius error, far field | {_fmt(s['far_field_ring_radius_error']['median'], mm=True)} | "
                     f"{worst(far, 'ring_radius_error')} | | |")
    lines.append(f"| flux error, captured | {_fmt(s['captured_flux_error']['median'], True)} | "
                 f"{worst(captured, 'flux_error')} | | |")
    lines.append(f"| SSIM, captured | {_fmt(s['captured_ssim']['median'])} | | | |")
    lines.append(f"| rel. L2 of the photo measurement itself | {_fmt(s['measurement_rel_l2']['median'], True)} | "
                 f"{worst(results['measurement'])} | | |")
    if results.get("departed_summary"):
        from .departed import summary_rows

        lines += summary_rows(results["departed_summary"])
    lines += ["", "## 1. Measurement from the photographs", "",
              "Photo → sRGB-linear HDR merge → lamp_off subtracted → ArUco homography → E = π·v/(gain·t·T), "
              "against `floor.exr` (no fitting involved):", "", TABLE_HEAD]
    lines += [_row(n, m) for n, m in sorted(results["measurement"].items())]
    lines += ["", "Calibration chain (what the photographer wrote down, nothing fitted): sRGB code → linear value v "
              "(IEC 61966-2-1) → inverse-variance merge of the bracket → L = v/(gain·t) → minus the smoothed "
              "lamp_off frame → E = π·L/T (Lambertian sheet of transmittance T) → per W of flame flux (the flame "
              "emits 1 W). Its uncertainty: per-pixel noise from the camera model (shot + read + half a code), "
              "propagated to each radial bin (azimuthal scatter ⊕ noise); the notes' gain and T are taken as exact. "
              "The measured maps above carry the whole chain: their flux error is the calibration's scale error.",
              ""]
    if results["bare_flame"]:
        lines += ["Absolute cross-check on the no-water captures: measured E over the bare-flame "
                  "E = cos³θ/(4π d²) in directions that leave above the oil through the glass wall only "
                  "(expected ≈ the slab transmittance (1−R)/(1+R) = "
                  f"{next(iter(results['bare_flame'].values()))['expected_glass_slab']:.3f} at normal incidence, "
                  "less at oblique incidence):", "", "| capture | angles | median ratio | robust spread |",
                  "|---|---|---|---|"]
        for name, row in sorted(results["bare_flame"].items()):
            lines.append(f"| {name} | {row['band_deg'][0]:.0f}–{row['band_deg'][1]:.0f}° | {_fmt(row['ratio'])} | "
                         f"{_fmt(row['spread'])} |")
        lines.append("")
    if results["hdr"]:
        lines += ["", "HDR merge: documented sRGB linearisation vs OpenCV Debevec (response recovered from the "
                  "bracket; its scale tied to the sRGB merge on well-exposed pixels). `rel L2 (best scale)` is "
                  "scale-free. The better one (lower error) is the pipeline's default.", "",
                  "| capture | sRGB rel L2 | sRGB best-scale | sRGB scale error | Debevec rel L2 | Debevec best-scale | marker residual |",
                  "|---|---|---|---|---|---|---|"]
        for name, row in sorted(results["hdr"].items()):
            a, b = row["srgb"], row["debevec"]
            lines.append(f"| {name} | {_fmt(a['rel_l2'], True)} | {_fmt(a['rel_l2_best_scale'], True)} | "
                         f"{_fmt(a['scale_error'], True)} | {_fmt(b['rel_l2'], True)} | "
                         f"{_fmt(b['rel_l2_best_scale'], True)} | {a['marker_residual_px']:.2f} px |")
    lines += ["", "## 2. Captured configurations", "",
              "One cone per fixture/fill, fitted jointly to its three heights, predicting each. Three models start "
              "from the description's 3-D ray optics of the finite flame (`fit.raytrace`: I(θ) and, per direction θ, "
              "32 equal-flux quantiles of where the rays' lines cross the flame's plane, i.e. the apex spread) or "
              "from nothing: the *photograph-led* crossing cone (`fit.photo_fit`: the ray optics warped by a lamp "
              "shift, an apex-spread scale and a source blur, times a factor c(θ) on 2° knots whose smoothness is "
              "chosen on held-out height), the *description's own* cone (`fit.cone.fit_physical`: blur and c(θ) on "
              "10° knots pulled to 1) and the *free* crossing cone (a(θ) on 6 knots, I from the photographs alone). "
              "The one kept is the one whose fit to ground + 6 in best predicts the 15 in photographs (the model "
              "column of the parameter table, with every model's held-out error).", "",
              TABLE_HEAD]
    lines += [_row(n, m) for n, m in sorted(captured.items())]
    if results["free_crossing"]:
        lines += ["", "The free crossing cone (I(θ) and a(θ) on 6 knots fitted to the photographs alone, "
                  "`fits/crossing`), for comparison (median "
                  f"{_fmt(s['free_crossing_rel_l2']['median'], True)}):", "", TABLE_HEAD]
        lines += [_row(n, m) for n, m in sorted(results["free_crossing"].items())]
    if results["single_apex"]:
        lines += ["", "The same with the single-apex near-field cone (constant apex offset + blur), for comparison:",
                  "", TABLE_HEAD]
        lines += [_row(n, m) for n, m in sorted(results["single_apex"].items())]
    lines += ["", "Fitted parameters (apex: flux-weighted mean depth of a(θ); c: the photographs' factor on the "
              "ray-optics I(θ), range over its knots; held-out: rel. L2 at 15 in of each model fitted to ground + "
              "6 in; description: the description's ray optics alone against each height's photographs):", "",
              "| fit | model | apex below flame | source radius | total flux | c(θ) | held-out 15 in: photo / physical / free | fit residual per height | description vs photos |",
              "|---|---|---|---|---|---|---|---|---|"]
    for key, f in sorted(results["fits"].items()):
        residual = ", ".join(f"{n.split('-')[-1]} {100 * v:.1f} %" for n, v in (f["residual_rel_l2"] or {}).items())
        choice = f.get("model_choice") or {}
        factor = (f.get("correction") or {}).get("factor")
        c_range = f"{min(factor):.3f}–{max(factor):.3f}" if factor else "n/a"
        held = choice.get("held_out_rel_l2") or {}
        described = ", ".join(f"{n.split('-')[-1]} {100 * row['description_rel_l2']:.1f} %"
                              for n, row in (f.get("disagreement") or {}).items())
        lines.append(f"| {key} | {choice.get('chosen', 'n/a')} | {1000 * f['apex_offset_m']:.1f} mm | "
                     f"{1000 * f['source_radius_m']:.1f} mm | {f['total_flux']:.3f} | {c_range} | "
                     + " / ".join(_fmt(held.get(m), True) for m in ("photo", "physical", "crossing"))
                     + f" | {residual} | {described or 'n/a'} |")
    lines += ["", "## 3. Ideal cone vs near-field cones", "",
              "The paper's ideal cone (point apex at the flame, no blur) fitted to ONE height, predicting every "
              "height; against the single-apex near-field cone and the crossing cone, both fitted to all three "
              "heights of the fixture/fill. Relative L2 at ground / six_inch / fifteen_inch:", "",
              "| ideal fitted at | ideal | single apex | fitted cone (section 2) |", "|---|---|---|---|"]
    heights = ("ground", "six_inch", "fifteen_inch")
    for source, row in sorted(results["ideal_vs_near"].items()):
        cells = [" / ".join(_fmt(row.get(h, {}).get(kind), True) for h in heights)
                 for kind in ("ideal", "single_apex", "near_field")]
        lines.append(f"| {source} | " + " | ".join(cells) + " |")
    if "ideal_vs_near" in figures:
        lines += ["", f"![ideal vs near field]({figures['ideal_vs_near']})"]
    from ..lamp_profiles.predict import DEFAULT_INTERPOLATION

    lines += ["", "## 4. Leave one fill out (medium from none + high)", "",
              "Physical = the 3-D ray optics of the apparatus at the target fill (it places the caustic: the water "
              "level is geometry) times the photographs' correction c(θ) of the two neighbouring fits blended "
              "linearly in fill, and their source radii likewise; guided = quantile displacement guided by the "
              "meridional point-flame ray optics; "
              "displacement = plain quantile interpolation; linear = linear blend of I(θ). The summary's "
              f"leave-one-out uses `floor-map`'s default, {DEFAULT_INTERPOLATION}. Linear blending scores a "
              "lower L2 here by hedging (it spreads light over both candidate rings: see the figure), "
              "which is not a prediction of where the caustic is.", "",
              "| capture | physical rel L2 | ring error | guided rel L2 | ring error | displacement rel L2 | ring error | linear blend rel L2 | ring error |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name in sorted(results["loo_fill"]):
        row = results["loo_fill"][name]
        lines.append(f"| {name} | " + " | ".join(
            f"{_fmt(row[m]['rel_l2'], True)} | {_fmt(row[m]['ring_radius_error'], mm=True)}"
            for m in ("physical", "guided", "displacement", "linear")) + " |")
    s_ = summary
    lines += ["", f"Medians: physical {_fmt(s_['loo_fill_physical_rel_l2']['median'], True)}, "
              f"guided {_fmt(s_['loo_fill_guided_rel_l2']['median'], True)}, displacement "
              f"{_fmt(s_['loo_fill_displacement_rel_l2']['median'], True)}, linear "
              f"{_fmt(s_['loo_fill_linear_rel_l2']['median'], True)}."]
    if "loo_fill" in figures:
        lines += ["", f"![fill leave-one-out]({figures['loo_fill']})"]
    lines += ["", "## 5. Leave one height out (fifteen_inch from ground + six_inch)", "", TABLE_HEAD]
    lines += [_row(n, m) for n, m in sorted(loo_height.items())]
    lines += [""] + far_field_lines(results.get("far_field", {})) + far_field_cause_lines(
        results.get("far_field_cause", {}))
    if results.get("departed"):
        from .departed import departed_lines

        lines += departed_lines(results["departed"])
    chosen = {k: (f.get("model_choice") or {}).get("chosen", "n/a") for k, f in results["fits"].items()}
    ground = {n: m for n, m in captured.items() if _height_name(n) == "ground"}
    raised = {n: m for n, m in captured.items() if _height_name(n) != "ground"}
    lines += ["## Known limits (read before using the numbers)", "",
              "- The brightest ground-mounted spots saturate even the shortest exposure (flat-high-ground: the "
              f"photo measurement itself is {_fmt(results['measurement'].get('flat-high-ground', {}).get('rel_l2'), True)} "
              "from the truth); saturated pixels are left out of the fit.",
              "- The cones start from the apparatus description (`captures/apparatus.toml`, or `--apparatus`): its ray "
              "optics give the shape, the photographs warp and re-weight it (photograph-led model) and the held-out "
              "height decides between that, the description's own cone and the free one (kept here: "
              + ", ".join(f"{k} {c}" for k, c in sorted(chosen.items())) + "). Past the photographed angles only the "
              "description speaks; there the band adds the description's disagreement with the photographs.",
              "- `floor.exr` and the far-field references are Mitsuba light tracings of the same apparatus description "
              "that `fit.raytrace` traces (independently written: numpy, analytic surfaces of revolution, smooth "
              "normals, Russian-roulette Fresnel), so sections 2, 4, 5 and 7 show that the photographs are "
              "consistent with the description and that the two tracers agree; section 8 shows lamps that depart from "
              "their description (traced from their own files, fitted with the nominal one).",
              "- Ring radius errors above 1 cm (the ring = the brightest annulus of 2πr E(r)): captured "
              + (", ".join(f"{n} {_fmt(m['ring_radius_error'], mm=True)}" for n, m in sorted(captured.items())
                           if abs(m["ring_radius_error"]) > 0.01) or "none")
              + "; far field " + (", ".join(f"{n} {_fmt(m['ring_radius_error'], mm=True)} (ring "
                                          f"{_fmt(m['ring_radius_truth'], mm=True).lstrip('+')})"
                                          for n, m in sorted(far.items()) if abs(m["ring_radius_error"]) > 0.01)
                                 or "none")
              + ". The no-water lamps' 2πr E(r) has no sharp ring at 15 in (the brightest annulus moves along a "
              "plateau: the photo measurement itself is off by "
              f"{_fmt(results['measurement'].get('round-none-fifteen_inch', {}).get('ring_radius_error'), mm=True)} "
              "on round-none-fifteen_inch)"
              + (f"; in the far field the worst ring is placed to "
                 f"{_fmt(max(abs(m['ring_radius_error']) / m['ring_radius_truth'] for m in far.values()), True)} "
                 "of its radius." if far else "."),
              "- The crossing cone (each direction from a few apexes on the axis, plus a Gaussian blur of the floor) "
              "approximates the rays of a finite flame; it is worst where the floor cuts the near field: ground-mounted "
              f"lamps, median {_fmt(_summary([m['rel_l2'] for m in ground.values()])['median'], True)} "
              f"(worst {worst(ground)}) against {_fmt(_summary([m['rel_l2'] for m in raised.values()])['median'], True)} "
              "for the raised ones.",
              "- Predictions at an uncaptured fill trace the ray optics at that fill when they are asked for "
              f"({predict_rays} rays; `floor-map --engine model --fill 0.7 --height 1`: 6 s cone, 6 s flat, 21 s "
              "round on this machine, idle; cached per process); Monte Carlo "
              "noise of the traced I(θ) is about 1/sqrt(rays per 0.5° cell), a few % at the caustic.",
              "- `floor-map --engine model` evaluates the crossing cone on level floors; tilted floors use one apex at "
              "the flux-weighted mean depth of a(θ) with the same I(θ); the Blender light (`--engine cycles|eevee`, "
              "the add-on) gets `fit.predict.light_profile`, the single-apex profile that reproduces the crossing cone "
              "on a level floor at its mounting height.",
              "- Heights beyond 15 in and tilted floors are extrapolations (`extrapolated: true`): no capture checks "
              "them; section 7 checks 1 m and 3 m (level floors) against Mitsuba references (used only to score), "
              "nothing checks tilted floors.",
              ""]
    lines += ["## 6. Figures", "", f"![I(theta)]({figures['intensity']})", ""]
    for key, name in sorted(figures.items()):
        if key.startswith("side_by_side"):
            lines += [f"![{key}]({name})", ""]
    write_text(os.path.join(out, "README.md"), "\n".join(lines) + "\n")
    write_text(os.path.join(out, "results.json"), json.dumps(results, indent=1, default=float) + "\n")


def run(args):
    fits = args.fits or os.path.join(args.captures, "fits")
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


# ---------------------------------------------------------------- far field (mosque heights)
FAR_FIELD_TITLE = "## 7. Far field (mosque heights) and uncaptured fill, vs Mitsuba references"


def far_field_results(references, profile_set, progress=print):
    """`floor-map --engine model` (``fit.floor_maps.floor_map``) against every reference of ``references``.

    {id: metrics + fixture, fill, height, extent, reference noise, flux on map}; empty if the folder is absent.
    """
    from ..fit import floor_maps
    from ..rig.references import load_reference
    from . import metrics

    rows = {}
    for folder in sorted(glob.glob(os.path.join(references, "*", "reference.toml"))):
        folder = os.path.dirname(folder)
        truth, settings = load_reference(folder)
        fixture, fill, height = settings["fixture"], settings["fill"], settings["height_m"]
        extent = settings["extent_m"]
        progress(f"far field {os.path.basename(folder)}")
        image, extrapolated, _ = floor_maps.floor_map(profile_set, fixture, fill, height, 0.0, extent, truth.shape[0])
        row = metrics.compare(image, truth, extent)
        row.update({"fixture": fixture, "fill": fill, "height_m": height, "extent_m": extent,
                    "extrapolated": bool(extrapolated), "reference_noise": settings["render"]["noise_reached"],
                    "reference_flux_on_map_w": settings["floor"]["flux_on_map_w"],
                    "finite": bool(np.isfinite(image).all())})
        rows[os.path.basename(folder)] = row
    return rows


def far_field_lines(rows):
    """Markdown lines of the far-field section."""
    if not rows:
        return []
    lines = [FAR_FIELD_TITLE, "",
             "Ground truth light traced by the rig's own Mitsuba tracer at heights and a fill no capture saw "
             f"(`captures/references/`, regenerate with `make references` = `python -m caustic_cones.rig.references`; "
             "128 x 128 maps, 3 m wide at 1 m, 8 m wide at 3 m; noise = the references' own relative RMS noise on "
             "pixels ≥ 5 % of the peak). Prediction = `floor-map --engine model` (`ProfileSet.floor_map`, default "
             "fill interpolation); every row is an extrapolation in height, fill 0.7 also in fill "
             "(the ray optics at 0.7 with the medium and high fits' corrections). Flux error = flux on the map. "
             "The references only score: nothing is fitted to them.", "",
             "| reference | rel. L2 | flux error | ring radius (ref) | ring radius error | ring width error | SSIM | ref. noise |",
             "|---|---|---|---|---|---|---|---|"]
    for name, m in sorted(rows.items(), key=lambda kv: (kv[1]["fixture"], -kv[1]["fill"], kv[1]["height_m"])):
        lines.append(f"| {name} | {_fmt(m['rel_l2'], True)} | {_fmt(m['flux_error'], True)} | "
                     f"{1000 * m['ring_radius_truth']:.0f} mm | {_fmt(m['ring_radius_error'], mm=True)} | "
                     f"{_fmt(m['ring_width_error'], mm=True)} | {_fmt(m['ssim'])} | {_fmt(m['reference_noise'], True)} |")
    l2 = [m["rel_l2"] for m in rows.values()]
    flux = [abs(m["flux_error"]) for m in rows.values()]
    lines += ["", f"Median rel. L2 {_fmt(statistics.median(l2), True)}, worst {_fmt(max(l2), True)}; "
              f"median |flux error| {_fmt(statistics.median(flux), True)}, worst {_fmt(max(flux), True)} "
              f"({len(rows)} references).", ""]
    return lines


def far_field_cause_lines(alternatives):
    """Markdown lines: the far-field error of the current cones against the free crossing cone and the ideal cone."""
    if not alternatives:
        return []
    lines = ["Where the error comes from. Rel. L2 of the current cones (section 2), of the free crossing cone "
             "(I(θ) and a(θ) on 6 knots fitted to the photographs alone, `fits/crossing`, fill 0.7 by quantile "
             "displacement between medium and high: the previous default) and, at the captured fill 0.9, of the "
             "ideal cone fitted at fifteen_inch alone (`fits/ideal`). Three heights up to 0.38 m do not pin I(θ) "
             "and a(θ) of the free fit separately (light trades between directions and apexes with the same "
             "near-field maps); the far field sees I(θ) alone:", "",
             "| reference | current | free crossing cone | ideal @ 15 in |", "|---|---|---|---|"]
    for ident, a in sorted(alternatives.items()):
        lines.append(f"| {ident} | {_fmt(a.get('current'), True)} | {_fmt(a.get('free_crossing'), True)} | "
                     f"{_fmt(a.get('ideal_fifteen_inch'), True)} |")
    free = [a["free_crossing"] for a in alternatives.values() if "free_crossing" in a]
    if free:
        lines += ["", f"Free crossing cone: median {_fmt(statistics.median(free), True)}, worst "
                  f"{_fmt(max(free), True)}."]
    return lines + [""]


def splice_far_field(readme, rows, alternatives=None):
    """README text with its far-field section replaced (or inserted before the known limits)."""
    new = far_field_lines(rows) + far_field_cause_lines(alternatives or {})
    lines = readme.split("\n")
    if FAR_FIELD_TITLE in lines:
        start = lines.index(FAR_FIELD_TITLE)
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        del lines[start:end]
    else:
        start = next((i for i, line in enumerate(lines) if line.startswith("## Known limits")), len(lines))
    lines[start:start] = new
    return "\n".join(lines)


def update_far_field(references, fits, out, captures=None, progress=print, apparatus=None):
    """Recompute only the far-field section of an existing report (README.md + results.json)."""
    from ..lamp_profiles import predict

    readme_path, json_path = os.path.join(out, "README.md"), os.path.join(out, "results.json")
    for path in (readme_path, json_path):
        if not os.path.isfile(path):
            raise InputError(f"--far-field-only: {path} missing (run the full validation first)")
    rows = far_field_results(references, predict.ProfileSet.load(fits, apparatus), progress)
    if not rows:
        raise InputError(f"--far-field-only: no references in {references} (run `make references`)")
    with open(readme_path, encoding="utf-8") as handle:
        readme = handle.read()
    with open(json_path, encoding="utf-8") as handle:
        results = json.load(handle)
    alternatives = far_field_alternatives(references, captures, fits, progress, apparatus) if captures else {}
    results["far_field"] = rows
    results["far_field_cause"] = alternatives
    write_text(readme_path, splice_far_field(readme, rows, alternatives))
    write_text(json_path, json.dumps(results, indent=1, default=float) + "\n")
    return rows


def far_field_alternatives(references, captures, fits, progress=print, apparatus=None):
    """Where the far-field error comes from: per reference, the rel. L2 of (a) `floor-map --engine model`
    (the fitted cones of ``fits``), (b) the same with the free crossing cones (``fits/crossing``: I(theta) and
    a(theta) fitted to the photographs alone, interpolated in fill by quantile displacement) and (c) at the
    captured fill 0.9 the ideal cone fitted at fifteen_inch (``fits/ideal``). ``captures`` is unused (kept for
    the call signature of ``update_far_field``)."""
    from ..core import planes
    from ..core.apparatus import load_apparatus
    from ..core.profile import CausticConeProfile
    from ..fit import floor_maps
    from ..lamp_profiles import predict
    from ..rig.references import load_reference
    from . import metrics

    apparatus = apparatus or load_apparatus()
    current = predict.ProfileSet.load(fits, apparatus)
    current.prior_cache = PRIOR_CACHE
    free_paths = sorted(glob.glob(os.path.join(fits, "crossing", "*.json")))
    free = predict.ProfileSet([CausticConeProfile.load_json(p) for p in free_paths], apparatus) if free_paths else None
    out = {}
    for folder in sorted(glob.glob(os.path.join(references, "*", "reference.toml"))):
        ident = os.path.basename(os.path.dirname(folder))
        truth, settings = load_reference(os.path.dirname(folder))
        fixture, fill, height = settings["fixture"], settings["fill"], settings["height_m"]
        extent, res = settings["extent_m"], truth.shape[0]
        progress(f"far-field cause {ident}")
        row = {"current": metrics.relative_l2(floor_maps.floor_map(current, fixture, fill, height, 0.0, extent, res)[0], truth)}
        if free is not None and fixture in free.profiles:
            row["free_crossing"] = metrics.relative_l2(floor_maps.floor_map(free, fixture, fill, height, 0.0, extent, res)[0],
                                                       truth)
        ideal_path = os.path.join(fits, "ideal", f"{fixture}-high-fifteen_inch.json")
        if abs(fill - 0.9) < 1e-9 and os.path.exists(ideal_path):
            ideal = CausticConeProfile.load_json(ideal_path)
            flame_z = apparatus.configuration(fixture, fill, height).flame_center[2]
            row["ideal_fifteen_inch"] = metrics.relative_l2(planes.floor_map(ideal, flame_z, extent, res, 0.0,
                                                                             supersample=2), truth)
        out[ident] = row
    return out
