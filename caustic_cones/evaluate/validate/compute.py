"""What `validate` computes: inputs, the HDR comparison, the far-field scores (report sections 1 and 7).

Maps of ``EXTENT`` = 1.2 m; the metrics of :mod:`.metrics`. The verb, the orchestration and
the section list are in :mod:`.validate`.
"""
import glob
import os

import numpy as np

from ...core.errors import InputError
from .. import ROOT

EXTENT = 1.2
PRIOR_CACHE = os.path.join(ROOT, "captures", ".cache", "priors")   # the ray optics at uncaptured fills, kept
HDR_SUBSET_HEIGHTS = ("ground", "fifteen_inch")


def _height_name(name):
    for height in ("fifteen_inch", "six_inch", "ground"):
        if name.endswith(height):
            return height
    raise InputError(f"{name}: capture name does not end in a height")


def fit_summary(profile):
    """The fitted parameters the report lists; a profile written by hand (not by `fit`) has only some of
    them in its provenance: the apex and source come from the profile itself, the rest is left empty."""
    provenance = profile.provenance
    numbers = {k: v for k, v in provenance.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    residuals = provenance.get("residual_rel_l2")
    choice = provenance.get("model_choice")
    return {"apex_offset_m": numbers.get("apex_offset_m", profile.apex_offset),
            "source_radius_m": numbers.get("source_radius_m", profile.source_radius),
            "residual_rel_l2": {str(n): float(v) for n, v in residuals.items() if isinstance(v, (int, float))}
            if isinstance(residuals, dict) else {},
            "smoothness": numbers.get("smoothness"), "measured_theta_max_deg": numbers.get("measured_theta_max_deg"),
            "model_choice": choice if isinstance(choice, dict) else None}


def _load_inputs(captures, fits):
    from ...core.exr import read_exr
    from ...core.profile import CausticConeProfile

    profiles = {}
    for path in sorted(glob.glob(os.path.join(fits, "*.json"))):
        profile = CausticConeProfile.load_json(path)
        if profile.provenance.get("kind") == "fitted":
            captured = profile.provenance.get("captures")
            if not (isinstance(captured, list) and captured and all(isinstance(c, str) for c in captured)):
                raise InputError(f"{path}: provenance.captures must list the capture names the profile was fitted to")
            if profile.fill is None:
                raise InputError(f"{path}: fitted profile has no fill")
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


def hdr_comparison(captures, apparatus, truth, progress=print):
    """Measured map (sRGB merge vs Debevec) against floor.exr on the ground and fifteen_inch captures."""
    from ...fit import calibrate, photos
    from .. import metrics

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


def far_field_results(references, profile_set, progress=print):
    """`floor-map --engine model` (``evaluate.model_maps.profile_set_floor_map``) against every reference of ``references``.

    {id: metrics + fixture, fill, height, extent, reference noise, flux on map}; empty if the folder is absent.
    """
    from .. import model_maps
    from ...rig.references import load_reference
    from .. import metrics

    rows = {}
    for folder in sorted(glob.glob(os.path.join(references, "*", "reference.toml"))):
        folder = os.path.dirname(folder)
        truth, settings = load_reference(folder)
        fixture, fill, height = settings["fixture"], settings["fill"], settings["height_m"]
        extent = settings["extent_m"]
        progress(f"far field {os.path.basename(folder)}")
        image, extrapolated, _ = model_maps.profile_set_floor_map(profile_set, fixture, fill, height, 0.0, extent, truth.shape[0])
        row = metrics.compare(image, truth, extent)
        row.update({"fixture": fixture, "fill": fill, "height_m": height, "extent_m": extent,
                    "extrapolated": bool(extrapolated), "reference_noise": settings["render"]["noise_reached"],
                    "reference_flux_on_map_w": settings["floor"]["flux_on_map_w"],
                    "finite": bool(np.isfinite(image).all())})
        rows[os.path.basename(folder)] = row
    return rows


def far_field_alternatives(references, captures, fits, progress=print, apparatus=None):
    """Where the far-field error comes from: per reference, the rel. L2 of (a) `floor-map --engine model`
    (the fitted cones of ``fits``), (b) the same with the free crossing cones (``fits/crossing``: I(theta) and
    a(theta) fitted to the photographs alone, interpolated in fill by quantile displacement) and (c) at the
    captured fill 0.9 the ideal cone fitted at fifteen_inch (``fits/ideal``). ``captures`` is unused (kept for
    the call signature of ``update_far_field``)."""
    from ...core import planes
    from ...core.apparatus import load_apparatus
    from ...core.profile import CausticConeProfile
    from .. import model_maps
    from ...lamp_profiles import predict
    from ...rig.references import load_reference
    from .. import metrics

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
        row = {"current": metrics.relative_l2(model_maps.profile_set_floor_map(current, fixture, fill, height, 0.0, extent, res)[0], truth)}
        if free is not None and fixture in free.profiles:
            row["free_crossing"] = metrics.relative_l2(model_maps.profile_set_floor_map(free, fixture, fill, height, 0.0, extent, res)[0],
                                                       truth)
        ideal_path = os.path.join(fits, "ideal", f"{fixture}-high-fifteen_inch.json")
        if abs(fill - 0.9) < 1e-9 and os.path.exists(ideal_path):
            ideal = CausticConeProfile.load_json(ideal_path)
            flame_z = apparatus.configuration(fixture, fill, height).flame_center[2]
            row["ideal_fifteen_inch"] = metrics.relative_l2(planes.profile_floor_map(ideal, flame_z, extent, res, 0.0,
                                                                             supersample=2), truth)
        out[ident] = row
    return out
