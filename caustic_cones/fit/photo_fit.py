"""The photograph-led crossing cone: the description is the starting shape, the photographs decide.

The apparatus description gives, by 3-D ray optics of its finite flame (:mod:`.raytrace`), a crossing
cone: I_ray(theta) and, per direction, equal-flux quantiles x0_q(theta) of the offset at which the rays'
lines cross the flame's plane and b_p(theta) of their skew (``raytrace.Prior``). A real lamp departs
from its description (glass, wall, size, flame size and height, water level), so here the photographs
of all captured heights fit a warped and re-weighted version of it:

    x0_q'(theta) = m(theta) + alpha (x0_q(theta) - m(theta)) + delta tan(theta)
    b_p'(theta)  = alpha b_p(theta)
    I(theta)     = I_ray(theta) c(theta)

with m the mean of the quantiles: delta (m) raises the lamp's optics above the described flame plane
(a flame burning higher, a water level or a vessel size misjudged move every caustic like that), alpha
scales the spread of the apexes (a larger or smaller flame), and c(theta) >= 0 is a free factor on
``KNOT_STEP`` knots (piecewise linear), with a second-difference smoothness prior of weight lambda and a
weak pull to 1 (weight ``PULL``: where no photograph looks, the description stands). The floor model of
one height is linear in c for fixed (delta, alpha, s) (``cone_model.design_matrix``, s the source blur), so c is
solved in closed form (clamped to >= 0) inside a Nelder-Mead search of (delta, alpha, s) on the summed
relative residual of all heights (variable projection).

lambda is chosen on held-out height: for each lambda of ``SMOOTHNESS_LADDER`` the factor is refitted to
all heights but one and scored (relative L2 of the radial profile, ring-area weighted) on the one left
out; the lambda with the smallest mean held-out error is kept. A held-out height also chooses between
this model, the description's own (``cone.fit_physical``, c on 10 degree knots pulled to 1) and the free
crossing cone (``caustic_cones.fit.pipeline.fit_best``).

Units: metres, radians; I in W/sr per W of flame flux.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..lamp_profiles import cone_model
from ..lamp_profiles.raytrace import offset_depth_function
from . import cone

KNOT_STEP = math.radians(2.0)
SMOOTHNESS_LADDER = (1e-4, 1e-3, 1e-2, 1e-1, 1.0)
PULL = 1e-3
SHIFT_RANGE = (-0.04, 0.04)       # m
SPREAD_RANGE = (0.3, 3.0)
SOURCE_RANGE = (0.0, 0.03)        # m
TAPER = math.radians(10.0)        # past the measured angles c returns to 1 over this angle
SEARCH_ITERATIONS = 120


@dataclass
class Warp:
    """The photographs' departure from the described optics: lamp shift (m), apex spread scale, blur (m)."""
    shift: float = 0.0
    spread: float = 1.0
    source_radius: float = 0.0

    def to_dict(self):
        return {"shift_m": self.shift, "spread": self.spread, "source_radius_m": self.source_radius}

    @classmethod
    def from_dict(cls, d):
        missing = [k for k in ("shift_m", "spread", "source_radius_m") if k not in d]
        if missing:
            raise ValueError(f"warp: missing key(s) {', '.join(missing)}")
        return cls(float(d["shift_m"]), float(d["spread"]), float(d["source_radius_m"]))


def warped_tables(prior, warp):
    """(offsets (K, Q), skew (K, B)) of the prior's crossing cone under ``warp`` (``raytrace.Prior.warped``)."""
    moved = prior.warped(warp.shift, warp.spread)
    return moved.offsets, moved.skew


