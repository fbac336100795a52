"""The cone from the photographed floors themselves: the description a prior, not the space of answers.

Two inverses of the radially symmetric light transport, each fitted to the floors of all captured heights
at once, need no list of the ways a lamp may depart from its description.

**Transport** (model "transport"): every direction theta keeps the description's crossing cone as a starting
shape (``raytrace.Prior``: flame-plane offsets x0_q(theta), skews b_p(theta), I_ray(theta)) and the photographs
move it per direction,

    x0_q'(theta) = m(theta) + alpha(theta) (x0_q(theta) - m(theta)) + d(theta) tan(theta)
    b_p'(theta)  = alpha(theta) b_p(theta)
    I(theta)     = I_ray(theta) c(theta)

with d(theta) (m: how far above the described flame plane direction theta's rays seem to come from) on
``APEX_STEP`` knots, log alpha(theta) (the apex spread) on ``SPREAD_STEP`` knots, one source blur s, and
c(theta) on the 2 degree knots of :mod:`.photo_fit` solved in closed form inside (variable projection).
The description enters only as the start (d = 0, alpha = 1, c = 1) and through the priors

    mu_d |D2 d / D_SCALE|^2 + nu |d / D_SCALE|^2 + mu_a |D2 log alpha|^2 + nu |log alpha|^2

(second differences along theta: a lamp's optics change smoothly with direction), minimised with the data
term sum_h |M_h(d, alpha, s) c - b_h|^2 by Levenberg-Marquardt (forward differences), starting from the
photograph-led warp (one d, one alpha: :func:`photo_fit.search_warp`). Past the photographed angles d and
alpha hold their last knot's value over ``TAPER`` and return to the description (c tapers to 1), so the
extrapolation is the description's.

**Quantile lines** (model "quantile"): the three heights see the same rays. The flux inside radius r on
floor h, Phi_h(r) = int_0^r 2 pi r' E_h(r') dr', is matched across heights: the radii r_h(f) holding the
same flux f lie on one line r = x0(f) + z_h tan(theta(f)) (z_h the flame's height above floor h), so a
least-squares line through them gives each flux level's direction and flame-plane offset, and
I(theta) = dPhi / dOmega. Folds of the caustics (rays of two directions crossing before a floor) break the
matched order, which the transport fit does not need; the comparison of both is in the validation report.

Units: metres, radians; I in W/sr per W of flame flux.
"""
import math

import numpy as np

from ..lamp_profiles import cone_model
from . import cone, photo_fit

APEX_STEP = math.radians(3.0)
SPREAD_STEP = math.radians(20.0)
D_SCALE = 0.01                   # m: the size of a per-direction apex move the priors measure against
APEX_SMOOTHNESS = 1e-4          # mu_d
SPREAD_SMOOTHNESS = 1e-4         # mu_a
PULL = 1e-6                      # nu: where no photograph looks, the description stands
D_RANGE = (-0.06, 0.06)          # m
LOG_SPREAD_RANGE = (math.log(0.2), math.log(4.0))
STEP = {"apex": 0.0015, "spread": 0.05, "source": 0.001}    # forward-difference steps (m, log, m)
ITERATIONS = 8
TAPER = photo_fit.TAPER
QUANTILE_LEVELS = 200
QUANTILE_COVERAGE = 0.97         # match fluxes up to this fraction of the least flux any floor holds


def _knots(top, step):
    knots = np.arange(0.0, top + step / 2, step)
    if knots[-1] < top - 1e-9:
        knots = np.r_[knots, top]
    knots[-1] = top
    return knots


class TransportModel(photo_fit.TrackModel):
    """The prior's crossing cone as fixed angle samples (``photo_fit.TrackModel``), moved per direction."""

    def __init__(self, prior, top, knots, apex_knots, spread_knots, samples=cone_model.CROSSING_SAMPLES):
        super().__init__(prior, top, knots, samples)
        step = top / samples
        theta = (np.arange(samples) + 0.5) * step
        self.apex_knots, self.spread_knots = apex_knots, spread_knots
        self.apex_basis = cone_model.interpolation_matrix(theta, apex_knots)
        self.spread_basis = cone_model.interpolation_matrix(theta, spread_knots)

    def warp(self, params):
        """A :class:`photo_fit.Warp` whose shift and spread are per-sample arrays (broadcast over quantiles)."""
        d, log_a, source = self.split(params)
        shift = (self.apex_basis @ d)[:, None, None]
        spread = np.exp(self.spread_basis @ log_a)[:, None, None]
        return photo_fit.Warp(shift, spread, float(source))

    def split(self, params):
        k = self.apex_knots.size
        return params[:k], params[k:k + self.spread_knots.size], params[-1]


