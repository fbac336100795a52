"""Real renders: a Caustic Cone over a diffuse floor matches E = I(theta) cos^3(theta) / h^2.

Small maps (48 x 48 over 1.2 m, apex 0.381 m high: theta up to 66 deg at the
corners). The calibration E = pi * pixel (white Lambertian floor, linear EXR) is
checked first on a plain Blender point light, whose intensity is P / (4 pi).
Tolerances (relative L2 over the map): Cycles 3 %, EEVEE 5 %, from issue 2.
The same scene is rendered by Cycles and then, with only the render engine
switched, by EEVEE: the light needs no editing between engines.
"""
import math

import numpy as np
import pytest

from caustic_cones.core.planes import profile_floor_map
from caustic_cones.lamp_profiles import analytic

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

RES, EXTENT, HEIGHT = 48, 1.2, 0.381
PROFILES = ("test_flat", "test_ring", "test_peak20")


def relative_l2(rendered, expected):
    return float(np.linalg.norm(rendered - expected) / np.linalg.norm(expected))


def test_calibration_with_a_plain_point_light(blender):
    bpy = blender
    from caustic_cones.blender.measure.floor_render import render_to_array, setup_floor_scene
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=1)
    data = bpy.data.lights.new("plain", "POINT")
    data.energy, data.shadow_soft_size = 4 * math.pi, 0.0      # I = P / (4 pi) = 1 W/sr
    obj = bpy.data.objects.new("plain", data)
    obj.location = (0, 0, HEIGHT)
    scene.collection.objects.link(obj)
    pixels, _ = render_to_array(scene)
    centres = (np.arange(RES) + 0.5) / RES * EXTENT - EXTENT / 2
    radius = np.hypot(centres[None, :], centres[:, None])
    expected = HEIGHT / (radius ** 2 + HEIGHT ** 2) ** 1.5       # cos^3 / h^2 = h / d^3
    assert relative_l2(math.pi * pixels, expected) < 1e-3


def test_tilted_floor_layout_in_cycles():
    from caustic_cones.blender.measure.floor_render import render_floor_map
    profile = analytic.test_profile("test_ring")
    tilt = math.radians(30)
    rendered, _ = render_floor_map(profile, apex_height=HEIGHT, tilt_rad=tilt, extent=EXTENT, res=32,
                                   engine="cycles", samples=2)
    expected = profile_floor_map(profile, HEIGHT, extent=EXTENT, res=32, tilt=tilt)
    assert relative_l2(rendered, expected) < 0.03
    assert rendered[:, :16].sum() > rendered[:, 16:].sum()     # column 0 = -u, nearer the lamp


@pytest.fixture(scope="module")
def both_engines():
    """{profile: (cycles map, eevee map, expected)}: one scene per profile, engine switched in between."""
    bpy = pytest.importorskip("bpy")
    import caustic_cones
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import configure_render, render_to_array, setup_floor_scene
    results = {}
    bpy.ops.wm.read_factory_settings(use_empty=True)
    caustic_cones.register()
    try:
        for name in PROFILES:
            bpy.ops.wm.read_factory_settings(use_empty=True)
            scene = bpy.context.scene
            profile = analytic.test_profile(name)
            setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=2)
            lights.add_caustic_cone(scene, name, power=1.0, location=(0, 0, HEIGHT))
            cycles_pixels, _ = render_to_array(scene)
            configure_render(scene, res=RES, engine="eevee", samples=4)
            eevee_pixels, _ = render_to_array(scene)
            results[name] = (math.pi * cycles_pixels, math.pi * eevee_pixels,
                             profile_floor_map(profile, HEIGHT, extent=EXTENT, res=RES))
    finally:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        caustic_cones.unregister()
    return results


@pytest.mark.parametrize("name", PROFILES)
def test_cycles_matches_the_profile(both_engines, name):
    cycles_map, _, expected = both_engines[name]
    assert relative_l2(cycles_map, expected) < 0.03


@pytest.mark.parametrize("name", PROFILES)
def test_eevee_matches_the_profile(both_engines, name):
    _, eevee_map, expected = both_engines[name]
    assert relative_l2(eevee_map, expected) < 0.05
