"""The forward model of a Caustic Cone: its floor profile E(r) on a level floor (numpy only; it ships).

Floor irradiance at radius r (W/m^2 per W) of a cone whose intensity I(theta) is piecewise
linear on ``nodes`` (``fit.cone`` fits I to photographs with this model; lamp placement
turns a crossing cone into a single-apex light profile with it, ``predict.light_profile``):

* one apex ``a`` below the flame (H = F - a): E(r) = I(theta) cos^3(theta) / H^2,
  theta = atan(r / H), each bin the area-weighted mean over its annulus;
* the crossing cone: each direction theta radiates from its own apex a(theta) on the axis
  (where that exit ray crosses it; or a spread of apexes, or lines passing the axis at a
  distance b), landing at r = |F - a(theta)| tan(theta); E per bin = flux landing in the
  bin / bin area;

both blurred by the finite source of radius s: the radial form of a 2-D Gaussian of
standard deviation sigma = s / 2,

    K_s(r, r') = exp(-(r - r')^2 / (2 sigma^2)) i0e(r r' / sigma^2) r' / sigma^2,

rows normalised (``blur_matrix``; i0e is the exponentially scaled modified Bessel function
I0, evaluated here by the Cephes Chebyshev series so that the add-on needs numpy only).
Metres, radians.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import InputError

BIN_SUBSAMPLES = 5
CROSSING_SAMPLES = 4000
PREDICTION_SAMPLES = 40000
PREDICTION_PIECES_AT_ONCE = 1 << 16
CORRECTION_STEP = math.radians(10.0)   # knot step of a physical fit's correction c(theta) of the ray optics


@dataclass
class Observation:
    """One height's azimuthal floor profile and the flame's height above that floor."""
    name: str
    flame_z: float
    radius: np.ndarray
    mean: np.ndarray
    sem: np.ndarray
    valid: np.ndarray
    files: list = field(default_factory=list)

    def to_dict(self):
        return {"name": self.name, "flame_z": self.flame_z, "radius": self.radius.tolist(),
                "mean": self.mean.tolist(), "sem": self.sem.tolist(), "valid": self.valid.tolist(),
                "files": list(self.files)}

    @classmethod
    def from_dict(cls, d):
        return cls(d["name"], float(d["flame_z"]), np.array(d["radius"]), np.array(d["mean"]),
                   np.array(d["sem"]), np.array(d["valid"], dtype=bool), list(d.get("files", [])))


# Chebyshev coefficients of exp(-x) I0(x) on [0, 8] and of exp(-x) I0(x) sqrt(x) on (8, inf)
# (Cephes, S. L. Moshier; the series scipy.special.i0e and numpy.i0 evaluate)
_I0E_SMALL = (
    -4.41534164647933937950E-18,
    3.33079451882223809783E-17,
    -2.43127984654795469359E-16,
    1.71539128555513303061E-15,
    -1.16853328779934516808E-14,
    7.67618549860493561688E-14,
    -4.85644678311192946090E-13,
    2.95505266312963983461E-12,
    -1.72682629144155570723E-11,
    9.67580903537323691224E-11,
    -5.18979560163526290666E-10,
    2.65982372468238665035E-9,
    -1.30002500998624804212E-8,
    6.04699502254191894932E-8,
    -2.67079385394061173391E-7,
    1.11738753912010371815E-6,
    -4.41673835845875056359E-6,
    1.64484480707288970893E-5,
    -5.75419501008210370398E-5,
    1.88502885095841655729E-4,
    -5.76375574538582365885E-4,
    1.63947561694133579842E-3,
    -4.32430999505057594430E-3,
    1.05464603945949983183E-2,
    -2.37374148058994688156E-2,
    4.93052842396707084878E-2,
    -9.49010970480476444210E-2,
    1.71620901522208775349E-1,
    -3.04682672343198398683E-1,
    6.76795274409476084995E-1
    )
_I0E_LARGE = (
    -7.23318048787475395456E-18,
    -4.83050448594418207126E-18,
    4.46562142029675999901E-17,
    3.46122286769746109310E-17,
    -2.82762398051658348494E-16,
    -3.42548561967721913462E-16,
    1.77256013305652638360E-15,
    3.81168066935262242075E-15,
    -9.55484669882830764870E-15,
    -4.15056934728722208663E-14,
    1.54008621752140982691E-14,
    3.85277838274214270114E-13,
    7.18012445138366623367E-13,
    -1.79417853150680611778E-12,
    -1.32158118404477131188E-11,
    -3.14991652796324136454E-11,
    1.18891471078464383424E-11,
    4.94060238822496958910E-10,
    3.39623202570838634515E-9,
    2.26666899049817806459E-8,
    2.04891858946906374183E-7,
    2.89137052083475648297E-6,
    6.88975834691682398426E-5,
    3.36911647825569408990E-3,
    8.04490411014108831608E-1
    )


def _chebyshev(x, coefficients):
    """Cephes ``chbevl``: the Chebyshev series of ``coefficients`` at ``x`` (numpy arrays)."""
    b0, b1, b2 = np.full_like(x, coefficients[0]), np.zeros_like(x), np.zeros_like(x)
    for c in coefficients[1:]:
        b2 = b1
        b1 = b0
        b0 = x * b1 - b2 + c
    return 0.5 * (b0 - b2)


def i0e(x):
    """exp(-|x|) I0(x), the exponentially scaled modified Bessel function of order 0 (numpy only)."""
    x = np.abs(np.asarray(x, dtype=np.float64))
    small = x <= 8.0
    out = np.empty_like(x)
    out[small] = _chebyshev(x[small] / 2.0 - 2.0, _I0E_SMALL)
    large = x[~small]
    out[~small] = _chebyshev(32.0 / large - 2.0, _I0E_LARGE) / np.sqrt(large)
    return out


class BandedBlur:
    """The radial blur as a banded matrix: ``blur @ values`` for a vector or a matrix of columns.

    Row i holds the weights ``weights[i, k]`` of bins ``columns[i, k]`` (zero past the ends); the
    product adds the band's terms in column order, as a sparse row-major matrix does."""

    def __init__(self, columns, weights):
        self.columns, self.weights = columns, weights

    def __matmul__(self, values):
        values = np.asarray(values)
        out = np.zeros((self.columns.shape[0],) + values.shape[1:], dtype=np.result_type(values, self.weights))
        for k in range(self.columns.shape[1]):
            weight = self.weights[:, k] if values.ndim == 1 else self.weights[:, k, None]
            out += weight * values[self.columns[:, k]]
        return out


