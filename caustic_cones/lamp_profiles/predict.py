"""Predict the Caustic Cone of any fixture at any fill and height from the fitted cones (numpy only; it ships).

Height is geometry: the fitted near-field cone (I(theta), apex offset a below the
flame, source radius s) is placed with its apex at H = F - a, F the flame centre of
the requested configuration (``core.apparatus``: the flame rides on the liquid, so F
moves with fill and height); ``evaluate.model_maps`` draws the floor it lights.

Fill (default, "physical"): when a captured neighbour is a physical fit (their
provenance holds ``ray_optics``, :func:`caustic_cones.fit.cone.fit_physical`), the profile at the
requested fill is the 3-D ray optics of the apparatus at that fill (:mod:`.raytrace`:
the water level is geometry, so the ray optics places the caustic; for the shipped fixtures
interpolated in the priors traced at fit time on a grid of fills, :mod:`.fill_grid`), I_ray(theta) and
its apex spread, times the photographs' correction c(theta) of the two neighbours
blended linearly in fill (held at the nearer one past the captured fills; a neighbour
that fell back to the free crossing cone has no correction, the other's is used);
the source radius is blended linearly.

Otherwise the captured fills (0, 0.5, 0.9) are interpolated by *displacement
(quantile) interpolation* of the angular flux distribution, which moves a caustic
instead of cross-fading it into two rings (what a linear blend of I does). With
p(theta) = 2 pi I(theta) sin(theta) / Phi, its CDF C and quantile function Q = C^-1,

    Q_w(u) = (1 - w) Q_0(u) + w Q_1(u),     Phi_w = (1 - w) Phi_0 + w Phi_1,

between the two nearest captured fills (w in [0, 1]), and linear extrapolation
of the same (w > 1, with Q kept monotone and in [0, pi]) past the last one. I_w
per output cell [t0, t1] is Phi_w (C_w(t1) - C_w(t0)) / (2 pi (cos t0 - cos t1)).
Guided (an option; the default is plain displacement, which did better on the
fill leave-one-out of reports/validation): the ray optics of the apparatus (:mod:`.rayoptics`, a point
flame traced through the fixture's glass and liquids) says how the angular
distribution moves between fills; each captured neighbour is first displaced by
that model's change of quantiles (and its flux scaled by the model's flux ratio),
then the two are blended as above. Past the last captured fill this is an
extrapolation along the physics, not along a straight line.

The apex offset and source radius (and a crossing cone's apex depth a(theta),
on common knots) are interpolated linearly in fill.

Crossing cones (a profile whose provenance holds ``apex_depth``, a(theta)) are
evaluated on level floors by their radial model (flux binning of the rays
r = |F - a(theta)| tan(theta), see ``cone_model.design_matrix``) and on any other plane
by their rays splatted from their own apexes (:mod:`.near_field`); ``apex_offset`` holds
the flux-weighted mean depth.

``extrapolated`` is true when fill or height lies outside the captured range, or
the floor is tilted (no capture saw a tilted floor).
"""
import glob
import math
import os

import numpy as np

from ..core import checks
from ..core.apparatus import load_apparatus
from ..core.errors import InputError
from ..core.profile import CausticConeProfile
from ..data import APPARATUS, PROFILES
from .cone_model import CORRECTION_STEP, depth_function, predict_radial

OUTPUT_STEP = math.radians(0.25)
QUANTILES = 4001
MIN_APEX_HEIGHT = 0.002
RAY_COUNT = 4000
PREDICT_RAYS = 200000
INTERPOLATIONS = ("physical", "guided", "displacement", "linear")
DEFAULT_INTERPOLATION = "physical"   # falls back to "displacement" for profiles without ray optics
# A fill this close to a captured one is that fill: Blender keeps a lamp's fill as a 32-bit float (0.9 comes back
# as 0.89999998), which would otherwise take the interpolation path a hair's breadth from the fitted profile.
FILL_MATCH = 1e-6


def captured_fill(fills, fill):
    """The captured fill of ``fills`` that ``fill`` is (within FILL_MATCH), or None."""
    for captured in fills:
        if abs(captured - fill) < FILL_MATCH:
            return captured
    return None


