"""Operators: Add > Light > Caustic Cone, and rebuilding a light's representations."""
import bpy
from bpy.props import EnumProperty, FloatProperty, FloatVectorProperty, StringProperty

from ...core.errors import InputError
from . import lights, properties


def _builtin_items(self, context):
    return properties.builtin_items(self, context)


class OBJECT_OT_caustic_cone_add(bpy.types.Operator):
    """Add a Caustic Cone: a lamp's fitted radial intensity profile as a light (Cycles and EEVEE)"""
    bl_idname = "object.caustic_cone_add"
    bl_label = "Caustic Cone"
    bl_options = {"REGISTER", "UNDO"}

    source: EnumProperty(name="Profile Source", items=properties.SOURCE_ITEMS[:3], default="BUILTIN")
    builtin: EnumProperty(name="Built-in Profile", items=_builtin_items)
    filepath: StringProperty(name="Profile File", subtype="FILE_PATH")
    power: FloatProperty(name="Flame Power", default=1.0, unit="POWER",
                         description="Radiant flux of the flame (W), must be > 0")
    height: FloatProperty(name="Height", default=0.381, unit="LENGTH",
                          description="Mounting height the profile is used for (m), must be > 0")
    location: FloatVectorProperty(name="Location", subtype="TRANSLATION", size=3,
                                  description="Apex of the cone (default: the 3D cursor)")

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            cls.poll_message_set("Needs a scene")
            return False
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to add a light")
            return False
        return True

    def invoke(self, context, event):
        self.location = context.scene.cursor.location
        return self.execute(context)

    def execute(self, context):
        profile = self.builtin if self.source == "BUILTIN" else self.filepath
        try:
            obj = lights.add_caustic_cone(context.scene, profile, source=self.source, power=self.power,
                                          height=self.height, location=tuple(self.location),
                                          collection=context.collection)
        except (InputError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        for other in context.view_layer.objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


class LIGHT_OT_caustic_cone_sync(bpy.types.Operator):
    """Re-read the profile and rebuild the Cycles node tree and the EEVEE spot bundle"""
    bl_idname = "light.caustic_cone_sync"
    bl_label = "Rebuild Caustic Cone"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        light = getattr(context, "light", None) or (context.object.data if lights.is_caustic_cone(context.object)
                                                     else None)
        if light is None or not light.caustic_cone.is_caustic_cone:
            cls.poll_message_set("The active object is not a Caustic Cone light")
            return False
        return True

    def execute(self, context):
        light = getattr(context, "light", None) or context.object.data
        try:
            lights.reload(light)
        except (InputError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(OBJECT_OT_caustic_cone_add.bl_idname, text="Caustic Cone", icon="LIGHT_SPOT")


classes = (OBJECT_OT_caustic_cone_add, LIGHT_OT_caustic_cone_sync)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.VIEW3D_MT_light_add.append(menu_func)


def unregister():
    bpy.types.VIEW3D_MT_light_add.remove(menu_func)
    _unregister_classes()
