"""Night View: measured adaptation, the exposure it sets, the mesopic compositing, the metadata it writes, switching back."""
import math

import pytest
from numpy.testing import assert_allclose


def _glowing_wall(bpy, strength):
    """A camera looking at an emission plane that fills its view: every pixel has radiance ``strength``."""
    from caustic_cones.blender.materials import shader_material

    scene = bpy.context.scene
    mesh = bpy.data.meshes.new("wall")
    mesh.from_pydata([(-50, -50, 0), (50, -50, 0), (50, 50, 0), (-50, 50, 0)], [], [(0, 1, 2, 3)])
    mesh.materials.append(shader_material("glow", "ShaderNodeEmission",
                                          {"Color": (1, 1, 1, 1), "Strength": strength})[0])
    scene.collection.objects.link(bpy.data.objects.new("wall", mesh))
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.location = (0, 0, 5)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = 64, 36
    scene.view_settings.exposure = 9.0
    scene.view_settings.view_transform = "AgX"
    return scene


@pytest.mark.slow    # (renders)
def test_night_view_measures_sets_and_restores(addon, tmp_path):
    bpy = addon
    from caustic_cones.core import night_view

    from caustic_cones.core import mesopic

    strength = 0.0005                               # radiance W/m^2/sr -> 683 * 0.0005 = 0.34 cd/m^2
    scene = _glowing_wall(bpy, strength)
    own = bpy.data.node_groups.new("my compositing", "CompositorNodeTree")
    scene.compositing_node_group, scene.render.use_compositing = own, False
    settings = scene.caustic_cones
    settings.night_view = True
    assert settings.status == ""
    assert_allclose(settings.adaptation_luminance, 683 * strength + 1e-4, rtol=1e-3)
    # a white wall: V = 2.573 Y (Larson's fit for R = G = B), scotopic 683 * 2.573 * 0.0005 cd/m^2
    assert_allclose(settings.scotopic_adaptation, 683 * 2.5730615 * strength + 1e-4, rtol=1e-3)
    assert_allclose(scene.view_settings.exposure, night_view.exposure_ev(settings.adaptation_luminance), rtol=1e-5)
    assert scene.view_settings.view_transform == "Standard"
    assert scene.render.use_stamp_note and f"{scene.view_settings.exposure:+.2f} EV" in scene.render.stamp_note_text
    weight = mesopic.cone_weight(settings.adaptation_luminance, settings.scotopic_adaptation)
    assert f"cone weight {weight:.3f}" in scene.render.stamp_note_text
    assert scene.render.use_compositing and scene.compositing_node_group.name == "Night View (mesopic eye)"
    assert not scene.render.use_stamp                 # metadata only, nothing burnt into the picture
    scene.render.engine, scene.cycles.samples = "CYCLES", 1
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "night.png")
    bpy.ops.render.render(write_still=True)
    import OpenImageIO as oiio
    image = oiio.ImageInput.open(scene.render.filepath)
    assert image.spec().getattribute("Note") == scene.render.stamp_note_text
    image.close()
    settings.night_view = False
    assert scene.view_settings.exposure == 9.0 and scene.view_settings.view_transform == "AgX"
    assert not scene.render.use_stamp_note
    assert scene.compositing_node_group == own and not scene.render.use_compositing
    assert "Night View (mesopic eye)" not in bpy.data.node_groups


def test_rod_vision_off_keeps_the_exposure_and_the_compositing(addon):
    bpy = addon
    scene = _glowing_wall(bpy, 0.0005)
    settings = scene.caustic_cones
    compositing_before = scene.render.use_compositing
    settings.night_view = True
    ev = scene.view_settings.exposure
    settings.rod_vision = False
    assert scene.view_settings.exposure == ev and scene.compositing_node_group is None
    assert scene.render.use_compositing == compositing_before and "rods" not in scene.render.stamp_note_text
    settings.rod_vision = True
    assert scene.compositing_node_group.name == "Night View (mesopic eye)" and "rods" in scene.render.stamp_note_text


