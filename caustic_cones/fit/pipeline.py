"""`python -m caustic_cones fit`: photographs of every capture -> fitted Caustic Cone profiles.

For every capture folder ``captures/<fixture>-<fill>-<height>/``:
photos -> HDR -> markers -> calibrated floor irradiance (``calibrate``) on a grid of
``PROFILE_RES`` pixels (the photo's own resolution, 2.3 mm) -> axis and azimuthal
profile in one-pixel bins, plus the same in ``SECTORS`` azimuthal sectors.
For every fixture/fill three models are fitted to the photographs of all its heights: the
photograph-led crossing cone (:mod:`.photo_fit`: the description's 3-D ray optics,
``raytrace.prior``, as the starting shape, warped and re-weighted by the photographs), the
description's own crossing cone (``cone.fit_physical``: the ray optics with a source blur and a
smooth factor on 10 degree knots pulled to 1) and the free crossing cone (``cone.fit_cone``: apex
depth a(theta) on knots, I extended past the measured angles by the apparatus' geometry) and, where the
description is clearly wrong for the photographs (``candidate_models``), the two cones taken from the
photographed floors themselves (:mod:`.transport`: the description's crossing cone moved per direction, and
the matched flux quantiles of the three heights), which need no list of the ways a lamp departs. The one
kept is the one that best predicts a height it was not fitted to: each is refitted to the two
lower heights and scored on the highest (``held_out``; the direction the far field extrapolates
in). Per capture the fit reports how far photographs and description disagree
(``description_rel_l2``: the description's ray optics against that height's photographs, next to
the kept fit's residual; a warning when the description is clearly wrong, ``DISAGREEMENT_WARNING``).
The uncertainty band comes from what was measured (:func:`uncertainty_band`): the azimuthal sector
refits (photo noise and asymmetry), the held-out height error (the spread between heights), the fit
residual, the calibration scale and, past the photographed angles where only the description
speaks, the description's disagreement. Saved as JSON + IES.

The apparatus description is ``--apparatus FILE``, else the captures folder's own
``apparatus.toml``, else the project's (``captures/apparatus.toml``). A capture folder with photos
but no ``meta.toml`` is an error; a fixture/fill with fewer heights than the description's is fitted
with the heights it has, and says so.
Also saved: the free crossing cone (``crossing/``), the single-apex near-field cone (``near_field/``), the
leave-one-height-out fit (ground + six_inch only, ``loo_height/``), the ideal cone
fitted to each height alone, and each capture's measured floor map (EXR, 256 px)
and radial profile, which ``validate`` reads.

All results are computed before anything is written; every file is written
atomically. Any bad capture stops the run with one line naming it (exit 2).
"""
import glob
import json
import math
import os

import numpy as np

from ..core.apparatus import load_apparatus
from ..core.atomic import check_outputs, staged_files, write_text
from ..core.errors import InputError
from ..core.ies import write_ies
from ..data import PROFILES
from ..lamp_profiles import raytrace
from ..lamp_profiles.cone_model import Observation, predict_radial
from . import calibrate, cone, photo_fit, photos, radial, transport

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAPTURES = os.path.join(ROOT, "captures")
PROFILE_RES = 512
OVERSAMPLE = 2
MAP_RES = 256
EXTENT = 1.2
SECTORS = 8
CALIBRATION_UNCERTAINTY = 0.02   # relative, 1 sigma: residual scale error measured on the captures (see report)
DISAGREEMENT_WARNING = 0.10      # warn when the description is this far (rel L2) from a height's photographs ...
DISAGREEMENT_FACTOR = 2.0        # ... and this many times farther than the kept fit
CONTRADICTION = 0.6              # no model explains a height's photographs better than this: not one lamp
FREE_DISAGREEMENT = 0.12         # also fit the cones free of the description's shape (models "transport", "quantile")
                                 # when it is this far (median over heights) from the photographs: the 27 nominal
                                 # captures, traced from the description itself, are 3.0-10.4 % from it (cone-none:
                                 # the ground near field); the departed lamps 14-52 %
