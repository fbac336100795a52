"""Operators and the sidebar panel of the Córdoba scene: place lamps, bake, lux map.

Each operator only gathers its settings and calls the Python API
(:mod:`..lamps.place`, :mod:`..light.bake`, :mod:`.lux_map`); bad input becomes
one ``self.report({'ERROR'}, ...)`` and ``{'CANCELLED'}``.
"""
import os

import bpy
from bpy.app.translations import pgettext_iface as iface_

from ...core.atomic import check_file_target, staged_files
from ...core.errors import InputError
from ...data import PERIOD_LAMPS
from ..light import bake as lamps_bake
from ..light import lights
from ..light import properties as light_properties
from ..lamps import place as lamps_place
from ..tags import JAR_ROLE, PLAN_KEY, POLY_ROLE

FIXTURE_ITEMS = light_properties.FIXTURE_ITEMS
VESSEL_ITEMS = (
    ("STUDY", "Study's Vessels", "The study's photographed vessels (round, cone, flat): cones fitted to simulated "
                                 "photographs of them"),
    ("PERIOD", "Period Lamps (drawn)", "The period's jar lamp and polycandelon cup after the paper's description, "
                                       "drawn with estimated sizes (data/period_lamps.toml): cones from the drawing "
                                       "alone, not validated by photographs"),
    ("FILE", "Apparatus File", "A fixture of your own apparatus file (drawn outer and inner profiles): cones from "
                               "the drawing alone"),
)


def _has_hall(cls, context):
    if context.scene is None or not context.scene.get(PLAN_KEY):
        cls.poll_message_set("Build the Córdoba prayer hall first")
        return False
    return True


class _Progress:
    def __init__(self, context):
        self.wm = context.window_manager

    def __enter__(self):
        self.wm.progress_begin(0, 1)
        return lambda done, total: self.wm.progress_update(done / max(total, 1))

    def __exit__(self, *exc):
        self.wm.progress_end()


class _PlaceLamps:
    """Settings and execute() shared by the two placement operators; ``_place`` does the role's placement."""

    bl_options = {"REGISTER", "UNDO"}
    period_fixture = ""          # the period file's fixture of this role

    vessels: bpy.props.EnumProperty(name="Vessels", items=VESSEL_ITEMS, default="STUDY",
                                    description="Which glass the lamps are and where their light comes from")
    apparatus_path: bpy.props.StringProperty(name="Apparatus File", default="", subtype="FILE_PATH",
                                             description="An apparatus TOML file with drawn fixtures "
                                                         "(Vessels: Apparatus File)")
    drawn_fixture: bpy.props.StringProperty(name="Drawn Fixture", default="",
                                            description="The fixture of the apparatus file to hang (Period Lamps: "
                                                        "empty takes the period lamp of this kind)")
    fill_preset: bpy.props.EnumProperty(name="Fill", items=light_properties.FILL_ITEMS, default="HALF",
                                        description="How full of water the lamps are (the oil floats on the water)")
    fill: bpy.props.FloatProperty(name="Fill Level", default=0.5, min=0.0, max=1.0, subtype="FACTOR",
                                  description="Water level as a fraction of the vessel's usable depth (Fill: Other)")
    lumens: bpy.props.FloatProperty(name="Flame (lm)", default=lights.DEFAULT_LUMENS, min=0.1, max=1000.0,
                                    description="Light of one flame in lumens; a small oil flame gives about 5 to "
                                                "13 lm")
    models: bpy.props.BoolProperty(name="Show Lamps", default=True,
                                   description="Draw the glass, water, oil, wick, flame and chains for the camera "
                                               "(they cast no shadow: the light pattern already holds the glass)")
    share: bpy.props.BoolProperty(name="Lamps Flicker Together", default=True,
                                  description="Lamps of one kind share one light (fast, and they flicker as one); "
                                              "off: each lamp gets its own light and can flicker on its own")
    eevee_threshold: bpy.props.FloatProperty(
        name="EEVEE Light Cutoff (lx)", default=lamps_place.DEFAULT_EEVEE_THRESHOLD_LUX, min=0.0, max=100.0,
        precision=4, description="EEVEE only: ignore a lamp where it would add less than this illuminance "
                                 "(faster with many lamps); 0 lights everything (slow with many lamps)")
    eevee_shadows: bpy.props.BoolProperty(
        name="EEVEE Shadows", default=True,
        description="EEVEE only: the lamps cast shadows; off: hundreds of lamps render in seconds "
                    "instead of minutes, but columns cast no lamp shadows in EEVEE")

    def draw(self, context):
        from ..light.panels import draw_flame
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "vessels")
        if self.vessels == "STUDY":
            layout.prop(self, "fixture")
        else:
            if self.vessels == "FILE":
                layout.prop(self, "apparatus_path")
            layout.prop(self, "drawn_fixture")
            layout.label(text=iface_("Cones from the drawing alone (no photograph)"), icon="INFO")
        self._draw_role(layout)
        layout.prop(self, "fill_preset")
        if self.fill_preset == "CUSTOM":
            layout.prop(self, "fill")
        draw_flame(layout, self, "lumens")
        layout.prop(self, "models")
        layout.prop(self, "share")
        layout.prop(self, "eevee_threshold")
        layout.prop(self, "eevee_shadows")

    @classmethod
    def poll(cls, context):
        return _has_hall(cls, context)

    def vessel(self):
        """(fixture, apparatus file or None) the settings ask for; InputError for a missing file or name."""
        if self.vessels == "STUDY":
            return self.fixture, None
        if self.vessels == "PERIOD":
            return self.drawn_fixture or self.period_fixture, PERIOD_LAMPS
        path = bpy.path.abspath(self.apparatus_path) if self.apparatus_path else ""
        if not path:
            raise InputError("Apparatus File: choose an apparatus file with drawn fixtures")
        if not self.drawn_fixture:
            raise InputError("Drawn Fixture: name the fixture of the apparatus file to hang")
        return self.drawn_fixture, path

    def execute(self, context):
        common = dict(fill=light_properties.fill_preset_value(self.fill_preset, self.fill), lumens=self.lumens, models=self.models, share=self.share,
                      eevee_threshold_lux=self.eevee_threshold if self.eevee_threshold > 0 else None,
                      eevee_shadows=self.eevee_shadows)
        try:
            common["fixture"], common["apparatus"] = self.vessel()
            with _Progress(context) as progress:
                message = self._place(context.scene, progress, common)
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}


