"""Fit a Caustic Cone I(theta) jointly to the floor profiles of several mounting heights.

Models of the floor irradiance at radius r on a level floor (W/m^2 per W):

* ideal cone (the paper): a point apex at the flame centre, height F above the floor,

      E(r) = I(theta) cos^3(theta) / F^2,   theta = atan(r / F);

* near-field cone: the apex sits ``a`` metres below the flame centre (H = F - a;
  a lens of water focuses the light to a region away from the flame) and the source
  has a finite size: every ray of the cone is displaced sideways by a random offset
  of the order of the source radius s, a blur of fixed width on the floor whatever
  the height (the angular blur is already part of I):

      E(r) = integral K_s(r, r') I(theta') cos^3(theta') / H^2  r' dr',
      theta' = atan(r' / H),
      K_s(r, r') = exp(-(r - r')^2 / (2 sigma^2)) i0e(r r' / sigma^2) / sigma^2,  sigma = s / 2

  (the radial form of a 2-D Gaussian of standard deviation sigma; sigma = s/2 gives a
  uniform disc of radius s the same second moment). At large heights H >> s the
  blur vanishes and a -> 0 matters less and less: the near-field model tends to the
  ideal one, and both predict the far field the same way.

For fixed (a, s) the model is linear in the node values I_j of a piecewise-linear
I(theta) on ``NODE_STEP`` steps, so I is solved by non-negative least squares with a
second-difference smoothness penalty, and (a, s) by a coarse grid then Nelder-Mead
on the remaining residual (variable projection). Each height's residual is weighted
by ring area (2 pi r dr) and divided by that height's norm, so every height counts
as its relative L2 error.

The fitted nodes cover 0..theta_max (the widest angle any photograph saw).
Beyond that the profile is extended with the apparatus' geometry
(:func:`extend_profile`): directions that leave the flame above the liquid pass
through the glass wall only (I = tau/(4 pi), tau = (1 - R)/(1 + R) the slab
transmittance at normal incidence), directions through the open top are the bare
flame (1/(4 pi)); between the last measured angle and the first geometric one,
I is interpolated linearly.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.profile import CausticConeProfile
from ..lamp_profiles.cone_model import CORRECTION_STEP, depth_function, design_matrix, interpolation_matrix

NODE_STEP = math.radians(0.5)
CROSSING_KNOTS = 6
CROSSING_ITERATIONS = 200
DEPTH_RANGE = (-0.30, 0.30)   # metres below the flame, per knot of the crossing cone
SMOOTHNESS_LADDER = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
SEARCH_SMOOTHNESS = 1e-2
DISCREPANCY_RELATIVE = 1.1
MAX_RELATIVE_RESIDUAL = 0.6
APEX_RANGE = (-0.10, 0.30)     # metres below the flame centre
PHYSICAL_SOURCE_GRID = (0.0, 0.002, 0.004, 0.006, 0.008, 0.010, 0.012, 0.016, 0.020, 0.025, 0.030)
CORRECTION_WEIGHT = 10.0
SOURCE_RANGE = (0.0, 0.04)     # metres


class ConvergenceError(InputError):
    """The profile fit found no acceptable solution."""


@dataclass
class ConeFit:
    theta: np.ndarray           # node angles, radians (0..theta_max)
    intensity: np.ndarray       # W/sr per W at the nodes
    apex_offset: float
    source_radius: float
    model: str
    residuals: dict             # observation name -> relative L2 of its radial profile
    theta_max: float
    smoothness: float = 0.0
    stat_sigma: np.ndarray = None
    depth_theta: np.ndarray = None     # crossing cone: knot angles (radians) of the apex depth a(theta)
    depth_knots: np.ndarray = None     # ... and the depths there, m below the flame ((K, Q): Q quantiles each)
    correction: dict = None            # physical fit: the photographs' factor c(theta) on the ray-optics I
    # physical fit: depth_knots are the flame-plane offsets x0_q (K, Q), apexes a_q = -x0_q / tan(theta)
    skew: np.ndarray = None            # ... and quantiles of the distance at which the lines pass the axis (K, B)

    def depth(self):
        """a(theta) as a function, or None for a single apex."""
        if self.depth_knots is None:
            return None
        if self.model in ("physical", "photo", "transport"):
            from ..lamp_profiles.raytrace import offset_depth_function

            return offset_depth_function(self.depth_theta, self.depth_knots, self.skew)
        return depth_function(self.depth_theta, self.depth_knots)

    def to_dict(self):
        return {"theta": self.theta.tolist(), "intensity": self.intensity.tolist(),
                "apex_offset": self.apex_offset, "source_radius": self.source_radius, "model": self.model,
                "residuals": self.residuals, "theta_max": self.theta_max, "smoothness": self.smoothness,
                "depth_theta": None if self.depth_theta is None else self.depth_theta.tolist(),
                "depth_knots": None if self.depth_knots is None else self.depth_knots.tolist(),
                "stat_sigma": None if self.stat_sigma is None else self.stat_sigma.tolist(),
                "correction": self.correction}


def _second_difference(n):
    d = np.zeros((n - 2, n))
    i = np.arange(n - 2)
    d[i, i], d[i, i + 1], d[i, i + 2] = 1.0, -2.0, 1.0
    return d


def _weights(obs):
    step = float(obs.radius[1] - obs.radius[0])
    area = np.sqrt(2 * math.pi * obs.radius * step)
    norm = math.sqrt(float(np.sum((area * np.nan_to_num(obs.mean)) ** 2 * obs.valid))) or 1.0
    return np.where(obs.valid, area / norm, 0.0)


def theta_max_of(observations):
    return max(math.atan2(float(obs.radius[obs.valid][-1]), obs.flame_z) for obs in observations)


def _system(observations, nodes, apex_offset, source_radius, depth=None):
    """Stacked weighted design matrix and target, or None if an apex falls below a floor."""
    blocks, targets = [], []
    for obs in observations:
        a = design_matrix(obs, nodes, apex_offset, source_radius, depth)
        if a is None:
            return None
        w = _weights(obs)
        blocks.append(a * w[:, None])
        targets.append(np.nan_to_num(obs.mean) * w)
    return blocks, targets


def _penalty(blocks, n):
    """D^T D of the second difference, scaled to the data's column norms."""
    column_scale = float(np.sqrt(np.mean(np.vstack(blocks) ** 2)))
    d = _second_difference(n) * column_scale * math.sqrt(n)
    return d.T @ d


