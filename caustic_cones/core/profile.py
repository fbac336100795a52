"""The Caustic Cone profile: a lamp as a radially symmetric point-like light.

A profile is the radiant intensity I(theta) of the lamp, in W/sr per watt of
flame flux, as a function of the polar angle theta in radians measured from
straight down (theta = 0 is the nadir, theta = pi is straight up). It is sampled
at strictly increasing angles theta_0 = 0 < ... < theta_{n-1} = pi and is
piecewise linear in theta between samples (``evaluate``).

The light is emitted from an apex on the lamp's axis ``apex_offset`` metres
below the flame centre, blurred by a source of radius ``source_radius`` metres
(near-field models use it; the ideal cone ignores it).

Total flux of the profile (W per W of flame flux; <= 1 for a passive lamp):

    Phi = integral over the sphere of I dOmega = 2 pi * integral_0^pi I(theta) sin(theta) dtheta

which for a piecewise-linear I(theta) is integrated exactly, segment by segment
(``total_flux``). Irradiance on planes is in :mod:`caustic_cones.core.planes`.

Files: ``to_dict``/``from_dict`` and JSON (angles stored in degrees, the file
format's unit; everything in memory is radians).
"""
import json
import math
from dataclasses import dataclass, field

import numpy as np

from . import checks
from .atomic import write_text
from .errors import InputError

_REQUIRED_KEYS = ("theta_deg", "intensity")
_ANGLE_TOLERANCE = 1e-9
# W/sr per W of flame flux. A passive lamp sending all of its 1 W into 1e-9 sr (a cone of 0.001 degrees)
# stays below it; larger values come from a broken file and overflow the spot-bundle fit and float32 renderers.
MAX_INTENSITY = 1e9
# A flame is a centimetre across and its apex a few centimetres from it; a metre of either is no lamp, and
# 1e300 overflowed the source blur's and the apex's arithmetic.
MAX_SOURCE_RADIUS_M = 1.0
MAX_APEX_OFFSET_M = 10.0
# theta samples of one profile: the fits write 361-721; a million is still 8 MB and the light tables' sizes
MAX_SAMPLES = 1_000_000


def _samples(key, value):
    """One number per theta sample (NaN and inf are left to ``validate``, which says which sample)."""
    samples = checks.array(f"profile: {key}", value, finite=False)
    if samples.ndim != 1:
        checks.fail(f"profile: {key}", "a list of numbers", value)
    return samples