class CAUSTIC_CONES_OT_place_jar_lamps(_PlaceLamps, bpy.types.Operator):
    """Hang jar lamps on a grid in the lateral bays (replaces the jar lamps placed before, nothing else)"""

    bl_idname = "caustic_cones.place_jar_lamps"
    bl_label = "Place Jar Lamps"
    period_fixture = "jar_lamp"

    # soft limits only: a value past them reaches the placement, which refuses it with an error, where a hard
    # limit would have placed the lamps at the limit without a word
    spacing: bpy.props.FloatProperty(name="Spacing", default=3.1, soft_min=0.5, soft_max=50.0, unit="LENGTH",
                                     description="Distance between neighbouring lamps of the grid in each bay "
                                                 "(0.5 to 50 m)")
    height: bpy.props.FloatProperty(name="Hanging Height", default=3.0, soft_min=2.0, soft_max=4.0, unit="LENGTH",
                                    description="Height of the lamp's lowest point above the floor (2 to 4 m)")
    fixture: bpy.props.EnumProperty(name="Fixture", items=FIXTURE_ITEMS, default="round",
                                    description="The study's glass vessel of the lamps (Vessels: Study's Vessels)")

    def _draw_role(self, layout):
        layout.prop(self, "spacing")
        layout.prop(self, "height")

    def _place(self, scene, progress, common):
        stats = lamps_place.place_jar_lamps(scene, spacing=self.spacing, height=self.height, progress=progress,
                                            **common)
        return f"{stats['lamps']} jar lamps ({stats['fixture']}) in {stats['seconds']:.1f} s"


class CAUSTIC_CONES_OT_place_polycandela(_PlaceLamps, bpy.types.Operator):
    """Hang bronze polycandela with glass cups along the axial nave (replaces the polycandela placed before)"""

    bl_idname = "caustic_cones.place_polycandela"
    bl_label = "Place Polycandela"
    period_fixture = "polycandelon_cup"

    height: bpy.props.FloatProperty(name="Tray Height", default=3.5, soft_min=2.0, soft_max=6.0, unit="LENGTH",
                                    description="Height of the bronze tray above the floor, 2 to 6 m (its "
                                                "glass cups hang through its holes)")
    fixture: bpy.props.EnumProperty(name="Fixture", items=FIXTURE_ITEMS, default="cone",
                                    description="The study's glass vessel of the cups (Vessels: Study's Vessels)")
    large: bpy.props.IntProperty(name="Large Trays", default=4, min=0, max=100,
                                 description="How many trays nearest the maqsura are very large (al-Maqqari: four)")

    def _draw_role(self, layout):
        layout.prop(self, "height")
        layout.prop(self, "large")

    def _place(self, scene, progress, common):
        stats = lamps_place.place_polycandela(scene, height=self.height, large=self.large, progress=progress,
                                              **common)
        return f"{stats['trays']} polycandela, {stats['cones']} cups ({stats['fixture']}) in {stats['seconds']:.1f} s"


