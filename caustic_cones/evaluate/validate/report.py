"""The validation report's Markdown (``reports/validation/README.md``) and ``results.json``, and the far-field section splice."""
import json
import math
import os
import statistics

from ...core.atomic import write_text
from .compute import _height_name

TARGETS = {"captured_rel_l2": 0.10, "loo_rel_l2": 0.20, "ring_radius_m": 0.01}
TABLE_HEAD = ("| configuration | rel. L2 | flux error | ring radius error | ring width error | SSIM |\n"
              "|---|---|---|---|---|---|")
FAR_FIELD_TITLE = "## 7. Far field (mosque heights) and uncaptured fill, vs Mitsuba references"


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


def write_report(out, results, figures):
    """README.md (the report, section by section) and results.json (with the summary) into ``out``."""
    os.makedirs(out, exist_ok=True)
    summary = results["summary"] = _summary_values(results)
    lines = (_summary_lines(results, summary) + _measurement_lines(results) + _captured_lines(results, summary)
             + _ideal_lines(results, figures) + _loo_fill_lines(results, summary, figures) + _loo_height_lines(results)
             + _known_limits_lines(results) + _figure_lines(figures))
    write_text(os.path.join(out, "README.md"), "\n".join(lines) + "\n")
    write_text(os.path.join(out, "results.json"), json.dumps(results, indent=1, default=float) + "\n")


def _summary_values(results):
    """The summary's medians and worst values of every table of ``results``."""
    captured = results["captured"]
    from ...lamp_profiles.predict import DEFAULT_INTERPOLATION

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
    return summary


def _worst(table, key="rel_l2"):
    """The name of the worst entry of ``table`` and its value, formatted."""
    if not table:
        return "n/a"
    name = max(table, key=lambda n: abs(table[n][key]))
    percent = key in ("rel_l2", "flux_error")
    return f"{name} ({_fmt(table[name][key], percent=percent, mm=not percent)})"


def _met(value, target):
    return "met" if math.isfinite(value) and abs(value) <= target else "NOT met"


def _summary_lines(results, s):
    """The title, the reading note and the summary table."""
    captured, far = results["captured"], results.get("far_field") or {}
    lines = ["# Validation: fitted Caustic Cones against the ground truth", "",
             "Written by `python -m caustic_cones validate` (`make validate`) from the fits of "
             "`python -m caustic_cones fit` (`make fit`). Every prediction comes from the photographs and "
             "the apparatus description (`captures/apparatus.toml`; no true pose, no ground truth); `floor.exr` "
             "is used here to score them. Maps: 256 x 256 px over "
             "1.2 m; metrics in `caustic_cones/evaluate/metrics.py` (ring = brightest annulus of 2πr E(r)).", "",
             "## Summary", "",
             "| quantity | median | worst | target | |", "|---|---|---|---|---|"]
    lines.append(f"| rel. L2, captured configurations | {_fmt(s['captured_rel_l2']['median'], True)} | "
                 f"{_worst(captured)} | ≤ 10 % median | {_met(s['captured_rel_l2']['median'], 0.10)} |")
    lines.append(f"| rel. L2, leave-one-out (fill, {s['loo_fill_default_method']}; + height) | {_fmt(s['loo_rel_l2']['median'], True)} | "
                 f"{_fmt(s['loo_rel_l2']['worst'], True)} | ≤ 20 % median | {_met(s['loo_rel_l2']['median'], 0.20)} |")
    lines.append(f"| ring radius error, captured | {_fmt(s['captured_ring_radius_error']['median'], mm=True)} | "
                 f"{_worst(captured, 'ring_radius_error')} | within 1 cm | "
                 f"{_met(s['captured_ring_radius_error']['worst'], 0.01)} (worst) |")
    lines.append(f"| ring radius error, leave-one-out | {_fmt(s['loo_ring_radius_error']['median'], mm=True)} | "
                 f"{_fmt(s['loo_ring_radius_error']['worst'], mm=True)} | within 1 cm | "
                 f"{_met(s['loo_ring_radius_error']['worst'], 0.01)} (worst) |")
    if far:
        lines.append(f"| rel. L2, far field 1 m / 3 m vs Mitsuba references | "
                     f"{_fmt(s['far_field_rel_l2']['median'], True)} | {_worst(far)} | | |")
        lines.append(f"| ring radius error, far field | {_fmt(s['far_field_ring_radius_error']['median'], mm=True)} | "
                     f"{_worst(far, 'ring_radius_error')} | | |")
    lines.append(f"| flux error, captured | {_fmt(s['captured_flux_error']['median'], True)} | "
                 f"{_worst(captured, 'flux_error')} | | |")
    lines.append(f"| SSIM, captured | {_fmt(s['captured_ssim']['median'])} | | | |")
    lines.append(f"| rel. L2 of the photo measurement itself | {_fmt(s['measurement_rel_l2']['median'], True)} | "
                 f"{_worst(results['measurement'])} | | |")
    if results.get("departed_summary"):
        from .departed import summary_rows

        lines += summary_rows(results["departed_summary"])
    return lines


