"""The crossing cone as coaxial point lights that stand in for it (numpy only; it ships).

The coaxial lights (``coaxial_lights``): a Blender light has one origin, so the cone is K point
lights on the axis at offsets o_k below the flame, each with its own single-apex profile

    I_k(theta) = w_k(theta) I(theta),    w_k >= 0,    sum_k w_k(theta) = 1,

so the far field is exact (sum_k I_k = I). The offsets are the flame itself (o = 0: the apex of
the directions past the measured ones, of upward light and of walls) and the flux-weighted
quantiles (k + 1/2)/(K - 1) of the apex depth over 5-80 degrees (``depth_offsets``). The weights
w_k, linear between knots every 2 degrees to 90 (the last knot's value beyond), start as hat
weights (each apex quantile a_m(theta) split linearly between its two neighbouring offsets, which
keeps the mean apex depth of every direction) and are fitted by accelerated projected gradient
(FISTA; the simplex projection of Duchi et al. 2008 keeps them a partition of unity) to the
crossing cone's maps on a training set of surfaces, each weighted by 1/|E|^2 (relative L2): level
floors 5 cm to 4 m below the flame, planes tilted 30 and 60 degrees at 10-40 cm, walls 10 and 30 cm
from the axis (``training_surfaces``; their maps keep 90 % of the displaced flux in the margin,
``TRAINING_KEPT``, for speed; reports/validation/near_field.md gives the time), and, when the mounting height is known (``flame_z``, the
flame centre above the floor), the level floor there with weight ``MOUNTING_WEIGHT``. K is the
smallest count whose weighted mean relative L2 on that set is <= ``tolerance``, else the best up to
``max_lights``. What the construction cannot do: make a ring caustic that the crossing cone forms
within a few apex spreads of the lamp (that needs the light's angles remapped, which breaks the far
field); so on a level floor 10-20 cm below the flame it is worse than ``predict.light_profile``,
which is exact at its one height and wrong elsewhere (``reports/validation/near_field.md``).

The maps they are fitted to are the crossing cone's splat on planes (``near_field.splat.plane_map``).

Metres, radians, W/sr and W/m^2 per W of flame flux.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core import checks, planes
from ...core.errors import InputError
from ...core.planes import Plane
from ...core.profile import CausticConeProfile
from ..predict import profile_depth
from .splat import _apexes, _blur, _check_flame, _check_map, plane_map

TRAINING_KEPT = 0.9           # the training maps' margin holds this share of the displaced flux (splat's
                              # DISPLACED_FLUX: 0.99): a narrower margin; their grazing 10 % lands far
DEPTH_BAND = (math.radians(5.0), math.radians(80.0))   # where the apex depth is well posed (offsets' quantiles)


@dataclass(frozen=True)
class CoaxialLight:
    """One of the point lights a crossing cone becomes: at ``offset_m`` along the lamp axis, metres BELOW the
    flame centre (negative = above), radiating the single-apex ``profile`` (apex_offset 0; its source_radius is
    the blur it still carries, 0 when the mounting floor's blur is folded into the intensity)."""
    offset_m: float
    profile: CausticConeProfile

    def to_dict(self):
        return {"offset_m": float(self.offset_m), "profile": self.profile.to_dict()}

    @classmethod
    def from_dict(cls, data):
        missing = [k for k in ("offset_m", "profile") if k not in data]
        if missing:
            raise ValueError(f"coaxial light: missing keys {missing}")
        return cls(float(data["offset_m"]), CausticConeProfile.from_dict(data["profile"]))


def lights_plane_map(lights, flame_z, plane, extent=1.2, res=256, supersample=2):
    """Irradiance (res, res) of a set of coaxial lights (flame centre at (0, 0, flame_z)) on ``plane``: the sum of
    E = I_k(theta_k) cos(incidence) / d_k^2 from each light's own point (pixel averages of supersample^2 points),
    blurred by the lights' source radius (Gaussian sigma s/2 in the plane)."""
    extent, res, supersample = _check_map(extent, res, supersample)
    flame_z = _check_flame(flame_z)
    fine = res * supersample
    step = extent / fine
    sigma = max(light.profile.source_radius for light in lights) / 2
    pad = int(math.ceil(3 * sigma / step)) if sigma / step >= 0.3 else 0
    points = plane.grid(extent + 2 * pad * step, fine + 2 * pad)
    image = np.zeros(points.shape[:2])
    for light in lights:
        image += planes.irradiance_at(light.profile, (0.0, 0.0, flame_z - light.offset_m), points,
                                      np.array(plane.normal))
    image = _blur(image, sigma / step)[pad:pad + fine, pad:pad + fine]
    return image.reshape(res, supersample, res, supersample).mean(axis=(1, 3))


@dataclass(frozen=True)
class Surface:
    """A training or test surface: a plane and its map (extent m, res)."""
    name: str
    plane: Plane
    extent: float
    res: int


def training_surfaces(res=32):
    """Surfaces relative to a flame at the origin (module docstring): level floors, tilted planes and walls."""
    surfaces = []
    for depth in (0.05, 0.1, 0.2, 0.4, 1.0, 4.0):
        surfaces.append(Surface(f"level {depth:g} m", Plane.tilted(0.0, (0.0, 0.0, -depth)),
                                max(0.3, 2.5 * depth), res))
    for tilt in (30.0, 60.0):
        for depth in (0.1, 0.2, 0.4):
            surfaces.append(Surface(f"tilt {tilt:g} at {depth:g} m", Plane.tilted(math.radians(tilt), (0, 0, -depth)),
                                    max(0.3, 2.5 * depth), res))
    for distance in (0.1, 0.3):
        surfaces.append(Surface(f"wall {distance:g} m", Plane.tilted(-math.pi / 2, (distance, 0.0, -0.3)), 0.6, res))
    return surfaces


def _relative_l2(a, b):
    norm = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / norm) if norm > 0 else 0.0