def _nonnegative_solve(ata, atb, max_rounds=30):
    """min |A I - b|^2 + lam |D I|^2 with I >= 0, by clamping negative nodes and re-solving."""
    n = atb.size
    free = np.ones(n, dtype=bool)
    solution = np.zeros(n)
    for _ in range(max_rounds):
        sub = np.linalg.solve(ata[np.ix_(free, free)] + 1e-14 * np.trace(ata) / n * np.eye(free.sum()), atb[free])
        solution = np.zeros(n)
        solution[free] = sub
        negative = solution < 0
        if not negative.any():
            break
        free &= ~negative
    return np.maximum(solution, 0.0)


def solve_intensity(observations, nodes, apex_offset, source_radius, smoothness=None, noise_factor=2.0,
                    depth=None):
    """Node intensities I >= 0 for fixed (a, s); returns (I, weighted residual^2, per-obs rel L2, lam).

    The smoothness weight ``lam`` is chosen by the discrepancy principle on the
    ladder ``SMOOTHNESS_LADDER``: the largest one whose residual^2 stays within
    ``DISCREPANCY_RELATIVE`` times that of the least smooth solution plus
    ``noise_factor`` times the noise variance of the data (from the bins'
    standard errors). A given ``smoothness`` skips the choice.
    """
    system = _system(observations, nodes, apex_offset, source_radius, depth)
    if system is None:
        return None, math.inf, {}, None
    blocks, targets = system
    a = np.vstack(blocks)
    b = np.concatenate(targets)
    ata, atb = a.T @ a, a.T @ b
    dtd = _penalty(blocks, nodes.size)
    noise = sum(float(np.sum((_weights(obs) * np.nan_to_num(obs.sem)) ** 2)) for obs in observations)

    def attempt(lam):
        solution = _nonnegative_solve(ata + lam * dtd, atb)
        return solution, float(np.sum((a @ solution - b) ** 2))

    if smoothness is not None:
        chosen = smoothness
        solution, total = attempt(chosen)
    else:
        ladder = SMOOTHNESS_LADDER
        solution, total = attempt(ladder[0])
        floor = total
        chosen = ladder[0]
        for lam in ladder[1:]:
            candidate, cost = attempt(lam)
            if cost > DISCREPANCY_RELATIVE * floor + noise_factor * noise:
                break
            solution, total, chosen = candidate, cost, lam
    residuals = {}
    for obs, block, target in zip(observations, blocks, targets):
        residuals[obs.name] = math.sqrt(float(np.sum((block @ solution - target) ** 2)))
    return solution, total, residuals, chosen


