"""Panels: the Caustic Cone section in Light properties, the 3D View sidebar tab and its help.

Labels with numbers are translated templates (``iface_``) filled in afterwards, and
lengths are written as Blender writes a length property: in the scene's unit system,
times the scene's unit scale (``bpy.utils.units.to_string``).
"""
import os

import bpy
from bpy.app.translations import pgettext_iface as iface_

from ...core.units import LUMENS_PER_WATT
from ..tags import JAR_ROLE, POLY_ROLE, ROLE_KEY
from . import cycles, lights, properties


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
                note += f" (\N{PLUS-MINUS SIGN}{100 * uncertainty:.0f} % from a real lamp, median)"
        _NOTES.clear()
        _NOTES[key] = note
    return _NOTES[key]


def draw_flame(layout, owner, lumens="lumens", watts=None):
    """The flame in lumens, with its watts beside it (683 lm per W)."""
    row = layout.row()
    row.prop(owner, lumens)
    value = getattr(owner, watts) if watts else getattr(owner, lumens) / LUMENS_PER_WATT
    row.label(text=iface_("= {:.2f} mW").format(value * 1000), translate=False)


def draw_settings(layout, light, context=None):
    """The Light properties section (also used by tests with a recording layout)."""
    settings = light.caustic_cone
    layout.use_property_split = True
    note = description_note(light)
    if note:
        layout.label(text=note, icon="INFO")
    layout.prop(settings, "source")
    if settings.source == "BUILTIN":
        label = settings.builtin or "(none)"
        layout.menu(CAUSTIC_CONES_MT_builtin_profiles.bl_idname, text=label)
    elif settings.source in ("JSON", "IES"):
        layout.prop(settings, "filepath")
    draw_flame(layout, settings, "lumens", "power")
    layout.prop(settings, "flame_temperature")
    flux = settings.power * settings.profile_flux
    layout.label(text=iface_("Emits {:.4g} W ({:.4g} lm)").format(flux, flux * LUMENS_PER_WATT), translate=False)
    column = layout.column(heading="Lamp")
    if settings.source == "PREDICTED":
        column.prop(settings, "lamp_fixture")
        column.prop(settings, "fill_preset")
        if settings.fill_preset == "CUSTOM":
            column.prop(settings, "fill")
        column.prop(settings, "height")
        note = _profile_note(settings)
        if note:
            column.label(text=note, icon="ERROR" if not note.startswith("predicted") else "CHECKMARK")
    else:     # the profile says what it was made for; only a lamp prediction is chosen by these
        scene = getattr(context, "scene", None) or bpy.context.scene
        column.label(text=iface_("Made for: {} fixture, fill {:.2f}, height {}").format(
            settings.fixture or "?", settings.fill, scene_length(scene, settings.height)), translate=False)
    if settings.status:
        layout.label(text=settings.status, icon="ERROR")
    layout.operator("light.caustic_cone_sync", icon="FILE_REFRESH")
    layout.operator("object.caustic_cone_to_ies_light", icon="LIGHT_POINT")


def draw_details(layout, light):
    """The Details sub-panel: how each engine draws the lamp (the renderers' settings, not the lamp's)."""
    settings = light.caustic_cone
    layout.use_property_split = True
    layout.label(text=iface_("Light Power {:.4g} W: the node tree's scale, 4\u03c0 \u00d7 peak W/sr per W of flame "
                             "(locked)").format(light.energy), translate=False)
    box = layout.box()
    box.label(text="EEVEE (drawn with spot lights)")
    box.prop(settings, "eevee_tolerance")
    box.prop(settings, "eevee_max_spots")
    box.prop(settings, "eevee_cutoff_distance")
    box.prop(settings, "eevee_shadows")
    box.label(text=iface_("{:d} spot lights, floor error {:.2f} %").format(settings.bundle_size,
                                                                           100 * settings.bundle_error),
              translate=False)
    box = layout.box()
    box.label(text="Cycles (exact light pattern)")
    box.prop(settings, "near_surfaces")
    box.label(text=iface_("Pattern curve: {:d} points, {:.2f}\N{DEGREE SIGN} apart").format(
        cycles.TABLE_NODES, cycles.TABLE_STEP_DEG), translate=False)


