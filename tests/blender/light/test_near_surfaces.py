"""Near Surfaces: the Cycles light looks I(theta, d) up in a packed float table; d from the Light Falloff node.

A profile whose every ray leaves one apex 5 cm below the light (source radius 0) has an analytic level floor at
every height, E = I(t') cos^3 t' / (h - a)^2 with tan t' = r / (h - a); the far-field light (Near Surfaces off)
misses it near the lamp, the near light renders it at two heights. The table image is packed as a 32-bit float
EXR and its values come back; a baked file reopened without the add-on renders the same floor."""
import math

import numpy as np
import pytest

from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate.metrics import relative_l2
from tests.conftest import reopened_after_bake

pytestmark = pytest.mark.slow    # (renders)

APEX_DEPTH = 0.05
EXTENT, RES = 0.6, 48
THETA = np.linspace(0.0, math.pi, 181)
INTENSITY = 0.1 * (1.0 + 0.8 * np.cos(3 * THETA)) * (THETA < math.radians(100)) + 0.01


def _profile():
    return CausticConeProfile(theta=THETA, intensity=INTENSITY, apex_offset=0.0, source_radius=0.0,
                              provenance={"kind": "test", "apex_depth": {"theta_deg": [0.0, 90.0],
                                                                         "depth_m": [APEX_DEPTH, APEX_DEPTH]}})


def _analytic_floor(height):
    centres = (np.arange(RES) + 0.5) / RES * EXTENT - EXTENT / 2
    x, y = np.meshgrid(centres, -centres)
    radius = np.hypot(x, y)
    below = height - APEX_DEPTH
    t_true = np.arctan2(radius, below)
    expected = np.interp(t_true, THETA, INTENSITY) * np.cos(t_true) ** 3 / below ** 2
    return expected, np.arctan2(radius, height) < math.radians(60)


def _render(bpy, height, near):
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import render_to_array, setup_floor_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=2)
    obj = lights.add_caustic_cone(scene, _profile(), power=1.0, location=(0.0, 0.0, height))
    obj.data.caustic_cone.near_surfaces = near
    pixels, _ = render_to_array(scene)
    return math.pi * pixels, obj


@pytest.mark.parametrize("height", [0.15, 0.4])
def test_the_near_light_renders_every_level_floor(addon, height):
    expected, inside = _analytic_floor(height)
    near, obj = _render(addon, height, True)
    error = relative_l2(near[inside], expected[inside])
    assert error < 0.02
    far, _ = _render(addon, height, False)
    assert relative_l2(far[inside], expected[inside]) > 5 * error


def test_the_tree_is_the_table_when_on_and_todays_curve_when_off(addon):
    bpy = addon
    from caustic_cones.blender.light import cycles, lights

    obj = lights.add_caustic_cone(bpy.context.scene, _profile(), power=1.0, location=(0.0, 0.0, 0.3))
    light = obj.data
    before = [tuple(p.location) for p in light.node_tree.nodes["Caustic Cone Profile"].mapping.curves[0].points]
    energy = light.energy
    light.caustic_cone.near_surfaces = True
    nodes = light.node_tree.nodes
    assert cycles._near_parts(light) is not None and cycles._tree_parts(light) is None
    falloff = nodes["Caustic Cone Distance"]
    assert falloff.inputs["Strength"].default_value == 1.0 and falloff.inputs["Smooth"].default_value == 0.0
    assert nodes["Caustic Cone Table"].interpolation == "Linear" and nodes["Caustic Cone Table"].extension == "EXTEND"
    image = nodes["Caustic Cone Table"].image
    assert image.packed_file is not None and image.is_float and image.colorspace_settings.name == "Non-Color"
    # the flame power drives the same multiply node
    light.caustic_cone.power = 2.0
    bpy.context.view_layer.update()
    assert nodes["Caustic Cone Power"].inputs[1].default_value == pytest.approx(2.0)
    light.caustic_cone.near_surfaces = False
    assert cycles._tree_parts(light) is not None
    after = [tuple(p.location) for p in light.node_tree.nodes["Caustic Cone Profile"].mapping.curves[0].points]
    assert after == before and light.energy == energy


