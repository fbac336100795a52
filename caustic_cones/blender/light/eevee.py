"""EEVEE representation: a bundle of coaxial point/spot lights, children of the Caustic Cone object.

EEVEE has no light node trees, so the profile is approximated by
:func:`caustic_cones.core.spot_bundle.fit_spot_bundle` (fewest lights within the
light's ``eevee_tolerance``). Each bundle light is a child object at the cone's
origin: 'DOWN' spots point along the parent's -Z (straight down), 'UP' spots
along +Z, the 'POINT' light is isotropic. Light power P_k = 4 pi I_k * flame power
(W; I_k may be negative), driven by the cone's ``caustic_cone.power``; colour and exposure driven by the
cone light's (Light > Colour and Exposure act in both engines; the flame temperature sets that colour,
luminance 1, :func:`cycles.flame_rgb`). Each bundle object's ``hide_render`` and ``hide_viewport`` are
driven by the cone object's, so hiding the lamp hides it in EEVEE as in Cycles.

The children must not add light in Cycles: each has a node tree whose Emission
strength is 0 (Cycles then drops the light; EEVEE ignores node trees). Every
child shares one custom influence distance so positive and negative spots cut
off together.

Light linking and shadow linking: the cone object's ``light_linking`` receiver and
blocker collections are copied to every bundle light (EEVEE links per light object,
and the bundle lights are the ones EEVEE renders); :func:`follow_lamp` keeps
them equal afterwards (the depsgraph handler calls it when a cone changes), so
setting or clearing a collection on the lamp sets or clears it on its bundle; it does
the same for the lamp's ``hide_viewport`` and for the collections it is in (M).

Shadows: the weakest lights, together at most ``SHADOW_LEAK_FRACTION`` of the
bundle's peak intensity, cast none (``core.spot_bundle.shadowless_lights``): all
spots share one position and so one visibility, and the shadow maps of lights
that carry ~1 % of the light cost as much as those of the strong ones (with many
lamps EEVEE's shadow update is most of its render time, reports/mosque).
"""
import math

from ...core.errors import InputError
from ...core.spot_bundle import shadowless_lights
from . import cycles, drivers

BUNDLE_KEY = "caustic_cone_bundle_index"   # custom property marking a bundle child, value = index
_MIN_SPOT_SIZE = math.radians(1.0)
SHADOW_LEAK_FRACTION = 0.02    # light that may reach a shadowed point, fraction of the bundle's peak intensity


def bundle_children(obj):
    """``obj``'s bundle lights. Blender's ``obj.children`` scans every object in the file."""
    return [child for child in obj.children if BUNDLE_KEY in child.keys()]


LINKING_SLOTS = ("receiver_collection", "blocker_collection")


def sync_light_linking(obj, children=None):
    """Give ``obj``'s bundle lights the cone's light- and shadow-linking collections; returns how many changed."""
    wanted = [getattr(obj.light_linking, slot) for slot in LINKING_SLOTS]
    changed = 0
    for child in bundle_children(obj) if children is None else children:
        for slot, collection in zip(LINKING_SLOTS, wanted):
            if getattr(child.light_linking, slot) != collection:
                setattr(child.light_linking, slot, collection)
                changed += 1
    return changed


def follow_lamp(obj, children=None):
    """Give ``obj``'s bundle lights what the user last changed on the lamp object: its light- and
    shadow-linking collections, ``hide_viewport`` and the collections it is in (M moves only the lamp; a
    view layer that excludes its new collection must exclude its bundle too). Returns how many things changed.
    (``hide_render`` is a driver: it needs no add-on.)"""
    children = bundle_children(obj) if children is None else children
    changed = sync_light_linking(obj, children)
    wanted = list(obj.users_collection)
    # The bundle is moved and hidden as one: when its first light agrees, all do (``users_collection`` scans
    # every collection, and a new lamp, a changed lamp and a moved lamp all come here).
    if not children or (children[0].hide_viewport == obj.hide_viewport
                        and set(children[0].users_collection) == set(wanted)):
        return changed
    for child in children:
        if child.hide_viewport != obj.hide_viewport:
            child.hide_viewport = obj.hide_viewport
            changed += 1
        current = list(child.users_collection)
        for collection in wanted:
            if collection not in current:
                collection.objects.link(child)
                changed += 1
        for collection in current:
            if collection not in wanted:
                collection.objects.unlink(child)
                changed += 1
    return changed


def remove_bundle(obj, children=None):
    """Delete ``obj``'s bundle children (or the given ones) and their light datablocks (no orphans)."""
    import bpy
    for child in bundle_children(obj) if children is None else children:
        data = child.data
        bpy.data.objects.remove(child, do_unlink=True)
        if data is not None and data.users == 0:
            bpy.data.lights.remove(data)