def _profile_note(settings):
    import json

    from ...core.profile import CausticConeProfile
    from ...lamp_profiles.lamp import profile_note
    if not settings.profile_json:
        return ""
    return profile_note(CausticConeProfile.from_dict(json.loads(settings.profile_json)))


class CAUSTIC_CONES_MT_builtin_profiles(bpy.types.Menu):
    """The built-in profiles (the TEST ones only in developer mode)"""
    bl_idname = "CAUSTIC_CONES_MT_builtin_profiles"
    bl_label = "Built-in Profiles"

    def draw(self, context):
        light = getattr(context, "light", None)
        if light is None:
            return
        for name in properties.visible_builtins(context):
            self.layout.prop_enum(light.caustic_cone, "builtin", name)


class CausticConeLightPanel:
    """What the Light properties panels of a Caustic Cone share (as Blender's own DataButtonsPanel)."""
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        light = getattr(context, "light", None)
        return light is not None and light.caustic_cone.is_caustic_cone


class DATA_PT_caustic_cone(CausticConeLightPanel, bpy.types.Panel):
    bl_label = "Caustic Cone"

    def draw(self, context):
        draw_settings(self.layout, context.light, context)


class DATA_PT_caustic_cone_details(CausticConeLightPanel, bpy.types.Panel):
    bl_label = "Details"
    bl_parent_id = "DATA_PT_caustic_cone"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_details(self.layout, context.light)


# The lamp groups the sidebar list counts and filters by: the role a placement tags its cones with.
LAMP_GROUPS = (("ALL", "All Lamps", "Every Caustic Cone light of the scene"),
               (JAR_ROLE, "Jar Lamps", "The jar lamps Place Jar Lamps hung"),
               (POLY_ROLE, "Polycandela Cups", "The cups of the polycandela Place Polycandela hung"),
               ("OTHER", "Other", "Caustic Cones added by hand or from a script"))


def lamp_group(obj):
    """Which of LAMP_GROUPS (not ALL) the cone ``obj`` belongs to."""
    role = obj.get(ROLE_KEY)
    return role if role in (JAR_ROLE, POLY_ROLE) else "OTHER"


def group_counts(cones):
    """{group: number of cones} for the groups that have any, in LAMP_GROUPS' order."""
    counts = {}
    for obj in cones:
        counts[lamp_group(obj)] = counts.get(lamp_group(obj), 0) + 1
    return {key: counts[key] for key, _, _ in LAMP_GROUPS if key in counts}


class CAUSTIC_CONES_UL_lamps(bpy.types.UIList):
    """The scene's Caustic Cone lights, one row each, filtered by name and by lamp group"""

    filter_group: bpy.props.EnumProperty(name="Group", items=LAMP_GROUPS, default="ALL",
                                         description="Show only the lamps of this group")

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        settings = item.data.caustic_cone
        row = layout.row(align=True)
        row.label(text=item.name, icon="LIGHT_SPOT")
        row.label(text=iface_("{}, fill {:.2f}, {:.3g} lm").format(settings.fixture or "?", settings.fill,
                                                                  settings.lumens), translate=False)

    def draw_filter(self, context, layout):
        row = layout.row()
        row.prop(self, "filter_name", text="")
        row.prop(self, "filter_group", text="")

    def filter_items(self, context, data, propname):
        objects = getattr(data, propname)
        helper = bpy.types.UI_UL_list           # Blender's own name filter (wildcards) and sort
        by_name = helper.filter_items_by_name(self.filter_name, self.bitflag_filter_item, objects, "name") \
            if self.filter_name else [self.bitflag_filter_item] * len(objects)
        flags = [flag if flag and lights.is_caustic_cone(obj)
                 and (self.filter_group == "ALL" or lamp_group(obj) == self.filter_group) else 0
                 for flag, obj in zip(by_name, objects)]
        return flags, helper.sort_items_by_name(objects, "name") if self.use_filter_sort_alpha else []