class TrackModel:
    """The prior's crossing cone as fixed angle samples, for fast floor profiles under any :class:`Warp`.

    ``samples`` directions evenly over 0..``top`` (each of solid angle dOmega_i), each split into the prior's
    Q offset quantiles times B skew quantiles of equal flux I_ray(theta_i) dOmega_i / (Q B). The flux of a
    sample counts in the factor's columns: c is piecewise linear in theta on ``knots``. On a floor F below
    the described flame a sample lands at

        r = sqrt((alpha b)^2 + (m + alpha (x0 - m) + (F + delta) tan(theta))^2)

    and E per radial bin = flux landing in it / its area, blurred by the source (``cone_model.blur_matrix``)."""

    def __init__(self, prior, top, knots, samples=cone_model.CROSSING_SAMPLES):
        step = top / samples
        edges = np.arange(samples + 1) * step
        theta = 0.5 * (edges[:-1] + edges[1:])
        solid = 2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
        interpolate = lambda table: np.stack([np.interp(theta, prior.depth_theta, column)
                                              for column in np.asarray(table, dtype=np.float64).T], axis=1)
        offsets, skew = interpolate(prior.offsets), interpolate(prior.skew)
        q, b = offsets.shape[1], skew.shape[1]
        self.knots = np.asarray(knots, dtype=np.float64)
        self.tan = np.tan(theta)[:, None, None]
        self.mean = offsets.mean(axis=1)[:, None, None]
        self.deviation = (offsets - offsets.mean(axis=1, keepdims=True))[:, :, None]
        self.skew = skew[:, None, :]
        flux = np.interp(theta, prior.theta, prior.intensity) * solid / (q * b)
        j = np.clip(np.searchsorted(self.knots, theta, side="right") - 1, 0, self.knots.size - 2)
        t = np.clip((theta - self.knots[j]) / (self.knots[j + 1] - self.knots[j]), 0.0, 1.0)
        shape = (samples, q, b)
        self.columns = [np.broadcast_to(jj[:, None, None], shape).ravel() for jj in (j, j + 1)]
        self.weights = [np.broadcast_to((flux * ww)[:, None, None], shape).ravel() for ww in (1 - t, t)]
        self.size = self.knots.size
        self._blur = {}

    def blur(self, radius, sigma):
        key = (radius.size, float(radius[0]), float(radius[1] - radius[0]) if radius.size > 1 else 0.0, sigma)
        if key not in self._blur:
            self._blur[key] = cone_model.blur_matrix(radius, sigma)
        return self._blur[key]

    def matrix(self, obs, warp):
        """(bins, columns) model profile of ``obs`` per unit factor column (unweighted)."""
        step = float(obs.radius[1] - obs.radius[0])
        sigma = warp.source_radius / 2
        extra = int(math.ceil(3 * sigma / step))
        radius = np.r_[obs.radius, obs.radius[-1] + step * np.arange(1, extra + 1)]
        x = self.mean + warp.spread * self.deviation + (obs.flame_z + warp.shift) * self.tan
        landing = np.hypot(x, warp.spread * self.skew).ravel()
        index = np.floor(landing / step).astype(np.int64)
        inside = index < radius.size
        flat = np.zeros(radius.size * self.size)
        for columns, weights in zip(self.columns, self.weights):
            flat += np.bincount(index[inside] * self.size + columns[inside], weights[inside], minlength=flat.size)
        annulus = math.pi * step ** 2 * ((np.arange(radius.size) + 1) ** 2 - np.arange(radius.size) ** 2)
        point = flat.reshape(radius.size, self.size) / annulus[:, None]
        return (self.blur(radius, round(sigma, 9)) @ point)[:obs.radius.size]

    def system(self, observations, warp):
        """Per observation the weighted block M_h (model E_h = M_h c) and target b_h (norm 1)."""
        blocks, targets = [], []
        for obs in observations:
            w = cone._weights(obs)
            blocks.append(self.matrix(obs, warp) * w[:, None])
            targets.append(np.nan_to_num(obs.mean) * w)
        return blocks, targets


def penalty(knots, smoothness, pull=PULL):
    """(P, pull): P = lambda D2^T D2 (second differences of c along theta) + pull I, for :func:`solve_factor`."""
    k = knots.size
    d2 = cone._second_difference(k) if k > 2 else np.zeros((0, k))
    return smoothness * d2.T @ d2 + pull * np.eye(k), pull


