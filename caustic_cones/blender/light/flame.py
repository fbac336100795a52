"""The drawn flame's material: one per Caustic Cone Light datablock, lit by that light.

Its emission strength is the flame's radiance L = Phi / (pi A) (``core.lamp_model``; Phi the light's
``caustic_cone.power`` in W, A the flame's surface in m^2), driven by that power through the same
simple-expression drivers the cone's energies use (``drivers``), so it flickers with the lamp and
``bake`` bakes it with the rest. Its colour is its light's flame colour (``caustic_cone.flame_temperature``,
``core.colour``) at the luminance :data:`FLAME_LUMINANCE`, set again when the temperature changes
(``lights.on_colour_changed``). The lamp models (``lamps.models``) give their flame meshes this material.
"""
import bpy

from ..materials import shader_material
from ..tags import MODEL_ROLE, ROLE_KEY
from . import drivers
from .cycles import flame_rgb

# The flame's emission colour is its light's colour (``cycles.flame_rgb``, luminance 1) times this: the
# luminance of the hand-picked (1.0, 0.62, 0.26) it had before, so the drawn flame is as bright as it was.
FLAME_LUMINANCE = 0.6748


def _flame_name(light):
    return f"Cordoba flame {light.name}"


def _set_flame_colour(mat, light):
    rgb = [FLAME_LUMINANCE * c for c in flame_rgb(light)]
    mat.node_tree.nodes["Flame"].inputs["Color"].default_value = (*rgb, 1.0)
    mat.diffuse_color = (*(c / max(rgb) for c in rgb), 1.0)       # the viewport's solid colour, at most 1


def recolour_flame(light):
    """Give the flame material of ``light`` (if a lamp model made one) the light's colour."""
    mat = bpy.data.materials.get(_flame_name(light))
    if mat is not None and mat.node_tree is not None and "Flame" in mat.node_tree.nodes:
        _set_flame_colour(mat, light)


def flame_material(light, flame_area):
    """The flame material of Caustic Cone ``light``: emission = its flame's radiance, driven by its power,
    in its light's colour."""
    name = _flame_name(light)
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat, node = shader_material(name, "ShaderNodeEmission", {"Strength": 0.0})
        node.name = "Flame"
        mat.cycles.emission_sampling = "NONE"        # the Caustic Cone is the light; the flame is only seen
        mat[ROLE_KEY] = MODEL_ROLE
    _set_flame_colour(mat, light)
    drivers.drive(mat.node_tree, 'nodes["Flame"].inputs["Strength"].default_value', light,
                  1.0 / (3.141592653589793 * flame_area))
    return mat