class CAUSTIC_CONES_OT_bake_lights(bpy.types.Operator):
    """Bake the Caustic Cone lights' drivers into plain values so the file renders without the add-on"""

    bl_idname = "caustic_cones.bake_lights"
    bl_label = "Bake Lights for Farm"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        stats = lamps_bake.bake_scene(context.scene)
        self.report({"INFO"}, f"baked {stats['drivers']} drivers")
        return {"FINISHED"}


class CAUSTIC_CONES_OT_lux_map(bpy.types.Operator):
    """Render horizontal illuminance (lux) on a reading plane; write EXR, PNG and a per-bay table"""

    bl_idname = "caustic_cones.lux_map"
    bl_label = "Reading Light (Lux Map)"
    bl_options = {"REGISTER", "UNDO"}

    plane_height: bpy.props.FloatProperty(name="Plane Height", default=0.8, min=0.01, max=8.0, unit="LENGTH",
                                          description="0.45 m seated reading, 0.8 m standing")
    samples: bpy.props.IntProperty(name="Samples", default=64, min=2, max=100000,
                                   description="Render samples per map point, split over two renders (their "
                                               "difference estimates the noise): more is smoother and slower")
    pixel_size: bpy.props.FloatProperty(name="Pixel Size", default=0.1, min=0.01, max=5.0, unit="LENGTH",
                                        description="Size of one map point on the floor plan")
    out: bpy.props.StringProperty(name="Output", default="//lux_map", subtype="FILE_PATH",
                                  options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                                  description="path prefix: writes PREFIX.exr, PREFIX.png, PREFIX_bays.csv")

    @classmethod
    def poll(cls, context):
        return _has_hall(cls, context)

    def execute(self, context):
        from ...scene.compare import rows, single
        from ...scene.lux import output_paths, output_prefix, write_outputs
        from .lux_map import lux_map
        from .lux_view import chosen_path, show_lux
        try:
            prefix = chosen_path(self.out, "output")
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        try:
            folder, name = output_prefix(prefix, "lux_map")
            folder = os.path.abspath(folder)
            for path in output_paths(folder, name).values():
                check_file_target(path, "Output")
            result = lux_map(context.scene, plane_height=self.plane_height, samples=self.samples,
                             pixel_size=self.pixel_size)
            figures = single(result)
            table = rows(figures["figures"], figures["regions"], labels=("a",))
            # the files replace the previous ones together, or not at all
            with staged_files(folder) as (stage,):
                paths = write_outputs(result, os.path.join(stage, name), table)
        except (InputError, ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        paths = {kind: os.path.join(folder, os.path.basename(path)) for kind, path in paths.items()}
        show_lux(context, [result], table, compared=False)     # Image editor, floor overlay, panel rows
        self.report({"INFO"}, f"lux map: mean {result['lux'].mean():.2f} lx -> {paths['png']}")
        return {"FINISHED"}


class VIEW3D_PT_caustic_cones_cordoba(bpy.types.Panel):
    bl_label = "Córdoba"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        layout = self.layout
        layout.operator("caustic_cones.build_mosque", icon="HOME")
        column = layout.column(align=True)
        column.operator("caustic_cones.place_jar_lamps", icon="LIGHT_POINT")
        column.operator("caustic_cones.place_polycandela", icon="LIGHT_SPOT")
        layout.operator("caustic_cones.lux_map", icon="IMAGE_DATA")
        layout.operator("caustic_cones.bake_lights", icon="EXPORT")
        scene = context.scene
        if scene is not None and scene.get(PLAN_KEY):
            counts = {role: sum(1 for obj in scene.objects if obj.get("cc_role") == role and obj.type == "LIGHT")
                      for role in (JAR_ROLE, POLY_ROLE)}
            layout.label(text=iface_("{:d} jar lamps, {:d} cups").format(counts[JAR_ROLE], counts[POLY_ROLE]),
                         translate=False)
            for role, what in ((JAR_ROLE, "Jar lamps"), (POLY_ROLE, "Cups")):
                collection = bpy.data.collections.get(lamps_place.COLLECTIONS[role])
                if counts[role] and collection is not None and collection.get(lamps_place.FIXTURE_KEY):
                    layout.label(text=iface_("{}: {}").format(iface_(what), collection[lamps_place.FIXTURE_KEY]),
                                 translate=False)


classes = (CAUSTIC_CONES_OT_place_jar_lamps, CAUSTIC_CONES_OT_place_polycandela, CAUSTIC_CONES_OT_bake_lights,
           CAUSTIC_CONES_OT_lux_map, VIEW3D_PT_caustic_cones_cordoba)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
