"""A Caustic Cone profile as a bundle of coaxial spot lights (EEVEE has no light node trees).

Blender spot lights (Cycles and EEVEE alike) of power P watts, half-angle alpha
(``spot_size = 2 alpha``) and blend b radiate the intensity

    I(theta) = P / (4 pi) * S(theta),   S = smoothstep((cos theta - cos alpha) / ((1 - cos alpha) b))

with smoothstep(x) = 3x^2 - 2x^3 on [0, 1] (0 below, 1 above) and a hard edge for
b = 0; a point light is S = 1 everywhere. (Cycles ``kernel/light/spot.h``
``spot_light_attenuation``; EEVEE ``light_spot_attenuation``; both with unit object scale.)

The bundle is: one isotropic point light, downward spots with half-angles
t_1 < ... < t_n = 90 deg and upward spots likewise about theta' = pi - theta.
Spot k's edge is at knot t_k and its blend makes it fully on two knots
earlier, at t_{k-2} (t_{-1} = t_0 = 0):

    b_k = (cos t_{k-2} - cos t_k) / (1 - cos t_k)

so neighbouring ramps overlap and the bundle's slope in cos theta is a sum of
overlapping parabolic bumps (second-order accurate, where ramps over a single
interval would give a smoothed staircase). The spot intensities (W/sr per W of
flame flux, any sign: negative spots carve rings) are fitted by weighted least
squares; the knots are placed greedily and then refined one at a time.

Error measure: relative L2 of the irradiance on an infinite level floor (theta
< 90 deg) and ceiling (theta > 90 deg) at equal distance h from the apex. With
E = I cos^3(theta) / h^2 and dA = 2 pi h^2 tan(theta) sec^2(theta) dtheta the
h-independent weight is w(theta) = |cos theta|^3 sin theta:

    err_hemisphere = sqrt( int w (I_bundle - I)^2 dtheta / int w I^2 dtheta )

(each hemisphere's denominator is floored at 1 % of the whole sphere's, so a
lamp that sends almost nothing up needs no upward spots). ``fit_spot_bundle`` adds
spots greedily (a new hemisphere, or a knot where the error is largest) until
both hemispheres are within the tolerance or ``max_spots`` lights are used.

Influence distance (EEVEE). EEVEE fades every local light with the window
(``light_influence_attenuation``, eevee_light_lib.glsl, Frostbite's)

    w(d) = clamp(1 - (d / R)^4, 0, 1)^2

of its influence distance R, and culls it (no shading, no shadow pages) beyond R.
All lights of a bundle share R, so the bundle's sum is faded as a whole: the
irradiance the window removes from a surface at distance d is at most
I_peak P (1 - w(d/R)) / d^2, where I_peak = max |I_bundle| (W/sr per W) and P the
flame power (W). With x = d / R, (1 - w) / x^2 = 2 x^2 - x^6 (x < 1), 1 / x^2 (x >= 1),
largest at x^4 = 2/3 with value (4/3) sqrt(2/3) = 1.0887. So

    R = sqrt(1.0887 I_peak P / E_t)

is the smallest influence distance at which no lamp loses more than E_t (W/m^2)
anywhere (:func:`influence_distance`).

Shadows (EEVEE). All lights of a bundle sit at one point, so one occluder hides
all of them from a surface point; EEVEE still gives each light its own shadow
maps (cube faces: 6 for a point light, 5 for a spot wider than 90 deg, else 1),
and their update is most of EEVEE's render time with many lamps. A light that
casts no shadow shines through occluders; if the lights U do not cast shadows,
what a shadowed point wrongly receives is sum_{k in U} I_k S_k(theta), at most
sum_{k in U} |I_k|. :func:`shadowless_lights` picks the largest U (weakest lights
first) with sum_{k in U} |I_k| <= f I_peak, so that light leaking into any shadow
is at most the fraction f of the bundle's peak intensity.
"""
import math
from dataclasses import dataclass, field

import numpy as np

