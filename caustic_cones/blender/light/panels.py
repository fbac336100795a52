"""Panels: the Caustic Cone section in Light properties, and the 3D View sidebar tab."""
import bpy

from . import cycles, lights


def draw_settings(layout, light):
    """The Light properties section (also used by tests with a recording layout)."""
    settings = light.caustic_cone
    layout.use_property_split = True
    layout.prop(settings, "source")
    if settings.source == "BUILTIN":
        layout.prop(settings, "builtin")
    elif settings.source in ("JSON", "IES"):
        layout.prop(settings, "filepath")
    layout.prop(settings, "power")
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
    box.label(text=f"{settings.bundle_size} lights, floor error {100 * settings.bundle_error:.2f} %")
    box = layout.box()
    box.label(text="Cycles Node Tree")
    box.label(text=f"Profile curve: {cycles.TABLE_NODES} nodes, {cycles.TABLE_STEP_DEG:.2f}\N{DEGREE SIGN} apart")
    if settings.status:
        layout.label(text=settings.status, icon="ERROR")
    layout.operator("light.caustic_cone_sync", icon="FILE_REFRESH")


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
        box.label(text=f"{settings.fixture or '?'}, fill {settings.fill:.2f}, height {settings.height:.3f} m")
        box.prop(settings, "power")


class VIEW3D_PT_caustic_cones(bpy.types.Panel):
    bl_label = "Caustic Cones"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        draw_scene_list(self.layout, context.scene)


classes = (DATA_PT_caustic_cone, VIEW3D_PT_caustic_cones)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
