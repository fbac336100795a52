"""Night View: the scene as a night-adapted eye saw it (``core.night_view``, ``core.mesopic``), a switch a historian can use.

``scene.caustic_cones`` holds the scene's settings. Switching Night View on measures the
eye's adaptation from a small Cycles render of the camera's view (the log-average photopic
and scotopic luminance, ``core.mesopic.NightMapping.of_view``, of 48 px at 256 samples: fewer
samples bias it low, see ``MEASURE_SAMPLES``; "Measure Eye Adaptation" measures again after the
lamps or the camera change), sets the "Standard" view transform and the exposure Ward's model
chooses, and, with *Rod Vision* on (the default), makes the scene's compositing node group the
mesopic mixing of ``core.mesopic`` (cones and rods by CIE 191:2010's adaptation coefficient, the
rods' share a bluish grey): Math nodes on the render's pixels with the numbers it chose written
into them. The choice goes into the render's metadata: Blender's stamp Note field
(``render.stamp_note_text``, written into PNG/EXR metadata; not burnt into the image). Switching
it off restores the exposure, view transform and compositing the scene had before.

Metadata, exposure and the node group are plain scene data, so a saved (baked) file renders the
night view without the add-on; ``scenes/render.py --night-view`` measures and sets it there too
(with a copy of the node tree: ``tests/scenes`` keeps the two equal).
"""
import os

import bpy
from bpy.app.translations import pgettext_iface as iface_
from bpy.props import BoolProperty, FloatProperty, PointerProperty, StringProperty

from ..core import interrupts, mesopic, night_view
from ..core.errors import InputError
from ..core.exr import read_exr

# The adaptation render: a log-average of noisy pixels is biased low, E[ln X] ~ ln mu - var/(2 mu^2),
# and many lights make each Cycles pixel noisy: at 96 px and 4 spp the full hall's L_wa came out
# 0.156 cd/m^2 against 0.268 converged (-42 %: +0.23 EV too bright). With var ~ 1.1 mu^2 per 4
# samples the bias is ~2.2/N of N samples: 256 spp, < 1 %, on fewer pixels (the mean is what counts).
MEASURE_WIDTH = 48            # px, the adaptation render's width (its height follows the camera's aspect)
MEASURE_SAMPLES = 256


NODE_GROUP_NAME = "Night View (mesopic eye)"


def measure_adaptation(scene):
    """The eye's adaptation (``core.mesopic.NightMapping``): log-average photopic and scotopic luminance of a
    small, well-sampled linear Cycles render of the camera's view."""
    if scene.camera is None:
        raise InputError("night view needs a camera (the scene has none)")
    render, view = scene.render, scene.view_settings
    saved = {"engine": render.engine, "x": render.resolution_x, "y": render.resolution_y,
             "percent": render.resolution_percentage, "path": render.filepath, "format": render.image_settings.file_format,
             "depth": render.image_settings.color_depth, "samples": scene.cycles.samples,
             "denoise": scene.cycles.use_denoising, "transform": view.view_transform, "look": view.look,
             "exposure": view.exposure, "gamma": view.gamma, "compositing": render.use_compositing,
             "stamp": render.use_stamp}
    with interrupts.temporary_folder("caustic-cones-adaptation-") as folder:
        pixels = _render_view(scene, saved, folder)
    if pixels.ndim != 3 or pixels.shape[-1] < 3:
        raise InputError("night view: the adaptation render has no colour channels")
    return mesopic.NightMapping.of_view(pixels[..., :3], scene.caustic_cones.display_white)


def _render_view(scene, saved, folder):
    """The measuring render in ``folder`` (linear RGB pixels); the render settings ``saved`` restored after it."""
    render, view = scene.render, scene.view_settings
    path = os.path.join(folder, "view.exr")
    try:
        aspect = render.resolution_y / max(render.resolution_x, 1)
        render.engine = "CYCLES"
        render.resolution_x, render.resolution_y = MEASURE_WIDTH, max(1, round(MEASURE_WIDTH * aspect))
        render.resolution_percentage = 100
        render.image_settings.file_format = "OPEN_EXR"
        render.image_settings.color_depth = "32"
        render.use_compositing = False
        render.use_stamp = False
        scene.cycles.samples = MEASURE_SAMPLES
        scene.cycles.use_denoising = False
        view.view_transform, view.look, view.exposure, view.gamma = "Standard", "None", 0.0, 1.0
        render.filepath = path
        # a signal ends the process at once (core.interrupts): as headless.render_still, which is in this layer
        with interrupts.exits_at_once(folder, bpy.app.tempdir):
            bpy.ops.render.render(write_still=True, scene=scene.name)
        pixels = read_exr(path)
    finally:
        render.engine, render.resolution_x, render.resolution_y = saved["engine"], saved["x"], saved["y"]
        render.resolution_percentage, render.filepath = saved["percent"], saved["path"]
        render.image_settings.file_format, render.image_settings.color_depth = saved["format"], saved["depth"]
        scene.cycles.samples, scene.cycles.use_denoising = saved["samples"], saved["denoise"]
        view.view_transform, view.look = saved["transform"], saved["look"]
        view.exposure, view.gamma = saved["exposure"], saved["gamma"]
        render.use_compositing, render.use_stamp = saved["compositing"], saved["stamp"]
    return pixels


