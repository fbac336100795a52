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
"""
import numpy as np

from ..core import srgb

CLIP_CODE = 250
BLACK_CODE = 2.0
QUANTISATION_CODES = 0.5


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