POOR_FIT = 0.25                  # ... better than this only: said, not refused (a departed flat jar on the ground: 0.42)
MODELS = ("photo", "physical", "crossing", "transport", "quantile")
FREE_MODELS = ("transport", "quantile")
HEIGHT_ORDER = ("ground", "six_inch", "fifteen_inch")
FILL_ORDER = ("none", "medium", "high")


def add_arguments(parser):
    parser.add_argument("--captures", default=CAPTURES, help="folder of capture folders (default captures/)")
    parser.add_argument("--out", default=None, help="output folder (default <captures>/fits)")
    parser.add_argument("--config", nargs="*", default=None, help="only these fixture-fill groups, e.g. round-high")
    parser.add_argument("--hdr", choices=calibrate.HDR_METHODS, default="srgb", help="HDR merge (default srgb)")
    parser.add_argument("--export-builtins", action="store_true",
                        help="also copy the fitted profiles into the add-on's built-ins (caustic_cones/data/profiles)")
    parser.add_argument("--apparatus", default=None,
                        help="the lamp description (default: <captures>/apparatus.toml if present, "
                             "else the project's captures/apparatus.toml)")
    parser.add_argument("--prior-cache", default=None,
                        help="folder of traced ray-optics priors to reuse (keyed by geometry, rays and seed)")


def resolve_apparatus(captures, path=None):
    """The description to fit with: ``path``, else the captures folder's own apparatus.toml, else the project's."""
    if path is not None:
        if not os.path.isfile(path):
            raise InputError(f"--apparatus {path}: no such file")
        return load_apparatus(path)
    own = os.path.join(captures, "apparatus.toml")
    return load_apparatus(own if os.path.isfile(own) else None)


def capture_folders(captures):
    """Capture folders (with meta.toml) of ``captures``; a folder of photos without meta.toml is an error."""
    folders = []
    for folder in sorted(glob.glob(os.path.join(captures, "*", ""))):
        folder = os.path.dirname(folder)
        if os.path.isfile(os.path.join(folder, "meta.toml")):
            folders.append(folder)
        elif os.path.isdir(os.path.join(folder, "photos")):
            raise InputError(f"{os.path.join(folder, 'meta.toml')}: missing (the capture's photographer's notes: "
                             "fixture, fill, height, exposures)")
    return folders


def _downsample(image, factor):
    res = image.shape[0] // factor
    with np.errstate(invalid="ignore"):
        blocks = image[:res * factor, :res * factor].reshape(res, factor, res, factor)
        valid = np.isfinite(blocks).sum(axis=(1, 3))
        total = np.nansum(blocks, axis=(1, 3))
    return np.where(valid == factor * factor, total / np.maximum(valid, 1), np.nan)


def capture_configuration(folder, meta, apparatus):
    """The apparatus configuration meta.toml describes; its fill and height must be the apparatus' level names
    (the fits are named and grouped by them), the numbers (fill_value, height_m) within the apparatus' ranges."""
    path = os.path.join(folder, "meta.toml")
    for key in ("fixture", "fill", "height"):
        if not isinstance(meta[key], str):
            raise InputError(f"{path}: {key} = {meta[key]!r} must be a name (e.g. round, none, six_inch)")
    try:
        apparatus.configuration(meta["fixture"], meta["fill"], meta["height"])
        return apparatus.configuration(meta["fixture"], meta.get("fill_value", meta["fill"]),
                                       meta.get("height_m", meta["height"]))
    except (ValueError, TypeError) as error:
        # the apparatus names the bad fixture, fill or height; the user must learn which file says it
        raise InputError(f"{path}: {error}") from None


