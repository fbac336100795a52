"""Operators: Add > Light > Caustic Cone, and rebuilding a light's representations."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty, StringProperty

from ...core.errors import InputError
from ...core.units import lumens_to_watts
from ..registration import classes_and_menu
from . import lights, properties


def _builtin_items(self, context):
    return properties.builtin_items(self, context)


def flame_watts(operator):
    """The flame's radiant flux an Add operator asks for: its hidden ``power`` (W) when a script set it, else its
    ``lumens`` (683 lm per W)."""
    return operator.power if operator.properties.is_property_set("power") else lumens_to_watts(operator.lumens)


def _at_file_candela(operator):
    """An IES file's luminaire at the candela the file states (the flame's lumens do not scale it)."""
    return operator.source == "IES" and operator.ies_own_candela


class OBJECT_OT_caustic_cone_add(bpy.types.Operator):
    """Add a Caustic Cone: a lamp's fitted radial intensity profile as a light (Cycles and EEVEE)"""
    bl_idname = "object.caustic_cone_add"
    bl_label = "Caustic Cone"
    bl_options = {"REGISTER", "UNDO"}

    source: EnumProperty(name="Light Pattern From", items=properties.SOURCE_ITEMS[:4], default="BUILTIN",
                         description="Where the lamp's light pattern comes from")
    builtin: EnumProperty(name="Built-in Profile", items=_builtin_items,
                          description="A light pattern fitted to the simulated photographs of one of the study's vessels (fixture, fill)")
    filepath: StringProperty(name="Profile File", subtype="FILE_PATH", options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                             description="A Caustic Cone profile (.json) or photometric (.ies) file")
    lumens: FloatProperty(name="Flame (lm)", default=lights.DEFAULT_LUMENS, min=0.0, soft_max=1000.0,
                          description="Light of the flame in lumens: a small oil flame gives about 5 to 13 lm")
    power: FloatProperty(name="Flame Power (W)", default=0.0, unit="POWER", options={"HIDDEN", "SKIP_SAVE"},
                         description="For scripts: the flame's radiant flux in W; when given it replaces the "
                                     "lumens (683 lm per W)")
    ies_own_candela: BoolProperty(name="At the File's Candela", default=True,
                                  description="An IES file's luminaire gives the candela the file states; off: "
                                              "its shape only, scaled to the flame's lumens above")
    lamp_fixture: EnumProperty(name="Fixture", items=properties.FIXTURE_ITEMS, default="round",
                               description="The glass vessel (when the pattern comes from the lamp)")
    fill_preset: EnumProperty(name="Fill", items=properties.FILL_ITEMS, default="HALF",
                              description="How full of water the vessel is (when the pattern comes from the lamp)")
    fill: FloatProperty(name="Fill Level", default=0.5, min=0.0, max=1.0, subtype="FACTOR",
                        description="Water level as a fraction of the vessel's usable depth (Fill: Other)")
    height: FloatProperty(name="Hanging Height", default=0.381, unit="LENGTH",
                          description="Height of the vessel's lowest point above the floor, must be > 0")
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

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "source")
        if self.source == "BUILTIN":
            column = layout.column(heading="Built-in Profile")
            for name in properties.visible_builtins(context):
                column.prop_enum(self, "builtin", name)
        elif self.source == "PREDICTED":
            layout.prop(self, "lamp_fixture")
            layout.prop(self, "fill_preset")
            if self.fill_preset == "CUSTOM":
                layout.prop(self, "fill")
        else:
            layout.prop(self, "filepath")
            if self.source == "IES":
                layout.prop(self, "ies_own_candela")
        from .panels import draw_flame
        if not _at_file_candela(self):
            draw_flame(layout, self, "lumens")
        layout.prop(self, "height")
        layout.prop(self, "location")

    def execute(self, context):
        power = flame_watts(self)
        fill = properties.fill_preset_value(self.fill_preset, self.fill)
        try:
            if self.source == "PREDICTED":
                profile = lights.load_profile("PREDICTED", lamp=(self.lamp_fixture, fill, self.height))
                obj = lights.add_caustic_cone(context.scene, profile, power=power, height=self.height, fill=fill,
                                              location=tuple(self.location), collection=context.collection)
                settings = obj.data.caustic_cone
                with lights._Quiet():
                    settings.source, settings.lamp_fixture = "PREDICTED", self.lamp_fixture
                    settings.fill_preset = self.fill_preset
            else:
                profile = self.builtin if self.source == "BUILTIN" else self.filepath
                if _at_file_candela(self) and not self.properties.is_property_set("power"):
                    # the file's candela are its profile (W/sr per W of flame) times the flame it was read at
                    power = lights.load_profile("IES", filepath=self.filepath).provenance["ies_flame_power_w"]
                obj = lights.add_caustic_cone(context.scene, profile, source=self.source, power=power,
                                              height=self.height, location=tuple(self.location),
                                              collection=context.collection)
        except (InputError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        lights.select_only(context.view_layer, obj)
        return {"FINISHED"}


class LIGHT_OT_caustic_cone_sync(bpy.types.Operator):
    """Read the light pattern again from its source (file, built-in or lamp) and redraw it for Cycles and EEVEE"""
    bl_idname = "light.caustic_cone_sync"
    bl_label = "Reload Light Pattern"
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
        except (InputError, ValueError) as error:      # a bad profile, or a lamp linked from a library
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(OBJECT_OT_caustic_cone_add.bl_idname, text="Caustic Cone", icon="LIGHT_SPOT")


classes = (OBJECT_OT_caustic_cone_add, LIGHT_OT_caustic_cone_sync)

register, unregister = classes_and_menu(classes, "VIEW3D_MT_light_add", menu_func)