def _regular_rows(model, params):
    """The priors of the module docstring as residual rows (their squares sum to the prior term)."""
    d, log_a, _ = model.split(params)
    rows = []
    for values, scale, smooth in ((d, D_SCALE, APEX_SMOOTHNESS), (log_a, 1.0, SPREAD_SMOOTHNESS)):
        if values.size > 2:
            rows.append(math.sqrt(smooth) * cone._second_difference(values.size) @ values / scale)
        rows.append(math.sqrt(PULL) * values / scale)
    return np.concatenate(rows)


def _inside(model, params):
    d, log_a, source = model.split(params)
    return (np.all((d >= D_RANGE[0]) & (d <= D_RANGE[1])) and np.all((log_a >= LOG_SPREAD_RANGE[0])
            & (log_a <= LOG_SPREAD_RANGE[1])) and photo_fit.SOURCE_RANGE[0] <= source <= photo_fit.SOURCE_RANGE[1])


def residual_vector(observations, model, params, regular):
    """(stacked residuals: data then priors, c) at ``params``; c solved (``photo_fit.solve_factor``)."""
    blocks, targets = model.system(observations, model.warp(params))
    c = photo_fit.solve_factor(blocks, targets, regular)
    data = np.concatenate([blk @ c - t for blk, t in zip(blocks, targets)])
    return np.concatenate([data, _regular_rows(model, params)]), c


def search_transport(observations, model, start):
    """Parameters (d knots, log alpha knots, s) minimising data + priors by Levenberg-Marquardt from ``start``
    (a scalar :class:`photo_fit.Warp`), and the cost there."""
    regular = photo_fit.penalty(model.knots, photo_fit.SMOOTHNESS_LADDER[2])
    p = np.r_[np.full(model.apex_knots.size, start.shift), np.full(model.spread_knots.size, math.log(start.spread)),
              start.source_radius]
    p = np.clip(p, [D_RANGE[0]] * model.apex_knots.size + [LOG_SPREAD_RANGE[0]] * model.spread_knots.size
                + [photo_fit.SOURCE_RANGE[0]], [D_RANGE[1]] * model.apex_knots.size
                + [LOG_SPREAD_RANGE[1]] * model.spread_knots.size + [photo_fit.SOURCE_RANGE[1]])
    steps = np.r_[np.full(model.apex_knots.size, STEP["apex"]), np.full(model.spread_knots.size, STEP["spread"]),
                  STEP["source"]]
    r0, _ = residual_vector(observations, model, p, regular)
    best = float(r0 @ r0)
    damping = 1e-2
    for _ in range(ITERATIONS):
        jac = np.empty((r0.size, p.size))
        for k in range(p.size):
            trial = p.copy()
            trial[k] += steps[k]
            if not _inside(model, trial):
                trial[k] -= 2 * steps[k]
            rk, _ = residual_vector(observations, model, trial, regular)
            jac[:, k] = (rk - r0) / (trial[k] - p[k])
        jtj, jtr = jac.T @ jac, jac.T @ r0
        improved = False
        for _attempt in range(4):
            dp = -np.linalg.solve(jtj + damping * np.diag(np.diag(jtj) + 1e-12), jtr)
            trial = p + dp
            if _inside(model, trial):
                rt, _ = residual_vector(observations, model, trial, regular)
                value = float(rt @ rt)
                if value < best:
                    p, r0, best, improved = trial, rt, value, True
                    damping = max(damping / 3, 1e-4)
                    break
            damping *= 10
        if not improved or float(np.max(np.abs(dp / steps))) < 0.05:
            break
    return p, best


def _tapered(values_at, knots, theta, base):
    """A knot function on ``theta``: ``values_at`` inside the knots, returning to ``base`` over ``TAPER`` past."""
    inside = np.interp(theta, knots, values_at)
    taper = np.clip((theta - knots[-1]) / TAPER, 0.0, 1.0)
    return np.where(theta > knots[-1], values_at[-1] + (base - values_at[-1]) * taper, inside)


