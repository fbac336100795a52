"""Between a Caustic Cone and a plain Blender IES light, both ways (Object ▸ Convert).

A plain IES light is a point light whose node tree is IES Texture -> Emission
Strength -> Light Output, the way Blender users light with IES files. Cycles gives
it the radiant intensity P / (4 pi) * candela * 4 pi / 177.83 = P * candela / 177.83
W/sr for power P (``intern/cycles/util/ies.cpp``), a Caustic Cone of flame power p
read from the same file has p * candela / 683 W/sr, so the two are the same light at

    P = p * 177.83 / 683 = 0.2604 W per W of flame    (CYCLES_IES_WATTS_PER_FLAME_WATT)

(measured on a floor by tests/blender/light/test_convert.py and, for real files,
test_ies_cycles.py). The plain light also carries Light ▸ Exposure (x 2^exposure)
and the IES node's Strength input, which the conversion to a Caustic Cone folds
into the flame power.

* :func:`to_ies_light`: a Caustic Cone -> a plain point light (radius 0) of power
  0.2604 W x flame power whose IES Texture reads the profile written as LM-63-2002 for
  1 W of flame, stored in the .blend as a text datablock (nothing written to disk).
  Same transform, parent, collections and light linking; the lamp is removed unless
  kept. EEVEE ignores light node trees, so there the plain light is an isotropic
  point light: it is a light for Cycles and for tools that read IES files. An
  animated flame power (flicker) is not carried over.
* :func:`from_ies_light`: the reverse; the IES text comes from the node's internal
  text or its external file, read as :func:`caustic_cones.core.ies.parse_ies` reads it.

Both raise InputError for a light they cannot convert, before anything is created.
"""
import math

import bpy

from ...core.errors import InputError
from ...core.ies import CYCLES_IES_WATTS_PER_FLAME_WATT, ies_text, parse_ies, read_ies
from ..registration import classes_and_menu
from . import eevee, lights


def _ies_tree(light):
    """(IES Texture node, its Strength) if ``light``'s tree is IES Texture -> Emission Strength -> Output, else None."""
    tree = light.node_tree if light.use_nodes else None
    if tree is None:
        return None
    for node in tree.nodes:
        if node.bl_idname != "ShaderNodeTexIES" or node.inputs["Vector"].is_linked or node.inputs["Strength"].is_linked:
            continue
        for link in node.outputs["Fac"].links:
            emission = link.to_node
            if emission.bl_idname == "ShaderNodeEmission" and link.to_socket.identifier == "Strength" and any(
                    out.to_node.bl_idname == "ShaderNodeOutputLight" for out in emission.outputs["Emission"].links):
                return node, node.inputs["Strength"].default_value
    return None


def is_ies_light(obj):
    """True for a plain (not Caustic Cone) point light whose node tree is an IES Texture -> Emission."""
    return (obj is not None and obj.type == "LIGHT" and obj.data.type == "POINT"
            and not obj.data.caustic_cone.is_caustic_cone and _ies_tree(obj.data) is not None)


def _profile_of_ies_light(light):
    """(profile, flame power) of a plain IES light; raises InputError."""
    node, strength = _ies_tree(light)
    if node.mode == "INTERNAL":
        if node.ies is None:
            raise InputError(f"light {light.name!r}: its IES Texture node has no text")
        try:
            profile = parse_ies(node.ies.as_string())
        except InputError as error:
            raise InputError(f"light {light.name!r}, text {node.ies.name!r}: {error}") from None
    else:
        if not node.filepath:
            raise InputError(f"light {light.name!r}: its IES Texture node has no file")
        profile = read_ies(bpy.path.abspath(node.filepath))
    # The profile is W/sr per W of flame at the file's flame power w (1 W for a foreign file):
    # P * candela / 177.83 = p * candela / (683 w)  gives  p = P w / 0.2604.
    file_power = profile.provenance.get("ies_flame_power_w", 1.0)
    power = light.energy * 2.0 ** light.exposure * strength * file_power / CYCLES_IES_WATTS_PER_FLAME_WATT
    if not (math.isfinite(power) and power > 0):
        raise InputError(f"light {light.name!r}: its power {light.energy:g} W (x exposure, x strength) must be > 0")
    return profile, power


def _place_like(new, old, collections):
    """Put ``new`` where ``old`` is: in ``collections`` too, same parent, transform, light linking."""
    for collection in collections:
        collection.objects.link(new)
    new.parent = old.parent
    new.matrix_parent_inverse = old.matrix_parent_inverse.copy()
    new.rotation_mode = old.rotation_mode
    new.matrix_basis = old.matrix_basis.copy()      # current even before the depsgraph has run (matrix_world is not)
    for slot in eevee.LINKING_SLOTS:
        setattr(new.light_linking, slot, getattr(old.light_linking, slot))