@dataclass
class CausticConeProfile:
    theta: np.ndarray
    intensity: np.ndarray
    apex_offset: float = 0.0
    source_radius: float = 0.0
    fixture: str = ""
    fill: float | None = None
    height: float | None = None
    provenance: dict = field(default_factory=dict)
    intensity_low: np.ndarray | None = None
    intensity_high: np.ndarray | None = None

    def __post_init__(self):
        self.theta = np.array(self.theta, dtype=np.float64).reshape(-1)
        self.intensity = np.array(self.intensity, dtype=np.float64).reshape(-1)
        for name in ("intensity_low", "intensity_high"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, np.array(value, dtype=np.float64).reshape(-1))
        self.provenance = dict(self.provenance or {})
        self.validate()

    def validate(self):
        """Raise ValueError naming the first thing that is wrong."""
        theta, intensity = self.theta, self.intensity
        if not 2 <= theta.size <= MAX_SAMPLES:
            raise ValueError(f"profile: theta needs at least 2 samples (at most {MAX_SAMPLES}), got {theta.size}")
        if intensity.size != theta.size:
            raise ValueError(f"profile: intensity has {intensity.size} samples but theta has {theta.size}")
        if not np.isfinite(theta).all():
            raise ValueError("profile: theta contains NaN or infinite values")
        if not np.isfinite(intensity).all():
            bad = int(np.flatnonzero(~np.isfinite(intensity))[0])
            raise ValueError(f"profile: intensity[{bad}] is {intensity[bad]} (must be finite)")
        if (intensity < 0).any():
            bad = int(np.flatnonzero(intensity < 0)[0])
            raise ValueError(f"profile: intensity[{bad}] = {intensity[bad]:g} is negative")
        if (intensity > MAX_INTENSITY).any():
            bad = int(np.flatnonzero(intensity > MAX_INTENSITY)[0])
            raise ValueError(f"profile: intensity[{bad}] = {intensity[bad]:g} W/sr per W is absurd "
                             f"(more than {MAX_INTENSITY:g}, all of a 1 W flame in 1e-9 sr)")
        if (np.diff(theta) <= 0).any():
            bad = int(np.flatnonzero(np.diff(theta) <= 0)[0])
            raise ValueError(f"profile: theta must increase strictly (theta[{bad}] >= theta[{bad + 1}])")
        if abs(theta[0]) > _ANGLE_TOLERANCE or abs(theta[-1] - math.pi) > _ANGLE_TOLERANCE:
            raise ValueError(f"profile: theta must span 0 to 180 degrees, got "
                             f"{math.degrees(theta[0]):g} to {math.degrees(theta[-1]):g}")
        theta[0], theta[-1] = 0.0, math.pi
        checks.in_range("profile: apex_offset", self.apex_offset, -MAX_APEX_OFFSET_M, MAX_APEX_OFFSET_M, unit=" m")
        checks.non_negative("profile: source_radius", self.source_radius, high=MAX_SOURCE_RADIUS_M, unit=" m")
        if self.fill is not None:
            checks.fill("profile: fill", self.fill)
        if self.height is not None:
            checks.height("profile: height", self.height)
        for name in ("intensity_low", "intensity_high"):
            band = getattr(self, name)
            if band is not None and (band.shape != intensity.shape or not np.isfinite(band).all()
                                     or (band < 0).any() or (band > MAX_INTENSITY).any()):
                raise ValueError(f"profile: {name} must be finite with one value per theta sample, each in "
                                 f"[0, {MAX_INTENSITY:g}] W/sr per W")
        if self.intensity_low is not None and self.intensity_high is not None:
            if (self.intensity_low > self.intensity_high).any():
                raise ValueError("profile: intensity_low exceeds intensity_high")

    def evaluate(self, theta):
        """I(theta) in W/sr per W, linear between samples; theta in radians (array or scalar)."""
        return np.interp(np.asarray(theta, dtype=np.float64), self.theta, self.intensity)

    def total_flux(self):
        """Phi = 2 pi * integral I(theta) sin(theta) dtheta, exact for the piecewise-linear profile."""
        t0, t1 = self.theta[:-1], self.theta[1:]
        i0, i1 = self.intensity[:-1], self.intensity[1:]
        slope = (i1 - i0) / (t1 - t0)
        constant_part = i0 * (np.cos(t0) - np.cos(t1))
        # integral of (theta - t0) sin(theta) over [t0, t1] = -(t1 - t0) cos t1 + sin t1 - sin t0
        linear_part = slope * (-(t1 - t0) * np.cos(t1) + np.sin(t1) - np.sin(t0))
        return float(2.0 * math.pi * np.sum(constant_part + linear_part))

    def scaled(self, factor):
        """The same profile with every intensity (and band) multiplied by ``factor`` >= 0."""
        if not (math.isfinite(factor) and factor >= 0):
            raise ValueError(f"profile: scale factor {factor} must be finite and >= 0")
        data = self.to_dict()
        for key in ("intensity", "intensity_low", "intensity_high"):
            if data.get(key) is not None:
                data[key] = [v * factor for v in data[key]]
        return CausticConeProfile.from_dict(data)

    @classmethod
    def from_function(cls, function, samples=721, **fields):
        """Sample ``function(theta)`` (W/sr per W, theta in radians) at ``samples`` even angles."""
        theta = np.linspace(0.0, math.pi, samples)
        return cls(theta=theta, intensity=np.asarray(function(theta), dtype=np.float64), **fields)

    def to_dict(self):
        return {
            "theta_deg": [float(v) for v in np.degrees(self.theta)],
            "intensity": [float(v) for v in self.intensity],
            "intensity_low": None if self.intensity_low is None else [float(v) for v in self.intensity_low],
            "intensity_high": None if self.intensity_high is None else [float(v) for v in self.intensity_high],
            "apex_offset": float(self.apex_offset),
            "source_radius": float(self.source_radius),
            "fixture": self.fixture,
            "fill": self.fill,
            "height": self.height,
            "provenance": self.provenance,
            "units": {"theta_deg": "degrees from straight down", "intensity": "W/sr per W of flame flux",
                      "apex_offset": "m below the flame centre", "source_radius": "m", "height": "m"},
        }

    @classmethod
    def from_dict(cls, data):
        if not isinstance(data, dict):
            raise ValueError(f"profile: expected a JSON object, got {type(data).__name__}")
        missing = [key for key in _REQUIRED_KEYS if key not in data]
        if missing:
            raise ValueError(f"profile: missing keys {missing}")
        if not isinstance(data.get("provenance") or {}, dict):
            raise ValueError(f"profile: provenance must be an object, got {type(data['provenance']).__name__}")
        for key in ("theta_deg", "intensity", "intensity_low", "intensity_high"):
            value = data.get(key)
            if not (isinstance(value, list) or (value is None and key.startswith("intensity_"))):
                raise ValueError(f"profile: {key} must be a list of numbers (got {type(value).__name__})")
        if not isinstance(data.get("fixture", ""), str):
            raise ValueError(f"profile: fixture must be a string, got {type(data['fixture']).__name__}")
        theta = np.radians(_samples("theta_deg", data["theta_deg"]))
        intensity = _samples("intensity", data["intensity"])
        bands = {key: None if data.get(key) is None else _samples(key, data[key])
                 for key in ("intensity_low", "intensity_high")}
        numbers = {key: checks.number(key, data.get(key, 0.0)) for key in ("apex_offset", "source_radius")}
        optional = {key: None if data.get(key) is None else checks.number(key, data[key]) for key in ("fill", "height")}
        return cls(theta=theta, intensity=intensity, fixture=str(data.get("fixture", "")),
                   provenance=dict(data.get("provenance") or {}), **bands, **numbers, **optional)

    def save_json(self, path):
        """Write the profile as JSON, atomically (never a half-written file)."""
        write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load_json(cls, path):
        """Read a profile JSON; any problem is an InputError naming the file.

        A file is a lamp to light a scene with, so one that emits nothing (every intensity 0) is refused
        too; a profile built in memory may be dark (``scaled(0)``)."""
        data = checks.load_json(path, "profile")
        try:
            profile = cls.from_dict(data)
        except ValueError as error:
            raise InputError(f"{path}: {error}") from None
        if not profile.total_flux() > 0:
            raise InputError(f"{path}: profile emits no light (every intensity is 0)")
        return profile
