"""Operators and the sidebar panel of the Córdoba scene: place lamps, bake, lux map.

Each operator only gathers its settings and calls the Python API
(:mod:`.lamps_place`, :mod:`.lamps_bake`, :mod:`.mosque_lux`); bad input becomes
one ``self.report({'ERROR'}, ...)`` and ``{'CANCELLED'}``.
"""
import bpy

from ...core.errors import InputError
from ..light import bake as lamps_bake
from ..lamps import place as lamps_place
from ..tags import JAR_ROLE, PLAN_KEY, POLY_ROLE

FIXTURE_ITEMS = [("round", "Round", "round globe"), ("cone", "Cone", "truncated cone"), ("flat", "Flat", "flat-bottomed jar")]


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

    fill: bpy.props.FloatProperty(name="Fill", default=0.5, min=0.0, max=1.0, subtype="FACTOR")
    lumens: bpy.props.FloatProperty(name="Flame (lm)", default=lamps_place.DEFAULT_LUMENS, min=0.1, max=1000.0,
                                    description="luminous flux of one flame; a small oil flame gives ~5-13 lm")
    models: bpy.props.BoolProperty(name="Glass Models", default=True)
    share: bpy.props.BoolProperty(name="Share Light Data", default=True,
                                  description="lamps with one profile share one light (fast); off: one light each, "
                                              "so each can flicker on its own")
    eevee_threshold: bpy.props.FloatProperty(
        name="EEVEE Threshold (lx)", default=lamps_place.DEFAULT_EEVEE_THRESHOLD_LUX, min=0.0, max=100.0,
        precision=4, description="EEVEE influence distance: the most light (lx) its cut-off may take from any "
                                 "surface per lamp; 0 keeps the light's own distance (100 m, slow with many lamps)")
    eevee_shadows: bpy.props.BoolProperty(
        name="EEVEE Shadows", default=True,
        description="the lamps' EEVEE spot bundles cast shadows; off: hundreds of lamps render in seconds "
                    "instead of minutes, but columns cast no lamp shadows in EEVEE")

    @classmethod
    def poll(cls, context):
        return _has_hall(cls, context)

    def execute(self, context):
        common = dict(fill=self.fill, lumens=self.lumens, models=self.models, share=self.share,
                      eevee_threshold_lux=self.eevee_threshold if self.eevee_threshold > 0 else None,
                      eevee_shadows=self.eevee_shadows)
        try:
            with _Progress(context) as progress:
                message = self._place(context.scene, progress, common)
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}


class CC_OT_place_jar_lamps(_PlaceLamps, bpy.types.Operator):
    """Hang jar lamps on a grid in the lateral bays (replaces the jar lamps placed before, nothing else)"""

    bl_idname = "caustic_cones.place_jar_lamps"
    bl_label = "Place Jar Lamps"

    spacing: bpy.props.FloatProperty(name="Spacing", default=3.1, min=0.5, max=50.0, unit="LENGTH")
    height: bpy.props.FloatProperty(name="Hanging Height", default=3.0, min=2.0, max=4.0, unit="LENGTH",
                                    description="height of the lamp's lowest point above the floor")
    fixture: bpy.props.EnumProperty(name="Fixture", items=FIXTURE_ITEMS, default="round")

    def _place(self, scene, progress, common):
        stats = lamps_place.place_jar_lamps(scene, spacing=self.spacing, height=self.height, fixture=self.fixture,
                                            progress=progress, **common)
        return f"{stats['lamps']} jar lamps in {stats['seconds']:.1f} s"


class CC_OT_place_polycandela(_PlaceLamps, bpy.types.Operator):
    """Hang bronze polycandela with glass cups along the axial nave (replaces the polycandela placed before)"""

    bl_idname = "caustic_cones.place_polycandela"
    bl_label = "Place Polycandela"

    height: bpy.props.FloatProperty(name="Tray Height", default=3.5, min=2.0, max=6.0, unit="LENGTH")
    large: bpy.props.IntProperty(name="Large Trays", default=4, min=0, max=100,
                                 description="how many trays nearest the maqsura are very large (al-Maqqari: four)")

    def _place(self, scene, progress, common):
        stats = lamps_place.place_polycandela(scene, height=self.height, large=self.large, progress=progress,
                                              **common)
        return f"{stats['trays']} polycandela, {stats['cones']} cups in {stats['seconds']:.1f} s"


class CC_OT_bake_lights(bpy.types.Operator):
    """Bake the Caustic Cone lights' drivers into plain values so the file renders without the add-on"""

    bl_idname = "caustic_cones.bake_lights"
    bl_label = "Bake Lights for Farm"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        stats = lamps_bake.bake_scene(context.scene)
        self.report({"INFO"}, f"baked {stats['drivers']} drivers")
        return {"FINISHED"}


class CC_OT_lux_map(bpy.types.Operator):
    """Render horizontal illuminance (lux) on a reading plane; write EXR, PNG and a per-bay table"""

    bl_idname = "caustic_cones.lux_map"
    bl_label = "Reading Light (Lux Map)"
    bl_options = {"REGISTER"}

    plane_height: bpy.props.FloatProperty(name="Plane Height", default=0.8, min=0.01, max=8.0, unit="LENGTH",
                                          description="0.45 m seated reading, 0.8 m standing")
    samples: bpy.props.IntProperty(name="Samples", default=64, min=1, max=100000)
    pixel_size: bpy.props.FloatProperty(name="Pixel Size", default=0.1, min=0.01, max=5.0, unit="LENGTH")
    out: bpy.props.StringProperty(name="Output", default="//lux_map", subtype="FILE_PATH",
                                  description="path prefix: writes PREFIX.exr, PREFIX.png, PREFIX_bays.csv")

    @classmethod
    def poll(cls, context):
        return _has_hall(cls, context)

    def execute(self, context):
        from ...scene.lux import write_outputs
        from .lux_map import lux_map
        try:
            result = lux_map(context.scene, plane_height=self.plane_height, samples=self.samples,
                             pixel_size=self.pixel_size)
            paths = write_outputs(result, bpy.path.abspath(self.out))
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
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
            layout.label(text=f"{counts[JAR_ROLE]} jar lamps, {counts[POLY_ROLE]} cups")


classes = (CC_OT_place_jar_lamps, CC_OT_place_polycandela, CC_OT_bake_lights, CC_OT_lux_map,
           VIEW3D_PT_caustic_cones_cordoba)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
