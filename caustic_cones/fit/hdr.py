"""HDR merge of bracketed 8-bit sRGB photographs into sheet radiance.

Camera model (what the photographer knows, ``meta.toml`` / ``[photo_rig]``):

    value = gain * L * t + noise,   sigma^2 = shot * value + read^2,
    code  = round(255 * srgb(clip(value, 0, 1)))        (then JPEG)

with L the sheet radiance [W/(m^2 sr)], t the exposure [s] and gain the linear
pixel value per W/(m^2 sr) per second. Two merges are offered:

* ``merge_srgb`` (the default): invert the sRGB transfer function exactly,
  ``v = c/12.92`` for ``c <= 0.04045`` else ``((c + 0.055)/1.055)^2.4``, average the
  three channels (the light is grey), and take the inverse-variance weighted mean
  of ``L_i = v_i / (gain t_i)`` over the exposures with

      var(L_i) = (shot v_i + read^2 + q_i^2) / (gain t_i)^2,
      q_i = (dv/dc) / 255 * 0.5   (8-bit quantisation + JPEG, half a code RMS),

  dropping clipped samples (any channel code >= ``CLIP_CODE``) and the black floor
  (mean code < ``BLACK_CODE``, where clipping at 0 biases the mean).
* ``merge_debevec``: OpenCV's ``CalibrateDebevec`` response + ``MergeDebevec``.
  The response is only known up to a scale, so the result is relative radiance
  (its scale is fixed later by a reference; comparisons use the best-fit scale).

A pixel clipped in every exposure gets the lower bound from the shortest one and
is flagged in ``saturated``.

A camera of unknown response (``recover_response`` + ``merge_recovered``): OpenCV's
``CalibrateDebevec`` solves, per channel, for g(z) = ln f^-1(z) with
g(z_ij) = ln E_i + ln t_j on sampled pixels (smoothness ``lambda``), from the lamp-on
and lamp-off brackets side by side (same times, twice the range of radiances). The
nominal times of a real camera are a few per cent off; ``refine_exposures`` measures
each frame's time relative to the first from the median ratio f^-1(z_j+1)/f^-1(z_j) of
pixels well exposed in both, and the response is solved again with those times. The
merge is the inverse-variance mean of f^-1(z_j)/t_j over the frames where
``RESPONSE_LOW <= z <= CLIP_CODE``, with var_j = (sigma_z df^-1/dz)^2 / t_j^2 and
sigma_z = ``CODE_NOISE`` (quantisation, JPEG and sensor noise, in codes). The result is
relative radiance per channel (each channel's own arbitrary scale).
"""
import math

import numpy as np

from ..core import srgb
from ..core.errors import InputError

CLIP_CODE = 250
BLACK_CODE = 2.0
QUANTISATION_CODES = 0.5
RESPONSE_LOW = 4             # codes below: the black floor (noise clipped at 0 biases them)
WELL_EXPOSED = (20, 235)     # codes both frames of a pair must be in for their time ratio
CODE_NOISE = 1.0
MIN_WELL_EXPOSED = 500       # pixels a response or a time ratio needs
KNOTS = (0, 4, 8, 12, 16, 24, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 192, 208, 224, 240, 255)
SMOOTHNESS = 1e-3
REFINEMENTS = 2
PAIR_FILTER_PX = 9


def srgb_to_linear(codes):
    """8-bit sRGB codes (any shape) -> linear values in [0, 1]."""
    return srgb.decode(np.asarray(codes, dtype=np.float64) / 255.0)


def _srgb_slope(linear):
    """d(linear)/d(code) at a linear value, from the inverse sRGB curve."""
    return srgb.decode_slope(srgb.encode(linear)) / 255.0


def merge_srgb(frames, exposures, gain, shot, read):
    """Merge uint8 frames (H, W, 3) taken at ``exposures`` seconds.

    Returns (radiance, variance, saturated): radiance L [W/(m^2 sr)] and its
    variance per pixel, and a bool mask of pixels clipped at every exposure.
    """
    numerator = 0.0
    weights = 0.0
    order = np.argsort(exposures)
    shortest = None
    saturated = None
    for index in order:
        frame = np.asarray(frames[index])
        t = float(exposures[index])
        codes = frame.astype(np.float64)
        linear = srgb_to_linear(codes).mean(axis=-1)
        clipped = codes.max(axis=-1) >= CLIP_CODE
        usable = ~clipped & (codes.mean(axis=-1) >= BLACK_CODE)
        quantisation = _srgb_slope(linear) * QUANTISATION_CODES
        variance = (shot * linear + read ** 2 + quantisation ** 2) / (gain * t) ** 2
        estimate = linear / (gain * t)
        weight = np.where(usable, 1.0 / variance, 0.0)
        numerator = numerator + weight * estimate
        weights = weights + weight
        if shortest is None:
            shortest = estimate
            saturated = clipped
        else:
            saturated = saturated & clipped
    with np.errstate(invalid="ignore", divide="ignore"):
        radiance = np.where(weights > 0, numerator / np.maximum(weights, 1e-300), shortest)
        variance = np.where(weights > 0, 1.0 / np.maximum(weights, 1e-300), np.inf)
    # a pixel black in every exposure is zero radiance with the read-noise variance of the longest frame
    t_long = float(np.max(exposures))
    black = weights == 0
    black &= ~saturated
    radiance = np.where(black, 0.0, radiance)
    variance = np.where(black, (read / (gain * t_long)) ** 2, variance)
    return radiance, variance, saturated


