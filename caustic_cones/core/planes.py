"""Irradiance of a Caustic Cone on planes: level floors, tilted floors, any point.

A profile I(theta) (W/sr per W of flame flux) radiates from its apex A on the
lamp axis (world z up; theta from straight down). At a point P with unit normal n
(the face that receives light), with d = |P - A| and w = (P - A)/d:

    cos(theta) = -w . z,     E(P) = power * I(theta) * max(0, -w . n) / d^2     [W/m^2]

On a level floor at depth h below the apex this is the Caustic Cone formula
E = I(theta) cos^3(theta) / h^2, since cos(incidence) = cos(theta) = h/d.

Floor maps follow APPARATUS.md: a square of side ``extent`` metres centred on the
axis, ``res`` x ``res`` pixels, row 0 at +v (= +y), column 0 at -u, pixel centres;
a floor tilted by ``tilt`` radians about world y passes through the origin with
normal (sin t, 0, cos t), u = (cos t, 0, -sin t), v = (0, 1, 0).
``supersample`` k averages k x k points per pixel (the map is then a pixel
average, as a renderer's is, instead of a point sample at the pixel centre).

Any plane (``Plane``: origin O, the lit face's unit normal n, map axes u, v with u x v = n) is what
the crossing cone's splat (``lamp_profiles.near_field.splat``) and the light-traced plane references map.

Every public function checks its numbers as the CLI does (InputError naming the argument):
power finite and > 0 (W of flame flux), distances finite, the tilt finite and within 89 degrees.
"""
import math
from dataclasses import dataclass

import numpy as np

from . import checks
from .checks import MAX_TILT, MAX_TILT_DEG
from .errors import InputError

_MIN_DISTANCE = 1e-12  # metres; a point on the apex itself receives nothing rather than inf
MAX_SAMPLES = 1 << 26   # res^2 * supersample^2 points at once: 64 Mi points are ~1.5 GB of float64 vectors


def tilted_frame(tilt):
    """(normal, u, v) unit vectors of the plane rotated by ``tilt`` radians about world y (the APPARATUS.md
    convention): normal (sin t, 0, cos t), u = (cos t, 0, -sin t), v = world y. No range check (a wall is
    t = -pi/2); callers check the tilts they accept."""
    s, c = math.sin(tilt), math.cos(tilt)
    return np.array([s, 0.0, c]), np.array([c, 0.0, -s]), np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Plane:
    """A receiving plane: a point ``origin`` (the map centre), the lit face's unit ``normal`` and the map axes
    ``u``, ``v`` (unit, with u x v = normal; a map's column 0 is at -u, its row 0 at +v). World metres."""
    origin: tuple
    normal: tuple
    u: tuple
    v: tuple

    def __post_init__(self):
        for name in ("origin", "normal", "u", "v"):
            object.__setattr__(self, name, tuple(float(c) for c in checks.vector(f"plane: {name}", getattr(self, name))))
        n, u, v = (np.array(getattr(self, k)) for k in ("normal", "u", "v"))
        for name, axis in (("normal", n), ("u", u), ("v", v)):
            if abs(np.linalg.norm(axis) - 1.0) > 1e-6:
                raise InputError(f"plane: {name} {list(axis)} must be a unit vector")
        if abs(u @ v) > 1e-6 or np.linalg.norm(np.cross(u, v) - n) > 1e-6:
            raise InputError("plane: u, v must be orthogonal with u x v = normal")

    @classmethod
    def tilted(cls, tilt, origin=(0.0, 0.0, 0.0)):
        """The APPARATUS.md tilted floor through ``origin``: rotated by ``tilt`` radians about world y, normal
        (sin t, 0, cos t), u = (cos t, 0, -sin t), v = y (tilt -pi/2: a wall facing -x, u = up)."""
        tilt = checks.finite("plane: tilt", tilt)
        if abs(tilt) > math.pi + 1e-12:
            raise InputError(f"plane: tilt {math.degrees(tilt):g} degrees must be within +-180")
        return cls(origin, *tilted_frame(tilt))

    def to_dict(self):
        return {"origin_m": list(self.origin), "normal": list(self.normal), "u": list(self.u), "v": list(self.v)}

    @classmethod
    def from_dict(cls, data):
        missing = [k for k in ("origin_m", "normal", "u", "v") if k not in data]
        if missing:
            raise ValueError(f"plane: missing keys {missing}")
        return cls(data["origin_m"], data["normal"], data["u"], data["v"])

    def grid(self, extent, cells, pad=0):
        """World points (cells + 2 pad, cells + 2 pad, 3) at the centres of a square grid of side ``extent``
        (cells of extent/cells, ``pad`` extra cells each side), row 0 at +v, column 0 at -u."""
        step = extent / cells
        centres = (np.arange(-pad, cells + pad) + 0.5) * step - extent / 2
        o, u, v = (np.array(getattr(self, k)) for k in ("origin", "u", "v"))
        return o + centres[None, :, None] * u + (-centres)[:, None, None] * v



