"""Panels: the Caustic Cone section in Light properties, and the 3D View sidebar tab.

Labels with numbers are translated templates (``iface_``) filled in afterwards, and
lengths are written as Blender writes a length property: in the scene's unit system,
times the scene's unit scale (``bpy.utils.units.to_string``).
"""
import bpy
from bpy.app.translations import pgettext_iface as iface_

from ...core.units import LUMENS_PER_WATT
from . import cycles, lights


# Blender's length units: metres per unit, symbol (Scene > Units > Length).
_LENGTH_UNITS = {"KILOMETERS": (1e3, "km"), "METERS": (1.0, "m"), "CENTIMETERS": (1e-2, "cm"),
                 "MILLIMETERS": (1e-3, "mm"), "MICROMETERS": (1e-6, "\u00b5m"), "MILES": (1609.344, "mi"),
                 "FEET": (0.3048, "'"), "INCHES": (0.0254, '"'), "THOU": (2.54e-5, "thou")}


def scene_length(scene, value):
    """``value`` (Blender units) as Blender shows a length property in ``scene``: unit system, length unit
    and unit scale."""
    units = scene.unit_settings
    metres = value * units.scale_length
    if units.system == "NONE":
        return f"{metres:.3f}"
    if units.length_unit in _LENGTH_UNITS:
        factor, symbol = _LENGTH_UNITS[units.length_unit]
        return f"{metres / factor:.3f} {symbol}" if symbol[0].isalpha() or symbol[0] == "\u00b5" \
            else f"{metres / factor:.3f}{symbol}"
    return bpy.utils.units.to_string(units.system, "LENGTH", metres, precision=3, split_unit=units.use_separate)


_NOTES = {}


def description_note(light):
    """A line for a profile from the description alone (no photograph), with its uncertainty; else ""."""
    text = light.caustic_cone.profile_json
    key = hash(text)
    if key not in _NOTES:
        import json

        provenance = json.loads(text).get("provenance", {}) if text else {}
        note = ""
        if provenance.get("source") == "description":
            uncertainty = (provenance.get("uncertainty") or {}).get("relative_l2")
            note = "From the description alone: not validated by photographs"
            if uncertainty is not None:
                note += f" (\N{PLUS-MINUS SIGN}{100 * uncertainty:.0f} % provisional)"
        _NOTES.clear()
        _NOTES[key] = note
    return _NOTES[key]


def draw_settings(layout, light):
    """The Light properties section (also used by tests with a recording layout)."""
    settings = light.caustic_cone
    layout.use_property_split = True
    note = description_note(light)
    if note:
        layout.label(text=note, icon="INFO")
    layout.prop(settings, "source")
    if settings.source == "BUILTIN":
        layout.prop(settings, "builtin")
    elif settings.source in ("JSON", "IES"):
        layout.prop(settings, "filepath")
    layout.prop(settings, "power")
    flux = settings.power * settings.profile_flux
    layout.label(text=iface_("Emits {:.4g} W ({:.4g} lm)").format(flux, flux * LUMENS_PER_WATT), translate=False)
    layout.label(text=iface_("Light Power {:.4g} W: the node tree's scale, 4\u03c0 \u00d7 peak W/sr per W of flame "
                             "(locked)").format(light.energy), translate=False)
    column = layout.column(heading="Made For")
    column.prop(settings, "fixture")
    column.prop(settings, "fill")
    column.prop(settings, "height")
    box = layout.box()
    box.label(text="EEVEE Spot Bundle")
    box.prop(settings, "eevee_tolerance")
    box.prop(settings, "eevee_max_spots")
    box.prop(settings, "eevee_cutoff_distance")
    box.prop(settings, "eevee_shadows")
    box.label(text=iface_("{:d} lights, floor error {:.2f} %").format(settings.bundle_size,
                                                                      100 * settings.bundle_error), translate=False)
    box = layout.box()
    box.label(text="Cycles Node Tree")
    box.label(text=iface_("Profile curve: {:d} nodes, {:.2f}\N{DEGREE SIGN} apart").format(
        cycles.TABLE_NODES, cycles.TABLE_STEP_DEG), translate=False)
    if settings.status:
        layout.label(text=settings.status, icon="ERROR")
    layout.operator("light.caustic_cone_sync", icon="FILE_REFRESH")
    layout.operator("object.caustic_cone_to_ies_light", icon="LIGHT_POINT")


class DATA_PT_caustic_cone(bpy.types.Panel):
    bl_label = "Caustic Cone"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        light = getattr(context, "light", None)
        return light is not None and light.caustic_cone.is_caustic_cone

    def draw(self, context):
        draw_settings(self.layout, context.light)


def draw_scene_list(layout, scene, window_manager=None):
    """The sidebar list: every Caustic Cone light with its fixture, fill, height and power."""
    if window_manager is not None:
        layout.prop(window_manager.caustic_cones, "show_cones")
    cones = lights.caustic_cone_lights(scene)
    if not cones:
        layout.label(text="No Caustic Cone lights in this scene")
        layout.operator("object.caustic_cone_add", icon="ADD")
        return
    for obj in cones:
        settings = obj.data.caustic_cone
        box = layout.box()
        box.label(text=obj.name, icon="LIGHT_SPOT")
        box.label(text=iface_("{}, fill {:.2f}, height {}").format(settings.fixture or "?", settings.fill,
                                                                   scene_length(scene, settings.height)),
                  translate=False)
        box.prop(settings, "power")


class VIEW3D_PT_caustic_cones(bpy.types.Panel):
    bl_label = "Caustic Cones"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        draw_scene_list(self.layout, context.scene, getattr(context, "window_manager", None))


classes = (DATA_PT_caustic_cone, VIEW3D_PT_caustic_cones)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