def fit_transport(observations, prior, select=True):
    """The transport cone (module docstring) of one fixture/fill's observations: a ConeFit with model
    "transport", the photograph-led ``correction`` (c, the chosen lambda and its held-out scores) and
    ``transport`` (the knots and values of d and alpha)."""
    if not observations:
        raise cone.ConvergenceError("no observations to fit")
    top, knots, theta_max = photo_fit.fit_span(prior, observations)
    apex_knots, spread_knots = _knots(top, APEX_STEP), _knots(top, SPREAD_STEP)
    model = TransportModel(prior, top, knots, apex_knots, spread_knots)
    start, _ = photo_fit.search_warp(observations, model, photo_fit.SMOOTHNESS_LADDER[2])
    params, _ = search_transport(observations, model, start)
    blocks, targets = model.system(observations, model.warp(params))
    scores = {}
    if select and len(observations) >= 2:
        scores = photo_fit.held_out_scores(blocks, targets, knots)
        smoothness = min(scores, key=lambda lam: (scores[lam], -lam))
    else:
        smoothness = photo_fit.SMOOTHNESS_LADDER[2]
    c = photo_fit.solve_factor(blocks, targets, photo_fit.penalty(knots, smoothness))
    residuals = photo_fit.relative_residuals(observations, blocks, targets, c)
    d, log_a, source = model.split(params)
    depth_theta = np.asarray(prior.depth_theta, dtype=np.float64)
    shift = _tapered(d, apex_knots, depth_theta, 0.0)[:, None]
    spread = np.exp(_tapered(log_a, spread_knots, depth_theta, 0.0))[:, None]
    offsets = np.asarray(prior.offsets, dtype=np.float64)
    mean = offsets.mean(axis=1, keepdims=True)
    offsets = mean + spread * (offsets - mean) + shift * np.tan(depth_theta)[:, None]
    skew = spread * np.asarray(prior.skew, dtype=np.float64)
    intensity = prior.intensity * photo_fit.full_factor(prior, knots, c)
    fit = cone.ConeFit(prior.theta.copy(), intensity, 0.0, float(source), "transport", residuals, float(theta_max),
                       smoothness=smoothness, depth_theta=depth_theta.copy(), depth_knots=offsets, skew=skew,
                       correction={"theta_deg": np.degrees(knots).tolist(), "factor": c.tolist(),
                                   "smoothness": smoothness, "pull": photo_fit.PULL, "weight": photo_fit.PULL,
                                   "held_out_by_smoothness": {f"{lam:g}": v for lam, v in scores.items()}})
    fit.apex_offset = photo_fit._mean_depth(prior, offsets, intensity, theta_max)
    fit.warp = start
    fit.transport = {"apex_theta_deg": np.degrees(apex_knots).tolist(), "apex_rise_m": d.tolist(),
                     "spread_theta_deg": np.degrees(spread_knots).tolist(), "spread": np.exp(log_a).tolist(),
                     "source_radius_m": float(source)}
    fit.model_params = params
    fit.transport_model = model
    return fit


def transport_sector_uncertainty(fit, sector_observations):
    """Standard error of I(theta) from refits of c on azimuthal sectors (d, alpha, s and lambda fixed)."""
    model = fit.transport_model
    warp = model.warp(fit.model_params)
    pen = photo_fit.penalty(model.knots, fit.smoothness)
    knots = model.knots
    curves = []
    for observations in sector_observations:
        blocks, targets = model.system(observations, warp)
        curves.append(np.interp(fit.theta, knots, photo_fit.solve_factor(blocks, targets, pen)))
    if len(curves) < 2:
        return np.zeros_like(fit.intensity)
    base = fit.intensity / np.maximum(np.interp(fit.theta, knots, np.asarray(fit.correction["factor"])), 1e-12)
    sigma = base * np.std(curves, axis=0, ddof=1) / math.sqrt(len(curves))
    return np.where(fit.theta <= knots[-1], sigma, 0.0)