def solve_factor(blocks, targets, regular):
    """min sum_h |M_h c - b_h|^2 + s (lambda |D2 c|^2 + pull |c - 1|^2), c >= 0 (active set),
    s = mean diag(M^T M); ``regular`` = (P, pull) of :func:`penalty`."""
    matrix, pull = regular
    m = np.vstack(blocks)
    b = np.concatenate(targets)
    ata = m.T @ m
    n = ata.shape[0]
    scale = float(np.mean(np.diag(ata))) or 1.0
    lhs = ata + scale * matrix
    rhs = m.T @ b + scale * pull
    free = np.ones(n, dtype=bool)
    c = np.ones(n)
    for _ in range(40):
        c = np.zeros(n)
        c[free] = np.linalg.solve(lhs[np.ix_(free, free)], rhs[free])
        if not (c < 0).any():
            break
        free &= c >= 0
    return np.maximum(c, 0.0)


def relative_residuals(observations, blocks, targets, c):
    """{name: relative L2 of the radial profile (ring-area weighted)} (targets are normalised to 1)."""
    return {obs.name: math.sqrt(float(np.sum((blk @ c - t) ** 2))) for obs, blk, t in zip(observations, blocks, targets)}


def held_out_scores(blocks, targets, knots, ladder=SMOOTHNESS_LADDER):
    """{lambda: mean over heights of the relative L2 at the height left out of the factor's fit}."""
    scores = {}
    for lam in ladder:
        pen = penalty(knots, lam)
        errors = []
        for k in range(len(blocks)):
            keep = [j for j in range(len(blocks)) if j != k]
            c = solve_factor([blocks[j] for j in keep], [targets[j] for j in keep], pen)
            errors.append(math.sqrt(float(np.sum((blocks[k] @ c - targets[k]) ** 2))))
        scores[lam] = float(np.mean(errors))
    return scores


def search_warp(observations, model, smoothness, start=None):
    """(Warp, total residual^2) minimising the summed squared relative residuals, c solved inside."""
    from scipy.optimize import minimize

    pen = penalty(model.knots, smoothness)

    def cost(params):
        shift, spread, source = params
        if not (SHIFT_RANGE[0] <= shift <= SHIFT_RANGE[1] and SPREAD_RANGE[0] <= spread <= SPREAD_RANGE[1]
                and SOURCE_RANGE[0] <= source <= SOURCE_RANGE[1]):
            return math.inf
        blocks, targets = model.system(observations, Warp(shift, spread, source))
        c = solve_factor(blocks, targets, pen)
        return sum(float(np.sum((blk @ c - t) ** 2)) for blk, t in zip(blocks, targets))

    if start is None:
        grid = [(d, a, s) for d in (-0.012, 0.0, 0.012) for a in (0.7, 1.0, 1.4) for s in (0.004,)]
        costs = [cost(p) for p in grid]
        start = np.array(grid[int(np.argmin(costs))], dtype=float)
    else:
        start = np.array([start.shift, start.spread, start.source_radius], dtype=float)
    simplex = [start, start + [0.004, 0, 0], start + [0, 0.2, 0], start + [0, 0, 0.003]]
    result = minimize(cost, start, method="Nelder-Mead",
                      options={"xatol": 1e-4, "fatol": 1e-9, "maxiter": SEARCH_ITERATIONS, "initial_simplex": simplex})
    start_cost = cost(start)
    best = result.x if result.fun <= start_cost else start
    return Warp(*(float(v) for v in best)), float(min(result.fun, start_cost))


def full_factor(prior, knots, c):
    """c(theta) on the prior's cells: the knots' values, returning to 1 over ``TAPER`` past the last knot."""
    inside = np.interp(prior.theta, knots, c)
    taper = np.clip((prior.theta - knots[-1]) / TAPER, 0.0, 1.0)
    return np.where(prior.theta > knots[-1], c[-1] + (1.0 - c[-1]) * taper, inside)