def cdf(profile, theta):
    """Normalised cumulative flux C(theta) of a profile at angles ``theta`` (exact for piecewise-linear I)."""
    fine = np.union1d(profile.theta, theta)
    partial = CausticConeProfile(theta=fine, intensity=profile.evaluate(fine))
    t0, t1 = fine[:-1], fine[1:]
    i0, i1 = partial.intensity[:-1], partial.intensity[1:]
    slope = (i1 - i0) / (t1 - t0)
    piece = i0 * (np.cos(t0) - np.cos(t1)) + slope * (-(t1 - t0) * np.cos(t1) + np.sin(t1) - np.sin(t0))
    cumulative = np.r_[0.0, np.cumsum(2 * math.pi * piece)]
    total = cumulative[-1]
    if total <= 0:
        raise InputError("profile has no flux to interpolate")
    return np.interp(theta, fine, cumulative / total), total


def quantile_function(profile, u):
    grid = np.linspace(0.0, math.pi, 7201)
    c, total = cdf(profile, grid)
    # strictly increasing for inversion: drop flat stretches (no flux there)
    keep = np.r_[True, np.diff(c) > 1e-15]
    return np.interp(u, c[keep], grid[keep]), total


def _profile_from_quantiles(u, q, flux, **fields):
    q = np.clip(np.maximum.accumulate(q), 0.0, math.pi)
    edges = np.arange(0.0, math.pi + OUTPUT_STEP / 2, OUTPUT_STEP)
    keep = np.r_[True, np.diff(q) > 1e-12]
    c = np.interp(edges, q[keep], u[keep])
    solid = 2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    cell = flux * np.diff(c) / solid
    centres = 0.5 * (edges[:-1] + edges[1:])
    theta = np.r_[0.0, centres, math.pi]
    intensity = np.r_[cell[0], cell, cell[-1]]
    return CausticConeProfile(theta=theta, intensity=np.maximum(intensity, 0.0), **fields)


def displacement_interpolate(profile_a, profile_b, w, guide=None, **fields):
    """Profile at weight w (0 -> a, 1 -> b, > 1 extrapolates) by quantile interpolation.

    ``guide`` = (target, at_a, at_b), each (quantile function on ``QUANTILES`` levels,
    flux) of the ray-optics model at the requested fill and at the two captured
    ones: each captured profile is then first displaced by the model's change,
    Q_x + (Q_target - Q_model,x), and its flux scaled by Phi_target / Phi_model,x.
    """
    u = np.linspace(0.0, 1.0, QUANTILES)
    qa, flux_a = quantile_function(profile_a, u)
    qb, flux_b = quantile_function(profile_b, u)
    if guide is not None:
        (q_target, phi_target), (q_model_a, phi_a), (q_model_b, phi_b) = guide
        qa, flux_a = qa + (q_target - q_model_a), flux_a * phi_target / phi_a
        qb, flux_b = qb + (q_target - q_model_b), flux_b * phi_target / phi_b
    q = (1 - w) * qa + w * qb
    flux = float(np.clip((1 - w) * flux_a + w * flux_b, 0.0, 1.0))
    return _profile_from_quantiles(u, q, flux, **fields)


def linear_blend(profile_a, profile_b, w, **fields):
    """The naive alternative (for comparison): I_w = (1 - w) I_a + w I_b on a common grid."""
    theta = np.union1d(profile_a.theta, profile_b.theta)
    intensity = np.maximum((1 - w) * profile_a.evaluate(theta) + w * profile_b.evaluate(theta), 0.0)
    return CausticConeProfile(theta=theta, intensity=intensity, **fields)


# Apex depths and skews and the warp's shift, metres: a lamp is decimetres, so a metre is no fit.
MAX_APEX_M = 1.0
# The offsets x0 = a tan(theta) at which the directions' lines pass the flame's level: at the 90 degree knot
# tan is 1.6e16, so a centimetre's apex depth is an offset of ~1e14 (the fits hold up to 7e12); 1e15 keeps
# every real one while 1e300 (a map of zeros) is refused.
MAX_OFFSET_M = 1e15
SPREAD_RANGE = (0.1, 10.0)      # the warp's spread of the apexes about their mean: a fit finds ~1
MAX_CORRECTION = 1e3            # the photographs' correction factor of the ray optics: a fit finds ~0.5-2


def _knots(name, value, where):
    """Knot angles in degrees: increasing, within [0, 180]."""
    knots = checks.array(name, value, where, high=180.0)
    if knots.ndim != 1 or knots.size < 2 or (np.diff(knots) <= 0).any() or knots.min() < 0:
        checks.fail(name, "2 or more increasing angles in [0, 180] degrees", value, where)
    return knots