@pytest.mark.slow    # (renders)
def test_the_compositor_renders_the_numpy_mapping(addon, tmp_path):
    """A tiny Cycles render of coloured emitters (saturated red, warm, blue, white, black, and a dim grey)
    through Night View's node tree against core.mesopic.mix of the same render without compositing.
    Cycles CPU is deterministic for a fixed seed, so the two renders' linear pixels are the same; the
    compositor computes in float32 through ~20 operations, the reference in float64: a relative error
    of a few 1e-7 per operation, so rtol 2e-5 with an absolute floor 1e-6 of the brightest value."""
    import numpy as np

    from caustic_cones.blender.materials import shader_material
    from caustic_cones.core import mesopic
    from caustic_cones.core.exr import read_exr

    bpy = addon
    scene = bpy.context.scene
    colours = [(1, 0, 0), (1, 0.45, 0.12), (0.05, 0.2, 1), (1, 1, 1), (0, 0, 0), (0.02, 0.02, 0.02)]
    for index, colour in enumerate(colours):
        mesh = bpy.data.meshes.new(f"patch {index}")
        x0 = -3 + index
        mesh.from_pydata([(x0, -1, 0), (x0 + 1, -1, 0), (x0 + 1, 1, 0), (x0, 1, 0)], [], [(0, 1, 2, 3)])
        mesh.materials.append(shader_material(f"glow {index}", "ShaderNodeEmission",
                                              {"Color": (*colour, 1), "Strength": 0.002})[0])
        scene.collection.objects.link(bpy.data.objects.new(f"patch {index}", mesh))
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.location = (0, 0, 4)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = 48, 16
    scene.caustic_cones.night_view = True
    assert scene.caustic_cones.status == ""
    weight = mesopic.cone_weight(scene.caustic_cones.adaptation_luminance, scene.caustic_cones.scotopic_adaptation)
    assert 0.05 < weight < 0.95                      # the view is mesopic: both cones and rods count
    scene.render.engine, scene.cycles.samples, scene.cycles.seed = "CYCLES", 2, 7
    scene.render.image_settings.file_format, scene.render.image_settings.color_depth = "OPEN_EXR", "32"
    images = {}
    for composited in (False, True):
        scene.render.use_compositing = composited
        scene.render.filepath = str(tmp_path / f"composited_{composited}.exr")
        bpy.ops.render.render(write_still=True)
        images[composited] = read_exr(scene.render.filepath)[..., :3].astype(float)
    expected = mesopic.mix(images[False], weight)
    assert not np.allclose(images[True], images[False], rtol=1e-2)     # the node tree did something
    assert_allclose(images[True], expected, rtol=2e-5, atol=1e-6 * expected.max())
    assert np.ptp(expected[..., :3], axis=-1).max() > 1e-4     # colour left: the test would see a wrong factor


def test_night_view_without_a_camera_says_so(addon):
    bpy = addon
    scene = bpy.context.scene
    scene.caustic_cones.night_view = True
    assert "camera" in scene.caustic_cones.status
    with pytest.raises(RuntimeError, match="camera"):
        bpy.ops.scene.caustic_cones_measure_adaptation()


@pytest.mark.slow    # (renders)
def test_adaptation_of_a_view_lit_by_many_lamps_is_not_biased_by_noise(addon):
    """A white floor under 40 point lamps of unequal power, seen from above: the measured log-average
    luminance against exp(mean ln L) of the exact radiance at the measurement's pixel centres,
    L = 683 * sum_i P_i / (4 pi) h / d_i^3 / pi. The log of a noisy pixel is biased low (the former 96 px at
    4 spp measured this view 7.8 % low); the measurement must be within 2 %."""
    import numpy as np

    from caustic_cones.blender import night_view as blender_night_view
    from caustic_cones.blender.measure.floor_render import setup_floor_scene

    bpy = addon
    scene = bpy.context.scene
    extent, height = 2.0, 0.6
    setup_floor_scene(scene, extent=extent, res=64, tilt_rad=0.0, engine="cycles", samples=1)
    rng = np.random.default_rng(3)
    positions = rng.uniform(-1.2, 1.2, (40, 2))
    powers = 0.01 * rng.uniform(0.1, 1.0, 40) ** 3
    for index, ((x, y), power) in enumerate(zip(positions, powers)):
        data = bpy.data.lights.new(f"lamp {index}", "POINT")
        data.energy, data.shadow_soft_size = float(power), 0.0
        lamp = bpy.data.objects.new(f"lamp {index}", data)
        lamp.location = (float(x), float(y), height)
        scene.collection.objects.link(lamp)
    measured = blender_night_view.measure_adaptation(scene).photopic_adaptation

    width = blender_night_view.MEASURE_WIDTH
    centres = (np.arange(width) + 0.5) / width * extent - extent / 2
    u, v = np.meshgrid(centres, centres)
    distance = np.sqrt((u[..., None] - positions[:, 0]) ** 2 + (v[..., None] - positions[:, 1]) ** 2 + height ** 2)
    irradiance = (powers / (4 * math.pi) * height / distance ** 3).sum(axis=-1)
    expected = np.exp(np.mean(np.log(1e-4 + 683.0 * irradiance / math.pi)))
    assert_allclose(measured, expected, rtol=0.02)


def _tree_description(tree):
    """Every node (type, operation, unlinked input values) and link of a node group, in a comparable form."""
    names = {node.name: index for index, node in enumerate(tree.nodes)}
    nodes = [(node.bl_idname, getattr(node, "operation", None),
              tuple(round(float(socket.default_value), 12) for socket in node.inputs
                    if not socket.is_linked and socket.enabled and isinstance(getattr(socket, "default_value", None), float)))
             for node in tree.nodes]
    links = sorted((names[link.from_node.name], link.from_socket.identifier, names[link.to_node.name],
                    link.to_socket.identifier) for link in tree.links)
    return nodes, links


def test_render_script_builds_the_same_node_tree(addon):
    import importlib.util
    import os

    from caustic_cones.blender import night_view as blender_night_view

    bpy = addon
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    spec = importlib.util.spec_from_file_location("render_script", os.path.join(root, "scenes", "render.py"))
    render = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(render)
    ours = blender_night_view.build_mesopic_nodes(bpy.data.node_groups.new("add-on", "CompositorNodeTree"), 0.58)
    theirs = render.build_mesopic_nodes(bpy.data.node_groups.new("script", "CompositorNodeTree"), 0.58)
    assert _tree_description(ours) == _tree_description(theirs)
    assert len(ours.nodes) > 20 and len(ours.links) > 30
