"""`python -m caustic_cones fit`: photographs of every capture -> fitted Caustic Cone profiles.

For every capture folder ``captures/<fixture>-<fill>-<height>/``:
photos -> HDR -> markers -> calibrated floor irradiance (``calibrate``) on a grid of
``PROFILE_RES`` pixels (the photo's own resolution, 2.3 mm) -> axis and azimuthal
profile in one-pixel bins, plus the same in ``SECTORS`` azimuthal sectors.
For every fixture/fill: the physical crossing cone (``cone.fit_physical``: I(theta) and the
apex spread a_q(theta) from the 3-D ray optics of the finite flame through the apparatus,
``raytrace.prior``; the source blur and a smooth correction c(theta) of I from the photographs
of all its heights), unless the photographs disagree with it (its worst height residual more
than ``PRIOR_TOLERANCE`` above the free fit's), then the free crossing cone (apex depth
a(theta) on knots, source blur, ``cone.fit_cone``, I extended past the measured angles by the
apparatus' geometry); its uncertainty band (sector refits, 2 standard errors, plus the
calibration uncertainty ``CALIBRATION_UNCERTAINTY`` in quadrature); saved as JSON + IES.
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
from ..core.atomic import write_text
from ..core.errors import InputError
from ..core.ies import write_ies
from ..data import PROFILES
from ..lamp_profiles import raytrace
from ..lamp_profiles.cone_model import Observation
from . import calibrate, cone, photos, radial

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAPTURES = os.path.join(ROOT, "captures")
PROFILE_RES = 512
OVERSAMPLE = 2
MAP_RES = 256
EXTENT = 1.2
SECTORS = 8
CALIBRATION_UNCERTAINTY = 0.02   # relative, 1 sigma: residual scale error measured on the captures (see report)
PRIOR_TOLERANCE = 0.15           # physical fit kept if its worst height residual is within this of the free fit's
HEIGHT_ORDER = ("ground", "six_inch", "fifteen_inch")
FILL_ORDER = ("none", "medium", "high")


def add_arguments(parser):
    parser.add_argument("--captures", default=CAPTURES, help="folder of capture folders (default captures/)")
    parser.add_argument("--out", default=None, help="output folder (default <captures>/fits)")
    parser.add_argument("--config", nargs="*", default=None, help="only these fixture-fill groups, e.g. round-high")
    parser.add_argument("--hdr", choices=calibrate.HDR_METHODS, default="srgb", help="HDR merge (default srgb)")
    parser.add_argument("--export-builtins", action="store_true",
                        help="also copy the fitted profiles into the add-on's built-ins (caustic_cones/data/profiles)")


def capture_folders(captures):
    folders = []
    for meta in sorted(glob.glob(os.path.join(captures, "*", "meta.toml"))):
        folders.append(os.path.dirname(meta))
    return folders


def _downsample(image, factor):
    res = image.shape[0] // factor
    with np.errstate(invalid="ignore"):
        blocks = image[:res * factor, :res * factor].reshape(res, factor, res, factor)
        valid = np.isfinite(blocks).sum(axis=(1, 3))
        total = np.nansum(blocks, axis=(1, 3))
    return np.where(valid == factor * factor, total / np.maximum(valid, 1), np.nan)


def measure_capture(folder, apparatus, hdr_method="srgb"):
    """One capture's measurement: floor maps, axis, radial profiles (whole and per sector)."""
    capture = photos.load_capture(folder)
    meta = capture.meta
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
    fill = meta.get("fill_value", meta["fill"])
    height = meta.get("height_m", meta["height"])
    configuration = apparatus.configuration(meta["fixture"], fill, height)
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


def fit_group(group, apparatus, model="crossing", start_fit=None, prior=None):
    """Fitted ConeFit and full profile for one fixture/fill's measured captures.

    ``model`` "physical" needs the ray-optics ``prior`` (``raytrace.prior`` of the group's configuration)."""
    observations = [observation(m) for m in group]
    name = f"{group[0]['fixture']}-{group[0]['fill_name']}"
    try:
        if model == "physical":
            fit = cone.fit_physical(observations, prior)
        else:
            fit = cone.fit_cone(observations, model, start_fit=start_fit)
    except cone.ConvergenceError as error:
        raise InputError(f"{name}: {error}") from None
    sector_sets = [[observation(m, m["sectors"][k]) for m in group] for k in range(SECTORS)]
    if model == "physical":
        sigma = cone.physical_sector_uncertainty(fit, prior, sector_sets)
    else:
        sigma = cone.sector_uncertainty(fit, sector_sets)
    spread = np.sqrt((2 * sigma) ** 2 + (2 * CALIBRATION_UNCERTAINTY * fit.intensity) ** 2)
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
        "uncertainty": "intensity_low/high = I -/+ sqrt((2 sem_sectors)^2 + (2 * 0.02 I)^2): "
                       f"{SECTORS} azimuthal sector refits and the calibration scale",
    }
    if model == "physical":
        provenance["ray_optics"] = {
            "rays": prior.rays, "seed": raytrace.SEED, "lost_flux": prior.lost,
            "apex_quantiles": int(prior.offsets.shape[1]), "correction": fit.correction,
            "meaning": "I = I_ray(theta) c(theta): I_ray and the apex quantiles from the 3-D ray optics of a "
                       "finite flame through the apparatus (caustic_cones.lamp_profiles.raytrace); s and c from the photographs"}
        provenance["extension"] = {"measured_theta_max_deg": math.degrees(fit.theta_max),
                                   "rule": "beyond the measured angles: the ray optics (c tapers to 1)"}
    profile = cone.extend_profile(fit, first["configuration"], apparatus.materials.glass_ior,
                                  fixture=first["fixture"], fill=first["fill"], provenance=provenance, band=band)
    return fit, profile


