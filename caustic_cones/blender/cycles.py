"""Cycles representation: a point light whose node tree is IES Texture -> Emission.

Convention (measured by renders in tests/blender/test_cycles_convention.py and
test_render_correctness.py; source: Cycles ``util/ies.cpp``, ``kernel/svm/ies.h``,
``kernel/light/spot.h``):

* A Blender point or spot light of power P (``normalize`` on, radius 0) has the
  radiant intensity P / (4 pi) W/sr; on a level floor h below it that is
  E = P / (4 pi) cos^3(theta) / h^2 exactly.
* With a node tree, the Emission strength s and the IES Texture factor F(theta)
  multiply it: I(theta) = P / (4 pi) * s * F(theta).
* Cycles converts the IES candela to its units with the factor
  K_ies = 4 pi / 177.83 = 0.0706650768394 (D65 efficacy), so F = K_ies * candela.
  There is no other normalisation.
* The IES node's default vector (the light's incoming direction, in light
  coordinates) gives theta from the light's -Z axis exactly: the lookup angle is
  acos(-z). It is exact only for radius 0 (``shadow_soft_size = 0``): with a
  radius the shading normal is a point on the light's sphere, not the direction
  to the receiver, and the table is smeared over the sphere's visible cap.
* Cycles interpolates the table with uniform-spacing cubics, so the table is
  written on a uniform grid (``cycles_step_deg``).
* World light adds to the floor: the factory world (grey 0.05) adds
  pi * 0.05 W/m^2 everywhere, a few per cent under a 1 W/sr lamp and, since the
  lamp's share falls as cos^3, tens of per cent at 60 degrees - an error of the
  measuring scene, not of the light (floor renders therefore have no world).

So the light gets P = 4 pi * I_peak, the IES table holds candela =
683 * I(theta) / I_peak, and the IES node's Strength is power / (683 K_ies)
(a driver on ``caustic_cone.power``), giving
I(theta) = power * I_profile(theta). A point light (not a spot) because the
profile covers theta up to 180 degrees (light sent up to the ceiling).

The light's EEVEE influence factors are 0: EEVEE ignores light node trees, so
EEVEE renders the spot bundle (:mod:`.eevee`) instead, and Cycles ignores those
factors.

Render cost: the IES lookup is the light's whole overhead over a plain spot
(measured: the same tree with the IES node unlinked costs what a spot costs,
``light_bench --no-ies``; removing the bundle lights changes nothing). Cycles
finds the table row by a linear search over the vertical angles
(``kernel/svm/ies.h``, ``kernel_ies_interp``), about theta / step iterations per
light sample; a 2 degree table was not measurably cheaper than 0.5 degrees on
the shared machine, and it costs accuracy (1.9 % on the 20 degree peak).
"""
import json
import math

import numpy as np

from ..core.ies import ies_text
from ..core.profile import CausticConeProfile
from ..core.units import LUMENS_PER_WATT
from . import drivers

CYCLES_IES_FACTOR = 0.0706650768394   # Cycles util/ies.cpp: candela -> its units, 4 pi / 177.83
EMISSION_STRENGTH = 1.0 / (LUMENS_PER_WATT * CYCLES_IES_FACTOR)
_EEVEE_FACTORS = ("diffuse_factor", "specular_factor", "volume_factor", "transmission_factor")


def table(profile, step_deg):
    """(theta, intensity / peak, peak): the profile on the uniform IES grid, flux-conserving.

    Each node holds the profile's mean intensity over its cell (the angles nearer
    to it than to its neighbours), weighted by solid angle:
    I_k = integral_cell I sin(theta) dtheta / integral_cell sin(theta) dtheta.
    Point samples would drop (or multiply) a fold caustic narrower than a step;
    cell means keep every cell's flux, and differ from point samples of a smooth
    profile only by O(step^2 I'').
    """
    count = int(round(180.0 / step_deg)) + 1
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


# Name of the last light this module gave a complete node tree. New Caustic Cone lights are
# copies of it: naming a node and adding a driver each scan every ID's animation data in
# the file (Blender's RNA fixes animation paths), so building each tree from scratch made
# adding N lamps O(N^2), while copying a light (with its tree and driver) does not.
_template = {"name": ""}
_ies_cache = {}
_IES_CACHE_SIZE = 64


def _tree_parts(light):
    """(IES node, Emission node) if ``light`` has the complete Caustic Cone tree, else None."""
    tree = light.node_tree if light.use_nodes else None
    if tree is None:
        return None
    ies, emission = tree.nodes.get("Caustic Cone IES"), tree.nodes.get("Caustic Cone Emission")
    outputs = [node for node in tree.nodes if node.bl_idname == "ShaderNodeOutputLight"]
    if ies is None or emission is None or len(outputs) != 1 or len(tree.nodes) != 3 or len(tree.links) != 2:
        return None
    strength, surface = emission.inputs["Strength"], outputs[0].inputs["Surface"]
    if not (strength.is_linked and strength.links[0].from_node == ies and surface.is_linked
            and surface.links[0].from_node == emission):
        return None
    return ies, emission


