"""Axis of the caustic and its azimuthal radial profile, with per-bin uncertainty.

Axis: the caustic is symmetric under a point reflection through its axis; the
axis is the centre c that minimises sum (E(p) - E(2c - p))^2 (see ``find_axis``).

Radial profile: pixels are binned by distance from the axis (bin width
``bin_width`` m). In each bin, outliers farther than ``CLIP_SIGMA`` robust
standard deviations (1.4826 MAD) from the median are rejected, then

    mean_k = mean of the kept values,
    sem_k^2 = scatter_k^2 / n_k + mean noise variance_k / n_k

(the azimuthal scatter holds what is not radially symmetric: noise, JPEG,
residual misregistration; the noise term keeps bins with few pixels honest).
"""
from dataclasses import dataclass

import numpy as np

from . import markers

CLIP_SIGMA = 4.0


@dataclass
class RadialProfile:
    radius: np.ndarray       # bin centres, m
    mean: np.ndarray         # W/m^2 per W
    sem: np.ndarray          # standard error of the mean
    scatter: np.ndarray      # azimuthal standard deviation after rejection
    count: np.ndarray        # pixels kept
    rejected: np.ndarray     # pixels rejected
    centre: tuple            # axis (x, y) in metres

    def to_dict(self):
        return {key: (value.tolist() if isinstance(value, np.ndarray) else list(value))
                for key, value in self.__dict__.items()}

    def valid(self, min_count=3):
        return (self.count >= min_count) & np.isfinite(self.mean) & np.isfinite(self.sem)


def find_axis(irradiance, extent):
    """Axis (x, y) in metres of a radially symmetric map (NaN = unknown).

    Minimises the point-reflection asymmetry sum (E(p) - E(2c - p))^2 over the
    pixels valid in both (bilinear sampling, Nelder-Mead from the weighted
    centroid of the brightest pixels), which is sub-pixel and ignores masks.
    """
    from scipy import ndimage, optimize

    image = np.asarray(irradiance, dtype=np.float64)
    res = image.shape[0]
    pixel = extent / res
    valid = np.isfinite(image)
    filled = np.where(valid, image, 0.0)
    bright = valid & (filled >= np.percentile(filled[valid], 90))
    rows, cols = np.nonzero(bright)
    weights = filled[bright]
    start = np.array([np.average(rows, weights=weights), np.average(cols, weights=weights)])
    rr, cc = np.indices(image.shape, dtype=np.float64)
    scale = float(np.mean(filled[valid] ** 2)) or 1.0

    def asymmetry(centre):
        coords = np.array([2 * centre[0] - rr, 2 * centre[1] - cc])
        mirrored = ndimage.map_coordinates(filled, coords, order=1, mode="constant", cval=0.0)
        both = valid & (ndimage.map_coordinates(valid.astype(float), coords, order=1, cval=0.0) > 0.999)
        return float(np.mean(np.where(both, (filled - mirrored) ** 2, 0.0))) / scale

    result = optimize.minimize(asymmetry, start, method="Nelder-Mead",
                               options={"xatol": 0.01, "fatol": 1e-10, "initial_simplex":
                                        [start, start + [1.5, 0], start + [0, 1.5]]})
    row, col = result.x
    # pixel (row, col) centre -> floor (x, y): column 0 at -x, row 0 at +y
    return float((col + 0.5) * pixel - extent / 2), float(extent / 2 - (row + 0.5) * pixel)


def radial_profile(irradiance, extent, centre=(0.0, 0.0), bin_width=None, r_max=None, variance=None,
                   exclude=None):
    """Azimuthal profile of a floor map around ``centre`` (m); NaN/``exclude`` pixels are skipped."""
    res = irradiance.shape[0]
    pixel = extent / res
    bin_width = pixel if bin_width is None else bin_width
    x, y = markers.grid_points(extent, res)
    r = np.hypot(x - centre[0], y - centre[1])
    r_max = float(r.max()) if r_max is None else r_max
    edges = np.arange(0.0, r_max + bin_width, bin_width)
    values = np.asarray(irradiance, dtype=np.float64)
    ok = np.isfinite(values)
    if exclude is not None:
        ok &= ~exclude
    noise = np.zeros_like(values) if variance is None else np.nan_to_num(variance, nan=0.0, posinf=0.0)
    index = np.digitize(r[ok], edges) - 1
    vals, noise_vals = values[ok], noise[ok]
    n_bins = len(edges) - 1
    mean = np.full(n_bins, np.nan)
    sem = np.full(n_bins, np.nan)
    scatter = np.full(n_bins, np.nan)
    count = np.zeros(n_bins, dtype=int)
    rejected = np.zeros(n_bins, dtype=int)
    order = np.argsort(index, kind="stable")
    index, vals, noise_vals = index[order], vals[order], noise_vals[order]
    starts = np.searchsorted(index, np.arange(n_bins))
    stops = np.searchsorted(index, np.arange(n_bins), side="right")
    for k in range(n_bins):
        v = vals[starts[k]:stops[k]]
        if v.size == 0:
            continue
        nv = noise_vals[starts[k]:stops[k]]
        median = np.median(v)
        mad = 1.4826 * np.median(np.abs(v - median))
        keep = np.abs(v - median) <= CLIP_SIGMA * max(mad, 1e-12 * abs(median), np.sqrt(np.mean(nv)))
        v, nv = v[keep], nv[keep]
        count[k], rejected[k] = v.size, int((~keep).sum())
        mean[k] = v.mean()
        scatter[k] = v.std(ddof=1) if v.size > 1 else np.sqrt(nv.mean())
        sem[k] = np.sqrt((scatter[k] ** 2 + nv.mean()) / v.size)
    centres = 0.5 * (edges[:-1] + edges[1:])
    return RadialProfile(centres, mean, sem, scatter, count, rejected, tuple(centre))