_GRID = 2048                    # fine theta samples per hemisphere for the fit and the error
_MIN_KNOT_GAP = math.radians(0.5)
_MIN_HALF_ANGLE = math.radians(0.5)   # Blender's smallest spot_size is 1 degree
_HEMISPHERE_FLOOR = 0.01       # floor of each hemisphere's error denominator, fraction of the whole sphere's
WINDOW_LOSS_PEAK = 4.0 / 3.0 * math.sqrt(2.0 / 3.0)   # max over x of (1 - w(x)) / x^2 for EEVEE's window


def influence_window(x):
    """EEVEE's distance window w = clamp(1 - x^4, 0, 1)^2 at x = d / R (module docstring)."""
    return np.clip(1.0 - np.asarray(x, dtype=np.float64) ** 4, 0.0, 1.0) ** 2


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def spot_attenuation(theta, half_angle, blend):
    """S(theta) of a Blender spot pointing along theta = 0 (half-angle and theta in radians)."""
    cos_theta, cos_edge = np.cos(theta), math.cos(half_angle)
    if blend <= 0:
        return (cos_theta >= cos_edge).astype(np.float64)
    return smoothstep((cos_theta - cos_edge) / ((1.0 - cos_edge) * blend))


@dataclass
class BundleLight:
    """One light of the bundle: ``kind`` 'POINT', 'DOWN' or 'UP'; intensity in W/sr per W of flame flux."""
    kind: str
    intensity: float
    half_angle: float = math.pi
    blend: float = 0.0

    def attenuation(self, theta):
        theta = np.asarray(theta, dtype=np.float64)
        if self.kind == "POINT":
            return np.ones_like(theta)
        local = theta if self.kind == "DOWN" else math.pi - theta
        return spot_attenuation(local, self.half_angle, self.blend)

    def blender_energy(self, flame_power):
        """Blender light power (W) for this light at ``flame_power`` W: P = 4 pi I."""
        return 4.0 * math.pi * self.intensity * flame_power

    def to_dict(self):
        return {"kind": self.kind, "intensity": float(self.intensity),
                "half_angle_deg": math.degrees(self.half_angle), "blend": float(self.blend)}

    @classmethod
    def from_dict(cls, data):
        try:
            kind = str(data["kind"])
            if kind not in ("POINT", "DOWN", "UP"):
                raise ValueError(f"spot bundle: kind {kind!r} is not POINT, DOWN or UP")
            return cls(kind=kind, intensity=float(data["intensity"]),
                       half_angle=math.radians(float(data.get("half_angle_deg", 180.0))),
                       blend=float(data.get("blend", 0.0)))
        except KeyError as error:
            raise ValueError(f"spot bundle: light is missing key {error.args[0]!r}") from None


@dataclass
class SpotBundle:
    lights: list
    error_down: float = 0.0
    error_up: float = 0.0
    tolerance: float = 0.0
    provenance: dict = field(default_factory=dict)

    @property
    def error(self):
        return max(self.error_down, self.error_up)

    def evaluate(self, theta):
        """Bundle intensity (W/sr per W of flame flux) at ``theta`` radians."""
        theta = np.asarray(theta, dtype=np.float64)
        total = np.zeros_like(theta)
        for light in self.lights:
            total = total + light.intensity * light.attenuation(theta)
        return total

    def to_dict(self):
        return {"lights": [light.to_dict() for light in self.lights], "error_down": self.error_down,
                "error_up": self.error_up, "tolerance": self.tolerance, "provenance": self.provenance}

    @classmethod
    def from_dict(cls, data):
        if "lights" not in data:
            raise ValueError("spot bundle: missing key 'lights'")
        return cls(lights=[BundleLight.from_dict(d) for d in data["lights"]],
                   error_down=float(data.get("error_down", 0.0)), error_up=float(data.get("error_up", 0.0)),
                   tolerance=float(data.get("tolerance", 0.0)), provenance=dict(data.get("provenance") or {}))


def _hemisphere_lights(kind, knots):
    """Spots (unit intensity) for knots 0 = t_0 < ... < t_n = pi/2 of one hemisphere."""
    lights = []
    for k in range(1, len(knots)):
        previous, edge = knots[max(k - 2, 0)], knots[k]
        blend = (math.cos(previous) - math.cos(edge)) / (1.0 - math.cos(edge))
        lights.append(BundleLight(kind, 1.0, max(edge, _MIN_HALF_ANGLE), min(max(blend, 0.0), 1.0)))
    return lights


