"""The light's colour is its flame's (``caustic_cone.flame_temperature``), and no photometric number moves."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.colour import FLAME_TEMPERATURE_K, blackbody_rgb

RES, EXTENT, HEIGHT = 24, 1.2, 0.381


def _colours(obj):
    from caustic_cones.blender.light import eevee
    return [tuple(obj.data.color)] + [tuple(child.data.color) for child in eevee.bundle_children(obj)]


def test_a_new_caustic_cone_has_the_flame_colour_on_both_engines(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01)
    assert obj.data.caustic_cone.flame_temperature == FLAME_TEMPERATURE_K
    colours = _colours(obj)
    assert len(colours) > 1                                    # the Cycles light and its EEVEE bundle
    assert_allclose(colours, [blackbody_rgb(FLAME_TEMPERATURE_K)] * len(colours), rtol=1e-6)
    emission = obj.data.node_tree.nodes["Caustic Cone Emission"].inputs["Color"].default_value
    assert_allclose(tuple(emission), (1.0, 1.0, 1.0, 1.0))    # the light's colour alone tints it


def test_add_caustic_cone_takes_a_flame_temperature_and_refuses_one_outside_the_formula(addon):
    bpy = addon
    from tests.conftest import datablock_counts
    from caustic_cones.blender.light import lights
    from caustic_cones.core.errors import InputError
    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01, flame_temperature=6500.0)
    assert obj.data.caustic_cone.flame_temperature == pytest.approx(6500.0)
    assert_allclose(_colours(obj), [blackbody_rgb(6500.0)] * len(_colours(obj)), rtol=1e-6)
    before = datablock_counts(bpy)
    for bad in (1000.0, float("nan"), "hot"):
        with pytest.raises(InputError, match="flame colour temperature|could not convert"):
            lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01, flame_temperature=bad)
    assert datablock_counts(bpy) == before


def test_changing_the_temperature_recolours_the_light_and_bake_keeps_it(addon):
    bpy = addon
    from caustic_cones.blender.light import bake, lights
    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01)
    obj.data.caustic_cone.flame_temperature = 2856.0
    colours = _colours(obj)
    assert_allclose(colours, [blackbody_rgb(2856.0)] * len(colours), rtol=1e-6)
    lights.sync(obj.data)                                      # a rebuild keeps it
    assert_allclose(_colours(obj), [blackbody_rgb(2856.0)] * len(colours), rtol=1e-6)
    bake.bake_scene(bpy.context.scene)
    assert_allclose(_colours(obj), [blackbody_rgb(2856.0)] * len(colours), rtol=1e-6)
    animation = obj.data.animation_data
    assert animation is None or not [f for f in animation.drivers if f.data_path == "color"]


def test_out_of_range_temperatures_are_clamped_by_the_property(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01)
    obj.data.caustic_cone.flame_temperature = 500.0
    assert obj.data.caustic_cone.flame_temperature == 1667.0
    assert_allclose(tuple(obj.data.color), blackbody_rgb(1667.0), rtol=1e-6)


def _floor(bpy, engine, temperature, samples):
    """(luminance map, RGB map) of a Caustic Cone on the white floor; ``temperature`` None: white light."""
    from caustic_cones.blender.light import eevee, lights
    from caustic_cones.blender.measure.floor_render import render_rgb, render_to_array, setup_floor_scene
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine=engine, samples=samples)
    obj = lights.add_caustic_cone(scene, "test_ring", power=1.0, location=(0.0, 0.0, HEIGHT))
    if temperature is None:
        for data in [obj.data] + [child.data for child in eevee.bundle_children(obj)]:
            data.color = (1.0, 1.0, 1.0)
    else:
        obj.data.caustic_cone.flame_temperature = temperature
    return render_to_array(scene)[0], render_rgb(scene)[0]


# Cycles: equal to float rounding. EEVEE: the floor's mean equal to 1e-4, single pixels to 0.5 %: EEVEE's
# own precision, not the colour's (white vs. white renders identically, 6500 K (near white) vs. white
# differs by 0.26 % in single pixels; 24 x 24 map, 1 and 4 samples).
@pytest.mark.slow    # (renders)
@pytest.mark.parametrize("engine, samples, pixel_rtol, mean_rtol", [("cycles", 2, 1e-5, 1e-6),
                                                                    ("eevee", 1, 1e-2, 5e-4)])
def test_the_floor_luminance_of_a_flame_coloured_light_is_the_white_one(addon, engine, samples, pixel_rtol,
                                                                       mean_rtol):
    bpy = addon
    white, white_rgb = _floor(bpy, engine, None, samples)
    warm, warm_rgb = _floor(bpy, engine, 1900.0, samples)
    assert white.max() > 0
    assert_allclose(white_rgb[..., 0], white, rtol=1e-5, atol=1e-7 * white.max())   # white: Y = R = G = B
    assert_allclose(warm, white, rtol=pixel_rtol, atol=pixel_rtol * white.max())
    assert_allclose(warm.mean(), white.mean(), rtol=mean_rtol)
    lit = white > 0.05 * white.max()
    red, green, _ = blackbody_rgb(1900.0)
    assert_allclose(warm_rgb[lit][:, 0] / warm_rgb[lit][:, 1], red / green, rtol=pixel_rtol)   # and it is orange