def active_lamp(scene, window_manager, cones):
    """The lamp picked in the list, else the first lamp (None when there is none)."""
    index = window_manager.caustic_cones.lamp_index if window_manager is not None else -1
    if 0 <= index < len(scene.objects) and lights.is_caustic_cone(scene.objects[index]):
        return scene.objects[index]
    return cones[0] if cones else None


def draw_scene_list(layout, scene, window_manager=None):
    """The sidebar list: the scene's Caustic Cones counted per group, a filterable list, and the picked lamp."""
    if window_manager is not None:
        layout.prop(window_manager.caustic_cones, "show_cones")
    cones = lights.caustic_cone_lights(scene)
    if not cones:
        layout.label(text="No Caustic Cone lights in this scene")
        layout.operator("object.caustic_cone_add", icon="ADD")
        return
    names = {key: name for key, name, _ in LAMP_GROUPS}
    layout.label(text=", ".join(iface_("{}: {:d}").format(names[key], count)
                                for key, count in group_counts(cones).items()), translate=False)
    if window_manager is not None:
        layout.template_list("CAUSTIC_CONES_UL_lamps", "", scene, "objects", window_manager.caustic_cones,
                             "lamp_index", rows=6)
    obj = active_lamp(scene, window_manager, cones)
    settings = obj.data.caustic_cone
    box = layout.box()
    box.label(text=obj.name, icon="LIGHT_SPOT")
    box.label(text=iface_("{}, fill {:.2f}, height {}").format(settings.fixture or "?", settings.fill,
                                                               scene_length(scene, settings.height)),
              translate=False)
    draw_flame(box, settings, "lumens", "power")


class VIEW3D_PT_caustic_cones(bpy.types.Panel):
    bl_label = "Caustic Cones"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        draw_scene_list(self.layout, context.scene, getattr(context, "window_manager", None))


SOURCES_DOC = "scenes/README.md"
VALIDATION_DOC = "reports/validation/README.md"
PROJECT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def validation_summary(project=PROJECT):
    """Lines with the validation report's headline numbers (``make validate``), or [] if the report
    is not beside the add-on (an installed extension sees only its own folder)."""
    import json
    try:
        with open(os.path.join(project, "reports", "validation", "results.json"), encoding="utf-8") as stream:
            summary = json.load(stream)["summary"]
        captured, left_out = summary["captured_rel_l2"], summary["loo_fill_physical_rel_l2"]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [f"Floor light vs. photographs: median error {100 * captured['median']:.1f} % "
            f"({captured['n']} lamps)",
            f"Fill not photographed (left out): median error {100 * left_out['median']:.1f} %"]


def draw_help(layout):
    """What the lights are, where the numbers come from (the help panel; tests use a recording layout)."""
    column = layout.column(align=True)
    column.label(text="Each lamp is a Caustic Cone: a light whose pattern is fitted to")
    column.label(text="SIMULATED photographs (light-traced; the study's originals are lost)")
    column.label(text="of three modern test vessels: round globe, cone, flat jar.")
    column.label(text="A vessel you draw yourself: from its drawing only, no photograph.")
    column.label(text="Flames in lumens (683 lm = 1 W); fills empty / half / full.")
    column.label(text=iface_("Historical sources of the hall and lamps: {}").format(SOURCES_DOC), translate=False)
    column.label(text=iface_("How well the patterns match the photographs: {}").format(VALIDATION_DOC),
                 translate=False)
    for line in validation_summary():
        column.label(text=line)
    for doc in (SOURCES_DOC, VALIDATION_DOC):
        path = os.path.join(PROJECT, doc)
        if os.path.isfile(path):
            layout.operator("wm.path_open", text=iface_("Open {}").format(doc), translate=False, icon="HELP").filepath = path


class VIEW3D_PT_caustic_cones_help(bpy.types.Panel):
    bl_label = "Help and Sources"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_help(self.layout)


classes = (CAUSTIC_CONES_MT_builtin_profiles, CAUSTIC_CONES_UL_lamps, DATA_PT_caustic_cone, DATA_PT_caustic_cone_details,
           VIEW3D_PT_caustic_cones, VIEW3D_PT_caustic_cones_help)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