class _Fitter:
    def __init__(self, profile):
        half = np.linspace(0.0, math.pi / 2, _GRID)
        extra = profile.theta[(profile.theta > 0) & (profile.theta < math.pi)]
        theta = np.unique(np.concatenate([half, math.pi - half, extra]))
        # trapezoid weights of the grid times w(theta) = |cos|^3 sin
        step = np.gradient(theta)
        self.theta = theta
        self.weight = np.abs(np.cos(theta)) ** 3 * np.sin(theta) * step
        self.target = profile.evaluate(theta)
        self.down = theta < math.pi / 2
        self.up = ~self.down
        energy = self.weight * self.target ** 2
        total = energy.sum()
        self.norm_down = max(energy[self.down].sum(), _HEMISPHERE_FLOOR * total, 1e-30)
        self.norm_up = max(energy[self.up].sum(), _HEMISPHERE_FLOOR * total, 1e-30)

    def fit(self, down_knots, up_knots):
        lights = [BundleLight("POINT", 1.0)]
        if down_knots is not None:
            lights += _hemisphere_lights("DOWN", down_knots)
        if up_knots is not None:
            lights += _hemisphere_lights("UP", up_knots)
        basis = np.stack([light.attenuation(self.theta) for light in lights], axis=1)
        root_w = np.sqrt(self.weight)[:, None]
        values, *_ = np.linalg.lstsq(basis * root_w, self.target * root_w[:, 0], rcond=None)
        for light, value in zip(lights, values):
            light.intensity = float(value)
        residual = basis @ values - self.target
        local = self.weight * residual ** 2
        error_down = math.sqrt(local[self.down].sum() / self.norm_down)
        error_up = math.sqrt(local[self.up].sum() / self.norm_up)
        return lights, error_down, error_up, local


def _split_candidates(knots, local, hemisphere_theta, count=3):
    """New knot sets: split the ``count`` intervals with the largest error at their error-weighted centre."""
    scores = []
    for lo, hi in zip(knots[:-1], knots[1:]):
        inside = (hemisphere_theta >= lo) & (hemisphere_theta <= hi)
        mass = local[inside].sum()
        if mass <= 0 or hi - lo < 2 * _MIN_KNOT_GAP:
            continue
        centre = float((hemisphere_theta[inside] * local[inside]).sum() / mass)
        centre = min(max(centre, lo + _MIN_KNOT_GAP), hi - _MIN_KNOT_GAP)
        scores.append((mass, centre))
    scores.sort(reverse=True)
    return [sorted(knots + [centre]) for _, centre in scores[:count]]


def _refine(fitter, state, result, passes=2):
    """Move each interior knot within its neighbours (golden-section search) while the error drops."""
    golden = (math.sqrt(5.0) - 1.0) / 2.0

    def error_of(candidate):
        fitted = fitter.fit(*candidate)
        return max(fitted[1], fitted[2]), fitted

    best_error = max(result[1], result[2])
    for _ in range(passes):
        improved = False
        for which in (0, 1):
            knots = state[which]
            if knots is None:
                continue
            for index in range(1, len(knots) - 1):
                lo, hi = knots[index - 1] + _MIN_KNOT_GAP, knots[index + 1] - _MIN_KNOT_GAP
                if hi <= lo:
                    continue

                def trial(value):
                    moved = list(state[which])
                    moved[index] = value
                    candidate = (moved, state[1]) if which == 0 else (state[0], moved)
                    return error_of(candidate) + (candidate,)

                a, b = lo, hi
                x1, x2 = b - golden * (b - a), a + golden * (b - a)
                f1, f2 = trial(x1), trial(x2)
                for _ in range(10):
                    if f1[0] < f2[0]:
                        b, x2, f2 = x2, x1, f1
                        x1 = b - golden * (b - a)
                        f1 = trial(x1)
                    else:
                        a, x1, f1 = x1, x2, f2
                        x2 = a + golden * (b - a)
                        f2 = trial(x2)
                winner = min(f1, f2, key=lambda item: item[0])
                if winner[0] < best_error * (1.0 - 1e-6):
                    best_error, result, state = winner[0], winner[1], winner[2]
                    knots = state[which]
                    improved = True
        if not improved:
            break
    return state, result


