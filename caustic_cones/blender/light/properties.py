"""``bpy.types.Light.caustic_cone``: every setting of a Caustic Cone light, on the Light datablock.

Units: power in W of flame flux (the profile is W/sr per W), height in m,
angles shown in degrees by Blender's UI but stored in radians where they are angles.
Changing the profile source re-reads the profile and rebuilds both engine
representations; changing an accuracy setting rebuilds them; the flame power
drives the lights' energies through drivers, so keyframed (flickering) power
needs no handler.
"""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ...lamp_profiles import builtins as profiles

SOURCE_ITEMS = [
    ("BUILTIN", "Built-in", "A profile shipped with the extension"),
    ("JSON", "JSON File", "A Caustic Cone profile JSON file"),
    ("IES", "IES File", "An IES LM-63 photometric file (type C, radially symmetric)"),
    ("EMBEDDED", "Embedded", "A profile given through the Python API, stored in the .blend"),
]

# Blender keeps only pointers to enum item strings: the list must outlive the callback.
_builtin_items_cache = {"names": None, "items": []}


def builtin_items(self, context):
    names = tuple(profiles.builtin_names())
    if names != _builtin_items_cache["names"]:
        items = []
        for index, name in enumerate(names):
            try:
                description = profiles.describe(name)
            except ValueError as error:
                description = f"unreadable: {error}"
            items.append((name, name, description, index))
        _builtin_items_cache["names"], _builtin_items_cache["items"] = names, items or [("NONE", "(none)", "", 0)]
    return _builtin_items_cache["items"]


def _source_changed(self, context):
    from . import lights
    lights.on_source_changed(self.id_data)


def _power_changed(self, context):
    # The drivers read this value; tagging the light makes the depsgraph re-run them
    # (without it a reopened file kept the old energies until something else changed).
    self.id_data.update_tag()


def _representation_changed(self, context):
    from . import lights
    lights.on_representation_changed(self.id_data)


class CausticConeSettings(bpy.types.PropertyGroup):
    is_caustic_cone: BoolProperty(name="Caustic Cone", default=False,
                                  description="This light is a Caustic Cone (managed by the extension)")
    source: EnumProperty(name="Profile Source", items=SOURCE_ITEMS, default="BUILTIN", update=_source_changed)
    builtin: EnumProperty(name="Built-in Profile", items=builtin_items, update=_source_changed)
    filepath: StringProperty(name="Profile File", subtype="FILE_PATH", update=_source_changed,
                             description="Profile JSON or IES file")
    profile_json: StringProperty(name="Profile Data", options={"HIDDEN"},
                                 description="The loaded profile (JSON), so the .blend needs no external file")
    power: FloatProperty(name="Flame Power", default=1.0, min=0.0, soft_max=100.0, unit="POWER",
                         update=_power_changed,
                         description="Radiant flux of the flame (W); the profile is W/sr per W of flame flux")
    fixture: StringProperty(name="Fixture", description="Glass fixture the profile was made for")
    fill: FloatProperty(name="Fill", default=0.0, min=0.0, max=1.0, subtype="FACTOR",
                        description="Water fill level the profile was made for (0 none, 0.5 medium, 0.9 high)")
    height: FloatProperty(name="Height", default=0.381, min=0.0, unit="LENGTH",
                          description="Mounting height of the fixture above the floor the profile was made for")
    eevee_tolerance: FloatProperty(name="EEVEE Tolerance", default=0.02, min=0.001, max=0.5, precision=3,
                                   update=_representation_changed,
                                   description="Largest relative L2 error of the spot bundle's floor irradiance")
    eevee_max_spots: IntProperty(name="Max Spots", default=12, min=1, max=32, update=_representation_changed,
                                 description="Most lights the EEVEE spot bundle may use")
    eevee_cutoff_distance: FloatProperty(name="Influence Distance", default=100.0, min=0.01, unit="LENGTH",
                                         update=_representation_changed,
                                         description="EEVEE light influence distance, the same for every spot "
                                                     "of the bundle so that negative spots cancel exactly")
    eevee_shadows: BoolProperty(name="EEVEE Shadows", default=True, update=_representation_changed,
                                description="The bundle's lights cast shadows. Off: hundreds of lamps render in "
                                            "seconds instead of minutes (EEVEE's shadow update is most of its "
                                            "time), but nothing casts this lamp's shadow in EEVEE")
    bundle_size: IntProperty(name="Bundle Size", default=0, options={"HIDDEN"})
    bundle_error: FloatProperty(name="Bundle Error", default=0.0, options={"HIDDEN"})
    status: StringProperty(name="Status", default="", options={"HIDDEN"},
                           description="Last problem with this light's profile, empty when all is well")


classes = (CausticConeSettings,)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Light.caustic_cone = PointerProperty(type=CausticConeSettings)


def unregister():
    del bpy.types.Light.caustic_cone
    _unregister_classes()