def fit_cone(observations, model="near_field", apex_range=APEX_RANGE, source_range=SOURCE_RANGE, start_fit=None):
    """Fit I(theta), apex offset(s) and source radius to one fixture/fill's observations.

    ``model``: "ideal" (apex at the flame, no blur), "near_field" (one apex, blur) or
    "crossing" (apex depth a(theta) on ``CROSSING_KNOTS`` knots, blur), which starts
    from the near-field fit (``start_fit``, fitted here if not given).
    """
    from scipy.optimize import minimize

    if not observations:
        raise ConvergenceError("no observations to fit")
    theta_max = theta_max_of(observations)
    nodes = np.arange(0.0, theta_max + NODE_STEP, NODE_STEP)
    if model == "ideal":
        intensity, total, residuals, lam = solve_intensity(observations, nodes, 0.0, 0.0)
        best = (0.0, 0.0)
    elif model == "near_field":
        lowest = min(obs.flame_z for obs in observations)
        a_high = min(apex_range[1], lowest - 0.005)

        def cost(params):
            a, s = params
            if not (apex_range[0] <= a <= a_high and source_range[0] <= s <= source_range[1]):
                return math.inf
            return solve_intensity(observations, nodes, a, s, smoothness=SEARCH_SMOOTHNESS)[1]

        grid = [(a, s) for a in np.linspace(apex_range[0], a_high, 9) for s in (0.0, 0.006, 0.015)]
        costs = [cost(p) for p in grid]
        start = np.array(grid[int(np.argmin(costs))])
        result = minimize(cost, start, method="Nelder-Mead",
                          options={"xatol": 2e-4, "fatol": 1e-7, "maxiter": 120,
                                   "initial_simplex": [start, start + [0.02, 0], start + [0, 0.003]]})
        best = tuple(float(v) for v in (result.x if result.fun <= min(costs) else start))
        intensity, total, residuals, lam = solve_intensity(observations, nodes, *best)
    elif model == "crossing":
        if start_fit is None:
            start_fit = fit_cone(observations, "near_field", apex_range, source_range)
        knots_theta = np.linspace(0.0, nodes[-1], CROSSING_KNOTS)

        def cost(params):
            depths, s = params[:-1], params[-1]
            if not (source_range[0] <= s <= source_range[1]) or (depths < DEPTH_RANGE[0]).any() \
                    or (depths > DEPTH_RANGE[1]).any():
                return math.inf
            return solve_intensity(observations, nodes, 0.0, s, smoothness=SEARCH_SMOOTHNESS,
                                   depth=depth_function(knots_theta, depths))[1]

        start = np.r_[np.full(CROSSING_KNOTS, start_fit.apex_offset), start_fit.source_radius]
        simplex = [start] + [start + np.eye(start.size)[k] * (0.003 if k == start.size - 1 else 0.02)
                             for k in range(start.size)]
        result = minimize(cost, start, method="Nelder-Mead",
                          options={"xatol": 2e-4, "fatol": 1e-8, "maxiter": CROSSING_ITERATIONS,
                                   "initial_simplex": simplex})
        params = result.x if result.fun <= cost(start) else start
        depth = depth_function(knots_theta, params[:-1])
        intensity, total, residuals, lam = solve_intensity(observations, nodes, 0.0, params[-1], depth=depth)
        if intensity is None or not np.isfinite(total):
            raise ConvergenceError("the cone fit did not converge (no finite solution)")
        theta_measured = nodes[nodes <= theta_max]
        weights = np.interp(theta_measured, nodes, intensity) * np.sin(theta_measured)
        mean_depth = float(np.sum(weights * depth(theta_measured)) / max(np.sum(weights), 1e-300))
        fit = ConeFit(nodes, intensity, mean_depth, float(params[-1]), model, residuals, float(theta_max),
                      smoothness=lam, depth_theta=knots_theta, depth_knots=np.asarray(params[:-1], dtype=float))
        _check_residual(residuals)
        return fit
    else:
        raise ValueError(f"unknown cone model {model!r}")
    if intensity is None or not np.isfinite(total) or not np.isfinite(intensity).all():
        raise ConvergenceError("the cone fit did not converge (no finite solution)")
    _check_residual(residuals)
    return ConeFit(nodes, intensity, best[0], best[1], model, residuals, float(theta_max), smoothness=lam)


def _physical_system(observations, prior, nodes, knots, source_radius):
    """Weighted blocks M_h (per observation) of the correction c on ``knots``: model E_h = M_h c, target b_h."""
    depth = prior.depth()
    base = np.interp(nodes, prior.theta, prior.intensity)
    spread = interpolation_matrix(nodes, knots) * base[:, None]
    blocks, targets = [], []
    for obs in observations:
        a = design_matrix(obs, nodes, 0.0, source_radius, depth)
        w = _weights(obs)
        blocks.append((a * w[:, None]) @ spread)
        targets.append(np.nan_to_num(obs.mean) * w)
    return blocks, targets