def merge_debevec(frames, exposures, samples=200, seed=0):
    """OpenCV Debevec merge: relative radiance (H, W), grey (channel mean)."""
    import cv2

    cv2.setRNGSeed(seed)
    images = [np.ascontiguousarray(frame, dtype=np.uint8) for frame in frames]
    times = np.asarray(exposures, dtype=np.float32)
    response = cv2.createCalibrateDebevec(samples=samples).process(images, times)
    hdr = cv2.createMergeDebevec().process(images, times, response)
    return np.asarray(hdr, dtype=np.float64).mean(axis=-1), response


def _stacked(frame_sets):
    """Per exposure, the frames of every set side by side (one image per exposure, uint8 (H, W * sets, 3))."""
    return [np.ascontiguousarray(np.hstack(images), dtype=np.uint8) for images in zip(*frame_sets)]


def _filtered(images):
    """Codes (frames, H, W, 3) box-filtered over ``PAIR_FILTER_PX`` and rounded.

    Noise in the codes biases the pair equations toward the peaks of the image's histogram (regression
    dilution: on a rig bracket the unfiltered solve is 0.26-0.37 off in ln f^-1 RMS, 9 x 9 filtered 0.06-0.09);
    the filter leaves a smooth image's codes as they are and only smooths the noise."""
    import cv2

    size = (PAIR_FILTER_PX, PAIR_FILTER_PX)
    return np.stack([np.round(cv2.blur(image.astype(np.float32), size)).astype(np.intp) for image in images])


def _hats(knots):
    """(256, K) piecewise-linear interpolation weights of each code on the knots."""
    codes = np.arange(256, dtype=np.float64)
    weights = np.zeros((256, len(knots)))
    index = np.clip(np.searchsorted(knots, codes, side="right") - 1, 0, len(knots) - 2)
    fraction = (codes - knots[index]) / (knots[index + 1] - knots[index])
    weights[np.arange(256), index] = 1 - fraction
    weights[np.arange(256), index + 1] = fraction
    return weights


def solve_response(codes, times, smoothness=SMOOTHNESS):
    """ln f^-1 per code and channel (256, 3), 0 at code 128, from every pixel pair of neighbouring frames.

    Debevec's equations g(z_j+1) - g(z_j) = ln(t_j+1 / t_j) for each pixel and channel whose codes are both
    in [RESPONSE_LOW, CLIP_CODE), g piecewise linear on ``KNOTS`` with a second-difference penalty
    (``smoothness`` times the pixel count), solved by least squares from the 256 x 256 histogram of code
    pairs (all pixels, not a sample)."""
    knots = np.asarray(KNOTS, dtype=np.float64)
    hats = _hats(knots)
    k = len(knots)
    curvature = np.zeros((k - 2, k))
    for i in range(k - 2):
        h0, h1 = knots[i + 1] - knots[i], knots[i + 2] - knots[i + 1]
        curvature[i, i:i + 3] = [1 / h0, -(1 / h0 + 1 / h1), 1 / h1]
    curvature *= 64.0
    result = np.zeros((256, 3))
    for c in range(3):
        normal = np.zeros((k, k))
        rhs = np.zeros(k)
        count = 0
        for j in range(len(times) - 1):
            a, b = codes[j][..., c].ravel(), codes[j + 1][..., c].ravel()
            both = (a >= RESPONSE_LOW) & (a < CLIP_CODE) & (b >= RESPONSE_LOW) & (b < CLIP_CODE)
            pairs = np.bincount(a[both].astype(np.intp) * 256 + b[both], minlength=256 * 256).reshape(256, 256)
            za, zb = np.nonzero(pairs)
            n = pairs[za, zb].astype(np.float64)
            rows = hats[zb] - hats[za]
            normal += rows.T @ (rows * n[:, None])
            rhs += rows.T @ (n * math.log(times[j + 1] / times[j]))
            count += int(n.sum())
        if count < MIN_WELL_EXPOSED:
            return None
        normal += smoothness * count * curvature.T @ curvature
        anchor = hats[128]
        normal += count * np.outer(anchor, anchor)
        result[:, c] = hats @ np.linalg.solve(normal, rhs)
    return result