def _measurement_lines(results):
    """Section 1: the photographs' measurement against the truth, the bare-flame check, the HDR merge."""
    lines = ["", "## 1. Measurement from the photographs", "",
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
    return lines


def _captured_lines(results, s):
    """Section 2: the captured configurations, the other models, the fitted parameters."""
    captured = results["captured"]
    lines = ["", "## 2. Captured configurations", "",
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
    return lines


def _ideal_lines(results, figures):
    """Section 3: the ideal cone fitted at one height against the near-field cones."""
    lines = ["", "## 3. Ideal cone vs near-field cones", "",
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
    return lines


def _loo_fill_lines(results, summary, figures):
    """Section 4: leave one fill out, every interpolation."""
    from ...lamp_profiles.predict import DEFAULT_INTERPOLATION

    lines = ["", "## 4. Leave one fill out (medium from none + high)", "",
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
    return lines


def _loo_height_lines(results):
    """Section 5 (leave one height out), 7 (the far field and its causes) and 8 (the departed lamps)."""
    lines = ["", "## 5. Leave one height out (fifteen_inch from ground + six_inch)", "", TABLE_HEAD]
    lines += [_row(n, m) for n, m in sorted(results["loo_height"].items())]
    lines += [""] + far_field_lines(results.get("far_field", {})) + far_field_cause_lines(
        results.get("far_field_cause", {}))
    if results.get("departed"):
        from .departed import departed_lines

        lines += departed_lines(results["departed"])
    return lines


def _known_limits_lines(results):
    """What the numbers do not show, with the figures that bound it."""
    from ...lamp_profiles.predict import PREDICT_RAYS as predict_rays

    captured, far = results["captured"], results.get("far_field") or {}
    chosen = {k: (f.get("model_choice") or {}).get("chosen", "n/a") for k, f in results["fits"].items()}
    ground = {n: m for n, m in captured.items() if _height_name(n) == "ground"}
    raised = {n: m for n, m in captured.items() if _height_name(n) != "ground"}
    return ["## Known limits (read before using the numbers)", "",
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
            f"(worst {_worst(ground)}) against {_fmt(_summary([m['rel_l2'] for m in raised.values()])['median'], True)} "
            "for the raised ones.",
            "- Predictions at an uncaptured fill take the ray optics at that fill from the grid of fills traced at "
            f"fit time ({predict_rays} rays per fill, `caustic_cones/data/ray_optics_fills.npz`, `make fill-grid`), "
            "interpolated linearly between its two nearest fills (a description other than the shipped one is "
            "traced when asked for); the interpolation against direct traces at mid-grid fills is in "
            "[fill_grid.md](fill_grid.md). Monte Carlo noise of a traced I(θ) is about 1/sqrt(rays per 0.5° cell), "
            "a few % at the caustic.",
            "- `floor-map --engine model` evaluates the crossing cone on level floors (its radial model) and on "
            "tilted ones (its rays splatted from their own apexes, `lamp_profiles.near_field`); the Blender light "
            "(`--engine cycles|eevee`, the add-on) gets `fit.predict.light_profile`, the single-apex profile that "
            "reproduces the crossing cone on a level floor at its mounting height.",
            "- Heights beyond 15 in and tilted floors are extrapolations (`extrapolated: true`): no capture checks "
            "them; section 7 checks 1 m and 3 m (level floors) against Mitsuba references (used only to score); "
            "tilted floors, walls and a step near the lamp are checked against their own Mitsuba references in "
            "[near_field.md](near_field.md) (`make near-field`).",
            ""]


def _figure_lines(figures):
    """Section 6: the figures."""
    lines = ["## 6. Figures", "", f"![I(theta)]({figures['intensity']})", ""]
    for key, name in sorted(figures.items()):
        if key.startswith("side_by_side"):
            lines += [f"![{key}]({name})", ""]
    return lines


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
