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

from ...core.colour import FLAME_TEMPERATURE_K, KANG_RANGE_K
from ...core.units import LUMENS_PER_WATT
from ...lamp_profiles import builtins as profiles
from ...lamp_profiles import lamp

ADDON_ID = __name__.split(".blender.")[0]        # the add-on's package (preferences live under it)
TEST_PREFIX = "test_"

SOURCE_ITEMS = [
    ("BUILTIN", "Built-in", "A profile shipped with the extension"),
    ("PREDICTED", "Lamp", "The profile predicted for the fixture, fill and hanging height below, from the "
                          "fitted photographs the extension ships"),
    ("JSON", "JSON File", "A Caustic Cone profile JSON file"),
    ("IES", "IES File", "An IES LM-63 photometric file (type C, radially symmetric)"),
    ("EMBEDDED", "Embedded", "A profile given through the Python API, stored in the .blend"),
]

FIXTURE_ITEMS = [("round", "Round", "Round glass globe, open at the top (a jar lamp)"),
                 ("cone", "Cone", "Truncated glass cone (a polycandelon cup)"),
                 ("flat", "Flat", "Flat-bottomed glass jar")]
FILL_ITEMS = [(name.upper(), f"{name.title()} ({value:.2f})", f"Water {value:.0%} of the vessel's usable depth", i)
              for i, (name, value) in enumerate(lamp.fill_presets())] + [
    ("CUSTOM", "Other", "A fill level of your own (Fill below)", 3)]


def fill_preset_value(preset, custom):
    """The fill fraction of a preset identifier ('EMPTY', 'HALF', 'FULL'), or ``custom`` for 'CUSTOM'."""
    return dict((name.upper(), value) for name, value in lamp.fill_presets()).get(preset, custom)