def blur_matrix(radius, sigma):
    """Radial 2-D Gaussian blur (rows normalised, banded) on the evenly spaced bin centres ``radius``."""
    radius = np.asarray(radius, dtype=np.float64)
    n = radius.size
    step = float(radius[1] - radius[0]) if n > 1 else 1.0
    if sigma < 0.3 * step:
        return BandedBlur(np.arange(n)[:, None], np.ones((n, 1)))

    # the kernel is negligible (< e^-18) beyond 6 sigma: evaluate it on that band only
    band = int(math.ceil(6 * sigma / step))
    rows, offsets = np.arange(n)[:, None], np.arange(-band, band + 1)[None, :]
    cols = rows + offsets
    ok = (cols >= 0) & (cols < n)
    r, rp = radius[np.broadcast_to(rows, cols.shape)[ok]], radius[cols[ok]]
    values = np.exp(-(r - rp) ** 2 / (2 * sigma ** 2)) * i0e(r * rp / sigma ** 2) * rp / sigma ** 2
    row_index = np.broadcast_to(rows, cols.shape)[ok]
    values = values / np.bincount(row_index, values, minlength=n)[row_index]
    weights = np.zeros(cols.shape)
    weights[ok] = values
    return BandedBlur(np.clip(cols, 0, n - 1), weights)


