"""Object ▸ Caustic Cones: every operator of the add-on in a menu, so F3 (menu search) finds it too.

Blender's operator search looks through menus; an operator only on a panel button cannot be found
by name. The menu names operators by their ``bl_idname`` alone, so it depends on no other module of
the adapter and is registered last. Add ▸ Light holds the two Add operators and Object ▸ Convert the
two conversions (``light.operators``, ``lamps.from_profile``, ``light.convert``); this menu repeats
those too, so one place lists everything.
"""
import bpy

from .registration import classes_and_menu

# (operator, icon) in the order a user meets them: the hall, its lamps, the lights, measuring, finishing.
SECTIONS = (
    (("caustic_cones.build_mosque", "HOME"), ("caustic_cones.place_jar_lamps", "LIGHT_POINT"),
     ("caustic_cones.place_polycandela", "LIGHT_POINT")),
    (("object.caustic_cone_add", "LIGHT_SPOT"), ("object.caustic_cone_from_profile", "LIGHT_SPOT"),
     ("light.caustic_cone_sync", "FILE_REFRESH"), ("object.caustic_cone_to_ies_light", "LIGHT_POINT"),
     ("object.ies_light_to_caustic_cone", "LIGHT_SPOT")),
    (("object.caustic_cone_flicker_build", "MOD_WAVE"), ("object.caustic_cone_flicker_clear", "X")),
    (("caustic_cones.lux_map", "IMAGE_DATA"), ("caustic_cones.compare_setups", "IMAGE_DATA"),
     ("scene.caustic_cones_measure_adaptation", "HIDE_OFF")),
    (("caustic_cones.bake_lights", "EXPORT"),),
)


class VIEW3D_MT_caustic_cones(bpy.types.Menu):
    """Every Caustic Cones operator: the Córdoba hall, its lamps, the lights, the flicker, the measurements, bake"""
    bl_idname = "VIEW3D_MT_caustic_cones"
    bl_label = "Caustic Cones"

    def draw(self, context):
        layout = self.layout
        for number, section in enumerate(SECTIONS):
            if number:
                layout.separator()
            for idname, icon in section:
                layout.operator(idname, icon=icon)


def menu_func(self, context):
    self.layout.menu(VIEW3D_MT_caustic_cones.bl_idname)


register, unregister = classes_and_menu((VIEW3D_MT_caustic_cones,), "VIEW3D_MT_object", menu_func)