def test_lamps_of_one_profile_share_one_image(addon):
    bpy = addon
    from caustic_cones.blender.light import lights

    images = set()
    for x in (0.0, 1.0):
        obj = lights.add_caustic_cone(bpy.context.scene, _profile(), power=1.0, location=(x, 0.0, 0.3))
        obj.data.caustic_cone.near_surfaces = True
        images.add(obj.data.node_tree.nodes["Caustic Cone Table"].image.name)
    assert len(images) == 1 and len(bpy.data.images) == 1


def test_the_packed_table_survives_and_renders_without_the_addon(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import cycles
    from caustic_cones.blender.measure.floor_render import render_to_array

    height = 0.15
    with_addon, obj = _render(bpy, height, True)
    table = cycles.near_table(_profile(), 0.0)
    with reopened_after_bake(bpy, bpy.context.scene, tmp_path / "near.blend"):
        assert not hasattr(bpy.types.Light, "caustic_cone")
        (image,) = [image for image in bpy.data.images if cycles.NEAR_IMAGE_KEY in image.keys()]
        assert image.packed_file is not None and bytes(image.packed_file.data[:4]) == b"v/1\x01"     # OpenEXR
        width, rows = image.size
        pixels = np.empty(width * rows * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
        stored = pixels.reshape(rows, width, 4)[..., 0][:, ::-1]
        np.testing.assert_allclose(stored, table.relative.astype(np.float32), rtol=0, atol=0)
        without, _ = render_to_array(bpy.context.scene)
    np.testing.assert_allclose(math.pi * without, with_addon, rtol=1e-5, atol=1e-6 * with_addon.max())


def test_the_near_surfaces_field_and_its_tooltip(addon):
    import types

    from recording_layout import WORKSPACE, RecordingLayout, draw_panel

    bpy = addon
    from caustic_cones.blender.light import lights, panels

    rna = bpy.types.Light.bl_rna.properties["caustic_cone"].fixed_type.properties["near_surfaces"]
    assert rna.name == "Near Surfaces" and rna.default is False
    assert "within about half a metre" in rna.description and "a desk, a step, a column base" in rna.description
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=1.0)
    layout = RecordingLayout()
    draw_panel(panels.DATA_PT_caustic_cone_details, layout,
               types.SimpleNamespace(light=obj.data, scene=bpy.context.scene, workspace=WORKSPACE))
    assert "near_surfaces" in layout.props()


def test_a_lamp_prediction_takes_its_crossing_cone_at_the_flame(addon):
    """A placed lamp's stored profile is the single-apex light at the flame for its height; its table is made
    from the fixture's and fill's crossing cone with the light at the flame. Any other profile is its own, the
    light at its apex."""
    bpy = addon
    from caustic_cones.blender.light import lights
    from caustic_cones.lamp_profiles import lamp, predict

    obj = lights.add_caustic_cone(bpy.context.scene, lamp.predicted_profile("round", 0.9, 0.3), power=1.0)
    settings = obj.data.caustic_cone
    settings.source, settings.lamp_fixture, settings.fill = "PREDICTED", "round", 0.9      # (no rebuild yet)
    crossing, offset = lights.near_source(obj.data, lights.get_profile(obj.data))
    assert offset == 0.0 and predict.profile_depth(crossing) is not None
    assert crossing.to_dict() == lamp.crossing_profile("round", settings.fill).to_dict()     # (the float32 fill)
    embedded = _profile()
    embedded.apex_offset = 0.02
    other = lights.add_caustic_cone(bpy.context.scene, embedded, power=1.0)
    assert lights.near_source(other.data, embedded) == (embedded, 0.02)