def measure_capture(folder, apparatus, hdr_method="srgb"):
    """One capture's measurement: floor maps, axis, radial profiles (whole and per sector)."""
    capture = photos.load_capture(folder)
    meta = capture.meta
    configuration = capture_configuration(folder, meta, apparatus)
    measurement = calibrate.measure_floor(capture, apparatus.photo_rig, EXTENT, PROFILE_RES, hdr_method, OVERSAMPLE)
    image = measurement.irradiance
    if not np.isfinite(image).any() or np.nanmax(image) <= 0:
        raise InputError(f"{capture.name}: the lamp adds no light to the sheet (lamp_on equals lamp_off)")
    centre = radial.find_axis(image, EXTENT)
    exclude = measurement.saturated
    profile = radial.radial_profile(image, EXTENT, centre, variance=measurement.variance, exclude=exclude)
    from . import markers

    x, y = markers.grid_points(EXTENT, PROFILE_RES)
    azimuth = np.arctan2(y - centre[1], x - centre[0])
    sector_index = np.floor((azimuth + math.pi) / (2 * math.pi) * SECTORS).astype(int) % SECTORS
    sectors = [radial.radial_profile(image, EXTENT, centre, variance=measurement.variance,
                                     exclude=exclude | (sector_index != k)) for k in range(SECTORS)]
    return {"name": capture.name, "capture": capture, "measurement": measurement, "centre": centre,
            "profile": profile, "sectors": sectors, "configuration": configuration,
            "fixture": str(meta["fixture"]), "fill_name": str(meta["fill"]), "height_name": str(meta["height"]),
            "fill": configuration.fill, "height": configuration.height,
            "flame_z": configuration.flame_center[2],
            "map": _downsample(image, PROFILE_RES // MAP_RES),
            "files": [os.path.join(capture.name, f) for f in capture.files]}


def observation(measured, profile=None):
    p = measured["profile"] if profile is None else profile
    return Observation(measured["name"], measured["flame_z"], p.radius, p.mean, p.sem, p.valid(), measured["files"])


def sector_sigma(group, fit, prior):
    """Standard error of the fit's I(theta) from refits on ``SECTORS`` azimuthal sectors of the photographs."""
    sector_sets = [[observation(m, m["sectors"][k]) for m in group] for k in range(SECTORS)]
    if fit.model == "photo":
        return photo_fit.sector_uncertainty(fit, prior, sector_sets)
    if fit.model == "transport":
        return transport.transport_sector_uncertainty(fit, sector_sets)
    if fit.model == "physical":
        return cone.physical_sector_uncertainty(fit, prior, sector_sets)
    return cone.sector_uncertainty(fit, sector_sets)


def fit_group(group, apparatus, model="crossing", start_fit=None, prior=None, sectors=True):
    """Fitted ConeFit, full profile and the sector standard error of I (None unless ``sectors``) for one
    fixture/fill's captures.

    ``model`` "photo", "physical" and "transport" need the ray-optics ``prior`` (``raytrace.prior`` of the
    group's configuration); "quantile" (:func:`transport.fit_quantile`) reads it for nothing but the shape of its
    arrays. The profile's band is the sector one; :func:`uncertainty_band` replaces it once the
    held-out error is known."""
    observations = [observation(m) for m in group]
    name = f"{group[0]['fixture']}-{group[0]['fill_name']}"
    try:
        if model == "photo":
            fit = photo_fit.fit_photo(observations, prior)
        elif model == "physical":
            fit = cone.fit_physical(observations, prior)
        elif model == "transport":
            fit = transport.fit_transport(observations, prior)
        elif model == "quantile":
            fit = transport.fit_quantile(observations, prior)
        else:
            fit = cone.fit_cone(observations, model, start_fit=start_fit)
    except cone.ConvergenceError as error:
        raise InputError(f"{name}: {error}") from None
    sigma = sector_sigma(group, fit, prior) if sectors else None
    spread = np.sqrt((2 * (0.0 if sigma is None else sigma)) ** 2 + (2 * CALIBRATION_UNCERTAINTY * fit.intensity) ** 2)
    band = (np.maximum(fit.intensity - spread, 0.0), fit.intensity + spread)
    first = group[0]
    provenance = {
        "kind": "fitted", "label": f"{first['fixture']} lamp, fill {first['fill_name']} (fitted)",
        "model": model, "captures": [m["name"] for m in group], "photographs": sum((m["files"] for m in group), []),
        "heights_m": [m["height"] for m in group], "flame_z_m": [m["flame_z"] for m in group],
        "residual_rel_l2": fit.residuals, "apex_offset_m": fit.apex_offset, "source_radius_m": fit.source_radius,
        "smoothness": fit.smoothness, "measured_theta_max_deg": math.degrees(fit.theta_max),
        "hdr": first["measurement"].hdr_method, "calibration": first["measurement"].chain,
        "marker_residual_px": {m["name"]: m["measurement"].marker_residual_px for m in group},
        "axis_m": {m["name"]: list(m["centre"]) for m in group},
        "uncertainty": ("intensity_low/high = I -/+ sqrt((2 sem_sectors)^2 + (2 * 0.02 I)^2): "
                        f"{SECTORS} azimuthal sector refits and the calibration scale") if sectors else
                       "intensity_low/high = I -/+ 2 * 0.02 I: the calibration scale alone",
    }
    if model in ("physical", "photo", "transport"):
        provenance["ray_optics"] = {
            "rays": prior.rays, "seed": raytrace.SEED, "lost_flux": prior.lost,
            "apex_quantiles": int(prior.offsets.shape[1]), "correction": fit.correction,
            "meaning": "I = I_ray(theta) c(theta): I_ray and the apex quantiles from the 3-D ray optics of a "
                       "finite flame through the apparatus (caustic_cones.lamp_profiles.raytrace); s and c from the photographs"}
        provenance["extension"] = {"measured_theta_max_deg": math.degrees(fit.theta_max),
                                   "rule": "beyond the measured angles: the ray optics (c tapers to 1)"}
    if model in ("photo", "transport"):
        provenance["ray_optics"]["warp"] = fit.warp.to_dict()
        provenance["ray_optics"]["meaning"] = (
            "photograph-led crossing cone (caustic_cones.fit.photo_fit): the ray optics of the description with "
            "its apex offsets moved by shift_m tan(theta), their spread (and skew) scaled by spread, I = I_ray c "
            "(c on 2 degree knots, smoothness chosen on held-out height), source blur from the photographs")
    if model == "transport":
        provenance["ray_optics"]["transport"] = fit.transport
        provenance["ray_optics"]["meaning"] = (
            "the description's crossing cone moved per direction by the photographs (caustic_cones.fit.transport: "
            "every line of direction theta raised by apex_rise_m(theta) tan(theta), the apex spread scaled by "
            "spread(theta), I = I_ray c (c on 2 degree knots, smoothness chosen on held-out height), one source "
            "blur); past the photographed angles the description's")
    if model == "quantile":
        provenance["quantile_lines"] = (
            "matched flux quantiles of the heights (caustic_cones.fit.transport.fit_quantile): the radii holding "
            "the same flux on each floor joined by a line per flux level, its direction and flame-plane offset the "
            "cone's, I = dPhi/dOmega")
    profile = cone.extend_profile(fit, first["configuration"], apparatus.materials.glass_ior,
                                  fixture=first["fixture"], fill=first["fill"], provenance=provenance, band=band)
    return fit, profile, sigma


def held_out_rel_l2(fit, measured):
    """Relative L2 (ring-area weighted radial profile) of a fit's prediction at a capture it was not fitted to."""
    obs = observation(measured)
    model = predict_radial(fit, obs.radius, obs.flame_z, fit.depth())
    w = cone._weights(obs)
    return math.sqrt(float(np.sum((w * (model - np.nan_to_num(obs.mean))) ** 2)))


def fit_best(group, apparatus, prior, start_fit=None, progress=print, models=MODELS):
    """The model (of ``models``) that best predicts the highest height from the lower ones, fitted to all.

    Every model is fitted to all heights and, separately, to all but the highest; the one whose fit to the
    lower heights is closest to the highest height's photographs (``held_out_rel_l2``) is kept. Returns
    (fit, profile, sector sigma, choice dict, {model: (fit, profile)} of all, {model: lower-heights
    profile})."""
    name = f"{group[0]['fixture']}-{group[0]['fill_name']}"
    full, lower_fits, errors = {}, {}, {}
    lower, held = group[:-1], group[-1]
    for model in models:
        try:
            full[model] = fit_group(group, apparatus, model, start_fit=start_fit, prior=prior, sectors=False)
        except InputError as error:
            progress(f"{name}: model {model} failed ({error})")
            continue
        if len(group) >= 2:
            try:
                lower_fit, lower_profile, _ = fit_group(lower, apparatus, model, prior=prior, sectors=False)
            except InputError:
                continue
            lower_fits[model] = lower_profile
            errors[model] = held_out_rel_l2(lower_fit, held)
    if not full:
        raise InputError(f"{name}: no model fits the photographs")
    candidates = [m for m in models if m in full and (m in errors or not errors)]
    chosen = min(candidates, key=lambda m: errors.get(m, 0.0) if errors else models.index(m))
    choice = {"rule": f"held-out height: fitted to {', '.join(m['height_name'] for m in lower)}, "
                      f"scored on {held['height_name']} (rel L2 of the radial profile)",
              "held_out_rel_l2": errors, "held_out_capture": held["name"] if errors else None,
              "worst_residual": {m: max(f[0].residuals.values()) for m, f in full.items()}, "chosen": chosen}
    if "physical" in full:
        choice["physical_worst_residual"] = choice["worst_residual"]["physical"]
    if "crossing" in full:
        choice["free_crossing_worst_residual"] = choice["worst_residual"]["crossing"]
    fit, profile, _ = full[chosen]
    sigma = sector_sigma(group, fit, prior)
    profile.provenance["model_choice"] = choice
    return fit, profile, sigma, choice, full, lower_fits


def description_disagreement(group, prior):
    """{capture: relative L2 of the description's own ray optics (``prior``) against that height's photographs}
    (``photo_fit.description_residuals``): computed once per group, for the model choice and the report."""
    return photo_fit.description_residuals([observation(m) for m in group], prior)


def candidate_models(group, described, progress=print):
    """``MODELS`` without ``FREE_MODELS`` unless the description is clearly wrong for these photographs (the
    median over heights of ``described``, :func:`description_disagreement`, above ``FREE_DISAGREEMENT``): a lamp
    as described keeps its description's fits."""
    median = float(np.median(list(described.values())))
    name = f"{group[0]['fixture']}-{group[0]['fill_name']}"
    if median <= FREE_DISAGREEMENT:
        return tuple(m for m in MODELS if m not in FREE_MODELS)
    progress(f"{name}: the description is {100 * median:.0f} % from the photographs: fitting the cone the floors "
             "themselves give too")
    return MODELS


def uncertainty_band(fit, sigma, held_out, residuals, disagreement):
    """(low, high, parts): I -/+ 2 sigma_rel I on the fit's nodes (then the profile's extension), with

        sigma_rel^2 = (sem_sectors / I)^2 + CALIBRATION_UNCERTAINTY^2 + e_model^2          (photographed angles)
        sigma_rel^2 = CALIBRATION_UNCERTAINTY^2 + e_model^2 + d^2                          (beyond them)

    e_model = the larger of the held-out height error and the rms fit residual (the spread between heights
    and what the model cannot follow), d = the median disagreement of photographs and description (beyond the
    photographed angles only the description speaks). A band of 2 sigma: it claims to hold the truth ~95 %
    of the time."""
    intensity = np.asarray(fit.intensity)
    rms_residual = math.sqrt(float(np.mean([v * v for v in residuals.values()])))
    e_model = max(float(held_out or 0.0), rms_residual)
    with np.errstate(divide="ignore", invalid="ignore"):
        sector = np.where(intensity > 0, np.asarray(sigma) / intensity, 0.0)
    inside = np.sqrt(sector ** 2 + CALIBRATION_UNCERTAINTY ** 2 + e_model ** 2)
    beyond = math.sqrt(CALIBRATION_UNCERTAINTY ** 2 + e_model ** 2 + disagreement ** 2)
    relative = np.where(np.asarray(fit.theta) <= fit.theta_max, inside, beyond)
    low, high = np.maximum(intensity * (1 - 2 * relative), 0.0), intensity * (1 + 2 * relative)
    parts = {"calibration": CALIBRATION_UNCERTAINTY, "model": e_model, "held_out": held_out,
             "rms_residual": rms_residual, "description_disagreement": disagreement,
             "sector_median": float(np.median(sector[np.asarray(fit.theta) <= fit.theta_max]))}
    return low, high, parts


def description_profile(prior, first, source):
    """The description's own crossing cone (its ray optics, no photograph): what it predicts unaided."""
    provenance = {"kind": "description", "description_file": source, "rays": prior.rays,
                  "apex_depth": {"theta_deg": np.degrees(prior.depth_theta).tolist(), "offset_m": prior.offsets.tolist(),
                                 "skew_m": prior.skew.tolist(),
                                 "meaning": "the ray optics of the description (caustic_cones.fit.raytrace)"}}
    return cone.CausticConeProfile(theta=prior.theta.copy(), intensity=prior.intensity.copy(),
                                   apex_offset=prior.mean_depth(), source_radius=0.0, fixture=first["fixture"],
                                   fill=first["fill"], provenance=provenance)


def disagreement_report(group, described, fit):
    """{capture: {description_rel_l2, fit_rel_l2, noise_rel_l2, warning}}: how far the description's own ray
    optics (no correction, best blur; ``described``, :func:`description_disagreement`) are from each height's
    photographs, next to the kept fit."""
    observations = [observation(m) for m in group]
    rows = {}
    for obs in observations:
        w = cone._weights(obs)
        noise = math.sqrt(float(np.sum((w * np.nan_to_num(obs.sem)) ** 2)))
        d, f = described[obs.name], fit.residuals[obs.name]
        rows[obs.name] = {"description_rel_l2": d, "fit_rel_l2": f, "noise_rel_l2": noise,
                          "warning": bool(d > DISAGREEMENT_WARNING and d > DISAGREEMENT_FACTOR * f)}
    return rows


def _atomic_json(path, data):
    write_text(path, json.dumps(data, indent=1) + "\n")


def _groups(measured):
    groups = {}
    for m in measured:
        groups.setdefault(f"{m['fixture']}-{m['fill_name']}", []).append(m)
    for key in groups:
        groups[key].sort(key=lambda m: m["flame_z"])
    return groups


def _check_heights(groups, apparatus, progress):
    """Say which heights a fixture/fill was fitted without (an explicit choice, logged)."""
    for key, group in sorted(groups.items()):
        names = {m["height_name"] for m in group}
        missing = [h for h in HEIGHT_ORDER if h in apparatus.heights and h not in names]
        if missing:
            progress(f"{key}: fitting {len(group)} of {len(group) + len(missing)} heights "
                     f"(no capture folder for {', '.join(missing)})")


def run_fit(captures, out, configs=None, hdr_method="srgb", export_builtins=False, progress=print,
            apparatus=None, prior_cache=None):
    from ..core.exr import write_exr

    if not os.path.isdir(captures):
        raise InputError(f"--captures {captures}: no such folder")
    apparatus = apparatus or resolve_apparatus(captures)
    folders = capture_folders(captures)
    if configs:
        folders = [f for f in folders if any(os.path.basename(f).startswith(c) for c in configs)]
    if not folders:
        raise InputError(f"no capture folders (with meta.toml) in {captures}"
                         + (f" matching {' '.join(configs)}" if configs else ""))
    progress(f"description: {apparatus.source}")
    measured = []
    for folder in folders:
        progress(f"measure {os.path.basename(folder)}")
        measured.append(measure_capture(folder, apparatus, hdr_method))
    groups = _groups(measured)
    _check_heights(groups, apparatus, progress)
    results = {}
    for key, group in sorted(groups.items()):
        progress(f"fit {key} ({len(group)} heights)")
        near_fit, near_profile, _ = fit_group(group, apparatus, "near_field", sectors=False)
        near_profile.provenance["kind"] = "near-field-single-apex"
        first = group[0]
        prior = raytrace.prior(apparatus.configuration(first["fixture"], first["fill"], 0.0), cache=prior_cache)
        described = description_disagreement(group, prior)
        models = candidate_models(group, described, progress)
        fit, profile, sigma, choice, full, lower = fit_best(group, apparatus, prior, start_fit=near_fit,
                                                             progress=progress, models=models)
        worst = max(fit.residuals, key=fit.residuals.get)
        if fit.residuals[worst] > CONTRADICTION:
            raise InputError(f"{key}: the photographs of {', '.join(m['name'] for m in group)} cannot be one lamp: "
                             f"no model fits them together closer than {100 * fit.residuals[worst]:.0f} % "
                             f"({worst}; more than {100 * CONTRADICTION:.0f} %)")
        if fit.residuals[worst] > POOR_FIT:
            progress(f"warning: {worst}: the kept fit is {100 * fit.residuals[worst]:.0f} % from these photographs "
                     "(the other heights pull it away; check this capture)")
        disagreement = disagreement_report(group, described, fit)
        d_median = float(np.median([row["description_rel_l2"] for row in disagreement.values()]))
        held_out = choice["held_out_rel_l2"].get(choice["chosen"])
        low, high, parts = uncertainty_band(fit, sigma, held_out, fit.residuals, d_median)
        n = fit.theta.size
        profile.intensity_low = np.r_[low, profile.intensity_low[n:]]
        profile.intensity_high = np.r_[high, profile.intensity_high[n:]]
        profile.provenance["uncertainty"] = (
            "intensity_low/high = I (1 -/+ 2 sigma_rel), sigma_rel^2 = (sem_sectors/I)^2 + calibration^2 + "
            "model^2 over the photographed angles, calibration^2 + model^2 + description_disagreement^2 beyond "
            "(caustic_cones.fit.pipeline.uncertainty_band); a 2 sigma band")
        profile.provenance["uncertainty_parts"] = parts
        profile.provenance["description"] = {"file": apparatus.source, "disagreement": disagreement,
                                             "median_description_rel_l2": d_median}
        progress(f"{key}: model {choice['chosen']} (held-out {choice.get('held_out_capture')}: "
                 + ", ".join(f"{m} {100 * v:.1f} %" for m, v in choice["held_out_rel_l2"].items()) + ")")
        for name, row in disagreement.items():
            progress(f"{name}: description {100 * row['description_rel_l2']:.1f} % from the photographs, "
                     f"fit {100 * row['fit_rel_l2']:.1f} %, photo noise {100 * row['noise_rel_l2']:.1f} %")
            if row["warning"]:
                warp = (profile.provenance.get("ray_optics") or {}).get("warp")
                hint = (f" (the photographs move the optics {1000 * warp['shift_m']:+.1f} mm, scale the apex spread "
                        f"x{warp['spread']:.2f}, blur {1000 * warp['source_radius_m']:.1f} mm)" if warp else "")
                progress(f"warning: {name}: the description ({os.path.basename(apparatus.source)}) is clearly wrong "
                         f"for this lamp: its ray optics are {100 * row['description_rel_l2']:.0f} % from the "
                         f"photographs, the fit {100 * row['fit_rel_l2']:.0f} %{hint}; re-measure the flame "
                         "height and size, the water level and the vessel")
        free_profile = cone.CausticConeProfile.from_dict(full["crossing"][1].to_dict()) if "crossing" in full else None
        if free_profile is not None:
            free_profile.provenance["kind"] = "free-crossing-cone"
        entry = {"fit": fit, "profile": profile, "group": group, "near_field": near_profile,
                 "free_crossing": free_profile, "choice": choice,
                 "description": description_profile(prior, first, apparatus.source)}
        by_height = {m["height_name"]: m for m in group}
        if "fifteen_inch" in by_height and len(group) >= 3 and choice["chosen"] in lower:
            loo = lower[choice["chosen"]]
            loo.provenance["kind"] = "leave-one-height-out"
            entry["loo_height"] = loo
        entry["ideal"] = {}
        for m in group:
            _, ideal, _ = fit_group([m], apparatus, model="ideal", sectors=False)
            ideal.provenance["kind"] = "ideal-single-height"
            entry["ideal"][m["name"]] = ideal
        results[key] = entry

    # everything computed: now write, all files at once (an interrupt leaves the previous fits)
    finals = [out] + ([PROFILES] if export_builtins else [])
    with staged_files(*finals) as stages:
        _write_results(stages[0], stages[1] if export_builtins else None, measured, results)
    for key, entry in results.items():
        fit = entry["fit"]
        progress(f"{key}: apex {fit.apex_offset * 1000:.1f} mm below flame, source {fit.source_radius * 1000:.1f} mm, "
                 "residual " + ", ".join(f"{n} {v:.3f}" for n, v in fit.residuals.items()))
    return results


def _write_results(out, builtins, measured, results):
    from ..core.exr import write_exr

    for m in measured:
        write_exr(os.path.join(out, "measured", m["name"] + ".exr"), np.nan_to_num(m["map"], nan=-1.0), half=True)
        _atomic_json(os.path.join(out, "measured", m["name"] + ".json"),
                     {"name": m["name"], "centre": list(m["centre"]), "flame_z": m["flame_z"],
                      "fixture": m["fixture"], "fill": m["fill"], "height": m["height"],
                      "profile": m["profile"].to_dict(), "measurement": m["measurement"].to_dict(),
                      "files": m["files"], "note": "map: W/m^2 per W, -1 where unknown (markers, outside photo)"})
    for key, entry in results.items():
        entry["profile"].save_json(os.path.join(out, key + ".json"))
        write_ies(entry["profile"], os.path.join(out, key + ".ies"))
        entry["near_field"].save_json(os.path.join(out, "near_field", key + ".json"))
        if entry["free_crossing"] is not None:
            entry["free_crossing"].save_json(os.path.join(out, "crossing", key + ".json"))
        entry["description"].save_json(os.path.join(out, "description", key + ".json"))
        if "loo_height" in entry:
            entry["loo_height"].save_json(os.path.join(out, "loo_height", key + ".json"))
        for name, ideal in entry["ideal"].items():
            ideal.save_json(os.path.join(out, "ideal", name + ".json"))
        if builtins:
            entry["profile"].save_json(os.path.join(builtins, key + ".json"))


def run(args):
    out = args.out or os.path.join(args.captures, "fits")
    check_outputs({"--out": out}, {"--captures": args.captures, "--apparatus": args.apparatus})
    apparatus = resolve_apparatus(args.captures, args.apparatus)
    run_fit(args.captures, out, args.config, args.hdr, args.export_builtins, apparatus=apparatus,
            prior_cache=args.prior_cache)
    return 0