def depth_offsets(profile, count):
    """``count`` offsets (m below the flame): the flame itself (0: the apex of the directions past the measured
    ones, upward light, walls) and the flux-weighted quantiles (k + 1/2)/(count - 1) of the apex depth over
    ``DEPTH_BAND`` (one light: the median)."""
    if count > 1:
        return np.r_[0.0, _depth_quantiles(profile, count - 1)]
    return _depth_quantiles(profile, 1)


def _depth_quantiles(profile, count):
    apexes = _apexes(profile)
    theta = np.linspace(*DEPTH_BAND, 301)
    a, _ = apexes(theta)
    weight = np.broadcast_to((profile.evaluate(theta) * np.sin(theta))[:, None], a.shape).ravel()
    order = np.argsort(a.ravel())
    cumulative = np.cumsum(weight[order])
    if not cumulative[-1] > 0:
        return np.full(count, float(np.mean(a)))
    levels = (np.arange(count) + 0.5) / count * cumulative[-1]
    return a.ravel()[order][np.minimum(np.searchsorted(cumulative, levels), order.size - 1)]


def hat_weights(offsets, depths):
    """(n, K) weights of the depths (n, M) on the sorted ``offsets`` (K,): each apex split linearly between its two
    neighbouring offsets (the end ones past the ends), averaged over the M apexes; rows sum to 1."""
    offsets = np.asarray(offsets, dtype=np.float64)
    count = offsets.size
    depths = np.asarray(depths, dtype=np.float64)
    if count == 1:
        return np.ones((depths.shape[0], 1))
    clipped = np.clip(depths, offsets[0], offsets[-1])
    j = np.clip(np.searchsorted(offsets, clipped, side="right") - 1, 0, count - 2)
    span = offsets[j + 1] - offsets[j]
    t = np.where(span > 0, (clipped - offsets[j]) / np.where(span > 0, span, 1.0), 0.0)
    weights = np.zeros((depths.shape[0], count))
    rows = np.repeat(np.arange(depths.shape[0]), depths.shape[1])
    np.add.at(weights, (rows, j.ravel()), (1 - t).ravel())
    np.add.at(weights, (rows, j.ravel() + 1), t.ravel())
    return weights / depths.shape[1]



FIT_KNOT_STEP = math.radians(2.0)      # knots of the fitted weights w_k(theta), 0..90 degrees
FIT_ITERATIONS = 3000
MOUNTING_WEIGHT = 4.0                  # the mounting floor's weight among the training surfaces


def _project_simplex(w):
    """Each row of ``w`` (J, K) projected onto the simplex {w >= 0, sum = 1} (Duchi et al. 2008)."""
    k = w.shape[1]
    u = -np.sort(-w, axis=1)
    cumulative = np.cumsum(u, axis=1) - 1.0
    index = np.arange(1, k + 1)
    rho = np.sum(u - cumulative / index > 0, axis=1)
    tau = cumulative[np.arange(w.shape[0]), rho - 1] / rho
    return np.maximum(w - tau[:, None], 0.0)


