"""Photographs of one capture -> floor irradiance map in W/m^2 per W of flame flux.

The chain (every factor is something the photographer wrote down):

1. HDR merge (:mod:`.hdr`) of each bracket -> linear value per second, divided by
   the gain: sheet radiance L [W/(m^2 sr)] = v / (gain t).
2. Room light: L_lamp = L_on - smooth(L_off). The room light is the same in both
   frames; the lamp_off map is smoothed (Gaussian, ``ROOM_SMOOTH_PX``) because it
   is uniform and its noise would otherwise double the noise of the difference.
3. Lambertian diffuse transmission of the sheet: the radiance below the sheet is
   L = T E / pi, hence

       E = pi L_lamp / T = pi (v_on/t - v_off/t) / (gain T)     [W/m^2]

   and, the flame emitting ``radiant_flux_w`` (1 W) by the apparatus, E is per
   W of flame flux.
4. Rectification (:mod:`.markers`): the photo is resampled on the floor grid
   (pixel average). Marker pixels (opaque) and pixels outside the photo are NaN.

Uncertainty: per pixel, the merge's noise variance (propagated through steps 2-4;
a grid pixel averages ``n`` photo pixels, ``n`` from the homography's Jacobian)
plus the relative uncertainty of the notes (``gain`` and ``T``: taken as exact
here, the bare-flame cross-check of :func:`bare_flame_ratio` measures what is
left). Pixels saturated in every exposure are flagged and excluded from fits.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import InputError
from . import hdr, markers

ROOM_SMOOTH_PX = 4.0
HDR_METHODS = ("srgb", "debevec")


@dataclass
class FloorMeasurement:
    name: str
    irradiance: np.ndarray          # (res, res) W/m^2 per W, NaN where unknown
    variance: np.ndarray            # (res, res) noise variance of ``irradiance``
    saturated: np.ndarray           # (res, res) bool, clipped at every exposure
    extent: float
    homography: np.ndarray          # floor (m) -> photo (px)
    marker_residual_px: float
    hdr_method: str
    chain: dict = field(default_factory=dict)

    def to_dict(self):
        return {"name": self.name, "extent": self.extent, "res": int(self.irradiance.shape[0]),
                "homography": self.homography.tolist(), "marker_residual_px": self.marker_residual_px,
                "hdr_method": self.hdr_method, "chain": self.chain}


def _grey(image):
    return np.round(np.asarray(image, dtype=np.float64).mean(axis=-1)).astype(np.uint8)


def _pixels_per_cell(h, extent, res):
    """Photo pixels falling into one grid cell, from the homography's Jacobian at each cell centre."""
    x, y = markers.grid_points(extent, res)
    step = extent / res
    base = markers._apply(h, np.c_[x.ravel(), y.ravel()])
    dx = markers._apply(h, np.c_[x.ravel() + step, y.ravel()]) - base
    dy = markers._apply(h, np.c_[x.ravel(), y.ravel() + step]) - base
    return np.abs(dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]).reshape(res, res)


