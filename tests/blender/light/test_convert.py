"""Caustic Cone <-> plain Blender IES light: the same light in Cycles both ways (floor renders, 1 spp exact)."""
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.colour import FLAME_TEMPERATURE_K, blackbody_rgb
from caustic_cones.core.ies import CYCLES_IES_WATTS_PER_FLAME_WATT

CORPUS = Path(__file__).parents[2] / "core" / "ies_corpus"
RES, HEIGHT = 48, 1.0
EXTENT = 2.0 * HEIGHT * math.tan(math.radians(70.0))


def _floor(bpy):
    from caustic_cones.blender.measure.floor_render import setup_floor_scene
    setup_floor_scene(bpy.context.scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=1)
    return bpy.context.scene


def _render(bpy):
    from caustic_cones.blender.measure.floor_render import render_to_array
    return math.pi * render_to_array(bpy.context.scene)[0]


def _agreement(a, b):
    from caustic_cones.blender.measure.ies_check import compare
    return compare({"cone": [a], "cycles": [b]})


def test_the_factor_is_177_83_over_683():
    # Cycles' candela factor 4 pi / 177.83 (D65's luminous efficacy) against 683 lm/W:
    assert CYCLES_IES_WATTS_PER_FLAME_WATT == pytest.approx(177.83 / 683.0, rel=1e-6)
    assert CYCLES_IES_WATTS_PER_FLAME_WATT == pytest.approx(0.2604, abs=1e-4)


@pytest.mark.slow
def test_caustic_cone_to_ies_light_renders_the_same_in_cycles(addon):
    bpy = addon
    from caustic_cones.blender.light import convert, eevee, lights
    scene = _floor(bpy)
    cone = lights.add_caustic_cone(scene, "test_ring", power=0.7, location=(0.0, 0.0, HEIGHT), name="Lamp")
    cone.rotation_euler = (0.1, 0.0, 0.0)
    receivers = bpy.data.collections.new("Receivers")
    receivers.objects.link(bpy.data.objects["Caustic Cones floor"])
    cone.light_linking.receiver_collection = receivers
    where = np.array(cone.matrix_basis)
    before = _render(bpy)
    plain = convert.to_ies_light(cone)
    assert not lights.caustic_cone_lights(scene) and not [o for o in bpy.data.objects if eevee.BUNDLE_KEY in o.keys()]
    assert plain.name == "Lamp" and plain.data.energy == pytest.approx(0.7 * CYCLES_IES_WATTS_PER_FLAME_WATT)
    assert_allclose(np.array(plain.matrix_basis), where, atol=1e-6)
    assert plain.light_linking.receiver_collection == receivers
    assert_allclose(tuple(plain.data.color), blackbody_rgb(FLAME_TEMPERATURE_K), rtol=1e-6)   # the flame's colour
    node = next(n for n in plain.data.node_tree.nodes if n.bl_idname == "ShaderNodeTexIES")
    assert node.mode == "INTERNAL" and node.ies.as_string().startswith("IESNA:LM-63-2002")
    ratio, shape = _agreement(before, _render(bpy))
    assert abs(ratio - 1.0) <= 0.01 and shape <= 0.03


@pytest.mark.slow
def test_ies_light_to_caustic_cone_renders_the_same_in_cycles(addon):
    bpy = addon
    from caustic_cones.blender.light import convert, lights
    scene = _floor(bpy)
    data = bpy.data.lights.new("Spot IES", "POINT")
    data.energy, data.exposure, data.shadow_soft_size = 2.0, 0.5, 0.0
    data.use_nodes = True
    node = data.node_tree.nodes.new("ShaderNodeTexIES")
    node.mode, node.filepath = "EXTERNAL", str(CORPUS / "bega_50988_1995.ies")
    node.inputs["Strength"].default_value = 1.5
    data.node_tree.links.new(node.outputs["Fac"], data.node_tree.nodes["Emission"].inputs["Strength"])
    plain = bpy.data.objects.new("Spot IES", data)
    plain.location = (0.0, 0.0, HEIGHT)
    scene.collection.objects.link(plain)
    assert convert.is_ies_light(plain)
    before = _render(bpy)
    cone = convert.from_ies_light(plain)
    assert lights.caustic_cone_lights(scene) == [cone] and cone.name == "Spot IES"
    assert not [obj for obj in bpy.data.objects if convert.is_ies_light(obj)]
    assert not [light for light in bpy.data.lights if light.users == 0]      # the plain light's data went too
    expected = 2.0 * 2 ** 0.5 * 1.5 / CYCLES_IES_WATTS_PER_FLAME_WATT
    assert cone.data.caustic_cone.power == pytest.approx(expected, rel=1e-6)
    ratio, shape = _agreement(_render(bpy), before)
    assert abs(ratio - 1.0) <= 0.01 and shape <= 0.03


