"""Built-in Caustic Cone profiles: every ``*.json`` file in ``data/profiles`` is one.

The list is data-driven so that fitted profiles (``captures/fits/*.json`` from the
fitting step, ``fit --export-builtins``) can be dropped in beside the analytic test profiles (``test_*.json``,
written by :mod:`caustic_cones.lamp_profiles.analytic`). The built-in's name is the
file name without ``.json``. Bpy-free.
"""
import os

from ..core.errors import InputError
from ..core.profile import CausticConeProfile
from ..data import PROFILES as FOLDER


def builtin_names():
    """Sorted names of the built-in profiles."""
    return sorted(name[:-5] for name in os.listdir(FOLDER) if name.endswith(".json") and not name.startswith("."))


def builtin_path(name):
    if name not in builtin_names():
        raise InputError(f"built-in profile {name!r} does not exist (have: {', '.join(builtin_names())})")
    return os.path.join(FOLDER, name + ".json")


def load_builtin(name):
    """The built-in profile ``name`` as a :class:`CausticConeProfile`."""
    return CausticConeProfile.load_json(builtin_path(name))


def describe(name):
    """One line for menus: fixture/fill/height or the provenance's label."""
    profile = load_builtin(name)
    label = profile.provenance.get("label")
    if label:
        return str(label)
    parts = [profile.fixture or "?"]
    if profile.fill is not None:
        parts.append(f"fill {profile.fill:g}")
    if profile.height is not None:
        parts.append(f"height {profile.height:g} m")
    return ", ".join(parts)