def _solve_correction(blocks, targets, weight):
    """min sum_h |M_h c - b_h|^2 + weight * mean(diag M^T M) |c - 1|^2, c >= 0."""
    m = np.vstack(blocks)
    b = np.concatenate(targets)
    ata = m.T @ m
    scale = weight * float(np.mean(np.diag(ata)))
    c = np.linalg.solve(ata + scale * np.eye(ata.shape[0]), m.T @ b + scale)
    return np.maximum(c, 0.0)


def fit_physical(observations, prior, source_grid=PHYSICAL_SOURCE_GRID, correction_step=CORRECTION_STEP,
                 correction_weight=CORRECTION_WEIGHT):
    """The ray-optics crossing cone (``raytrace.Prior``: I_ray(theta), apex quantiles a_q(theta)) with the
    photographs fitting the source blur s (grid) and a smooth correction of the intensity,

        I(theta) = I_ray(theta) c(theta),  c piecewise linear on ``correction_step`` knots over the measured
        angles, min sum_h |E_h - photo_h|^2 / |photo_h|^2 + weight |c - 1|^2 (weight on the data's scale),

    c tapering to 1 over one knot step past the measured angles (there the prior alone holds)."""
    if not observations:
        raise ConvergenceError("no observations to fit")
    theta_max = theta_max_of(observations)
    top = min(theta_max + math.radians(5.0), math.radians(89.5))
    nodes = prior.theta[prior.theta <= top + 1e-12]
    knots = np.arange(0.0, nodes[-1] + correction_step / 2, correction_step)
    knots[-1] = min(knots[-1], nodes[-1])
    best = None
    for s in source_grid:
        blocks, targets = _physical_system(observations, prior, nodes, knots, s)
        c = _solve_correction(blocks, targets, correction_weight)
        total = sum(float(np.sum((blk @ c - t) ** 2)) for blk, t in zip(blocks, targets))
        if best is None or total < best[0]:
            best = (total, s, c, blocks, targets)
    total, s, c, blocks, targets = best
    residuals = {obs.name: math.sqrt(float(np.sum((blk @ c - t) ** 2)))
                 for obs, blk, t in zip(observations, blocks, targets)}
    correction = np.interp(prior.theta, knots, c)
    past = prior.theta > knots[-1]
    taper = np.clip((prior.theta - knots[-1]) / correction_step, 0.0, 1.0)
    correction = np.where(past, c[-1] + (1.0 - c[-1]) * taper, correction)
    intensity = prior.intensity * correction
    mean_depth = prior.mean_depth(intensity, high=min(theta_max, math.radians(80.0)))
    fit = ConeFit(prior.theta.copy(), intensity, mean_depth, float(s), "physical", residuals, float(theta_max),
                  depth_theta=prior.depth_theta.copy(), depth_knots=prior.offsets.copy(), skew=prior.skew.copy(),
                  correction={"theta_deg": np.degrees(knots).tolist(), "factor": c.tolist(),
                              "weight": correction_weight})
    return fit


def physical_sector_uncertainty(fit, prior, sector_observations):
    """Standard error of I(theta) from refits of the correction on azimuthal sectors (fixed s)."""
    knots = np.radians(fit.correction["theta_deg"])
    top = min(fit.theta_max + math.radians(5.0), math.radians(89.5))
    nodes = prior.theta[prior.theta <= top + 1e-12]
    curves = []
    for observations in sector_observations:
        blocks, targets = _physical_system(observations, prior, nodes, knots, fit.source_radius)
        c = _solve_correction(blocks, targets, fit.correction["weight"])
        curves.append(prior.intensity * np.interp(prior.theta, knots, c, right=1.0))
    if len(curves) < 2:
        return np.zeros_like(fit.intensity)
    sigma = np.std(curves, axis=0, ddof=1) / math.sqrt(len(curves))
    return np.where(prior.theta <= knots[-1], sigma, 0.0)


def _check_residual(residuals):
    worst = max(residuals.values())
    if worst > MAX_RELATIVE_RESIDUAL:
        name = max(residuals, key=residuals.get)
        raise ConvergenceError(f"the cone fit did not converge ({name}: relative residual {worst:.2f} "
                               f"> {MAX_RELATIVE_RESIDUAL})")


