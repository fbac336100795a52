"""The tables a Caustic Cone light looks its intensity up in: I(theta) and, near surfaces, I(theta, d) (numpy only; it ships).

**The far-field table** (``table``): the profile on 257 uniform nodes theta_k = k pi / 256 (Cycles bakes a
Float Curve into RAMP_TABLE_SIZE + 1 = 257 values and interpolates them linearly), each node the
solid-angle-weighted mean of I over its cell (the angles nearer to it than to its neighbours),

    I_k = int_cell I(theta) sin(theta) dtheta / int_cell sin(theta) dtheta        [W/sr per W of flame],

so a fold caustic narrower than a step keeps its flux (point samples would drop or multiply it).

**The near-surfaces table** (``near_table``): one light, one origin, an intensity that depends on the distance
d (m) from the light to the lit point as well as on the polar angle theta from the light's -Z axis. The
crossing cone sends each direction from its own apexes a(theta) on the axis (``cone_model``), so no single
I(theta) is right at every distance: ``predict.light_profile`` is exact on the one level floor it is made for
and wrong on others near the lamp. A point X seen from the light origin at (theta, d) lies on the level floor
h = d cos(theta) below the origin at the radius r = d sin(theta); the table makes that floor exact at X:

    I(theta, d) = E_level(r = d sin theta, h = d cos theta) * d^2 / cos(theta)          [W/sr per W]

(a point light gives a level floor E = I cos(theta) / d^2), E_level (W/m^2 per W) the crossing cone's
level-floor model with the source blur (``cone_model.predict_radial``), the one ``predict.light_profile`` uses.
So every level floor below the lamp, at every height, is exact (to interpolation), and at the mounting height
the light equals today's light (``light_profile`` at that height). It is computed as rows of
``light_profile(profile, h + o, origin_offset=o)`` (o: the light origin below the flame) on a log grid of
heights h (``HEIGHT_STEP_RATIO`` nodes per row step of ln d: 8.1 % apart at 96 rows), cell means as above, read
at h = d cos(theta) (linear in ln h), then per column at the rows' distances. The radial model's bins are at
least sigma / 8 wide (sigma = s / 2, the source blur, which smooths anything finer): a floor millimetres below
the light would otherwise take thousands of bins across the blur. Interpolation error of a level floor against
``light_profile`` at that height (round, fill 0.9; I(theta) to 75 degrees, relative L2): 0.7 % at a flame
0.22 m above the floor, 0.3 % at 0.42 m, below 0.1 % from 1 m; but 3.7 % at 0.17 m and 6.5 % at 0.12 m, where
the floor is within a few apex depths of the flame and the caustic moves fast with h (the vessel a few cm
above the surface). The table does not depend on the mounting height (the lamp may be moved) and takes tens of seconds for a fitted profile (~90 heights; its time is in reports/validation/near_field.md), so the extension
caches it per profile and keeps it in the file.

The blend to the far field near the horizon. As theta -> 90 degrees, h = d cos theta -> 0: the level floor
through X passes through the lamp itself, where E_level is the light of apexes below that floor, meaningless
for a surface, and d^2 / cos(theta) amplifies it without bound. ``light_profile``'s own blend is kept (so that
the mounting height is today's light): a step from the level-floor rows to the fitted I(theta) at 80 degrees,

    I(theta, d) = E_level(d sin theta, d cos theta) d^2 / cos theta    (theta <= 80 deg)
    I(theta, d) = I(theta)                                              (theta > 80 deg, and theta >= 90 deg:
                                                                         no floor below, the far field),

with the 257-node cell that straddles 80 degrees a solid-angle mean of both. Why 80 degrees: a level floor
point there is r > 5.7 h from the axis, and the ray from an apex a below the light reaches X at an angle of
about |a| sin(theta) / d from the light's own ray; the level-floor correction is then a shift of the caustic by
|a| tan(theta) along a floor seen at grazing incidence, which the far field approximates to within that
angle (0.05 rad for |a| = 8 cm at d = 1.6 m). Closer than that, at grazing angles (a wall a hand's width
beside the lamp) the far field is what the light gives, which the near-field report measures
(``reports/validation/near_field.md``, walls). Heights h below ``HEIGHT_MIN`` (5 mm; cos(80 deg) x 3 cm) are
read at 5 mm.

The far field. Beyond ``distance_max`` (8 m, the last row) the light is the far-field profile I(theta) exactly
(the last row is ``table(profile)``, the light reading it clamped): there the apexes' spread (centimetres) is
below a 0.01 rad change of direction. Closer than ``distance_min`` (3 cm: inside the vessel, no surface) the
first row is read.

What it does not fix: on a surface that is not level the irradiance at X is E_level(X) (n . w0) / (z . w0)
from the table (w0 the unit direction from the light origin to X, n the surface normal, z up) while the
crossing cone's is E_level(X) (n . w) / (z . w) with w the true ray's direction from its apex (and a spread of
such rays, blurred by the source): off by the ratio of those incidence cosines, the angle between the
true ray and the ray from the origin being about a sin(theta) / d. ``reports/validation/near_field.md``
measures it (the near light against the crossing cone on the same planes).

The lookup in the light (``NearTable``): column i holds theta_i = i pi / 256 (the 257 nodes), row j the
distance d_j = d_min (d_max / d_min)^(j / (rows - 1)). A linear-interpolating texture of width W samples texel i
at u = (i + 1/2) / W, so the coordinates are

    u = (theta / pi * 256 + 1/2) / 257,    v = (ln(d / d_min) / ln(d_max / d_min) * (rows - 1) + 1/2) / rows,

both affine (in theta and in ln d), clamped at the edges (EXTEND); ``NearTable.evaluate`` is that lookup in
numpy (what Cycles does, for tests and the numpy emulation of the light).

What EEVEE could carry of it (``windowed_table``, a measurement, not a light the add-on makes). EEVEE has no light
node trees; the one property of its lights that depends on the distance is the influence window
w(d / R) = clamp(1 - (d / R)^4, 0, 1)^2 of each light's own influence distance R (``core.spot_bundle``). Lights at
one point with windows R_1 < ... < R_M on top of the far field give at most

    I_M(theta, d) = I_far(theta) + sum_m w(d / R_m) C_m(theta),

each C_m a bundle of spots. ``windowed_table`` fits the C_m exactly per column (weighted least squares over the
rows d >= ``distance_min``, uniform in ln d, each row weighted as the sphere of radius d about the light:
|cos theta|^3 sin theta over its squared norm) and returns that I_M on the table's grid: the best an EEVEE light of
M windows can do before its spots' own error. Beyond R_M it is the far field exactly.

Metres, radians, W/sr per W of flame flux.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.profile import CausticConeProfile
from ..core.spot_bundle import influence_window

TABLE_NODES = 257                      # Cycles RAMP_TABLE_SIZE + 1: the values a Float Curve becomes
DISTANCE_MIN = 0.03
DISTANCE_MAX = 8.0
ROWS = 96
HEIGHT_MIN = 0.005
HEIGHT_STEP_RATIO = 0.75               # height nodes per row step of ln d
# the radial model's bin width is at least the source blur sigma / 8 (below it the blur smooths every detail)
MIN_STEP_PER_SIGMA = 1.0 / 8


def table(profile, count=TABLE_NODES):
    """(theta, intensity / peak, peak): the profile on ``count`` uniform nodes over [0, pi], flux-conserving.

    Each node holds the profile's mean intensity over its cell (module docstring); cell means differ from
    point samples of a smooth profile only by O(step^2 I'').
    """
    theta = np.linspace(0.0, math.pi, count)
    edges = np.concatenate([[0.0], (theta[:-1] + theta[1:]) / 2, [math.pi]])
    # Every profile sample and 32 points per cell, so the trapezoid rule follows the profile's own kinks.
    fine = np.union1d(np.linspace(0.0, math.pi, 32 * (count - 1) + 1), profile.theta)
    weighted = profile.evaluate(fine) * np.sin(fine)
    cumulative = np.concatenate([[0.0], np.cumsum(np.diff(fine) * (weighted[1:] + weighted[:-1]) / 2)])
    cell_flux = np.diff(np.interp(edges, fine, cumulative))
    cell_solid_angle = np.cos(edges[:-1]) - np.cos(edges[1:])
    intensity = np.maximum(cell_flux, 0.0) / cell_solid_angle
    peak = float(intensity.max())
    relative = intensity / peak if peak > 0 else np.zeros_like(intensity)
    return theta, relative, peak


@dataclass
class NearTable:
    """I(theta, d) / peak on ``TABLE_NODES`` angles (columns) x ``rows`` log-spaced distances (module docstring).

    ``relative`` (rows, 257) in [0, 1]; ``peak`` W/sr per W; the distances ``distance_min`` .. ``distance_max``
    m; the last row is the far field."""
    relative: np.ndarray
    peak: float
    distance_min: float = DISTANCE_MIN
    distance_max: float = DISTANCE_MAX

    @property
    def rows(self):
        return self.relative.shape[0]

    @property
    def theta(self):
        return np.linspace(0.0, math.pi, self.relative.shape[1])

    @property
    def distance(self):
        return self.distance_min * (self.distance_max / self.distance_min) ** np.linspace(0.0, 1.0, self.rows)

    def u_affine(self):
        """(scale, offset): u = scale * theta + offset (texel centres, module docstring)."""
        columns = self.relative.shape[1]
        return (columns - 1) / (math.pi * columns), 0.5 / columns

    def v_affine(self):
        """(scale, offset): v = scale * ln(d) + offset."""
        span = math.log(self.distance_max / self.distance_min)
        scale = (self.rows - 1) / (span * self.rows)
        return scale, 0.5 / self.rows - scale * math.log(self.distance_min)

    def evaluate(self, theta, distance):
        """I(theta, d) in W/sr per W: the light's lookup (bilinear between texel centres, clamped at the edges)."""
        theta, distance = np.broadcast_arrays(np.asarray(theta, dtype=np.float64),
                                              np.asarray(distance, dtype=np.float64))
        rows, columns = self.relative.shape
        su, ou = self.u_affine()
        sv, ov = self.v_affine()
        x = np.clip((su * theta + ou) * columns - 0.5, 0.0, columns - 1.0)
        y = np.clip((sv * np.log(np.maximum(distance, 1e-30)) + ov) * rows - 0.5, 0.0, rows - 1.0)
        i0 = np.minimum(np.floor(x).astype(np.int64), columns - 2)
        j0 = np.minimum(np.floor(y).astype(np.int64), rows - 2) if rows > 1 else np.zeros_like(i0)
        fx, fy = x - i0, y - j0
        t = self.relative
        j1 = np.minimum(j0 + 1, rows - 1)
        value = ((1 - fy) * ((1 - fx) * t[j0, i0] + fx * t[j0, i0 + 1])
                 + fy * ((1 - fx) * t[j1, i0] + fx * t[j1, i0 + 1]))
        return value * self.peak

    def irradiance_at(self, origin, points, normal):
        """E (W/m^2 per W) at ``points`` (..., 3) on faces of unit ``normal`` (3,) from the light at ``origin``
        (its -Z axis straight down): I(theta, d) cos(incidence) / d^2."""
        to_point = np.asarray(points, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
        distance = np.maximum(np.linalg.norm(to_point, axis=-1), 1e-9)
        direction = to_point / distance[..., None]
        theta = np.arccos(np.clip(-direction[..., 2], -1.0, 1.0))
        cos_incidence = np.maximum(0.0, -direction @ np.asarray(normal, dtype=np.float64))
        return self.evaluate(theta, distance) * cos_incidence / distance ** 2

    def to_dict(self):
        return {"relative": self.relative.tolist(), "peak_w_per_sr": float(self.peak),
                "distance_min_m": float(self.distance_min), "distance_max_m": float(self.distance_max)}

    @classmethod
    def from_dict(cls, data):
        missing = [k for k in ("relative", "peak_w_per_sr", "distance_min_m", "distance_max_m") if k not in data]
        if missing:
            raise ValueError(f"near table: missing keys {missing}")
        return cls(np.asarray(data["relative"], dtype=np.float64), float(data["peak_w_per_sr"]),
                   float(data["distance_min_m"]), float(data["distance_max_m"]))


def _level_rows(profile, origin_offset, heights):
    """(len(heights), 257) cell-mean intensities of the light o m below the flame that makes each level floor
    ``heights`` below it exact (``predict.light_profile``)."""
    from .predict import light_profile

    min_step = MIN_STEP_PER_SIGMA * profile.source_radius / 2
    out = np.empty((len(heights), TABLE_NODES))
    for k, height in enumerate(heights):
        level = light_profile(profile, height + origin_offset, origin_offset=origin_offset,
                              min_step=min_step)
        _, relative, peak = table(level)
        out[k] = relative * peak
    return out


def near_table(profile, origin_offset=0.0, rows=ROWS, distance_min=DISTANCE_MIN, distance_max=DISTANCE_MAX):
    """The near-surfaces table (module docstring) of ``profile`` for a light ``origin_offset`` m below its flame
    centre (negative: above; a light placed at the profile's apex has origin_offset = apex_offset)."""
    if not isinstance(profile, CausticConeProfile):
        raise InputError(f"near table: expected a CausticConeProfile, got {type(profile).__name__}")
    if not (math.isfinite(origin_offset)):
        raise InputError(f"near table: origin offset {origin_offset!r} must be finite")
    if not (isinstance(rows, int) and rows >= 2):
        raise InputError(f"near table: rows {rows!r} must be an integer >= 2")
    if not (0 < distance_min < distance_max and math.isfinite(distance_max)):
        raise InputError(f"near table: distances {distance_min!r} .. {distance_max!r} m must be 0 < min < max")
    from .predict import profile_depth

    theta = np.linspace(0.0, math.pi, TABLE_NODES)
    _, far_relative, far_peak = table(profile)
    far = far_relative * far_peak
    distance = distance_min * (distance_max / distance_min) ** np.linspace(0.0, 1.0, rows)
    values = np.tile(far, (rows, 1))
    if profile_depth(profile) is not None:
        # heights on the rows' log grid, down to HEIGHT_MIN (what d cos(theta) reaches at 80 degrees)
        log_step = math.log(distance_max / distance_min) / (rows - 1) / HEIGHT_STEP_RATIO
        low = math.log(min(HEIGHT_MIN, distance_min))
        heights = np.exp(np.arange(math.log(distance_max), low - log_step, -log_step))[::-1]
        level = _level_rows(profile, origin_offset, heights)
        downward = theta < math.pi / 2
        log_h = np.log(np.maximum(distance[:-1, None] * np.cos(theta[None, downward]), heights[0]))
        for i in np.flatnonzero(downward):
            values[:-1, i] = np.interp(log_h[:, i], np.log(heights), level[:, i])
    peak = float(values.max())
    relative = values / peak if peak > 0 else values
    return NearTable(relative, peak, float(distance_min), float(distance_max))


def window_reaches(count, reach_min=0.08, reach_max=4.0):
    """``count`` influence distances (m) log-spaced over [``reach_min``, ``reach_max``]: the midpoints of ``count``
    equal steps of ln R (one window: their geometric mean)."""
    if not (isinstance(count, int) and count >= 1):
        raise InputError(f"window reaches: count {count!r} must be an integer >= 1")
    steps = (np.arange(count) + 0.5) / count
    return reach_min * (reach_max / reach_min) ** steps


def windowed_table(near, reaches, distance_min=0.05):
    """(NearTable of I_M, the fitted C_m (M, 257) in W/sr per W): ``near`` as far field + windowed terms of
    influence distances ``reaches`` (m) (module docstring); the upward columns (no near field) are the far field."""
    reaches = np.asarray(reaches, dtype=np.float64)
    if reaches.ndim != 1 or reaches.size == 0 or not np.all(np.isfinite(reaches) & (reaches > 0)):
        raise InputError(f"windowed table: reaches {reaches.tolist()!r} must be positive distances in m")
    theta, distance = near.theta, near.distance
    values = near.relative * near.peak
    far = values[-1]
    fitted = distance >= distance_min
    if np.count_nonzero(fitted) < reaches.size:
        raise InputError(f"windowed table: {np.count_nonzero(fitted)} rows at d >= {distance_min} m cannot fit "
                         f"{reaches.size} windows")
    sphere = np.abs(np.cos(theta)) ** 3 * np.sin(theta)
    row_norm = (sphere[None, :] * values[fitted] ** 2).sum(axis=1)
    row_weight = 1.0 / np.sqrt(np.maximum(row_norm, 1e-300))
    basis = influence_window(distance[:, None] / reaches[None, :])          # (rows, M)
    design = basis[fitted] * row_weight[:, None]
    # one least-squares problem per column, all with the same design matrix
    terms, *_ = np.linalg.lstsq(design, (values[fitted] - far[None, :]) * row_weight[:, None], rcond=None)
    terms[:, theta >= math.pi / 2] = 0.0
    windowed = far[None, :] + basis @ terms
    peak = float(np.abs(windowed).max())
    relative = windowed / peak if peak > 0 else windowed
    return NearTable(relative, peak, near.distance_min, near.distance_max), terms