def _table(name, value, rows, where, low=-MAX_APEX_M, high=MAX_APEX_M):
    """Numbers in [low, high], one row per knot (a column or a table)."""
    table = checks.array(name, value, where)
    if table.ndim not in (1, 2) or table.shape[0] != rows or 0 in table.shape:
        checks.fail(name, f"one value (or row) per knot ({rows} knots)", f"shape {list(table.shape)}", where)
    if table.min() < low or table.max() > high:
        bad = table.min() if table.min() < low else table.max()
        checks.fail(name, f"numbers in [{low:g}, {high:g}]", float(bad), where)
    return table


def _object(name, value, where):
    if not isinstance(value, dict):
        checks.fail(name, "an object", value, where)
    return value


def check_fit(profile, where):
    """InputError naming ``where`` (the file) and the key unless every number of a fitted profile's provenance
    that prediction reads is usable: heights_m, apex_depth (theta_deg with offset_m and skew_m, or depth_m) and
    ray_optics (correction's theta_deg and factor >= 0, warp's shift_m and spread)."""
    p = profile.provenance
    heights = p.get("heights_m", [])
    if not isinstance(heights, list):
        checks.fail("provenance.heights_m", "a list of heights in metres", heights, where)
    for i, height in enumerate(heights):
        checks.height(f"provenance.heights_m[{i}]", height, where)
    if p.get("apex_depth") is not None:
        knots = _object("provenance.apex_depth", p["apex_depth"], where)
        theta = _knots("provenance.apex_depth.theta_deg", knots.get("theta_deg"), where)
        if "offset_m" not in knots and "depth_m" not in knots:
            raise InputError(f"{where}: provenance.apex_depth needs offset_m or depth_m")
        for key, bound in (("offset_m", MAX_OFFSET_M), ("skew_m", MAX_APEX_M), ("depth_m", MAX_APEX_M)):
            if key in knots:
                _table(f"provenance.apex_depth.{key}", knots[key], theta.size, where, -bound, bound)
    if "ray_optics" in p:
        ray = _object("provenance.ray_optics", p["ray_optics"], where)
        correction = _object("provenance.ray_optics.correction", ray.get("correction"), where)
        theta = _knots("provenance.ray_optics.correction.theta_deg", correction.get("theta_deg"), where)
        factor = _table("provenance.ray_optics.correction.factor", correction.get("factor"), theta.size, where,
                        0.0, MAX_CORRECTION)
        if factor.ndim != 1:
            checks.fail("provenance.ray_optics.correction.factor", "one number per knot", correction["factor"], where)
        warp = _object("provenance.ray_optics.warp", ray.get("warp") or {}, where)
        checks.in_range("provenance.ray_optics.warp.shift_m", warp.get("shift_m", 0.0), -MAX_APEX_M, MAX_APEX_M,
                        where, unit=" m")
        checks.in_range("provenance.ray_optics.warp.spread", warp.get("spread", 1.0), *SPREAD_RANGE, where)