def sector_uncertainty(fit, sector_observations):
    """Standard error of the node intensities from refits on azimuthal sectors (fixed a, s).

    ``sector_observations`` is a list (one per sector) of observation lists.
    """
    solutions = []
    for observations in sector_observations:
        intensity, total, _, _ = solve_intensity(observations, fit.theta, fit.apex_offset, fit.source_radius,
                                                 smoothness=fit.smoothness, depth=fit.depth())
        if intensity is not None and np.isfinite(total):
            solutions.append(intensity)
    if len(solutions) < 2:
        return np.zeros_like(fit.intensity)
    return np.std(solutions, axis=0, ddof=1) / math.sqrt(len(solutions))


def slab_transmittance(n):
    """Unpolarised normal-incidence transmittance of a non-absorbing slab, multiple reflections: (1-R)/(1+R)."""
    r = ((n - 1) / (n + 1)) ** 2
    return (1 - r) / (1 + r)


def geometric_angles(configuration):
    """(theta_liquid, theta_open): directions beyond theta_liquid leave above the liquid (glass wall only),
    beyond theta_open through the open top (nothing), both from the flame centre, radians from down."""
    fixture = configuration.fixture
    height = configuration.height
    flame_z = configuration.flame_center[2] - height
    oil_z = configuration.oil_z - height
    below = max(flame_z - oil_z, 1e-6)
    theta_liquid = math.atan2(fixture.inner_radius(oil_z), below)
    rim = fixture.rim_z
    theta_open = math.pi - math.atan2(fixture.inner_radius(rim), max(rim - flame_z, 1e-6))
    return theta_liquid, theta_open


def extend_profile(fit, configuration, glass_ior, *, fixture, fill, height=None, provenance=None,
                   band=None, samples_beyond=180):
    """The full 0..pi CausticConeProfile: fitted nodes, then the geometric extension above."""
    theta_liquid, theta_open = geometric_angles(configuration)
    tau = slab_transmittance(glass_ior) / (4 * math.pi)
    bare = 1 / (4 * math.pi)
    start = float(fit.theta[-1]) + NODE_STEP
    first_geometric = max(theta_liquid, start + math.radians(2.0))
    # a physical fit already covers 0..pi (the ray optics beyond the measured angles): nothing to extend
    beyond = np.linspace(start, math.pi, samples_beyond) if start < math.pi else np.zeros(0)

    def geometric(theta):
        return np.where(theta >= theta_open, bare, tau)

    last = float(np.mean(fit.intensity[-8:])) if beyond.size else 0.0
    blend = np.clip((beyond - start) / max(first_geometric - start, 1e-9), 0.0, 1.0)
    values = np.where(beyond >= first_geometric, geometric(beyond), (1 - blend) * last + blend * tau)
    theta = np.r_[fit.theta, beyond]
    intensity = np.r_[fit.intensity, values]
    low = high = None
    if band is not None:
        low = np.r_[band[0], values]
        high = np.r_[band[1], values]
    provenance = dict(provenance or {})
    if fit.depth_knots is not None and fit.model in ("physical", "photo", "transport"):
        from ..lamp_profiles.raytrace import offset_depth_function

        provenance["apex_depth"] = {
            "theta_deg": np.degrees(fit.depth_theta).tolist(), "offset_m": fit.depth_knots.tolist(),
            "skew_m": fit.skew.tolist(),
            "meaning": "physical crossing cone: direction theta leaves along Q equal-flux lines that cross the "
                       "flame's plane at signed offsets offset_m (apex depth -offset/tan(theta)) and pass the axis at "
                       "the distances skew_m (equal-flux quantiles, every pair); apex_offset is "
                       "the flux-weighted mean depth over 5-80 deg"}
    elif fit.depth_knots is not None:
        provenance["apex_depth"] = {"theta_deg": np.degrees(fit.depth_theta).tolist(),
                                    "depth_m": fit.depth_knots.tolist(),
                                    "meaning": "crossing cone: direction theta radiates from the axis point "
                                               "depth(theta) below the flame; apex_offset is its flux-weighted mean"}
    provenance.setdefault("extension", {
        "measured_theta_max_deg": math.degrees(fit.theta_max),
        "theta_liquid_deg": math.degrees(theta_liquid), "theta_open_deg": math.degrees(theta_open),
        "rule": "beyond the measured angles: tau/(4 pi) through the glass wall, 1/(4 pi) through the open top"})
    return CausticConeProfile(theta=theta, intensity=intensity, apex_offset=fit.apex_offset,
                              source_radius=fit.source_radius, fixture=fixture, fill=fill, height=height,
                              provenance=provenance, intensity_low=low, intensity_high=high)