def build_mesopic_nodes(tree, cone_weight):
    """Fill compositor node group ``tree`` with ``core.mesopic.mix`` at ``cone_weight``: the render's image,
    clamped at 0, to XYZ, Larson's V, then C_out = cone C + rod_c V per channel (alpha passed through)."""
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    if "Image" not in [item.name for item in tree.interface.items_tree]:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    layers = nodes.new("CompositorNodeRLayers")
    separate = nodes.new("CompositorNodeSeparateColor")
    combine = nodes.new("CompositorNodeCombineColor")
    output = nodes.new("NodeGroupOutput")
    links.new(layers.outputs["Image"], separate.inputs["Image"])

    def math(operation, *inputs):
        node = nodes.new("ShaderNodeMath")
        node.operation = operation
        for socket, value in zip(node.inputs, inputs):
            if isinstance(value, (int, float)):
                socket.default_value = float(value)
            else:
                links.new(value, socket)
        return node.outputs[0]

    rgb = [math("MAXIMUM", separate.outputs[name], 0.0) for name in ("Red", "Green", "Blue")]
    x, y, z = (math("MULTIPLY_ADD", rgb[2], row[2], math("MULTIPLY_ADD", rgb[1], row[1], math("MULTIPLY", rgb[0], row[0])))
               for row in mesopic.RGB_TO_XYZ.tolist())
    # V = Y (1.33 (Y + Z) / X + 1.33 - 1.68); Blender's Math Divide gives 0 for X = 0 (a black pixel, Y = 0)
    ratio = math("DIVIDE", math("ADD", y, z), x)
    scotopic = math("MULTIPLY", y, math("MULTIPLY_ADD", ratio, mesopic.SCOTOPIC_GAIN,
                                        mesopic.SCOTOPIC_GAIN - mesopic.SCOTOPIC_OFFSET))
    cone, *rod = mesopic.channel_factors(cone_weight)
    for channel, name, rod_factor in zip(rgb, ("Red", "Green", "Blue"), rod):
        links.new(math("MULTIPLY_ADD", scotopic, rod_factor, math("MULTIPLY", channel, cone)), combine.inputs[name])
    links.new(separate.outputs["Alpha"], combine.inputs["Alpha"])
    links.new(combine.outputs["Image"], output.inputs[0])
    return tree


def apply_night_view(scene, mapping=None):
    """Set the exposure and (Rod Vision on) the mesopic compositing for ``mapping`` (a
    ``core.mesopic.NightMapping``; None: measure it). Returns the EV chosen."""
    settings = scene.caustic_cones
    if mapping is None:
        mapping = measure_adaptation(scene)
    ev = mapping.exposure_ev
    if not settings.night_view_applied:
        settings.saved_exposure = scene.view_settings.exposure
        settings.saved_view_transform = scene.view_settings.view_transform
        settings.saved_compositing = scene.render.use_compositing
        previous = scene.compositing_node_group
        settings.saved_node_group = previous.name if previous is not None and previous.name != NODE_GROUP_NAME else ""
    settings.night_view_applied = True
    settings.adaptation_luminance = mapping.photopic_adaptation
    settings.scotopic_adaptation = mapping.scotopic_adaptation
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = ev
    if settings.rod_vision:
        tree = bpy.data.node_groups.get(NODE_GROUP_NAME) or bpy.data.node_groups.new(NODE_GROUP_NAME, "CompositorNodeTree")
        build_mesopic_nodes(tree, mapping.cone_weight)
        scene.compositing_node_group = tree
        scene.render.use_compositing = True
        note = mapping.describe()
    else:
        _restore_compositing(scene)
        note = night_view.describe(mapping.photopic_adaptation, mapping.display_white)
    scene.render.use_stamp_note = True
    scene.render.stamp_note_text = note
    return ev


def _restore_compositing(scene):
    settings = scene.caustic_cones
    scene.compositing_node_group = bpy.data.node_groups.get(settings.saved_node_group) if settings.saved_node_group else None
    scene.render.use_compositing = settings.saved_compositing
    tree = bpy.data.node_groups.get(NODE_GROUP_NAME)
    if tree is not None and tree.users == 0:
        bpy.data.node_groups.remove(tree)


def clear_night_view(scene):
    """Restore the exposure and view transform the scene had before Night View."""
    settings = scene.caustic_cones
    if settings.night_view_applied:
        scene.view_settings.exposure = settings.saved_exposure
        scene.view_settings.view_transform = settings.saved_view_transform or "Standard"
        _restore_compositing(scene)
        settings.night_view_applied = False
    if scene.render.stamp_note_text.startswith("night view"):
        scene.render.stamp_note_text = ""
        scene.render.use_stamp_note = False