class ProfileSet:
    """The fitted profiles of every fixture and captured fill, and predictions from them."""

    def __init__(self, profiles, apparatus=None, prior_cache=None, fill_grid=True):
        self.apparatus = apparatus or load_apparatus(APPARATUS)
        self.profiles = {}
        self._ray_cache = {}
        self.prior_cache = prior_cache      # folder of traced priors (raytrace.prior's cache), or None
        # True: the shipped fill grid where it applies (fill_grid.grid_for); False: trace every uncaptured fill;
        # a fill_grid.FillGrid: that grid for the fixtures it holds
        self.fill_grid = fill_grid
        for profile in profiles:
            if profile.fill is None:
                raise InputError(f"profile of {profile.fixture!r} has no fill")
            self.profiles.setdefault(profile.fixture, {})[float(profile.fill)] = profile

    @classmethod
    def load(cls, folder=None, apparatus=None, fill_grid=True):
        """Fitted profiles from ``folder`` (a folder, or a list tried in order; default the add-on's built-ins);
        ``fill_grid`` as in the constructor."""
        folders = [folder] if isinstance(folder, (str, os.PathLike)) else list(folder or [PROFILES])
        for candidate in folders:
            paths = sorted(glob.glob(os.path.join(candidate, "*.json")))
            profiles = []
            claimed = {}
            for path in paths:
                # any file that is not a valid profile is an error naming it, not a fit to skip
                profile = CausticConeProfile.load_json(path)
                if profile.provenance.get("kind") == "fitted":
                    if profile.fill is None:
                        raise InputError(f"{path}: fitted profile has no fill")
                    check_fit(profile, path)
                    key = (profile.fixture, float(profile.fill))
                    if key in claimed:
                        raise InputError(f"{path} and {claimed[key]} are both fits of {profile.fixture!r} at fill "
                                         f"{profile.fill:g}; keep one of them")
                    claimed[key] = path
                    profiles.append(profile)
            if profiles:
                return cls(profiles, apparatus, fill_grid=fill_grid)
        raise InputError(f"no fitted profiles found in {' or '.join(folders)} (run `python -m caustic_cones fit`)")

    def captured_heights(self, fixture):
        heights = []
        for profile in self.profiles.get(fixture, {}).values():
            heights += profile.provenance.get("heights_m", [])
        return (min(heights), max(heights)) if heights else (0.0, 0.0)

    def profile(self, fixture, fill, interpolation=DEFAULT_INTERPOLATION):
        """(profile at ``fill``, extrapolated?) for a fixture."""
        if fixture not in self.profiles:
            raise InputError(f"no fitted profile for fixture {fixture!r} (have {', '.join(sorted(self.profiles))})")
        by_fill = self.profiles[fixture]
        fills = sorted(by_fill)
        fill = checks.finite("fill", fill)     # NaN passes every comparison below and indexes past the fills
        outside = not (fills[0] - FILL_MATCH <= fill <= fills[-1] + FILL_MATCH)
        captured = captured_fill(fills, fill)
        if captured is not None:
            return by_fill[captured], False
        if len(fills) == 1:
            return by_fill[fills[0]], True
        if fill < fills[0]:
            lo, hi = fills[0], fills[1]
        elif fill > fills[-1]:
            lo, hi = fills[-2], fills[-1]
        else:
            hi_index = int(np.searchsorted(fills, fill))
            lo, hi = fills[hi_index - 1], fills[hi_index]
        w = (fill - lo) / (hi - lo)
        a, b = by_fill[lo], by_fill[hi]
        fields = dict(apex_offset=(1 - w) * a.apex_offset + w * b.apex_offset,
                      source_radius=max(0.0, (1 - w) * a.source_radius + w * b.source_radius),
                      fixture=fixture, fill=fill,
                      provenance={"kind": "interpolated", "method": interpolation, "from_fills": [lo, hi],
                                  "weight": w})
        depth_a, depth_b = profile_depth(a), profile_depth(b)
        knots_a, knots_b = (p.provenance.get("apex_depth") or {} for p in (a, b))
        if "offset_m" in knots_a and "offset_m" in knots_b and knots_a["theta_deg"] == knots_b["theta_deg"] \
                and np.shape(knots_a["offset_m"]) == np.shape(knots_b["offset_m"]):
            fields["provenance"]["apex_depth"] = {
                "theta_deg": knots_a["theta_deg"],
                "offset_m": ((1 - w) * np.asarray(knots_a["offset_m"]) + w * np.asarray(knots_b["offset_m"])).tolist()}
            if "skew_m" in knots_a and "skew_m" in knots_b:
                fields["provenance"]["apex_depth"]["skew_m"] = (
                    (1 - w) * np.asarray(knots_a["skew_m"]) + w * np.asarray(knots_b["skew_m"])).tolist()
        elif depth_a is not None and depth_b is not None:
            # (not from 0: an apex from a flame-plane offset, -x0/tan(theta), is ill-posed on the axis)
            knots = np.linspace(math.radians(0.5), math.radians(90.0), 10)
            da, db = (d(knots) for d in (depth_a, depth_b))
            da, db = (np.asarray(x[0] if isinstance(x, tuple) else x) for x in (da, db))
            if da.ndim != db.ndim:
                da, db = (x if x.ndim == 2 else x[:, None] for x in (da, db))
            fields["provenance"]["apex_depth"] = {"theta_deg": np.degrees(knots).tolist(),
                                                  "depth_m": ((1 - w) * da + w * db).tolist()}
        if interpolation == "physical" and any("ray_optics" in p.provenance for p in (a, b)):
            return self.physical_profile(fixture, fill, a, b, w, fields), outside
        if interpolation == "physical":
            interpolation = "displacement"
            fields["provenance"]["method"] = interpolation
        if interpolation == "guided":
            guide = (self.ray_model(fixture, fill), self.ray_model(fixture, lo), self.ray_model(fixture, hi))
            return displacement_interpolate(a, b, w, guide=guide, **fields), outside
        blend = displacement_interpolate if interpolation == "displacement" else linear_blend
        return blend(a, b, w, **fields), outside

    def ray_prior(self, fixture, fill):
        """The ray-optics prior at a fill (cached): interpolated in the shipped fill grid (:mod:`.fill_grid`, traced
        at fit time) when this apparatus describes the fixture as the shipped one does, else traced now
        (:func:`raytrace.prior`, ``PREDICT_RAYS`` rays)."""
        key = ("prior", fixture, round(float(fill), 6))
        if key not in self._ray_cache:
            from . import fill_grid, raytrace

            grid = self.fill_grid
            if grid is True:
                grid = fill_grid.grid_for(self.apparatus, fixture)
            if isinstance(grid, fill_grid.FillGrid) and fixture in grid.fixtures:
                self._ray_cache[key] = grid.prior(fixture, fill)
            else:
                self._ray_cache[key] = raytrace.prior(self.apparatus.configuration(fixture, fill, 0.0), PREDICT_RAYS,
                                                      cache=self.prior_cache)
        return self._ray_cache[key]

    def use_prior(self, fixture, fill, prior):
        """Predict ``fixture`` at ``fill`` from this ray-optics prior (a :class:`raytrace.Prior`) from now on."""
        self._ray_cache[("prior", fixture, round(float(fill), 6))] = prior

    def physical_profile(self, fixture, fill, a, b, w, fields):
        """Ray optics at the requested fill (the water level is geometry: it places the caustic), times the
        photographs' correction c(theta) of the two captured neighbours blended with weight w (clamped to
        [0, 1] past the captured fills; only the one that has it if the other fell back to the free crossing
        cone), its apexes moved by the neighbours' warp (``fit.photo_fit``: shift and spread, blended alike; a
        neighbour fitted without one has none, shift 0 and spread 1); the source radius is blended as ``fields``
        says."""
        prior = self.ray_prior(fixture, fill)
        factors, sources, warps = [], [], []
        for neighbour in (a, b):
            if "ray_optics" not in neighbour.provenance:
                continue      # a neighbour that fell back to the free fit has no correction of the ray optics
            sources.append(float(neighbour.fill))
            warp = neighbour.provenance["ray_optics"].get("warp") or {}
            warps.append((float(warp.get("shift_m", 0.0)), float(warp.get("spread", 1.0))))
            c = neighbour.provenance["ray_optics"]["correction"]
            knots = np.radians(c["theta_deg"])
            past = np.clip((prior.theta - knots[-1]) / CORRECTION_STEP, 0.0, 1.0)
            inside = np.interp(prior.theta, knots, c["factor"])
            factors.append(np.where(prior.theta > knots[-1], c["factor"][-1] + (1 - c["factor"][-1]) * past, inside))
        # the correction is a calibration of the neighbours, not a trend: it is blended, never extrapolated
        blend = min(max(w, 0.0), 1.0)
        if len(factors) == 2:
            factor = np.maximum((1 - blend) * factors[0] + blend * factors[1], 0.0)
            shift, spread = ((1 - blend) * w0 + blend * w1 for w0, w1 in zip(*warps))
        else:
            factor = np.maximum(factors[0], 0.0)
            shift, spread = warps[0]
        if (shift, spread) != (0.0, 1.0):
            prior = prior.warped(shift, spread)
        fields = dict(fields)
        provenance = dict(fields.pop("provenance"))
        fields["apex_offset"] = prior.mean_depth(prior.intensity * factor)
        provenance["apex_depth"] = {"theta_deg": np.degrees(prior.depth_theta).tolist(),
                                    "offset_m": prior.offsets.tolist(), "skew_m": prior.skew.tolist()}
        provenance["ray_optics"] = {"rays": prior.rays, "correction_blend_weight": blend, "corrections_from_fills": sources,
                                    "warp": {"shift_m": shift, "spread": spread,
                                             "source_radius_m": fields["source_radius"]},
                                    "meaning": "I = I_ray(theta at this fill) * blended c(theta) of the neighbours; "
                                               "apexes moved by their blended warp"}
        return CausticConeProfile(theta=prior.theta.copy(), intensity=prior.intensity * factor,
                                  provenance=provenance, **fields)

    def ray_model(self, fixture, fill):
        """(quantile function, flux) of the meridional ray-optics model at a fill (cached)."""
        key = (fixture, round(float(fill), 6))
        if key not in self._ray_cache:
            from . import rayoptics

            theta, weight, _ = rayoptics.trace(self.apparatus.configuration(fixture, fill, 0.0), RAY_COUNT)
            self._ray_cache[key] = rayoptics.quantiles(theta, weight, np.linspace(0.0, 1.0, QUANTILES))
        return self._ray_cache[key]

    def apex_height(self, profile, fixture, fill, height):
        flame_z = self.apparatus.configuration(fixture, fill, height).flame_center[2]
        return max(flame_z - profile.apex_offset, MIN_APEX_HEIGHT), flame_z