def developer_mode(context=None):
    """The add-on preference that shows the TEST profiles (off when the add-on is not installed as one)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return bool(addon is not None and getattr(addon.preferences, "developer_mode", False))


def visible_builtins(context=None):
    """Built-in names to offer in the UI: the TEST profiles only in developer mode."""
    names = profiles.builtin_names()
    return names if developer_mode(context) else [n for n in names if not n.startswith(TEST_PREFIX)]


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


def _fill_preset_changed(self, context):
    if self.fill_preset != "CUSTOM":
        self.fill = fill_preset_value(self.fill_preset, self.fill)     # its update re-predicts the profile


def _get_lumens(self):
    return self.power * LUMENS_PER_WATT


def _set_lumens(self, value):
    self.power = value / LUMENS_PER_WATT


def _power_changed(self, context):
    from . import lights
    lights.on_power_changed(self.id_data)


def _colour_changed(self, context):
    from . import lights
    lights.on_colour_changed(self.id_data)


def _representation_changed(self, context):
    from . import lights
    lights.on_representation_changed(self.id_data)


class CausticConeSettings(bpy.types.PropertyGroup):
    is_caustic_cone: BoolProperty(name="Caustic Cone", default=False,
                                  description="This light is a Caustic Cone (managed by the extension)")
    source: EnumProperty(name="Light Pattern From", items=SOURCE_ITEMS, default="BUILTIN", update=_source_changed,
                         description="Where the lamp's light pattern (its intensity by angle) comes from")
    builtin: EnumProperty(name="Built-in Profile", items=builtin_items, update=_source_changed,
                          description="A light pattern fitted to the simulated photographs of one of the study's vessels (fixture, fill)")
    filepath: StringProperty(name="Profile File", subtype="FILE_PATH", update=_source_changed,
                             options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                             description="A Caustic Cone profile (.json) or photometric (.ies) file")
    profile_json: StringProperty(name="Profile Data", options={"HIDDEN"},
                                 description="The loaded profile (JSON), so the .blend needs no external file")
    power: FloatProperty(name="Flame Power (W)", default=1.0, min=0.0, soft_max=100.0, unit="POWER",
                         update=_power_changed, override={"LIBRARY_OVERRIDABLE"},
                         description="Radiant flux of the flame in W (683 lm per W); animate this to flicker")
    lumens: FloatProperty(name="Flame (lm)", min=0.0, soft_max=1000.0, get=_get_lumens, set=_set_lumens,
                          description="Light of the flame in lumens: a small oil flame gives about 5 to 13 lm, "
                                      "a candle about 12")
    flame_temperature: FloatProperty(
        name="Flame Colour Temperature", default=FLAME_TEMPERATURE_K, min=KANG_RANGE_K[0], max=KANG_RANGE_K[1],
        soft_max=4000.0, step=1000, precision=0, unit="COLOR_TEMPERATURE", update=_colour_changed,
        override={"LIBRARY_OVERRIDABLE"},
        description="Colour of the flame's light, as the temperature of a glowing body of that colour: a candle "
                    "or oil flame is about 1850 K (orange), a tungsten bulb about 2700 K. Changes the colour "
                    "only, never the amount of light")
    power_valid: FloatProperty(name="Last Valid Flame Power", default=1.0, options={"HIDDEN"}, unit="POWER",
                               override={"LIBRARY_OVERRIDABLE"},
                               description="The power a NaN, infinite or non-positive entry is taken back to")
    fixture: StringProperty(name="Fixture Name", description="Glass fixture the profile was made for (as stored "
                                                             "in the profile)")
    lamp_fixture: EnumProperty(name="Fixture", items=FIXTURE_ITEMS, default="round", update=_source_changed,
                               description="The glass vessel of the lamp (chooses the light pattern when the "
                                           "pattern comes from the lamp)")
    fill_preset: EnumProperty(name="Fill", items=FILL_ITEMS, default="HALF", update=_fill_preset_changed,
                              description="How full of water the vessel is (the oil floats on the water)")
    fill: FloatProperty(name="Fill Level", default=0.0, min=0.0, max=1.0, subtype="FACTOR", update=_source_changed,
                        description="Water level as a fraction of the vessel's usable depth (0 empty, 0.5 half, "
                                    "0.9 full)")
    height: FloatProperty(name="Hanging Height", default=0.381, min=0.0, unit="LENGTH", update=_source_changed,
                          description="Height of the vessel's lowest point above the floor")
    eevee_tolerance: FloatProperty(name="EEVEE Accuracy", default=0.02, min=0.001, max=0.5, precision=3,
                                   update=_representation_changed,
                                   description="EEVEE draws the pattern with a few spot lights: the largest "
                                               "relative error of the floor light they may make (0.02 = 2 %)")
    eevee_max_spots: IntProperty(name="EEVEE Spot Lights", default=12, min=1, max=32,
                                 update=_representation_changed,
                                 description="Most spot lights EEVEE may use to draw this lamp's pattern")
    eevee_cutoff_distance: FloatProperty(name="EEVEE Light Reach", default=100.0, min=0.01, unit="LENGTH",
                                         update=_representation_changed,
                                         description="Beyond this distance EEVEE ignores the lamp (faster with "
                                                     "many lamps; Cycles always lights everything)")
    eevee_shadows: BoolProperty(name="EEVEE Shadows", default=True, update=_representation_changed,
                                description="The lamp casts shadows in EEVEE. Off: hundreds of lamps render in "
                                            "seconds instead of minutes, but nothing casts this lamp's shadow "
                                            "in EEVEE")
    near_surfaces: BoolProperty(
        name="Near Surfaces", default=False, update=_representation_changed,
        description="Switch on when a surface (a desk, a step, a column base) is within about half a metre of "
                    "the lamp: Cycles then gives every surface the light the lamp casts at its distance, not "
                    "only the floor at the hanging height. Off by default: far surfaces need nothing more, the "
                    "lamp is then the same light as before, and the first lamp of each kind in a file takes up to a "
                    "minute to prepare. EEVEE's spot lights do not change")
    bundle_size: IntProperty(name="Bundle Size", default=0, options={"HIDDEN"},
                             description="How many spot lights EEVEE uses for this lamp")
    bundle_error: FloatProperty(name="Bundle Error", default=0.0, options={"HIDDEN"},
                                description="Relative floor-light error of EEVEE's spot lights")
    profile_flux: FloatProperty(name="Profile Flux", default=0.0, options={"HIDDEN"},
                                description="Radiant flux the lamp emits per W of flame flux (W/W)")
    status: StringProperty(name="Status", default="", options={"HIDDEN"},
                           description="Last problem with this light's profile, empty when all is well")


class CausticConesPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    developer_mode: BoolProperty(name="Developer Mode", default=False,
                                 description="Offer the TEST profiles (analytic rings, not lamp measurements) "
                                             "beside the fitted ones")

    def draw(self, context):
        self.layout.prop(self, "developer_mode")


classes = (CausticConeSettings, CausticConesPreferences)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Light.caustic_cone = PointerProperty(
        type=CausticConeSettings, override={"LIBRARY_OVERRIDABLE"},
        description="Caustic Cones: this light's lamp (pattern, flame, vessel)")


def unregister():
    del bpy.types.Light.caustic_cone
    _unregister_classes()