def measure_floor(capture, photo_rig, extent=1.2, res=256, hdr_method="srgb", oversample=4):
    """The calibrated, rectified floor irradiance of one :class:`~.photos.Capture`."""
    import cv2

    if hdr_method not in HDR_METHODS:
        raise InputError(f"unknown HDR method {hdr_method!r}; choose from {', '.join(HDR_METHODS)}")
    meta = capture.meta
    gain = float(meta["gain"])
    transmittance = float(meta["sheet_transmittance"])
    shot = float(meta.get("shot") if meta.get("shot") is not None else photo_rig["shot"])
    read = float(meta.get("read") if meta.get("read") is not None else photo_rig["read"])
    exposures = capture.exposures
    merged = {}
    for frame in ("lamp_on", "lamp_off"):
        radiance, variance, saturated = hdr.merge_srgb(capture.frames[frame], exposures, gain, shot, read)
        if hdr_method == "debevec":
            relative, _ = hdr.merge_debevec(capture.frames[frame], exposures)
            # the Debevec response has no absolute scale: tie it to the sRGB merge on well-exposed pixels
            good = (~saturated) & (radiance > np.percentile(radiance, 50))
            scale = float(np.sum(radiance[good] * relative[good]) / max(np.sum(relative[good] ** 2), 1e-300))
            radiance = relative * scale
        merged[frame] = (radiance, variance, saturated)
    on, var_on, sat_on = merged["lamp_on"]
    off, var_off, _ = merged["lamp_off"]

    detections = []
    for frame in ("lamp_on", "lamp_off"):
        for image in capture.frames[frame]:
            found = markers.detect(_grey(image), photo_rig["marker_dictionary"])
            if found:
                detections.append(found)
    try:
        h, residual = markers.homography(detections, list(photo_rig["marker_ids"]), photo_rig["marker_centers"],
                                         photo_rig["marker_side"])
    except InputError as error:
        raise InputError(f"{capture.name}: {error}") from None

    sheet = markers.rectify(np.ones_like(on), h, extent, res, oversample=1) > 0
    on_floor = markers.rectify(on, h, extent, res, oversample)
    off_floor = markers.rectify(off, h, extent, res, oversample)
    mask = markers.marker_mask(extent, res, photo_rig["marker_centers"], photo_rig["marker_side"])
    usable = sheet & ~mask & np.isfinite(on_floor) & np.isfinite(off_floor)
    if not usable.any():
        raise InputError(f"{capture.name}: the markers' homography maps no photo pixel onto the floor grid")
    mean_on, mean_off = float(np.mean(on_floor[usable])), float(np.mean(off_floor[usable]))
    noise_off = math.sqrt(float(np.mean(var_off)) / max(off.size, 1))
    if mean_off > mean_on + 3 * noise_off:
        raise InputError(f"{capture.name}: lamp_off is brighter than lamp_on "
                         f"(mean radiance {mean_off:.4g} > {mean_on:.4g} W/m^2/sr)")

    room = cv2.GaussianBlur(off.astype(np.float64), (0, 0), ROOM_SMOOTH_PX)
    lamp = on - room
    lamp_floor = markers.rectify(lamp, h, extent, res, oversample)
    cells = np.maximum(_pixels_per_cell(h, extent, res), 1.0)
    var_floor = markers.rectify(var_on, h, extent, res, oversample) / cells
    sat_floor = markers.rectify(sat_on.astype(np.float64), h, extent, res, oversample) > 0
    factor = math.pi / transmittance
    irradiance = np.where(usable, lamp_floor * factor, np.nan)
    variance = np.where(usable, var_floor * factor ** 2, np.nan)
    saturated_fraction = float(np.mean(sat_floor[usable]))
    chain = {"formula": "E = pi * (v_on - smooth(v_off)) / (gain * t * T)", "gain": gain,
             "sheet_transmittance": transmittance, "exposures_s": list(exposures), "noise_shot": shot,
             "noise_read": read, "room_radiance": float(np.median(off_floor[usable])),
             "saturated_fraction": saturated_fraction, "photo_pixels_per_cell": float(np.median(cells))}
    return FloorMeasurement(capture.name, irradiance, variance, sat_floor & usable, extent, h, residual,
                            hdr_method, chain)


def bare_flame_ratio(measurement, flame_height, theta_band=(0.35, 0.9)):
    """Median of measured / analytic bare-flame E = cos^3(theta) / (4 pi H^2) in an angle band.

    Used on a no-water capture: away from the caustic of the oil-bottom and the
    wick holder's shadow, light leaves through thin glass only, so the ratio is
    the glass transmittance (about (1 - R)/(1 + R) = 0.92 for n = 1.52) times
    whatever calibration error is left. Returns (median ratio, robust spread).
    """
    res = measurement.irradiance.shape[0]
    x, y = markers.grid_points(measurement.extent, res)
    theta = np.arctan2(np.hypot(x, y), flame_height)
    analytic = np.cos(theta) ** 3 / (4 * math.pi * flame_height ** 2)
    band = (theta >= theta_band[0]) & (theta <= theta_band[1]) & np.isfinite(measurement.irradiance)
    band &= ~measurement.saturated
    if band.sum() < 10:
        return float("nan"), float("nan")
    ratio = measurement.irradiance[band] / analytic[band]
    median = float(np.median(ratio))
    spread = float(1.4826 * np.median(np.abs(ratio - median)))
    return median, spread