def to_ies_light(obj, keep=False):
    """Replace the Caustic Cone ``obj`` by a plain Blender IES point light; returns the new object."""
    if not lights.is_caustic_cone(obj):
        raise InputError(f"{obj.name!r} is not a Caustic Cone light")
    lights.check_editable(obj.data, [obj])
    profile = lights.get_profile(obj.data)
    flame_power = obj.data.caustic_cone.power
    text = bpy.data.texts.new(f"{obj.name}.ies")
    text.from_string(ies_text(profile, flame_power_w=1.0))
    data = bpy.data.lights.new(obj.name, "POINT")
    data.energy = CYCLES_IES_WATTS_PER_FLAME_WATT * flame_power
    data.shadow_soft_size = 0.0
    data.color = obj.data.color          # the flame's colour (luminance 1: the same lux)
    data.use_nodes = True
    tree = data.node_tree
    node = tree.nodes.new("ShaderNodeTexIES")
    node.mode, node.ies = "INTERNAL", text
    node.location = (-250, 300)
    tree.links.new(node.outputs["Fac"], tree.nodes["Emission"].inputs["Strength"])
    new = bpy.data.objects.new(obj.name, data)
    _place_like(new, obj, obj.users_collection)
    if not keep:
        name = obj.name
        lights.remove_caustic_cone(obj)
        new.name = name
    return new


def from_ies_light(obj, keep=False):
    """Replace the plain IES point light ``obj`` by a Caustic Cone of the same file; returns the new object."""
    if not is_ies_light(obj):
        raise InputError(f"{obj.name!r} is not a point light whose node tree is IES Texture -> Emission")
    if not (obj.is_editable and obj.data.is_editable):
        raise InputError(f"{obj.name!r} is linked from a library: make it local first")
    profile, power = _profile_of_ies_light(obj.data)
    scene = bpy.context.scene
    collections = list(obj.users_collection)
    new = lights.add_caustic_cone(scene, profile, power=power, name=obj.name,
                                  collection=collections[0] if collections else scene.collection)
    _place_like(new, obj, collections[1:])      # the bundle lights are children: they follow
    eevee.sync_light_linking(new)
    if not keep:
        name, data = obj.name, obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data.users == 0:
            bpy.data.lights.remove(data)
        new.name = name
    return new


class _Convert:
    bl_options = {"REGISTER", "UNDO"}

    keep: bpy.props.BoolProperty(name="Keep Original", default=False,
                                 description="Keep the light that was converted (the new one is added beside it)")

    @classmethod
    def poll(cls, context):
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode")
            return False
        if not any(cls._wants(obj) for obj in context.selected_objects or [context.active_object]):
            cls.poll_message_set(cls.poll_text)
            return False
        return True

    def execute(self, context):
        chosen = [obj for obj in (context.selected_objects or [context.active_object]) if self._wants(obj)]
        made = []
        for obj in chosen:
            animated = lights.is_caustic_cone(obj) and _power_is_animated(obj.data)
            try:
                made.append(self._convert(obj, keep=self.keep))
            except (InputError, ValueError) as error:
                self.report({"ERROR"}, str(error))
                return {"CANCELLED"} if not made else {"FINISHED"}
            if animated:
                self.report({"WARNING"}, f"{made[-1].name!r}: the flame power's animation (flicker) is not "
                                         f"carried over; the light has the current power")
        # Removed originals stay in the view layer's object list (as None) until it is synced again.
        context.view_layer.update()
        for obj in context.view_layer.objects:
            obj.select_set(obj in made)
        context.view_layer.objects.active = made[-1]
        return {"FINISHED"}


def _power_is_animated(light):
    animation = light.animation_data
    return animation is not None and animation.action is not None


class OBJECT_OT_caustic_cone_to_ies_light(_Convert, bpy.types.Operator):
    """Replace the selected Caustic Cones by plain Blender point lights with an IES Texture of their profile \
(Cycles renders them the same; EEVEE ignores IES textures)"""
    bl_idname = "object.caustic_cone_to_ies_light"
    bl_label = "Caustic Cone to IES Light"
    poll_text = "Select a Caustic Cone light"

    @staticmethod
    def _wants(obj):
        return lights.is_caustic_cone(obj)

    @staticmethod
    def _convert(obj, keep):
        return to_ies_light(obj, keep)


class OBJECT_OT_ies_light_to_caustic_cone(_Convert, bpy.types.Operator):
    """Replace the selected point lights with an IES Texture by Caustic Cones of the same file \
(the same light in Cycles, and an EEVEE spot bundle)"""
    bl_idname = "object.ies_light_to_caustic_cone"
    bl_label = "IES Light to Caustic Cone"
    poll_text = "Select a point light whose node tree is IES Texture -> Emission"

    @staticmethod
    def _wants(obj):
        return is_ies_light(obj)

    @staticmethod
    def _convert(obj, keep):
        return from_ies_light(obj, keep)


def menu_func(self, context):
    self.layout.separator()
    self.layout.operator(OBJECT_OT_caustic_cone_to_ies_light.bl_idname)
    self.layout.operator(OBJECT_OT_ies_light_to_caustic_cone.bl_idname)


classes = (OBJECT_OT_caustic_cone_to_ies_light, OBJECT_OT_ies_light_to_caustic_cone)

register, unregister = classes_and_menu(classes, "VIEW3D_MT_object_convert", menu_func)