def _cumulative_flux(obs):
    """(ring outer radii, flux inside them) of a radial profile; unknown bins take their neighbours' E."""
    step = float(obs.radius[1] - obs.radius[0])
    e = np.asarray(obs.mean, dtype=np.float64)
    known = np.isfinite(e) & np.asarray(obs.valid, dtype=bool)
    e = np.interp(obs.radius, obs.radius[known], e[known]) if known.any() else np.zeros_like(e)
    edges = obs.radius + step / 2
    inner = np.maximum(obs.radius - step / 2, 0.0)
    return edges, np.cumsum(np.maximum(e, 0.0) * math.pi * (edges ** 2 - inner ** 2))


def quantile_lines(observations):
    """(theta, x0, flux) at ``QUANTILE_LEVELS`` matched flux levels (module docstring): direction (radians,
    made non-decreasing in flux), flame-plane offset (m) and the flux inside each level (W per W)."""
    if len(observations) < 2:
        raise cone.ConvergenceError("matched flux quantiles need at least two heights")
    cumulative = [_cumulative_flux(obs) for obs in observations]
    total = min(float(flux[-1]) for _, flux in cumulative)
    if not total > 0:
        raise cone.ConvergenceError("a floor holds no flux")
    levels = np.linspace(0.0, QUANTILE_COVERAGE * total, QUANTILE_LEVELS + 1)[1:]
    radii = np.stack([np.interp(levels, flux, edges) for edges, flux in cumulative])      # (H, L)
    z = np.array([obs.flame_z for obs in observations])
    design = np.stack([np.ones_like(z), z], axis=1)
    (x0, slope), *_ = np.linalg.lstsq(design, radii, rcond=None)
    theta = np.maximum.accumulate(np.arctan(np.maximum(slope, 0.0)))
    return theta, x0, levels


def fit_quantile(observations, prior):
    """The quantile-lines cone (module docstring): a ConeFit with model "crossing" whose apex depth
    a(theta) = -x0 / tan(theta) and I(theta) = dPhi/dOmega come from the matched flux levels, the description's
    I past the matched angles; the source blur the best of ``cone.PHYSICAL_SOURCE_GRID``."""
    if not observations:
        raise cone.ConvergenceError("no observations to fit")
    theta_l, x0_l, flux_l = quantile_lines(observations)
    theta_max = cone.theta_max_of(observations)
    top = min(float(theta_l[-1]), theta_max)
    nodes = np.arange(0.0, top + cone.NODE_STEP / 2, cone.NODE_STEP)
    keep = np.r_[True, np.diff(theta_l) > 1e-6]
    # I = dPhi/dOmega over cells centred on the nodes
    edges = np.r_[nodes[0], 0.5 * (nodes[1:] + nodes[:-1]), nodes[-1]]
    flux_edges = np.interp(edges, np.r_[0.0, theta_l[keep]], np.r_[0.0, flux_l[keep]])
    omega_edges = 2 * math.pi * (1 - np.cos(edges))
    intensity = np.diff(flux_edges) / np.maximum(np.diff(omega_edges), 1e-12)
    intensity[0] = intensity[1] if intensity.size > 1 else intensity[0]
    depth_theta = np.linspace(math.radians(3.0), max(top, math.radians(4.0)), cone.CROSSING_KNOTS)
    order = np.argsort(theta_l[keep])
    tan = np.tan(np.maximum(theta_l[keep][order], math.radians(1.0)))
    depth_knots = np.interp(depth_theta, theta_l[keep][order], -x0_l[keep][order] / tan)
    depth_knots = np.clip(depth_knots, cone.DEPTH_RANGE[0], cone.DEPTH_RANGE[1])
    best = None
    for source in cone.PHYSICAL_SOURCE_GRID:
        fit = cone.ConeFit(nodes, intensity, float(np.median(depth_knots)), float(source), "crossing", {},
                           float(top), depth_theta=depth_theta, depth_knots=depth_knots)
        residuals = {}
        for obs in observations:
            model = cone_model.predict_radial(fit, obs.radius, obs.flame_z, fit.depth())
            w = cone._weights(obs)
            residuals[obs.name] = math.sqrt(float(np.sum((w * (model - np.nan_to_num(obs.mean))) ** 2)))
        total = sum(v * v for v in residuals.values())
        if best is None or total < best[0]:
            fit.residuals = residuals
            best = (total, fit)
    fit = best[1]
    fit.quantile = True
    return fit