def fit_spot_bundle(profile, tolerance=0.02, max_spots=8):
    """Fewest lights (at most ``max_spots``, >= 1) whose floor/ceiling irradiance is within ``tolerance``.

    Returns a :class:`SpotBundle`; if ``max_spots`` is reached first, the best bundle
    found with that many lights (its ``error`` then exceeds ``tolerance``).
    """
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"spot bundle: tolerance {tolerance} must be > 0")
    if int(max_spots) < 1:
        raise ValueError(f"spot bundle: max_spots {max_spots} must be >= 1")
    fitter = _Fitter(profile)
    down_theta = fitter.theta[fitter.down]
    up_theta = math.pi - fitter.theta[fitter.up]
    state = (None, None)
    result = fitter.fit(*state)
    while max(result[1], result[2]) > tolerance and len(result[0]) < int(max_spots):
        lights, error_down, error_up, local = result
        candidates = []
        for which, hemisphere_local, hemisphere_theta in ((0, local[fitter.down], down_theta),
                                                          (1, local[fitter.up], up_theta)):
            knots = state[which]
            if knots is None:
                new_sets = [[0.0, math.pi / 2]]
            else:
                new_sets = _split_candidates(knots, hemisphere_local, hemisphere_theta)
            for new in new_sets:
                candidates.append((new, state[1]) if which == 0 else (state[0], new))
        if not candidates:
            break
        fitted = [fitter.fit(*candidate) for candidate in candidates]
        best = min(range(len(candidates)), key=lambda i: (max(fitted[i][1], fitted[i][2]), i))
        new_state, new_result = _refine(fitter, candidates[best], fitted[best])
        if max(new_result[1], new_result[2]) >= max(error_down, error_up):
            break
        state, result = new_state, new_result
    lights, error_down, error_up, _ = result
    return SpotBundle(lights=lights, error_down=error_down, error_up=error_up, tolerance=float(tolerance),
                      provenance={"max_spots": int(max_spots),
                                  "method": "greedy overlapping smoothstep knots, refined, weighted least squares"})


def peak_intensity(bundle):
    """max over theta of |I_bundle(theta)| (W/sr per W of flame flux), on the fit's fine grid plus the spot edges."""
    theta = np.linspace(0.0, math.pi, 2 * _GRID + 1)
    edges = [light.half_angle if light.kind == "DOWN" else math.pi - light.half_angle
             for light in bundle.lights if light.kind != "POINT"]
    theta = np.unique(np.concatenate([theta, np.clip(edges, 0.0, math.pi)]))
    return float(np.max(np.abs(bundle.evaluate(theta))))


def influence_distance(bundle, flame_power, threshold_irradiance):
    """R (m) with which EEVEE's distance window removes at most ``threshold_irradiance`` W/m^2 (module docstring).

    ``flame_power`` in W. A bundle that emits nothing gets 0.
    """
    if not (math.isfinite(flame_power) and flame_power >= 0):
        raise ValueError(f"spot bundle: flame_power {flame_power} must be >= 0")
    if not (math.isfinite(threshold_irradiance) and threshold_irradiance > 0):
        raise ValueError(f"spot bundle: threshold_irradiance {threshold_irradiance} must be > 0")
    return math.sqrt(WINDOW_LOSS_PEAK * peak_intensity(bundle) * flame_power / threshold_irradiance)


def shadowless_lights(bundle, fraction):
    """Indices of the bundle lights that may skip shadows: weakest first while sum |I_k| <= ``fraction`` I_peak."""
    if not (math.isfinite(fraction) and fraction >= 0):
        raise ValueError(f"spot bundle: shadow fraction {fraction} must be >= 0")
    budget = fraction * peak_intensity(bundle)
    chosen, spent = [], 0.0
    for index in sorted(range(len(bundle.lights)), key=lambda i: (abs(bundle.lights[i].intensity), i)):
        spent += abs(bundle.lights[index].intensity)
        if spent > budget:
            break
        chosen.append(index)
    return sorted(chosen)
