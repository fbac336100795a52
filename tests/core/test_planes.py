import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.core.planes import (Plane, profile_floor_map, floor_points, irradiance_at, level_floor_irradiance,
                                       perpendicular_frame)
from caustic_cones.core.profile import CausticConeProfile

ISOTROPIC = CausticConeProfile(theta=[0, math.pi], intensity=[1 / (4 * math.pi)] * 2)


def test_level_floor_is_cos_cubed_over_h_squared():
    h = 0.4
    radius = np.array([0.0, 0.1, 0.4, 1.0])
    expected = (1 / (4 * math.pi)) * h / (radius ** 2 + h ** 2) ** 1.5
    assert_allclose(level_floor_irradiance(ISOTROPIC, radius, h), expected, rtol=1e-12)
    points = np.stack([radius, np.zeros_like(radius), np.zeros_like(radius)], axis=-1)
    assert_allclose(irradiance_at(ISOTROPIC, [0, 0, h], points, [0, 0, 1]), expected, rtol=1e-12)


def test_half_the_isotropic_flux_reaches_an_infinite_floor():
    # The floor subtends a hemisphere: flux = 1/2; a 200 m square at h = 0.5 m misses 1/2 * h/R ~ 0.25 %.
    extent, res = 200.0, 800
    total = profile_floor_map(ISOTROPIC, 0.5, extent=extent, res=res, supersample=3).sum() * (extent / res) ** 2
    assert_allclose(total, 0.5 * (1 - 0.5 / (extent / 2 * math.sqrt(4 / math.pi))), rtol=3e-3)


def test_map_layout_row0_is_plus_y_column0_is_minus_x():
    points = floor_points(1.0, 4)[..., 0, :]
    assert_allclose(points[0, 0], [-0.375, 0.375, 0.0])
    assert_allclose(points[-1, -1], [0.375, -0.375, 0.0])
    # A light off-axis at +x, +y lands in the top-right of the map.
    lamp = irradiance_at(ISOTROPIC, [0.3, 0.3, 0.2], points, [0, 0, 1])
    assert np.unravel_index(np.argmax(lamp), lamp.shape) == (0, 3)


def test_tilted_floor_matches_direct_geometry():
    tilt = math.radians(50)
    image = profile_floor_map(ISOTROPIC, 0.5, extent=1.0, res=5, tilt=tilt)
    # Pixel (2, 0): u = -0.4 on a floor with u axis (cos t, 0, -sin t) and normal (sin t, 0, cos t).
    point = -0.4 * np.array([math.cos(tilt), 0, -math.sin(tilt)])
    to_apex = np.array([0, 0, 0.5]) - point
    d = np.linalg.norm(to_apex)
    expected = (1 / (4 * math.pi)) * (to_apex @ np.array([math.sin(tilt), 0, math.cos(tilt)])) / d ** 3
    assert_allclose(image[2, 0], expected, rtol=1e-12)
    assert image[:, :2].sum() > image[:, 3:].sum()


def test_points_behind_the_light_or_on_it_are_finite_and_zero():
    values = irradiance_at(ISOTROPIC, [0, 0, 0], np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 1]]), [0, 0, 1])
    assert np.isfinite(values).all()
    assert_allclose(values, 0.0)


@pytest.mark.parametrize("call, fragment", [
    (lambda: Plane((0, 0, 0), (0, 0, 2), (1, 0, 0), (0, 1, 0)), "normal"),
    (lambda: Plane((0, 0, 0), (0, 0, 1), (1, 0, 0), (1, 0, 0)), "orthogonal"),
    (lambda: Plane((0, 0, float("nan")), (0, 0, 1), (1, 0, 0), (0, 1, 0)), "origin"),
    (lambda: Plane.tilted(float("inf")), "tilt"),
])
def test_a_bad_plane_is_one_line_naming_it(call, fragment):
    with pytest.raises(InputError, match=fragment) as error:
        call()
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, -1), (0.95, 0.3, 0.1), (-0.2, 0.5, -0.84)])
def test_the_perpendicular_frame_is_orthonormal_and_right_handed(axis):
    axis = np.array(axis, dtype=float) / np.linalg.norm(axis)
    u, v = perpendicular_frame(axis)
    assert_allclose([u @ u, v @ v, u @ axis, v @ axis, u @ v], [1, 1, 0, 0, 0], atol=1e-12)
    assert_allclose(np.cross(u, v), axis, atol=1e-12)