# The effective light profile holds E(r) at these angles from the flame and the fitted
# profile beyond 80 deg, where every apex a(theta) is seen from the floor at nearly the same
# angle (r > 5.7 h), so the single-apex profile is already right there.
LIGHT_PROFILE_ANGLES_DEG = np.arange(0.0, 80.01, 0.25)


def light_profile(profile, flame_z, origin_offset=0.0, min_step=0.0):
    """The single-apex profile at the flame that reproduces the crossing cone on a level floor.

    A Blender light has one apex, but the crossing cone sends each direction from its own
    apex a(theta) (plus the source blur). At a known mounting height the level-floor
    irradiance E(r) of the crossing cone (``crossing_map``'s radial model) is reproduced
    exactly by a point light at the flame centre with

        I_eff(theta) = E(h tan theta) * h^2 / cos^3(theta),    h = flame_z,

    which is the Caustic Cone of the paper: one profile per fixture, fill and height.
    Directions past 80 degrees (far floor, walls, ceiling) keep the fitted I(theta). Returns the
    profile itself when it has no apex depth (a single-apex fit is already of this form).

    ``origin_offset`` o puts the point light o m below the flame instead (h = flame_z - o is then its
    height above the floor; the near-surfaces table of :mod:`.light_table` places the light at a
    profile's apex). ``min_step`` (m) is a floor under the radial model's bin width, h x 0.05 degrees:
    a floor millimetres below the light would otherwise take thousands of bins across the source blur.
    """
    depth = profile_depth(profile)
    height = flame_z - origin_offset
    if depth is None or not height > 0:
        return profile
    theta = np.radians(LIGHT_PROFILE_ANGLES_DEG)
    radius = height * np.tan(theta)
    # The radial model takes evenly spaced annulus centres (as crossing_map gives it): evaluate
    # on such a grid, fine enough for the sharpest ring, then read it at r = h tan(theta).
    step = max(height * math.radians(0.05), min_step)
    grid = (np.arange(int(math.ceil(radius[-1] / step)) + 1) + 0.5) * step
    floor = np.interp(radius, grid, np.maximum(predict_radial(profile, grid, flame_z, depth), 0.0), right=0.0)
    near = floor * height ** 2 / np.cos(theta) ** 3
    beyond = profile.theta[profile.theta > theta[-1] + 1e-9]
    return CausticConeProfile(
        theta=np.r_[theta, beyond], intensity=np.r_[near, profile.evaluate(beyond)],
        apex_offset=0.0, source_radius=0.0, fixture=profile.fixture, fill=profile.fill, height=None,
        provenance={"kind": "light profile at a height", "flame_z_m": float(flame_z),
                    **({"origin_offset_m": float(origin_offset)} if origin_offset else {}),
                    "from": {k: v for k, v in (profile.provenance or {}).items() if k != "apex_depth"}})


def profile_depth(profile):
    """The crossing cone's apex depth a(theta) of a profile (from its provenance), or None."""
    knots = (profile.provenance or {}).get("apex_depth")
    if not knots:
        return None
    theta_knots = np.radians(knots["theta_deg"])
    if "offset_m" in knots:
        from .raytrace import offset_depth_function

        inside = offset_depth_function(theta_knots, knots["offset_m"], knots.get("skew_m"))
    else:
        inside = depth_function(theta_knots, knots["depth_m"])
    last = float(theta_knots[-1])
    # past the measured angles the light leaves the flame straight through the glass wall
    # (fit.cone.extend_profile): its apex is the flame itself, depth 0
    def depth(theta):
        values = inside(theta)
        measured = np.asarray(theta) <= last + 1e-9
        if isinstance(values, tuple):
            return tuple(np.where(measured[..., None], v, 0.0) for v in values)
        return np.where(measured[..., None] if values.ndim > measured.ndim else measured, values, 0.0)

    return depth
