"""The viewport overlay's geometry (cone and floor ring), its switch, and that it stays out of renders."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.profile import CausticConeProfile


def _ring_profile(degrees):
    # a narrow triangle at ``degrees`` on a faint floor
    theta = np.radians([0, degrees - 0.5, degrees, degrees + 0.5, 180])
    return CausticConeProfile(theta=theta, intensity=[0.01, 0.01, 1.0, 0.01, 0.0])


def test_ring_angle_of_a_ring_and_of_a_downlight(addon):
    from caustic_cones.blender.light import overlay
    assert math.degrees(overlay.ring_angle(_ring_profile(30.0))) == pytest.approx(30.0, abs=0.06)
    # I = cos(theta) (0 above the horizon): floor irradiance ~ cos^4, half at acos(0.5 ** 0.25) = 32.765 deg
    downlight = CausticConeProfile.from_function(lambda t: np.maximum(np.cos(t), 0.0))
    assert math.degrees(overlay.ring_angle(downlight)) == pytest.approx(32.765, abs=0.06)


def test_cone_geometry_on_the_floor_plane(addon):
    bpy = addon
    from mathutils import Euler, Matrix, Vector
    from caustic_cones.blender.light import overlay
    theta = math.radians(30.0)
    ring, cone = overlay.cone_geometry(Matrix.Translation((1.0, 2.0, 2.0)), theta, height=0.381)
    assert ring.shape == (overlay.RING_SEGMENTS, 3) and cone.shape == (2 * overlay.CONE_LINES, 3)
    assert_allclose(ring[:, 2], 0.0, atol=1e-12)
    assert_allclose(np.hypot(ring[:, 0] - 1.0, ring[:, 1] - 2.0), 2.0 * math.tan(theta), rtol=1e-12)
    assert_allclose(cone[0::2], np.tile([1.0, 2.0, 2.0], (overlay.CONE_LINES, 1)))
    # a tilted lamp: an ellipse on z = 0, every point at theta from the lamp's axis
    tilted = Matrix.Translation((0.0, 0.0, 3.0)) @ Euler((0.3, 0.0, 0.0)).to_matrix().to_4x4()
    ring, _ = overlay.cone_geometry(tilted, theta, height=0.381)
    axis = np.array(tilted.to_3x3() @ Vector((0.0, 0.0, -1.0)))
    rays = ring - np.array([0.0, 0.0, 3.0])
    assert_allclose(ring[:, 2], 0.0, atol=1e-12)
    assert_allclose(rays @ axis / np.linalg.norm(rays, axis=1), math.cos(theta), rtol=1e-6)   # float32 matrix
    # a lamp turned up (or below the floor): the plane square to its axis, Height away
    up = Matrix.Translation((0.0, 0.0, 1.0)) @ Euler((math.pi, 0.0, 0.0)).to_matrix().to_4x4()
    ring, _ = overlay.cone_geometry(up, theta, height=0.5)
    assert_allclose(ring[:, 2], 1.5, atol=1e-12)


def test_switch_is_off_by_default_and_adds_one_handler(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, overlay
    settings = bpy.context.window_manager.caustic_cones
    assert not settings.show_cones and not overlay.is_shown()
    settings.show_cones = True
    assert overlay.is_shown()
    settings.show_cones = False
    assert not overlay.is_shown()
    settings.show_cones = True
    overlay._draw()                    # no 3D View here (a render, a script): it draws nothing and says nothing
    a = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=1.0, location=(0, 0, 2), name="A")
    b = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=1.0, location=(1, 0, 2), name="B")
    b.hide_set(True)
    bpy.context.view_layer.update()
    points = overlay.lines_for(bpy.context)
    assert points.shape == (2 * overlay.RING_SEGMENTS + 2 * overlay.CONE_LINES, 3)   # A only: B is hidden
    settings.show_cones = False


def test_unregister_removes_the_handler(blender):
    import caustic_cones
    from caustic_cones.blender.light import overlay
    caustic_cones.register()
    blender.context.window_manager.caustic_cones.show_cones = True
    caustic_cones.unregister()
    assert not overlay.is_shown()
