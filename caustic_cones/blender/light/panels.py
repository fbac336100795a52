"""Panels: the Caustic Cone section in Light properties, the 3D View sidebar tab and its help."""
import os

import bpy

from ...core.units import LUMENS_PER_WATT
from . import cycles, lights, properties


def draw_flame(layout, owner, lumens="lumens", watts=None):
    """The flame in lumens, with its watts beside it (683 lm per W)."""
    row = layout.row()
    row.prop(owner, lumens)
    value = getattr(owner, watts) if watts else getattr(owner, lumens) / LUMENS_PER_WATT
    row.label(text=f"= {value * 1000:.2f} mW")


def length_text(scene, metres):
    """A length in the scene's unit system (Scene > Units), e.g. 3 m -> '9.8\'' in imperial."""
    units = scene.unit_settings if scene is not None else None
    if units is None or units.system == "NONE":
        return f"{metres:.2f} m"
    return bpy.utils.units.to_string(units.system, "LENGTH", metres / (units.scale_length or 1.0), precision=3)


def draw_settings(layout, light, context=None):
    """The Light properties section (also used by tests with a recording layout)."""
    settings = light.caustic_cone
    layout.use_property_split = True
    layout.prop(settings, "source")
    if settings.source == "BUILTIN":
        label = settings.builtin or "(none)"
        layout.menu(CAUSTIC_CONES_MT_builtin_profiles.bl_idname, text=label)
    elif settings.source in ("JSON", "IES"):
        layout.prop(settings, "filepath")
    draw_flame(layout, settings, "lumens", "power")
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
        column.label(text=f"Made for: {settings.fixture or '?'} fixture, fill {settings.fill:.2f}, "
                          f"height {length_text(scene, settings.height)}")
    box = layout.box()
    box.label(text="EEVEE (drawn with spot lights)")
    box.prop(settings, "eevee_tolerance")
    box.prop(settings, "eevee_max_spots")
    box.prop(settings, "eevee_cutoff_distance")
    box.prop(settings, "eevee_shadows")
    box.label(text=f"{settings.bundle_size} spot lights, floor error {100 * settings.bundle_error:.2f} %")
    box = layout.box()
    box.label(text="Cycles (exact light pattern)")
    box.label(text=f"Pattern curve: {cycles.TABLE_NODES} points, {cycles.TABLE_STEP_DEG:.2f}\N{DEGREE SIGN} apart")
    if settings.status:
        layout.label(text=settings.status, icon="ERROR")
    layout.operator("light.caustic_cone_sync", icon="FILE_REFRESH")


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
        draw_settings(self.layout, context.light, context)


def draw_scene_list(layout, scene):
    """The sidebar list: every Caustic Cone light with its fixture, fill, height and power."""
    cones = lights.caustic_cone_lights(scene)
    if not cones:
        layout.label(text="No Caustic Cone lights in this scene")
        layout.operator("object.caustic_cone_add", icon="ADD")
        return
    for obj in cones:
        settings = obj.data.caustic_cone
        box = layout.box()
        box.label(text=obj.name, icon="LIGHT_SPOT")
        box.label(text=f"{settings.fixture or '?'}, fill {settings.fill:.2f}, "
                       f"height {length_text(scene, settings.height)}")
        draw_flame(box, settings, "lumens", "power")


class VIEW3D_PT_caustic_cones(bpy.types.Panel):
    bl_label = "Caustic Cones"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        draw_scene_list(self.layout, context.scene)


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
    column.label(text="Each lamp is a Caustic Cone: its light pattern was")
    column.label(text="fitted to photographs of a real glass, water and oil lamp.")
    column.label(text="Flames in lumens (683 lm = 1 W); fills empty / half / full.")
    column.label(text=f"Historical sources of the hall and lamps: {SOURCES_DOC}")
    column.label(text=f"How well the patterns match the photographs: {VALIDATION_DOC}")
    for line in validation_summary():
        column.label(text=line)
    for doc in (SOURCES_DOC, VALIDATION_DOC):
        path = os.path.join(PROJECT, doc)
        if os.path.isfile(path):
            layout.operator("wm.path_open", text=f"Open {doc}", icon="HELP").filepath = path


class VIEW3D_PT_caustic_cones_help(bpy.types.Panel):
    bl_label = "Help and Sources"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_help(self.layout)


classes = (CAUSTIC_CONES_MT_builtin_profiles, DATA_PT_caustic_cone, VIEW3D_PT_caustic_cones,
           VIEW3D_PT_caustic_cones_help)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