def interpolation_matrix(theta, nodes):
    """Weights (len(theta), len(nodes)) of piecewise-linear interpolation, constant past the ends."""
    theta = np.clip(np.asarray(theta, dtype=np.float64), nodes[0], nodes[-1])
    j = np.clip(np.searchsorted(nodes, theta, side="right") - 1, 0, len(nodes) - 2)
    t = (theta - nodes[j]) / (nodes[j + 1] - nodes[j])
    w = np.zeros((theta.size, nodes.size))
    rows = np.arange(theta.size)
    w[rows, j] = 1 - t
    w[rows, j + 1] += t
    return w


def depth_function(knots_theta, knots_depth):
    """Piecewise-linear apex depth below the flame, a(theta), from knot values (constant past the ends).

    ``knots_depth`` (K,) gives one apex per direction; (K, Q) gives Q apexes per direction
    (equal-flux quantiles of the apex spread), and the function returns (len(theta), Q)."""
    knots_theta = np.asarray(knots_theta, dtype=np.float64)
    knots_depth = np.asarray(knots_depth, dtype=np.float64)
    if knots_depth.ndim == 2:
        return lambda theta: np.stack([np.interp(theta, knots_theta, column) for column in knots_depth.T], axis=-1)
    return lambda theta: np.interp(theta, knots_theta, knots_depth)


def _annulus_areas(step, bins):
    return math.pi * step ** 2 * ((np.arange(bins) + 1) ** 2 - np.arange(bins) ** 2)


def _blur_grid(obs, source_radius):
    """(bin step, the bins of ``obs`` extended by 3 sigma of the source blur, sigma = s/2)."""
    step = float(obs.radius[1] - obs.radius[0])
    sigma = source_radius / 2
    extra = int(math.ceil(3 * sigma / step))
    return step, np.r_[obs.radius, obs.radius[-1] + step * np.arange(1, extra + 1)], sigma


def crossing_landings(flame_z, nodes, depth, samples, step, bins, cells=None):
    """Where the crossing cone's light lands: ``samples`` equal angle cells up to ``nodes[-1]`` (or only the cells
    ``cells`` = (first, last) of them), each split evenly over the apex quantiles of ``depth`` (a(theta), or (a, b)
    with the skew distances b), each landing at r = |F - a| tan(theta) (sqrt(b^2 + r^2) with a skew). Returns, for
    the pieces that land in the ``bins`` bins of width ``step``: (bin index, lower node j of the cell centre, its
    weight t towards node j + 1, solid angle)."""
    delta = nodes[-1] / samples
    first, last = (0, samples) if cells is None else cells
    edges = np.arange(first, last + 1) * delta
    samples = last - first
    theta = 0.5 * (edges[:-1] + edges[1:])
    solid = 2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    j = np.clip(np.searchsorted(nodes, theta, side="right") - 1, 0, nodes.size - 2)
    t = (theta - nodes[j]) / (nodes[j + 1] - nodes[j])
    depths = depth(theta)
    skew = None
    if isinstance(depths, tuple):
        # lines that pass the axis at a distance b (skew rays of a finite flame)
        depths, skew = depths
        skew = np.asarray(skew, dtype=np.float64)
    depths = np.asarray(depths, dtype=np.float64)
    # a spread of apexes per direction (quantiles of equal flux): each sample splits evenly
    count = depths.shape[1] if depths.ndim == 2 else 1
    landing = np.abs(flame_z - depths.reshape(samples, count)) * np.tan(theta)[:, None]
    if skew is not None:
        # (upward directions, tan < 0, stay off the floor)
        landing = np.where(landing >= 0, np.hypot(landing, skew.reshape(samples, count)), landing)
    # (rays near the horizon land past any int64: bin on the float, cast only what lands)
    scaled = landing.ravel() / step
    inside = np.flatnonzero((scaled >= 0) & (scaled < bins))
    sample = inside // count
    return np.floor(scaled[inside]).astype(np.int64), j[sample], t[sample], solid[sample] / count


