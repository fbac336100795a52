"""EEVEE representation: a bundle of coaxial point/spot lights, children of the Caustic Cone object.

EEVEE has no light node trees, so the profile is approximated by
:func:`caustic_cones.core.spot_bundle.fit_spot_bundle` (fewest lights within the
light's ``eevee_tolerance``). Each bundle light is a child object at the cone's
origin: 'DOWN' spots point along the parent's -Z (straight down), 'UP' spots
along +Z, the 'POINT' light is isotropic. Light power P_k = 4 pi I_k * flame power
(W; I_k may be negative), driven by the cone's ``caustic_cone.power``.

The children must not add light in Cycles: each has a node tree whose Emission
strength is 0 (Cycles then drops the light; EEVEE ignores node trees). Every
child shares one custom influence distance so positive and negative spots cut
off together.
"""
import math

from . import drivers

BUNDLE_KEY = "caustic_cone_bundle_index"   # custom property marking a bundle child, value = index
_MIN_SPOT_SIZE = math.radians(1.0)


def bundle_children(obj):
    return [child for child in obj.children if BUNDLE_KEY in child.keys()]


def remove_bundle(obj):
    """Delete ``obj``'s bundle children and their light datablocks (no orphans)."""
    import bpy
    for child in bundle_children(obj):
        data = child.data
        bpy.data.objects.remove(child, do_unlink=True)
        if data is not None and data.users == 0:
            bpy.data.lights.remove(data)


def _silence_in_cycles(light):
    light.use_nodes = True
    tree = light.node_tree
    tree.nodes.clear()
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 0.0
    output = tree.nodes.new("ShaderNodeOutputLight")
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])


def build_bundle(obj, bundle):
    """Replace ``obj``'s bundle children by lights for ``bundle`` (a SpotBundle)."""
    import bpy
    cone_light = obj.data
    settings = cone_light.caustic_cone
    remove_bundle(obj)
    collections = list(obj.users_collection) or [bpy.context.scene.collection]
    for index, part in enumerate(bundle.lights):
        kind = "POINT" if part.kind == "POINT" else "SPOT"
        data = bpy.data.lights.new(f"{obj.name} EEVEE {index}", kind)
        if kind == "SPOT":
            data.spot_size = min(max(2.0 * part.half_angle, _MIN_SPOT_SIZE), math.pi)
            data.spot_blend = min(max(part.blend, 0.0), 1.0)
            data.show_cone = False
        data.shadow_soft_size = 0.0
        data.normalize = True
        data.color = (1.0, 1.0, 1.0)
        data.use_custom_distance = True
        data.cutoff_distance = settings.eevee_cutoff_distance
        _silence_in_cycles(data)
        drivers.drive_energy(data, cone_light, 4.0 * math.pi * part.intensity)
        child = bpy.data.objects.new(data.name, data)
        child[BUNDLE_KEY] = index
        for collection in collections:
            collection.objects.link(child)
        child.parent = obj
        child.matrix_parent_inverse.identity()
        child.rotation_euler = (math.pi, 0.0, 0.0) if part.kind == "UP" else (0.0, 0.0, 0.0)
        child.hide_select = True
    return bundle_children(obj)