def fit_best(group, apparatus, prior, start_fit=None):
    """The physical fit unless the photographs disagree with the apparatus' ray optics.

    Both the free crossing cone and the physical one (:func:`cone.fit_physical`) are fitted; the physical one
    is kept when its worst per-height residual is within ``PRIOR_TOLERANCE`` of the free fit's (the prior
    explains the photographs), otherwise the free crossing cone (the photographs show a lamp the apparatus
    description does not). Returns (fit, profile, choice dict, the free crossing cone's profile)."""
    free_fit, free_profile = fit_group(group, apparatus, "crossing", start_fit=start_fit)
    choice = {"free_crossing_worst_residual": max(free_fit.residuals.values()), "tolerance": PRIOR_TOLERANCE}
    try:
        physical_fit, physical_profile = fit_group(group, apparatus, "physical", prior=prior)
    except InputError:
        physical_fit = None
    if physical_fit is not None:
        choice["physical_worst_residual"] = max(physical_fit.residuals.values())
        if choice["physical_worst_residual"] <= choice["free_crossing_worst_residual"] + PRIOR_TOLERANCE:
            choice["chosen"] = "physical"
            physical_profile.provenance["model_choice"] = choice
            return physical_fit, physical_profile, choice, free_profile
    choice["chosen"] = "crossing"
    free_profile.provenance["model_choice"] = choice
    return free_fit, free_profile, choice, free_profile


def _atomic_json(path, data):
    write_text(path, json.dumps(data, indent=1) + "\n")


def _groups(measured):
    groups = {}
    for m in measured:
        groups.setdefault(f"{m['fixture']}-{m['fill_name']}", []).append(m)
    for key in groups:
        groups[key].sort(key=lambda m: m["flame_z"])
    return groups


def run_fit(captures, out, configs=None, hdr_method="srgb", export_builtins=False, progress=print):
    from ..core.exr import write_exr

    apparatus = load_apparatus()
    folders = capture_folders(captures)
    if configs:
        folders = [f for f in folders if any(os.path.basename(f).startswith(c) for c in configs)]
    if not folders:
        raise InputError(f"no capture folders (with meta.toml) in {captures}"
                         + (f" matching {' '.join(configs)}" if configs else ""))
    measured = []
    for folder in folders:
        progress(f"measure {os.path.basename(folder)}")
        measured.append(measure_capture(folder, apparatus, hdr_method))
    results = {}
    for key, group in sorted(_groups(measured).items()):
        progress(f"fit {key} ({len(group)} heights)")
        near_fit, near_profile = fit_group(group, apparatus, "near_field")
        near_profile.provenance["kind"] = "near-field-single-apex"
        first = group[0]
        prior = raytrace.prior(apparatus.configuration(first["fixture"], first["fill"], 0.0))
        fit, profile, choice, free_profile = fit_best(group, apparatus, prior, start_fit=near_fit)
        free_profile = cone.CausticConeProfile.from_dict(free_profile.to_dict())
        free_profile.provenance["kind"] = "free-crossing-cone"
        progress(f"{key}: model {choice['chosen']} (worst residual physical "
                 f"{choice.get('physical_worst_residual', math.nan):.3f}, free crossing "
                 f"{choice['free_crossing_worst_residual']:.3f})")
        entry = {"fit": fit, "profile": profile, "group": group, "near_field": near_profile,
                 "free_crossing": free_profile}
        by_height = {m["height_name"]: m for m in group}
        if "fifteen_inch" in by_height and len(group) >= 3:
            fewer = [m for m in group if m["height_name"] != "fifteen_inch"]
            _, loo, _, _ = fit_best(fewer, apparatus, prior)
            loo.provenance["kind"] = "leave-one-height-out"
            entry["loo_height"] = loo
        entry["ideal"] = {}
        for m in group:
            _, ideal = fit_group([m], apparatus, model="ideal")
            ideal.provenance["kind"] = "ideal-single-height"
            entry["ideal"][m["name"]] = ideal
        results[key] = entry

    # everything computed: now write
    os.makedirs(out, exist_ok=True)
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
        entry["free_crossing"].save_json(os.path.join(out, "crossing", key + ".json"))
        if "loo_height" in entry:
            entry["loo_height"].save_json(os.path.join(out, "loo_height", key + ".json"))
        for name, ideal in entry["ideal"].items():
            ideal.save_json(os.path.join(out, "ideal", name + ".json"))
        if export_builtins:
            entry["profile"].save_json(os.path.join(PROFILES, key + ".json"))
        fit = entry["fit"]
        progress(f"{key}: apex {fit.apex_offset * 1000:.1f} mm below flame, source {fit.source_radius * 1000:.1f} mm, "
                 "residual " + ", ".join(f"{n} {v:.3f}" for n, v in fit.residuals.items()))
    return results


def run(args):
    out = args.out or os.path.join(args.captures, "fits")
    run_fit(args.captures, out, args.config, args.hdr, args.export_builtins)
    return 0