def _mean_depth(prior, offsets, intensity, theta_max):
    """Flux-weighted mean apex depth -x0/tan(theta) over 5 degrees .. min(theta_max, 80 degrees)."""
    band = (prior.theta >= math.radians(5.0)) & (prior.theta <= min(theta_max, math.radians(80.0)))
    depth = offset_depth_function(prior.depth_theta, offsets)(prior.theta[band]).mean(axis=1)
    weights = intensity[band] * np.sin(prior.theta[band])
    return float(np.sum(weights * depth) / max(np.sum(weights), 1e-300))


def fit_photo(observations, prior, select=True):
    """The photograph-led crossing cone (module docstring) of one fixture/fill's observations: a ConeFit
    with model "photo", ``correction`` (knots, factor, the chosen lambda, the held-out score of every
    lambda) and ``warp``. ``select`` False skips the held-out choice (lambda = the middle of the ladder)."""
    if not observations:
        raise cone.ConvergenceError("no observations to fit")
    top, knots, theta_max = fit_span(prior, observations)
    model = TrackModel(prior, top, knots)
    warp, _ = search_warp(observations, model, SMOOTHNESS_LADDER[2])
    blocks, targets = model.system(observations, warp)
    scores = {}
    if select and len(observations) >= 2:
        scores = held_out_scores(blocks, targets, knots)
        smoothness = min(scores, key=lambda lam: (scores[lam], -lam))
    else:
        smoothness = SMOOTHNESS_LADDER[2]
    c = solve_factor(blocks, targets, penalty(knots, smoothness))
    residuals = relative_residuals(observations, blocks, targets, c)
    intensity = prior.intensity * full_factor(prior, knots, c)
    offsets, skew = warped_tables(prior, warp)
    fit = cone.ConeFit(prior.theta.copy(), intensity, 0.0, warp.source_radius, "photo", residuals, float(theta_max),
                       smoothness=smoothness, depth_theta=prior.depth_theta.copy(), depth_knots=offsets, skew=skew,
                       correction={"theta_deg": np.degrees(knots).tolist(), "factor": c.tolist(),
                                   "smoothness": smoothness, "pull": PULL, "weight": PULL,
                                   "held_out_by_smoothness": {f"{lam:g}": v for lam, v in scores.items()}})
    fit.apex_offset = _mean_depth(prior, offsets, intensity, theta_max)
    fit.warp = warp
    return fit


def fit_span(prior, observations):
    """(top, knots, theta_max): directions fitted (5 degrees past the widest photographed angle) and c's knots."""
    theta_max = cone.theta_max_of(observations)
    top = min(theta_max + math.radians(5.0), math.radians(89.5))
    knots = np.arange(0.0, top + KNOT_STEP / 2, KNOT_STEP)
    knots[-1] = min(knots[-1], top)
    return top, knots, theta_max


def description_residuals(observations, prior):
    """{name: relative L2 of the description's own ray optics (c = 1, no warp; best source blur of
    ``cone.PHYSICAL_SOURCE_GRID``) against that height's photographs}: how far photographs and description
    disagree, before any fitting."""
    top, knots, _ = fit_span(prior, observations)
    model = TrackModel(prior, top, knots)
    best = None
    for source in cone.PHYSICAL_SOURCE_GRID:
        blocks, targets = model.system(observations, Warp(0.0, 1.0, source))
        residuals = relative_residuals(observations, blocks, targets, np.ones(model.size))
        total = sum(v * v for v in residuals.values())
        if best is None or total < best[0]:
            best = (total, residuals)
    return best[1]


def sector_uncertainty(fit, prior, sector_observations):
    """Standard error of I(theta) from refits of the factor on azimuthal sectors (warp and lambda fixed)."""
    knots = np.radians(fit.correction["theta_deg"])
    model = TrackModel(prior, float(knots[-1]), knots)
    pen = penalty(knots, fit.smoothness)
    curves = []
    for observations in sector_observations:
        blocks, targets = model.system(observations, fit.warp)
        c = solve_factor(blocks, targets, pen)
        curves.append(prior.intensity * full_factor(prior, knots, c))
    if len(curves) < 2:
        return np.zeros_like(fit.intensity)
    return np.std(curves, axis=0, ddof=1) / math.sqrt(len(curves))