def recover_response(frame_sets, exposures, name="the bracket", refine=True):
    """(inverse response (256, 3): relative linear value per code and channel, refined exposure times).

    ``frame_sets``: brackets of the same times (lamp_on, lamp_off, ...), each a list of uint8 (H, W, 3).
    InputError naming ``name`` when the response cannot be recovered: fewer than two exposures, too few
    pixels well exposed in two frames (every frame clipped or black), or a response that is not increasing."""
    exposures = [float(t) for t in exposures]
    if len(exposures) < 2:
        raise InputError(f"{name}: one exposure: the camera's response cannot be recovered from fewer than two")
    codes = _filtered(_stacked(frame_sets))
    inside = (codes >= WELL_EXPOSED[0]) & (codes <= WELL_EXPOSED[1])
    times = list(exposures)
    log_inverse = None
    if int(np.count_nonzero(inside.sum(axis=0) >= 2)) >= MIN_WELL_EXPOSED:
        log_inverse = solve_response(codes, times)
    if log_inverse is None:
        raise InputError(f"{name}: the camera's response cannot be recovered: fewer than {MIN_WELL_EXPOSED} "
                         f"pixels are well exposed ({WELL_EXPOSED[0]}-{WELL_EXPOSED[1]}) in two frames "
                         "(every frame clipped or black)")
    for _ in range(REFINEMENTS if refine else 0):
        times = refine_exposures(codes, np.exp(log_inverse), times)
        log_inverse = solve_response(codes, times)
    if not np.all(np.diff(log_inverse[RESPONSE_LOW:CLIP_CODE + 1], axis=0) > 0):
        raise InputError(f"{name}: the camera's response cannot be recovered: the solved response is not "
                         "increasing (frames of different scenes, or out of order)")
    return np.exp(log_inverse), times


def refine_exposures(codes, inverse, times):
    """Times of the frames from the median ratio of neighbouring frames' linear values on pixels well exposed in
    both, rescaled so that the first and the last frame keep their nominal times.

    (A bracket alone cannot tell an exposure error from a response of another gamma: scaling every ln t_j
    by kappa and g by kappa solves the same equations. Pinning the two ends spreads the ends' errors over
    the whole range: 4 % over a 512x bracket moves the exponent by 0.6 %.)"""
    refined = [times[0]]
    for j in range(1, len(times)):
        a, b = codes[j - 1], codes[j]
        both = (a >= WELL_EXPOSED[0]) & (a <= WELL_EXPOSED[1]) & (b >= WELL_EXPOSED[0]) & (b <= WELL_EXPOSED[1])
        channels = np.broadcast_to(np.arange(3), a.shape)
        if np.count_nonzero(both) < MIN_WELL_EXPOSED:
            refined.append(refined[-1] * times[j] / times[j - 1])
            continue
        ratio = inverse[b[both], channels[both]] / inverse[a[both], channels[both]]
        refined.append(refined[-1] * float(np.median(ratio)))
    kappa = math.log(times[-1] / times[0]) / math.log(refined[-1] / refined[0])
    return [times[0] * (t / refined[0]) ** kappa for t in refined]


def merge_recovered(frames, exposures, inverse):
    """Merge uint8 frames (H, W, 3) through a recovered inverse response (256, 3).

    Returns (radiance, variance, saturated), each (H, W, 3): relative radiance per channel, its variance, and
    the channels clipped at every exposure."""
    slope = np.gradient(inverse, axis=0)
    numerator, weights = 0.0, 0.0
    saturated, shortest = None, None
    for j in np.argsort(exposures):
        codes = np.asarray(frames[j]).astype(np.intp)
        t = float(exposures[j])
        channels = np.broadcast_to(np.arange(3), codes.shape)
        estimate = inverse[codes, channels] / t
        clipped = codes >= CLIP_CODE
        usable = ~clipped & (codes >= RESPONSE_LOW)
        variance = (CODE_NOISE * np.maximum(slope[codes, channels], 1e-12) / t) ** 2
        weight = np.where(usable, 1.0 / variance, 0.0)
        numerator = numerator + weight * estimate
        weights = weights + weight
        saturated = clipped if saturated is None else saturated & clipped
        shortest = estimate if shortest is None else shortest
    with np.errstate(invalid="ignore", divide="ignore"):
        radiance = np.where(weights > 0, numerator / np.maximum(weights, 1e-300), shortest)
        variance = np.where(weights > 0, 1.0 / np.maximum(weights, 1e-300), np.inf)
    black = (weights == 0) & ~saturated
    t_long = float(np.max(exposures))
    radiance = np.where(black, 0.0, radiance)
    variance = np.where(black, (CODE_NOISE * slope[RESPONSE_LOW] / t_long) ** 2, variance)
    return radiance, variance, saturated