# Light settings build() writes itself; a template may differ from a new light only in these.
_SET_BY_BUILD = frozenset(("name", "type", "energy", "shadow_soft_size", "normalize", "exposure", "color",
                           "use_nodes") + _EEVEE_FACTORS)
_defaults = {}


def _settings(light):
    """{name: value} of the light's plain settings and its Cycles settings (what ``copy()`` carries over)."""
    values = {}
    for owner, prefix in ((light, ""), (getattr(light, "cycles", None), "cycles.")):
        if owner is None:
            continue
        for prop in owner.bl_rna.properties:
            if prop.is_readonly or prop.type in ("POINTER", "COLLECTION"):
                continue
            value = getattr(owner, prop.identifier)
            values[prefix + prop.identifier] = tuple(value) if hasattr(value, "__len__") and \
                not isinstance(value, str) else value
    return values


def is_pristine(light, set_by_caller):
    """True if ``light`` has a new light's settings, except ``set_by_caller`` (so a copy of it is like a new one)."""
    if light.type not in _defaults:       # once per light type and session
        import bpy
        fresh = bpy.data.lights.new("Caustic Cones defaults", light.type)
        _defaults[light.type] = _settings(fresh)
        bpy.data.lights.remove(fresh)
    defaults = _defaults[light.type]
    return all(value == defaults.get(key) for key, value in _settings(light).items() if key not in set_by_caller)


def new_light(name):
    """A new POINT light for a Caustic Cone, settings at defaults.

    A copy of the last one built (so its node tree is reused) if that still has a new
    light's settings apart from those build() writes; otherwise a new light.
    """
    import bpy
    template = bpy.data.lights.get(_template["name"]) if _template["name"] else None
    animation = template.node_tree.animation_data if template is not None and template.node_tree else None
    if template is None or template.type != "POINT" or _tree_parts(template) is None \
            or animation is None or animation.action is not None or len(animation.drivers) != 1 \
            or not is_pristine(template, _SET_BY_BUILD):
        return bpy.data.lights.new(name, "POINT")
    light = template.copy()
    light.name = name
    light.property_unset("caustic_cone")          # the copy's own settings start from the defaults
    light.animation_data_clear()                  # e.g. a keyframed (flickering) power of the template
    return light


def _ies_table(profile, step_deg):
    """(IES file text of the normalised table, peak W/sr per W), cached: many lamps share a few profiles."""
    key = (json.dumps(profile.to_dict(), sort_keys=True), float(step_deg))
    if key not in _ies_cache:
        if len(_ies_cache) >= _IES_CACHE_SIZE:
            _ies_cache.pop(next(iter(_ies_cache)))
        theta, relative, peak = table(profile, step_deg)
        normalised = CausticConeProfile(theta=theta, intensity=relative, fixture=profile.fixture,
                                        provenance={"ies_keywords": [("TEST", "Caustic Cones Cycles table"),
                                                                     ("MANUFAC", "Caustic Cones")]})
        _ies_cache[key] = ies_text(normalised, 1.0), peak
    return _ies_cache[key]


def build(light, profile, step_deg):
    """Make ``light`` (bpy.types.Light, POINT) reproduce ``profile`` in Cycles; returns the peak W/sr per W."""
    table_text, peak = _ies_table(profile, step_deg)
    import bpy
    settings = light.caustic_cone
    text = settings.ies_text
    shared = text is not None and any(other != light and other.caustic_cone.ies_text == text
                                      for other in bpy.data.lights)
    if text is None or shared:     # a duplicated light must not rewrite its original's table
        text = bpy.data.texts.new(f"{light.name}.ies")
        settings.ies_text = text
    text.from_string(table_text)

    light.shadow_soft_size = 0.0
    light.normalize = True
    light.exposure = 0.0
    light.color = (1.0, 1.0, 1.0)
    for name in _EEVEE_FACTORS:
        setattr(light, name, 0.0)
    parts = _tree_parts(light)
    if parts is None:
        ies = _build_tree(light)
    else:
        ies = parts[0]
    if ies.ies != text:
        ies.ies = text
    # The flame power drives the IES factor's Strength (the node tree is its own ID, so no
    # dependency cycle); the light's energy is the constant per-watt part.
    light.energy = 4.0 * math.pi * peak
    drivers.drive(light.node_tree, f'nodes["{ies.name}"].inputs["Strength"].default_value', light,
                  EMISSION_STRENGTH)
    _template["name"] = light.name
    return peak


def _build_tree(light):
    """Give ``light`` the node tree IES Texture -> Emission Strength -> Light Output; returns the IES node."""
    light.use_nodes = True
    tree = light.node_tree
    tree.nodes.clear()
    ies = tree.nodes.new("ShaderNodeTexIES")
    ies.name = ies.label = "Caustic Cone IES"
    ies.mode = "INTERNAL"
    ies.location = (-400, 0)
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.name = "Caustic Cone Emission"
    emission.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    emission.inputs["Strength"].default_value = 1.0
    emission.location = (-150, 0)
    output = tree.nodes.new("ShaderNodeOutputLight")
    output.location = (100, 0)
    tree.links.new(ies.outputs["Fac"], emission.inputs["Strength"])
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return ies
