"""Metrics comparing a predicted floor irradiance map with a reference (ground truth).

Both maps are (res, res) arrays in the APPARATUS.md layout over the same extent;
pixels that are not finite in either map are ignored.

* relative L2:   |P - T|_2 / |T|_2
* flux error:    (sum P - sum T) / sum T  (the same as the error of the flux through the map)
* ring:          the brightest annulus of the radial flux density f(r) = 2 pi r E(r)
                 (azimuthal mean E in one-pixel bins around the map centre): its radius is
                 the peak of f refined by a parabola through the three bins around the
                 maximum, its width the full width at half maximum of that peak (linear
                 interpolation of the half-maximum crossings). Errors are pred - truth, metres.
* SSIM:          ``skimage.metrics.structural_similarity`` with data_range = max(T) - min(T)
                 (7 x 7 window), on the maps with unknown pixels set to the truth.
"""
import math

import numpy as np


def _common(pred, truth):
    pred = np.asarray(pred, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if pred.shape != truth.shape:
        raise ValueError(f"metrics: prediction shape {pred.shape} differs from truth {truth.shape}")
    valid = np.isfinite(pred) & np.isfinite(truth)
    if not valid.any():
        raise ValueError("metrics: no pixel is finite in both maps")
    return pred, truth, valid


def relative_l2(pred, truth):
    pred, truth, valid = _common(pred, truth)
    return float(np.linalg.norm(pred[valid] - truth[valid]) / np.linalg.norm(truth[valid]))


def flux_error(pred, truth):
    pred, truth, valid = _common(pred, truth)
    return float(pred[valid].sum() / truth[valid].sum() - 1.0)


def radial_mean(image, extent):
    """(radius bin centres, azimuthal mean) in one-pixel bins about the map centre, NaN-aware."""
    image = np.asarray(image, dtype=np.float64)
    res = image.shape[0]
    pixel = extent / res
    centres = -extent / 2 + (np.arange(res) + 0.5) * pixel
    r = np.hypot(centres[None, :], centres[:, None])
    index = (r / pixel).astype(int)
    valid = np.isfinite(image)
    sums = np.bincount(index[valid], weights=image[valid], minlength=index.max() + 1)
    counts = np.bincount(index[valid], minlength=index.max() + 1)
    with np.errstate(invalid="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return (np.arange(mean.size) + 0.5) * pixel, mean


def ring(image, extent, r_max=None):
    """(radius, fwhm) of the brightest annulus of 2 pi r E(r); r_max limits the search (default extent/2)."""
    radius, mean = radial_mean(image, extent)
    r_max = extent / 2 if r_max is None else r_max
    inside = radius <= r_max
    density = np.where(inside & np.isfinite(mean), 2 * math.pi * radius * np.nan_to_num(mean), 0.0)
    k = int(np.argmax(density))
    peak = density[k]
    if peak <= 0:
        return float("nan"), float("nan")
    step = radius[1] - radius[0]
    centre = radius[k]
    if 0 < k < density.size - 1:
        a, b, c = density[k - 1], density[k], density[k + 1]
        denominator = a - 2 * b + c
        if denominator < 0:
            centre = radius[k] + 0.5 * (a - c) / denominator * step
    half = peak / 2
    left = k
    while left > 0 and density[left] > half:
        left -= 1
    right = k
    while right < density.size - 1 and density[right] > half:
        right += 1

    def crossing(i, j):
        # half-maximum crossing between bins i (below half) and j (above)
        if density[j] == density[i]:
            return radius[i]
        return radius[i] + (half - density[i]) / (density[j] - density[i]) * (radius[j] - radius[i])

    r_left = crossing(left, left + 1) if density[left] <= half else radius[0] - step / 2
    r_right = crossing(right, right - 1) if density[right] <= half else radius[-1]
    return float(centre), float(r_right - r_left)


def ssim(pred, truth):
    from skimage.metrics import structural_similarity

    pred, truth, valid = _common(pred, truth)
    filled = np.where(valid, pred, truth)
    reference = np.where(np.isfinite(truth), truth, 0.0)
    filled = np.where(np.isfinite(filled), filled, 0.0)
    data_range = float(reference.max() - reference.min()) or 1.0
    return float(structural_similarity(filled, reference, data_range=data_range, win_size=7))


def compare(pred, truth, extent):
    """All metrics as a dict."""
    ring_pred = ring(pred, extent)
    ring_truth = ring(truth, extent)
    return {"rel_l2": relative_l2(pred, truth), "flux_error": flux_error(pred, truth),
            "ring_radius_pred": ring_pred[0], "ring_radius_truth": ring_truth[0],
            "ring_radius_error": ring_pred[0] - ring_truth[0],
            "ring_width_pred": ring_pred[1], "ring_width_truth": ring_truth[1],
            "ring_width_error": ring_pred[1] - ring_truth[1], "ssim": ssim(pred, truth)}


def ring_radius_error(pred, truth, extent):
    """Ring radius of the prediction minus that of the truth, metres (see :func:`ring`)."""
    return ring(pred, extent)[0] - ring(truth, extent)[0]