def design_matrix(obs, nodes, apex_offset, source_radius, depth=None, samples=None):
    """Model floor profile of ``obs`` = A @ I_nodes.

    ``depth`` None: the near-field cone with one apex ``apex_offset`` below the flame
    (analytic cos^3/H^2, bins averaged over their annulus). ``depth`` a function
    a(theta): the crossing cone, each direction theta radiating from its own apex on
    the axis a(theta) below the flame (where that exit ray crosses the axis), so it
    lands at r = |F - a(theta)| tan(theta); E per bin = flux landing in the bin / bin
    area (flux binning on ``CROSSING_SAMPLES`` angle samples, exact for folds too).
    """
    step, radius, sigma = _blur_grid(obs, source_radius)
    if depth is None:
        height = obs.flame_z - apex_offset
        if height <= 1e-3:
            return None
        # each bin is the area-weighted mean over its annulus (as a binned photo is), not a point sample:
        # otherwise nodes between bin centres are free and the solution may zig-zag between them
        offsets = (np.arange(BIN_SUBSAMPLES) + 0.5) / BIN_SUBSAMPLES - 0.5
        sub = np.maximum(radius[:, None] + step * offsets[None, :], 0.0)
        area = sub / sub.sum(axis=1, keepdims=True)
        theta = np.arctan2(sub.ravel(), height)
        point = interpolation_matrix(theta, nodes) * (np.cos(theta) ** 3 / height ** 2)[:, None]
        point = (point.reshape(radius.size, BIN_SUBSAMPLES, nodes.size) * area[:, :, None]).sum(axis=1)
    else:
        index, j, t, solid = crossing_landings(obs.flame_z, nodes, depth, samples or CROSSING_SAMPLES, step,
                                               radius.size)
        flat = np.zeros(radius.size * nodes.size)
        for column, weight in ((j, 1 - t), (j + 1, t)):
            flat += np.bincount(index * nodes.size + column, weight * solid, minlength=flat.size)
        point = flat.reshape(radius.size, nodes.size) / _annulus_areas(step, radius.size)[:, None]
    blurred = blur_matrix(radius, sigma) @ point
    return blurred[:obs.radius.size]


def _apex_count(depth):
    """Apexes per direction of an apex depth function."""
    values = depth(np.zeros(1))
    return int(np.asarray(values[0] if isinstance(values, tuple) else values).reshape(1, -1).shape[1])


def predict_radial(fit_or_profile, radius, flame_z, depth=None):
    """Near-field model floor profile E(r) of a fit (or profile) under a flame at ``flame_z``."""
    nodes = np.asarray(fit_or_profile.theta)
    intensity = np.asarray(fit_or_profile.intensity)
    obs = Observation("predict", flame_z, np.asarray(radius, dtype=np.float64), np.zeros(len(radius)),
                      np.zeros(len(radius)), np.ones(len(radius), dtype=bool))
    if depth is not None:
        # A @ I without A: each landing piece carries its cell's I (linear between the nodes) times its solid angle
        step, grid, sigma = _blur_grid(obs, fit_or_profile.source_radius)
        flux = np.zeros(grid.size)
        # a few hundred angle cells at a time: their landings (cells x apexes) stay in the CPU's cache
        chunk = max(1, PREDICTION_PIECES_AT_ONCE // _apex_count(depth))
        for first in range(0, PREDICTION_SAMPLES, chunk):
            index, j, t, solid = crossing_landings(flame_z, nodes, depth, PREDICTION_SAMPLES, step, grid.size,
                                                   (first, min(first + chunk, PREDICTION_SAMPLES)))
            flux += np.bincount(index, ((1 - t) * intensity[j] + t * intensity[j + 1]) * solid, minlength=grid.size)
        point = flux / _annulus_areas(step, grid.size)
        return (blur_matrix(grid, sigma) @ point)[:obs.radius.size]
    a = design_matrix(obs, nodes, fit_or_profile.apex_offset, fit_or_profile.source_radius, depth,
                      samples=PREDICTION_SAMPLES)
    if a is None:
        raise InputError(f"the apex lies below the floor (flame at {flame_z:.4f} m, "
                         f"apex {fit_or_profile.apex_offset:.4f} m below it)")
    return a @ intensity
