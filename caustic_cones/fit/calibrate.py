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

A camera of unknown gain (no ``gain`` in meta.toml: a user's camera) takes instead
(:func:`measure_recovered`): the response and the frames' true times from the bracket
(:func:`.hdr.recover_response`), hot pixels (a pixel of the longest lamp-off frame ``HOT_CODES``
or more above its 5 x 5 median) replaced by the median of the merged maps, the vignetting V from the flat field or else the lamp-off frame (the room light
is uniform on the sheet, so its photograph is V times a constant): ln V an even
polynomial of degree ``VIGNETTING_DEGREE`` in rho^2 = r^2 / (W/2)^2, fitted with 3-sigma
rejection; the radial distortion k1 with the homography from the marker corners and
the straightness of the sheet's edges (:func:`.markers.distorted_homography`; the
sheet is the floor map's square, ``extent``); per channel L_c = on_c / V - smooth(off_c / V),
the channels put on one scale by the lamp's colour (ratios on the well-exposed
pixels) and averaged over the unclipped ones, weighted by that colour; and the absolute scale from the
lux-meter reading at ``point_m``, averaged over the meter's disc:

    E = L (lux_on - lux_off) / (flame_lumens * mean over the disc of L)     [W/m^2 per W]

(lux per lumen is irradiance per watt for light of the flame's spectrum: glass and
water are grey in this apparatus, so the floor's light has the flame's colour).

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
HOT_CODES = 40
VIGNETTING_DEGREE = 5
LUX_DISC_SAMPLES = 64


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


def _detections(capture, photo_rig):
    """The markers found in every lamp-on and lamp-off photograph (one {id: quad} per photograph)."""
    found = [markers.detect(_grey(image), photo_rig["marker_dictionary"])
             for frame in ("lamp_on", "lamp_off") for image in capture.frames[frame]]
    return [f for f in found if f]


def measure_floor(capture, photo_rig, extent=1.2, res=256, hdr_method="srgb", oversample=4):
    """The calibrated, rectified floor irradiance of one :class:`~.photos.Capture`."""
    import cv2

    if hdr_method not in HDR_METHODS:
        raise InputError(f"unknown HDR method {hdr_method!r}; choose from {', '.join(HDR_METHODS)}")
    if not capture.known_gain:
        return measure_recovered(capture, photo_rig, extent, res, oversample)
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

    detections = _detections(capture, photo_rig)
    try:
        h, residual = markers.homography(detections, list(photo_rig["marker_ids"]), photo_rig["marker_centers"],
                                         photo_rig["marker_side"])
    except InputError as error:
        raise InputError(f"{capture.folder}/photos: {error}") from None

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


def fit_vignetting(grey, usable, degree=VIGNETTING_DEGREE):
    """(V (H, W) with V = 1 at the image centre, coefficients of ln V in rho^2) of a photograph of a uniform
    radiance (``grey``, any scale), fitted on the ``usable`` pixels with two 3-sigma rejections."""
    height, width = grey.shape
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    rho2 = ((u - (width - 1) / 2) ** 2 + (v - (height - 1) / 2) ** 2) / (width / 2) ** 2
    basis = np.stack([rho2 ** k for k in range(degree + 1)], axis=-1)
    keep = usable & (grey > 0)
    if np.count_nonzero(keep) < 100:
        raise InputError("no evenly lit sheet in the flat-field or lamp-off frames to measure the vignetting from")
    logs = np.log(np.where(keep, grey, 1.0))
    for _ in range(3):
        coefficients = np.linalg.lstsq(basis[keep], logs[keep], rcond=None)[0]
        residual = logs - basis @ coefficients
        sigma = 1.4826 * np.median(np.abs(residual[keep]))
        keep &= np.abs(residual) <= 3 * max(sigma, 1e-6)
    return np.exp(basis[..., 1:] @ coefficients[1:]), coefficients[1:].tolist()


