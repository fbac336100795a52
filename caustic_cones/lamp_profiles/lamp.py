"""The profile a lamp light asks for: fixture, fill and mounting height -> Caustic Cone (numpy only; it ships).

Lamp placement asks for one profile per fixture, fill and height; it is predicted from
the fitted cones the add-on ships (``data/profiles``) and the apparatus description it
ships (``data/apparatus.toml``) by :class:`.predict.ProfileSet`.

The fitted profiles' uncertainty band (``intensity_low/high``) is carried over to the
predicted light profile as a relative band: at each angle the relative half-width of the
fitted neighbours' bands, blended in fill like the prediction (held at the nearer one past
the captured fills), so a better band from the fit flows into every lamp and lux figure.

A fixture of another apparatus file (the period's lamps, ``data/period_lamps.toml``, or the user's
own) has no fits: its profile comes from its drawing alone (:func:`described_lamp_profile`, the
ray optics of :mod:`.description`), one trace per description, fill and height, kept for the session
(all lamps of a kind share it).
"""
import json

import numpy as np

from ..core.errors import InputError
from ..core.profile import CausticConeProfile
from . import builtins
from .predict import ProfileSet, captured_fill, light_profile

STAND_IN_PROFILE = "test_ring"
_PROFILE_SETS = {}


def _profile_set():
    if "set" not in _PROFILE_SETS:
        try:
            _PROFILE_SETS["set"] = ProfileSet.load()
        except InputError:
            _PROFILE_SETS["set"] = None
    return _PROFILE_SETS["set"]


def crossing_profile(fixture, fill):
    """The predicted crossing cone (with its apex depth) of ``fixture`` at ``fill``, or None where no fixture of
    that kind has been fitted (the near-surfaces light's table is made from it, ``light_table``)."""
    profiles = _profile_set()
    if profiles is None or fixture not in profiles.profiles:
        return None
    return profiles.profile(fixture, fill)[0]


def predicted_profile(fixture, fill, height):
    """The profile for a lamp of ``fixture`` filled to ``fill`` hung ``height`` m above the floor.

    The fitted prediction (``lamp_profiles.predict.ProfileSet``: the fitted profiles the
    add-on ships, ``data/profiles``, predicted over fill from the ray optics of the apparatus;
    a Blender light has one apex, so the crossing cone becomes the single-apex profile
    at the flame that reproduces its floor at this height, ``lamp_profiles.predict.light_profile``). Where no
    fixture of that kind has been fitted, the extension's built-in TEST ring
    ``test_ring`` stands in — not a lamp measurement; the provenance says so.
    """
    profiles = _profile_set()
    if profiles is not None and fixture in profiles.profiles:
        profile, extrapolated = profiles.profile(fixture, fill)
        flame_z = profiles.apex_height(profile, fixture, fill, height)[1]
        profile = CausticConeProfile.from_dict(light_profile(profile, flame_z).to_dict())   # a copy we may annotate
        profile.height = float(height)
        profile.provenance = dict(profile.provenance, predicted_by="lamp_profiles.predict.ProfileSet",
                                  fill_extrapolated=bool(extrapolated))
        band = relative_band(profiles, fixture, fill, profile.theta)
        if band is not None:
            relative, sources = band
            profile.intensity_low = np.maximum(profile.intensity * (1.0 - relative), 0.0)
            profile.intensity_high = profile.intensity * (1.0 + relative)
            profile.provenance["band"] = {"from_fills": sources, "band_sigmas": 2.0,
                                          "meaning": "relative half-width of the fitted neighbours' bands, "
                                                     "blended in fill"}
            profile.provenance["band_sigmas"] = 2.0
        return profile
    profile = builtins.load_builtin(STAND_IN_PROFILE)
    profile.fixture, profile.fill, profile.height = fixture, float(fill), float(height)
    profile.provenance = dict(profile.provenance,
                              stand_in=f"built-in {STAND_IN_PROFILE}: no fitted {fixture} profile in the project")
    return profile


_DESCRIBED = {}


def described_lamp_profile(apparatus, fixture, fill, height, rays=None):
    """The Caustic Cone of ``fixture`` of ``apparatus`` (a :class:`~caustic_cones.core.apparatus.Apparatus`) at
    ``fill`` hung ``height`` m up, from its description alone (:func:`.description.described_profile`, traced in
    this process); the same description, fill, height and rays are traced once (a copy is returned)."""
    from . import description

    described = apparatus.to_dict()
    described["fixtures"] = {fixture: described["fixtures"][apparatus.fixture(fixture).name]}
    described.pop("source")
    key = json.dumps([described, float(fill), float(height), rays], sort_keys=True)
    if key not in _DESCRIBED:
        _DESCRIBED[key] = description.described_profile(apparatus, fixture, fill, height, rays, workers=1)[0]
    return CausticConeProfile.from_dict(_DESCRIBED[key].to_dict())


def relative_band(profiles, fixture, fill, theta):
    """(relative half-width of the band at ``theta``, the fills it came from) or None when no neighbour has one."""
    by_fill = profiles.profiles.get(fixture, {})
    fills = sorted(f for f, p in by_fill.items() if p.intensity_low is not None and p.intensity_high is not None)
    if not fills:
        return None

    def relative(captured):
        p = by_fill[captured]
        half = 0.5 * (p.intensity_high - p.intensity_low)
        ratio = np.divide(half, p.intensity, out=np.zeros_like(half), where=p.intensity > 0)
        return np.interp(theta, p.theta, ratio)

    fill = float(fill)
    captured = captured_fill(fills, fill)
    if captured is not None:
        return relative(captured), [captured]
    if fill <= fills[0] or len(fills) == 1:
        return relative(fills[0]), [fills[0]]
    if fill >= fills[-1]:
        return relative(fills[-1]), [fills[-1]]
    upper = int(np.searchsorted(fills, fill))
    lo, hi = fills[upper - 1], fills[upper]
    w = (fill - lo) / (hi - lo)
    return (1.0 - w) * relative(lo) + w * relative(hi), [lo, hi]


# The fills a historian names, as the apparatus defines them (data/apparatus.toml [liquid] levels,
# the fills the rig photographed and the shipped profiles were fitted at).
FILL_PRESET_LEVELS = (("empty", "none"), ("half", "medium"), ("full", "high"))


def fill_presets():
    """[(preset name, fill fraction)]: empty / half / full from the shipped apparatus's levels."""
    from ..core.apparatus import load_apparatus
    from ..data import APPARATUS

    liquid = load_apparatus(APPARATUS).liquid
    return [(name, float(liquid.fill(level))) for name, level in FILL_PRESET_LEVELS]


def profile_note(profile):
    """One line on where a predicted profile comes from: fitted, extrapolated in fill, or a TEST stand-in."""
    provenance = profile.provenance or {}
    if provenance.get("stand_in"):
        return f"stand-in, not a measurement: {provenance['stand_in']}"
    if provenance.get("fill_extrapolated"):
        return "extrapolated: fill outside the photographed fills (less certain)"
    return "predicted from the fitted photographs"