def floor_frame(tilt):
    """(normal, u, v) unit vectors of a floor tilted by ``tilt`` radians about world y (within +-89 degrees)."""
    tilt = checks.finite("floor tilt", tilt)
    if abs(tilt) > MAX_TILT + 1e-12:
        checks.fail("floor tilt", f"within +-{MAX_TILT_DEG:g} degrees", f"{math.degrees(tilt):g} degrees")
    return tilted_frame(tilt)


def floor_points(extent, res, tilt=0.0, supersample=1):
    """World points of the floor map's sample positions, shape (res, res, k*k, 3)."""
    res, supersample = checks.count("floor map: res", res), checks.count("floor map: supersample", supersample)
    extent = checks.positive("floor map: extent", extent)
    if res * res * supersample * supersample > MAX_SAMPLES:
        raise InputError(f"floor map: res {res} with supersample {supersample} is {(res * supersample) ** 2} points "
                         f"at once (at most {MAX_SAMPLES})")
    _, u_axis, v_axis = floor_frame(tilt)
    pixel = extent / res
    sub = (np.arange(supersample) + 0.5) / supersample
    centres = -extent / 2 + (np.arange(res)[:, None] + sub[None, :]) * pixel   # (res, k)
    u = centres[None, :, None, :]            # column j, sub-sample b
    v = -centres[:, None, :, None]           # row i from +v down, sub-sample a
    u, v = np.broadcast_arrays(u, v)         # (res, res, k, k)
    points = u[..., None] * u_axis + v[..., None] * v_axis
    return points.reshape(res, res, supersample * supersample, 3)


def irradiance_at(profile, apex, points, normal, power=1.0):
    """E (W/m^2) at ``points`` (..., 3) on faces with unit ``normal`` (3,) from a profile at ``apex``."""
    power = checks.positive("power", power)
    apex, normal = checks.vector("apex (m)", apex), checks.vector("normal", normal)
    if not abs(np.linalg.norm(normal) - 1) < 1e-6:
        checks.fail("normal", "a unit vector", normal.tolist())
    to_point = np.asarray(points, dtype=np.float64) - np.asarray(apex, dtype=np.float64)
    distance = np.linalg.norm(to_point, axis=-1)
    safe = np.maximum(distance, _MIN_DISTANCE)
    direction = to_point / safe[..., None]
    cos_theta = np.clip(-direction[..., 2], -1.0, 1.0)
    cos_incidence = np.maximum(0.0, -direction @ np.asarray(normal, dtype=np.float64))
    irradiance = power * profile.evaluate(np.arccos(cos_theta)) * cos_incidence / safe ** 2
    return np.where(distance > _MIN_DISTANCE, irradiance, 0.0)


def profile_floor_map(profile, apex_height, extent=1.2, res=256, tilt=0.0, power=1.0, supersample=1):
    """Irradiance map (res, res) of a profile whose apex is on the z axis at ``apex_height`` metres."""
    power, apex_height = checks.positive("power", power), checks.finite("apex height", apex_height)
    normal, _, _ = floor_frame(tilt)
    points = floor_points(extent, res, tilt, supersample)
    apex = np.array([0.0, 0.0, apex_height])
    return irradiance_at(profile, apex, points, normal, power).mean(axis=-1)


def level_floor_irradiance(profile, radius, depth, power=1.0):
    """E(r) = power * I(theta) cos^3(theta) / depth^2 on a level floor ``depth`` m below the apex."""
    power, depth = checks.positive("power", power), checks.positive("level floor: depth", depth)
    theta = np.arctan2(np.asarray(radius, dtype=np.float64), depth)
    return power * profile.evaluate(theta) * np.cos(theta) ** 3 / depth ** 2


def perpendicular_frame(axis):
    """(u, v): two unit vectors square to the unit ``axis`` and to each other, u = axis x h / |axis x h| and
    v = axis x u, h the world x axis (the world y axis when ``axis`` is within 26 degrees of x)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)