def fit_weights(profile, offsets, surfaces, targets, weights=None):
    """Weights w_k(theta) on knots every ``FIT_KNOT_STEP`` to 90 degrees ((J, K), each row on the simplex, so
    sum_k I_k = I stays exact) minimising sum_s weight_s |E_lights,s - target_s|^2 / |target_s|^2 over the
    surfaces (unblurred maps, the flame at the origin), by projected gradient from the hat weights."""
    from ..cone_model import interpolation_matrix

    offsets = np.asarray(offsets, dtype=np.float64)
    knots = np.arange(0.0, math.pi / 2 + FIT_KNOT_STEP / 2, FIT_KNOT_STEP)
    count = offsets.size
    size = knots.size * count
    normal_matrix, rhs = np.zeros((size, size)), np.zeros(size)
    weights = np.ones(len(surfaces)) if weights is None else np.asarray(weights, dtype=np.float64)
    for surface, target, weight in zip(surfaces, targets, weights):
        points = surface.plane.grid(surface.extent, surface.res).reshape(-1, 3)
        normal = np.array(surface.plane.normal)
        columns = []
        for offset in offsets:
            to_point = points - np.array([0.0, 0.0, -offset])
            distance = np.maximum(np.linalg.norm(to_point, axis=1), 1e-12)
            direction = to_point / distance[:, None]
            theta = np.arccos(np.clip(-direction[:, 2], -1.0, 1.0))
            scale = profile.evaluate(theta) * np.maximum(0.0, -(direction @ normal)) / distance ** 2
            # past 90 degrees the weights hold their last knot's value (interpolation_matrix is constant there)
            columns.append(interpolation_matrix(theta, knots) * scale[:, None])
        a = np.concatenate(columns, axis=1)          # column k * J + j
        norm = max(float(np.sum(np.asarray(target, dtype=np.float64) ** 2)), 1e-300)
        normal_matrix += weight / norm * (a.T @ a)
        rhs += weight / norm * (a.T @ np.asarray(target, dtype=np.float64).ravel())
    a_knots, _ = _apexes(profile)(knots)
    w = hat_weights(offsets, a_knots)                # (J, K)
    lipschitz = float(np.linalg.eigvalsh(normal_matrix)[-1])
    if not lipschitz > 0:
        return knots, w
    # accelerated projected gradient (FISTA, Beck & Teboulle 2009) on the convex quadratic
    previous, momentum, t = w, w, 1.0
    for _ in range(FIT_ITERATIONS):
        gradient = (normal_matrix @ momentum.T.ravel() - rhs).reshape(count, knots.size).T
        current = _project_simplex(momentum - gradient / lipschitz)
        t_next = 0.5 * (1 + math.sqrt(1 + 4 * t * t))
        momentum = current + (t - 1) / t_next * (current - previous)
        previous, t = current, t_next
    return knots, previous


def _fitted_set(profile, offsets, knots, w):
    """Coaxial lights with I_k(theta) = w_k(theta) I(theta) (w linear between ``knots``, its last value past them)."""
    from ..cone_model import interpolation_matrix

    theta = profile.theta
    per_node = interpolation_matrix(theta, knots) @ w
    lights = []
    for k, offset in enumerate(offsets):
        lights.append(CoaxialLight(float(offset), CausticConeProfile(
            theta=theta, intensity=profile.intensity * per_node[:, k], apex_offset=0.0,
            source_radius=profile.source_radius, fixture=profile.fixture, fill=profile.fill, height=None,
            provenance={"kind": "coaxial light", "offset_m": float(offset), "of": len(offsets), "fitted": True,
                        "from": {k2: v for k2, v in (profile.provenance or {}).items() if k2 != "apex_depth"}})))
    return lights


def coaxial_lights(profile, flame_z=None, tolerance=0.05, max_lights=6, surfaces=None):
    """The crossing cone as K coaxial point lights (module docstring): K from ``tolerance`` (mean relative L2
    over ``surfaces``, default ``training_surfaces()``), at most ``max_lights``; ``flame_z`` the flame centre's
    height above the floor when known (the mounting height), else None."""
    if not isinstance(profile, CausticConeProfile):
        raise InputError(f"coaxial lights: expected a CausticConeProfile, got {type(profile).__name__}")
    tolerance = checks.positive("coaxial lights: tolerance", tolerance)
    checks.count("coaxial lights: max_lights", max_lights)
    if flame_z is not None:        # the flame above the floor
        flame_z = checks.positive("coaxial lights: flame_z", flame_z)
    if profile_depth(profile) is None:
        single = CausticConeProfile.from_dict({**profile.to_dict(), "apex_offset": 0.0})
        return [CoaxialLight(float(profile.apex_offset), single)]
    surfaces = list(training_surfaces() if surfaces is None else surfaces)
    weights = [1.0] * len(surfaces)
    if flame_z is not None:
        surfaces.append(Surface("mounting floor", Plane.tilted(0.0, (0.0, 0.0, -flame_z)), max(0.3, 2.5 * flame_z),
                                surfaces[0].res if surfaces else 32))
        weights.append(MOUNTING_WEIGHT)
    sharp = CausticConeProfile.from_dict({**profile.to_dict(), "source_radius": 0.0})
    exact = [plane_map(sharp, 0.0, s.plane, s.extent, s.res, kept=TRAINING_KEPT) for s in surfaces]
    best = None
    for count in range(1, int(max_lights) + 1):
        offsets = np.unique(depth_offsets(profile, count))
        knots, w = fit_weights(profile, offsets, surfaces, exact, weights)
        lights = _fitted_set(sharp, offsets, knots, w)
        errors = [_relative_l2(lights_plane_map(lights, 0.0, s.plane, s.extent, s.res), e)
                  for s, e in zip(surfaces, exact)]
        error = float(np.average(errors, weights=weights))
        lights = [CoaxialLight(light.offset_m, CausticConeProfile.from_dict(
            {**light.profile.to_dict(), "source_radius": profile.source_radius})) for light in lights]
        if best is None or error < best[0]:
            best = (error, lights)
        if error <= tolerance:
            break
    return best[1]
