"""Light a polycandelon tray blocks from its cups (bpy-free), against closed-form cases."""
import math

import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.scene.tray_occlusion import blocked_fraction, ring_layout


def test_centred_cup_is_blocked_between_its_hole_and_the_tray_rim():
    dz, hole, tray = 0.05, 0.04, 0.5
    theta = np.radians([5.0, 30.0, 60.0, 80.0, 89.0, 120.0])
    rho = dz * np.tan(theta)
    expected = ((rho > hole) & (rho <= tray) & (np.cos(theta) > 0)).astype(float)
    got = blocked_fraction(theta, (0.0, 0.0), dz, 0.0, tray, [(0.0, 0.0)], hole)
    assert_allclose(got, expected)


def test_off_centre_cup_sees_the_tray_rim_as_a_circle_arc():
    # cup at distance c from the tray centre: the ray ring of radius rho lies on the tray where
    # |c + rho e| <= R, i.e. cos(phi) <= k = (R^2 - c^2 - rho^2) / (2 c rho): fraction 1 - acos(k)/pi
    c, radius, dz, hole = 0.4, 0.5, 0.06, 0.01
    theta = np.radians(np.linspace(20.0, 85.0, 14))
    rho = dz * np.tan(theta)
    expected = 1.0 - np.arccos(np.clip((radius ** 2 - c ** 2 - rho ** 2) / (2 * c * rho), -1, 1)) / math.pi
    got = blocked_fraction(theta, (c, 0.0), dz, 0.0, radius, [(c, 0.0)], hole, azimuths=4096)
    assert_allclose(got, expected, atol=2e-3)


def test_apex_below_the_tray_blocks_only_upward_light():
    theta = np.radians([10.0, 60.0, 120.0, 170.0])
    got = blocked_fraction(theta, (0.0, 0.0), -0.05, 0.0, 0.5, [(0.0, 0.0)], 0.005)
    assert_allclose(got, [0.0, 0.0, 1.0, 1.0])


def test_ring_layout_spaces_cups():
    rings = ring_layout((0.25, 0.45), 0.16)
    assert [len(r) for r in rings] == [int(2 * math.pi * 0.25 / 0.16), int(2 * math.pi * 0.45 / 0.16)]
    for ring in rings:
        xy = np.array(ring)
        gaps = np.hypot(*(xy - np.roll(xy, 1, axis=0)).T)
        assert gaps.min() >= 0.16 - 1e-9