# Name of the last bundle light made of each kind; new ones are copies of it (see cycles._template: making
# the silencing node tree from scratch scans the whole file, copying a light does not).
_template = {"POINT": "", "SPOT": ""}
# Light settings build_bundle() writes itself (a template may differ from a new light only in these).
_SET_BY_BUILD = frozenset(("name", "type", "energy", "spot_size", "spot_blend", "show_cone", "shadow_soft_size",
                           "normalize", "color", "exposure", "use_custom_distance", "cutoff_distance", "use_nodes",
                           "use_shadow"))


def _silenced(light):
    """True if ``light``'s node tree is just Emission (strength 0) -> Light Output."""
    tree = light.node_tree if light.use_nodes else None
    if tree is None or len(tree.nodes) != 2 or len(tree.links) != 1 or tree.animation_data is not None:
        return False
    emission = tree.nodes.get("Emission")
    return (emission is not None and emission.bl_idname == "ShaderNodeEmission"
            and not emission.inputs["Strength"].is_linked and emission.inputs["Strength"].default_value == 0.0
            and emission.outputs["Emission"].is_linked
            and emission.outputs["Emission"].links[0].to_node.bl_idname == "ShaderNodeOutputLight")


def _silence_in_cycles(light):
    light.use_nodes = True
    tree = light.node_tree
    tree.nodes.clear()
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 0.0
    output = tree.nodes.new("ShaderNodeOutputLight")
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])


def _new_bundle_light(name, kind, template=None):
    """A new light of ``kind`` ('POINT'/'SPOT') whose node tree silences it in Cycles (named ``name`` if new).

    ``template``: a light of that kind just made by this function (else the last one is looked up by name).
    """
    import bpy
    if template is None and _template[kind]:
        template = bpy.data.lights.get(_template[kind])
    if template is not None and template.type == kind and _silenced(template) \
            and cycles.is_pristine(template, _SET_BY_BUILD):
        # The copy keeps Blender's copy name (template name + number): renaming an ID re-sorts
        # bpy.data by name and costs O(all IDs); the bundle's objects carry the readable names.
        data = template.copy()
        data.animation_data_clear()      # the template's drivers read another cone
    else:
        data = bpy.data.lights.new(name, kind)
        _silence_in_cycles(data)
    _template[kind] = data.name
    return data


def build_bundle(obj, bundle, collections=None, children=None):
    """Replace ``obj``'s bundle children by lights for ``bundle`` (a SpotBundle); returns the new children.

    ``collections`` (where ``obj`` is linked) and ``children`` (its current bundle
    children) skip ``obj.users_collection`` and ``obj.children``, which both scan the
    whole file; a caller that has just created ``obj`` knows them.
    """
    import bpy
    cone_light = obj.data
    settings = cone_light.caustic_cone
    remove_bundle(obj, children)
    if collections is None:
        collections = list(obj.users_collection) or [bpy.context.scene.collection]
    created = []
    made = {}      # kind -> the last light made here (a template without a name lookup)
    shadowless = set(shadowless_lights(bundle, SHADOW_LEAK_FRACTION))
    for index, part in enumerate(bundle.lights):
        kind = "POINT" if part.kind == "POINT" else "SPOT"
        data = made[kind] = _new_bundle_light(f"{obj.name} EEVEE {index}", kind, made.get(kind))
        if kind == "SPOT":
            data.spot_size = min(max(2.0 * part.half_angle, _MIN_SPOT_SIZE), math.pi)
            data.spot_blend = min(max(part.blend, 0.0), 1.0)
            data.show_cone = False
        data.shadow_soft_size = 0.0
        data.normalize = True
        for component in range(3):      # Light > Colour of the lamp reaches its bundle (the flame's by default)
            drivers.follow(data, "color", cone_light, component)
        drivers.follow(data, "exposure", cone_light)
        data.use_custom_distance = True
        data.cutoff_distance = settings.eevee_cutoff_distance
        data.use_shadow = settings.eevee_shadows and index not in shadowless
        drivers.drive_energy(data, cone_light, 4.0 * math.pi * part.intensity)
        child = bpy.data.objects.new(f"{obj.name} EEVEE {index}", data)
        child[BUNDLE_KEY] = index
        created.append(child)
        try:
            for collection in collections:
                collection.objects.link(child)
        except RuntimeError as error:       # e.g. a collection linked from a library: leave nothing behind
            remove_bundle(obj, created)
            raise InputError(f"{obj.name!r}: its EEVEE bundle cannot be built ({error})") from None
        child.parent = obj
        child.matrix_parent_inverse.identity()
        child.rotation_euler = (math.pi, 0.0, 0.0) if part.kind == "UP" else (0.0, 0.0, 0.0)
        child.hide_select = True
        drivers.follow(child, "hide_render", obj)      # renders without the add-on too
        child.hide_viewport = obj.hide_viewport
    sync_light_linking(obj, created)
    return created