def test_round_trip_keeps_power_and_profile(addon):
    bpy = addon
    from caustic_cones.blender.light import convert, lights
    cone = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=0.3)
    profile = lights.get_profile(cone.data)
    back = convert.from_ies_light(convert.to_ies_light(cone))
    assert back.data.caustic_cone.power == pytest.approx(0.3, rel=1e-6)     # float32 properties
    assert_allclose(lights.get_profile(back.data).evaluate(profile.theta), profile.intensity,
                    rtol=1e-6, atol=1e-7 * profile.intensity.max())


def test_operators_poll_convert_keep_and_refuse(addon):
    bpy = addon
    from caustic_cones.blender.light import convert, lights
    from tests.conftest import datablock_counts
    scene = bpy.context.scene
    cone = lights.add_caustic_cone(scene, "test_ring", power=1.0)
    plain = bpy.data.objects.new("plain", bpy.data.lights.new("plain", "POINT"))
    scene.collection.objects.link(plain)
    for obj in scene.objects:
        obj.select_set(obj in (plain,))
    bpy.context.view_layer.objects.active = plain
    assert not bpy.ops.object.caustic_cone_to_ies_light.poll()
    assert not bpy.ops.object.ies_light_to_caustic_cone.poll()      # no IES Texture: not an IES light
    plain.select_set(False)
    cone.select_set(True)
    bpy.context.view_layer.objects.active = cone
    assert bpy.ops.object.caustic_cone_to_ies_light(keep=True) == {"FINISHED"}
    made = bpy.context.view_layer.objects.active
    assert convert.is_ies_light(made) and lights.is_caustic_cone(cone)
    # an IES light whose text is gone: one ERROR line, nothing made
    next(n for n in made.data.node_tree.nodes if n.bl_idname == "ShaderNodeTexIES").ies = None
    before = datablock_counts(bpy)
    with pytest.raises(RuntimeError, match="has no text") as report:
        bpy.ops.object.ies_light_to_caustic_cone()
    assert "Traceback" not in str(report.value)
    assert datablock_counts(bpy) == before


def test_operators_replace_by_default_and_select_the_new_light(addon):
    bpy = addon
    from caustic_cones.blender.light import convert, eevee, lights
    scene = bpy.context.scene
    cone = lights.add_caustic_cone(scene, "test_ring", power=0.5, location=(1.0, 2.0, 3.0))
    bystander = bpy.data.objects.new("bystander", None)
    scene.collection.objects.link(bystander)
    for obj in scene.objects:
        obj.select_set(obj in (cone, bystander))
    bpy.context.view_layer.objects.active = cone
    assert bpy.ops.object.caustic_cone_to_ies_light() == {"FINISHED"}
    ies = bpy.context.view_layer.objects.active
    assert convert.is_ies_light(ies) and ies.name == "Caustic Cone"
    assert tuple(ies.location) == pytest.approx((1.0, 2.0, 3.0))
    assert not [obj for obj in bpy.data.objects if lights.is_caustic_cone(obj) or eevee.BUNDLE_KEY in obj.keys()]
    assert list(bpy.context.selected_objects) == [ies]          # the new light selected, the bystander not
    assert bpy.ops.object.ies_light_to_caustic_cone() == {"FINISHED"}
    back = bpy.context.view_layer.objects.active
    assert lights.is_caustic_cone(back) and back.name == "Caustic Cone"
    assert back.data.caustic_cone.power == pytest.approx(0.5, rel=1e-6)
    assert not [obj for obj in bpy.data.objects if convert.is_ies_light(obj)]
    assert list(bpy.context.selected_objects) == [back]
    assert len(eevee.bundle_children(back)) == back.data.caustic_cone.bundle_size > 1