def _night_view_changed(self, context):
    scene = self.id_data
    try:
        if self.night_view:
            apply_night_view(scene)
        else:
            clear_night_view(scene)
    except (InputError, ValueError) as error:
        self.status = str(error)
    else:
        self.status = ""


def _rod_vision_changed(self, context):
    if self.night_view_applied:
        try:
            apply_night_view(self.id_data, mesopic.NightMapping(self.adaptation_luminance, self.scotopic_adaptation,
                                                                self.display_white))
        except ValueError as error:
            self.status = str(error)
        else:
            self.status = ""


class CausticConesSceneSettings(bpy.types.PropertyGroup):
    night_view: BoolProperty(
        name="Night View", default=False, update=_night_view_changed,
        description="Show the scene as an eye adapted to this lamplight saw it: the exposure follows from the "
                    "view's measured brightness (Ward 1994), not a fixed value, and the dim parts lose their "
                    "colour as the eye's rods take over (see Rod Vision)")
    rod_vision: BoolProperty(
        name="Rod Vision", default=True, update=_rod_vision_changed,
        description="Mix in what the eye's rods see in dim light, as the CIE's mesopic photometry (CIE 191:2010) "
                    "weighs them for this view's brightness: colour fades to a bluish grey. Off: the exposure only")
    adaptation_luminance: FloatProperty(
        name="Eye Adapted To (cd/m²)", default=0.0, min=0.0, precision=4,
        description="Mean (log-average) luminance of the camera's view that the eye adapts to, measured "
                    "from a small render when Night View is switched on")
    scotopic_adaptation: FloatProperty(
        name="Eye Adapted To, Rods (cd/m²)", default=0.0, min=0.0, precision=4,
        description="Mean (log-average) scotopic luminance of the camera's view, what the rods adapt to, "
                    "measured with the luminance above")
    display_white: FloatProperty(
        name="Display White (cd/m²)", default=night_view.DISPLAY_MAX, min=1.0, max=10000.0,
        description="Luminance of white on the screen the pictures are shown on (100 for a typical monitor)")
    night_view_applied: BoolProperty(name="Night View Applied", default=False, options={"HIDDEN"},
                                     description="Night View has set the exposure (the saved values are the user's)")
    saved_exposure: FloatProperty(name="Exposure Before Night View", default=0.0, options={"HIDDEN"},
                                  description="The exposure to restore when Night View is switched off")
    saved_view_transform: StringProperty(name="View Transform Before Night View", default="", options={"HIDDEN"},
                                         description="The view transform to restore when Night View is switched off")
    saved_compositing: BoolProperty(name="Compositing Before Night View", default=False, options={"HIDDEN"},
                                    description="Whether compositing was on before Night View, restored when it is off")
    saved_node_group: StringProperty(name="Compositing Nodes Before Night View", default="", options={"HIDDEN"},
                                     description="The compositing node group to restore when Night View is switched off")
    status: StringProperty(name="Status", default="", options={"HIDDEN"},
                           description="Last problem with the night view, empty when all is well")


class SCENE_OT_caustic_cones_measure_adaptation(bpy.types.Operator):
    """Measure again how bright the camera's view is and set the night exposure from it"""
    bl_idname = "scene.caustic_cones_measure_adaptation"
    bl_label = "Measure Eye Adaptation"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            ev = apply_night_view(context.scene)
        except (InputError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"night view: {context.scene.caustic_cones.adaptation_luminance:.3g} cd/m², "
                              f"exposure {ev:+.2f} EV")
        return {"FINISHED"}


def draw_night_view(layout, scene):
    """The Night View panel (also used by tests with a recording layout)."""
    settings = scene.caustic_cones
    layout.use_property_split = True
    layout.prop(settings, "night_view")
    layout.prop(settings, "rod_vision")
    layout.prop(settings, "display_white")
    if settings.night_view_applied:
        layout.label(text=iface_("Eye adapted to {:.3g} cd/m², exposure {:+.2f} EV").format(
            settings.adaptation_luminance, scene.view_settings.exposure), translate=False)
        if settings.rod_vision and settings.scotopic_adaptation > 0:
            weight = mesopic.cone_weight(settings.adaptation_luminance, settings.scotopic_adaptation)
            layout.label(text=iface_("Colour seen by the cones: {:.0%}, by the rods: {:.0%}").format(
                weight, 1.0 - weight), translate=False)
        layout.operator(SCENE_OT_caustic_cones_measure_adaptation.bl_idname, icon="FILE_REFRESH")
    if settings.status:
        layout.label(text=settings.status, icon="ERROR")


class VIEW3D_PT_caustic_cones_night_view(bpy.types.Panel):
    bl_label = "Night View"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"

    def draw(self, context):
        draw_night_view(self.layout, context.scene)


classes = (CausticConesSceneSettings, SCENE_OT_caustic_cones_measure_adaptation, VIEW3D_PT_caustic_cones_night_view)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.caustic_cones = PointerProperty(
        type=CausticConesSceneSettings, description="Caustic Cones: the scene's Night View settings")


def unregister():
    del bpy.types.Scene.caustic_cones
    _unregister_classes()