def _hot_pixels(frame):
    """Pixels of the longest lamp-off frame (uint8 (H, W, 3)) ``HOT_CODES`` or more above their 5 x 5 median in
    some channel: the room light is smooth, a hot pixel's dark current is not."""
    import cv2

    codes = np.asarray(frame)
    median = cv2.medianBlur(np.ascontiguousarray(codes), 5)
    return np.any(codes.astype(np.int16) - median.astype(np.int16) >= HOT_CODES, axis=-1)


def _replace(image, mask):
    from scipy.ndimage import median_filter

    return np.where(mask[..., None], median_filter(image, size=(5, 5, 1)), image)


def lux_scale(reading, lamp, h, k1, extent, centres, side, name):
    """W/m^2 per W of flame flux per unit of ``lamp`` (relative radiance, photo pixels) from a lux reading."""
    import cv2

    x, y = reading["point_m"]
    radius = reading["sensor_radius_m"]
    where = f"{name}: lux_meter.point_m = [{x:g}, {y:g}]"
    if abs(x) + radius > extent / 2 or abs(y) + radius > extent / 2:
        raise InputError(f"{where} is outside the sheet (|x|, |y| <= {extent / 2 - radius:g} m for the meter's "
                         f"{radius * 100:g} cm sensor)")
    for cx, cy in centres:
        if abs(x - cx) <= side / 2 + radius and abs(y - cy) <= side / 2 + radius:
            raise InputError(f"{where} is on the marker at [{cx:g}, {cy:g}]")
    rho = radius * np.sqrt((np.arange(LUX_DISC_SAMPLES) + 0.5) / LUX_DISC_SAMPLES)
    phi = np.arange(LUX_DISC_SAMPLES) * 2.399963229728653
    points = np.c_[x + rho * np.cos(phi), y + rho * np.sin(phi)]
    pixels = markers.distort(markers._apply(h, points), k1, (lamp.shape[1], lamp.shape[0])).astype(np.float32)
    sampled = cv2.remap(lamp.astype(np.float32), pixels[:, :1], pixels[:, 1:], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
    value = float(np.mean(sampled))
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{where}: the photographs show no lamp light there (outside the photographed sheet?)")
    return (reading["lamp_on_lux"] - reading["lamp_off_lux"]) / reading["flame_lumens"] / value


def measure_recovered(capture, photo_rig, extent, res, oversample):
    """The floor irradiance of a capture from a camera of unknown response, gain and lens (module docstring)."""
    import cv2

    photos_folder = f"{capture.folder}/photos"
    inverse, times = hdr.recover_response([capture.frames["lamp_on"], capture.frames["lamp_off"]],
                                          capture.exposures, photos_folder)
    on, var_on, sat_on = hdr.merge_recovered(capture.frames["lamp_on"], times, inverse)
    off, _, _ = hdr.merge_recovered(capture.frames["lamp_off"], times, inverse)
    hot = _hot_pixels(capture.frames["lamp_off"][-1])
    on, off = _replace(on, hot), _replace(off, hot)
    if capture.flat_exposures:
        # the camera's response is the lamp brackets' (a flat bracket alone spans too few codes); its times refined
        flat_times = hdr.refine_exposures(np.stack([f.astype(np.intp) for f in capture.frames["flat"]]), inverse,
                                          list(capture.flat_exposures))
        uniform = _replace(hdr.merge_recovered(capture.frames["flat"], flat_times, inverse)[0], hot)
    else:
        uniform = off
    grey_uniform = uniform.mean(axis=-1)
    bright = grey_uniform > 0.25 * np.percentile(grey_uniform, 90)
    try:
        vignetting, vignetting_coefficients = fit_vignetting(grey_uniform, bright & ~hot)
    except InputError as error:
        raise InputError(f"{photos_folder}: {error}") from None

    detections = _detections(capture, photo_rig)
    size = (on.shape[1], on.shape[0])
    ids, centres, side = list(photo_rig["marker_ids"]), photo_rig["marker_centers"], photo_rig["marker_side"]
    try:
        h_plain, _ = markers.homography(detections, ids, centres, side)
        # one frame, linearised, for the edges: the merge's frame-to-frame switching roughens a step's profile
        longest = (capture.frames["flat"] if capture.flat_exposures else capture.frames["lamp_off"])[-1]
        linear = inverse[longest.astype(np.intp), np.arange(3)].mean(axis=-1)
        edges = markers.sheet_edge_points(linear, h_plain, extent / 2, size)
        h, k1, residual = markers.distorted_homography(detections, ids, centres, side, size, edges)
    except InputError as error:
        raise InputError(f"{photos_folder}: {error}") from None

    on_v, off_v = on / vignetting[..., None], off / vignetting[..., None]
    room = np.stack([cv2.GaussianBlur(off_v[..., c], (0, 0), ROOM_SMOOTH_PX) for c in range(3)], axis=-1)
    lamp_c = on_v - room
    var_c = var_on / vignetting[..., None] ** 2
    grey = lamp_c.mean(axis=-1)
    good = ~sat_on.any(axis=-1) & (grey > 0.2 * np.percentile(grey, 99))
    if np.count_nonzero(good) < 100:
        raise InputError(f"{photos_folder}: the lamp adds no light to the sheet (lamp_on equals lamp_off)")
    colour = np.array([np.sum(lamp_c[..., c][good]) for c in range(3)]) / np.sum(grey[good])
    # each unclipped channel weighted by its share of the lamp's light: E = sum L_c / sum colour_c. (Weights
    # 1/var_c from the code noise made it 4.5 % instead of 3.4 % on a rig capture: JPEG's chroma error is
    # not in that variance.)
    weights = np.where(sat_on, 0.0, colour)
    total = weights.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        lamp = np.where(total > 0, np.sum(weights * lamp_c / colour, axis=-1) / total, grey)
        variance = np.where(total > 0, np.sum(weights ** 2 * var_c / colour ** 2, axis=-1) / total ** 2, np.inf)
    saturated = sat_on.all(axis=-1)
    scale = lux_scale(capture.meta["lux_meter"], lamp, h, k1, extent, centres, side, f"{capture.folder}/meta.toml")

    sheet = markers.rectify(np.ones_like(lamp), h, extent, res, oversample=1, k1=k1) > 0
    lamp_floor = markers.rectify(lamp, h, extent, res, oversample, k1=k1)
    cells = np.maximum(_pixels_per_cell(h, extent, res), 1.0)
    var_floor = markers.rectify(np.where(np.isfinite(variance), variance, 0.0), h, extent, res, oversample,
                                k1=k1) / cells
    sat_floor = markers.rectify(saturated.astype(np.float64), h, extent, res, oversample, k1=k1) > 0
    mask = markers.marker_mask(extent, res, centres, side)
    usable = sheet & ~mask & np.isfinite(lamp_floor)
    irradiance = np.where(usable, lamp_floor * scale, np.nan)
    variance_floor = np.where(usable, var_floor * scale ** 2, np.nan)
    chain = {"formula": "E = L (lux_on - lux_off) / (flame_lumens * L at the lux point), "
                        "L = on/V - smooth(off/V) through the recovered response",
             "camera": "recovered", "exposures_s": list(capture.exposures), "refined_exposures_s": list(times),
             "inverse_response": inverse.tolist(), "vignetting_ln_coefficients_rho2": vignetting_coefficients,
             "vignetting_from": "flat field" if capture.flat_exposures else "lamp_off frames",
             "distortion_k1": k1, "hot_pixels": int(np.count_nonzero(hot)), "lamp_colour": colour.tolist(),
             "lux_meter": capture.meta["lux_meter"], "scale": scale,
             "saturated_fraction": float(np.mean(sat_floor[usable])),
             "photo_pixels_per_cell": float(np.median(cells))}
    return FloorMeasurement(capture.name, irradiance, variance_floor, sat_floor & usable, extent, h, residual,
                            "recovered", chain)
