"""The crossing cone on any plane against numbers derived another way.

- level floor: the splatted plane map equals the radial flux-binning model (``cone_model.predict_radial``
  through ``evaluate.model_maps.crossing_map``) of the same fitted crossing cone;
- a single apex on a tilted plane: E = I(theta) cos(incidence) / d^2 (``core.planes``);
- flux: the six faces of a box around the lamp receive the profile's whole flux;
- the fast splat (windows, apex table, culling, mirror images) is the direct computation.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core import planes
from caustic_cones.core.errors import InputError
from caustic_cones.core.planes import Plane
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate.model_maps import crossing_map
from caustic_cones.lamp_profiles.near_field import splat
from caustic_cones.lamp_profiles.near_field.coaxial import TRAINING_KEPT


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _smooth(**fields):
    return CausticConeProfile.from_function(lambda t: 0.08 + 0.05 * np.cos(2 * t) + 0.02 * np.sin(5 * t), **fields)


@pytest.mark.parametrize("flame_z, extent", [(0.2, 0.6), (0.45, 1.2)])
def test_level_floor_equals_the_radial_crossing_model(crossing, flame_z, extent):
    splatted = splat.plane_map(crossing, flame_z, Plane.tilted(0.0), extent, 48, 4)
    radial = crossing_map(crossing, flame_z, extent, 48, 8)
    assert _rel(splatted, radial) < 0.02
    assert_allclose(splatted.sum(), radial.sum(), rtol=0.01)


@pytest.mark.parametrize("apex_offset, tolerance", [(0.0, 2e-3), (0.03, 0.01), (-0.02, 0.01)])
@pytest.mark.parametrize("tilt_deg", [30.0, 60.0])
def test_single_apex_on_a_tilted_plane_is_the_point_formula(apex_offset, tolerance, tilt_deg):
    profile = _smooth(apex_offset=apex_offset)
    flame_z, tilt = 0.3, math.radians(tilt_deg)
    splatted = splat.plane_map(profile, flame_z, Plane.tilted(tilt), 0.8, 32, 4)
    analytic = planes.profile_floor_map(profile, flame_z - apex_offset, 0.8, 32, tilt, supersample=8)
    assert _rel(splatted, analytic) < tolerance


def test_a_box_around_the_lamp_receives_the_whole_flux(crossing):
    side = 1.0
    faces = [Plane.tilted(0.0, (0, 0, -side / 2)), Plane.tilted(math.pi, (0, 0, side / 2)),
             Plane.tilted(math.pi / 2, (-side / 2, 0, 0)),
             Plane.tilted(-math.pi / 2, (side / 2, 0, 0)),
             Plane((0, -side / 2, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0)),
             Plane((0, side / 2, 0), (0, -1, 0), (1, 0, 0), (0, 0, 1))]
    res = 48
    flux = sum(splat.plane_map(crossing, 0.0, face, side, res).sum() * (side / res) ** 2 for face in faces)
    assert_allclose(flux, crossing.total_flux(), rtol=0.005)


def test_points_are_the_mean_over_their_patch():
    profile = _smooth()
    points = np.array([[0.1, 0.05, 0.0], [-0.2, 0.0, 0.0], [0.0, 0.1, 0.05]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    values = splat.irradiance_at(profile, 0.3, points, normals, patch=0.004)
    expected = [planes.irradiance_at(profile, (0, 0, 0.3), p, n) for p, n in zip(points, normals)]
    assert_allclose(values, expected, rtol=2e-3)


def test_the_tilted_floor_map_of_floor_map_is_the_splat(crossing):
    from caustic_cones.evaluate.model_maps import near_field_map

    tilt = math.radians(30.0)
    direct = splat.plane_map(crossing, 0.3, Plane.tilted(tilt), 0.6, 16, 2)
    assert_allclose(near_field_map(crossing, 0.3 - crossing.apex_offset, 0.6, 16, tilt, 2, flame_z=0.3), direct)


@pytest.mark.parametrize("call, fragment", [
    (lambda p: splat.plane_map(p, 0.3, Plane.tilted(0.0), 1.0, 0), "res"),
    (lambda p: splat.plane_map(p, 0.3, Plane.tilted(0.0), float("nan"), 8), "extent"),
    (lambda p: splat.plane_map(p, float("nan"), Plane.tilted(0.0), 1.0, 8), "flame_z"),
    (lambda p: splat.irradiance_at(p, 0.3, [[0, 0, 0]], [[0, 0, 3]]), "unit"),
])
def test_bad_input_is_one_line_naming_it(call, fragment):
    with pytest.raises(InputError, match=fragment) as error:
        call(_smooth())
    assert "\n" not in str(error.value)


def _direct_plane_map(profile, flame_z, plane, extent, res, supersample, kept):
    """``plane_map`` computed directly, as the module docstring states it: the whole grid of cells (map and margin),
    each cell's direction from the flame, its apexes from the profile's apex function (every DITHER-th from
    2 (i % 2) + j % 2 on, skew sign (-1)^(i + j)), each ray's line A + t d intersected with the plane in 3-D, its
    flux (the sin-weighted mean of I over the cell's span, by np.interp of the cumulative) deposited with the
    quadratic B-spline on the whole grid, the dense Gaussian blur, then the map cut out and averaged. No windows,
    apex table, direction culling or mirror images."""
    from caustic_cones.lamp_profiles.predict import cdf

    apexes = splat._apexes(profile)
    fine = res * supersample
    step = extent / fine
    sigma = profile.source_radius / 2
    margin = splat.MARGIN_FACTOR * splat._displacement_bound(profile, apexes, kept) + 3 * sigma
    pad = int(math.ceil(margin / step)) + 1
    cells, side = fine + 2 * pad, extent + 2 * pad * step
    flame = np.array([0.0, 0.0, flame_z])
    normal, u, v, origin = (np.array(getattr(plane, k)) for k in ("normal", "u", "v", "origin"))
    to_point = plane.grid(side, cells) - flame
    distance = np.linalg.norm(to_point, axis=-1)
    polar = np.arccos(np.clip(-to_point[..., 2] / distance, -1.0, 1.0))
    rate_rows, rate_columns = np.gradient(polar)
    half = (0.5 * (np.abs(rate_rows) + np.abs(rate_columns))).ravel()
    rows, columns = (x.ravel() for x in np.indices((cells, cells)))
    direction = (to_point / distance[..., None]).reshape(-1, 3)
    distance = distance.ravel()
    facing = -(direction @ normal)
    keep = facing > 1e-9
    rows, columns, direction, distance, facing, half = (x[keep] for x in (rows, columns, direction, distance, facing,
                                                                          half))
    theta = np.arccos(np.clip(-direction[:, 2], -1.0, 1.0))
    a, b = apexes(theta)
    dither = splat.DITHER if a.shape[1] % splat.DITHER == 0 else 1
    share = (2 * (rows % 2) + columns % 2) % dither
    picks = share[:, None] + dither * np.arange(a.shape[1] // dither)[None, :]
    a, b = np.take_along_axis(a, picks, 1), np.take_along_axis(b, picks, 1)
    table = np.arange(0.0, math.pi + splat.CUMULATIVE_STEP / 2, splat.CUMULATIVE_STEP)
    table[-1] = math.pi
    fraction, total = cdf(profile, table)
    cumulative = fraction * total / (2 * math.pi)
    low, high = np.maximum(theta - half, 0.0), np.minimum(theta + half, math.pi)
    mean = (np.interp(high, table, cumulative) - np.interp(low, table, cumulative)) / (np.cos(low) - np.cos(high))
    weight = mean * step ** 2 * facing / distance ** 2 / a.shape[1]
    horizontal = np.hypot(direction[:, 0], direction[:, 1])
    skew_side = np.stack([-direction[:, 1], direction[:, 0], np.zeros_like(horizontal)], axis=1) / horizontal[:, None]
    sign = ((rows + columns) % 2) * 2.0 - 1.0
    apex = flame - a[..., None] * np.array([0.0, 0.0, 1.0]) + (b * sign[:, None])[..., None] * skew_side[:, None, :]
    t = ((origin - apex) @ normal) / (direction @ normal)[:, None]
    landing = apex + t[..., None] * direction[:, None, :] - origin
    column = ((landing @ u + side / 2) / step - 0.5).ravel()
    row = ((side / 2 - landing @ v) / step - 0.5).ravel()
    weight = np.broadcast_to(weight[:, None], a.shape).ravel()
    flux = np.zeros(cells * cells)
    r0, c0 = np.rint(row), np.rint(column)
    dr, dc = row - r0, column - c0
    spline = lambda d: (0.5 * (0.5 - d) ** 2, 0.75 - d ** 2, 0.5 * (0.5 + d) ** 2)
    for i, weight_row in zip((-1, 0, 1), spline(dr)):
        for j, weight_column in zip((-1, 0, 1), spline(dc)):
            rr, cc = (r0 + i).astype(np.int64), (c0 + j).astype(np.int64)
            on = (rr >= 0) & (rr < cells) & (cc >= 0) & (cc < cells)
            flux += np.bincount(rr[on] * cells + cc[on], (weight * weight_row * weight_column)[on], cells * cells)
    image = flux.reshape(cells, cells) / step ** 2
    if sigma / step >= 0.3:
        index = np.arange(cells)
        reach = np.arange(-int(math.ceil(8 * sigma / step)) - 1, int(math.ceil(8 * sigma / step)) + 2)
        gauss = np.exp(-0.5 * ((index[:, None] - index[None, :]) / (sigma / step)) ** 2)
        gauss /= np.exp(-0.5 * (reach / (sigma / step)) ** 2).sum()
        image = gauss @ image @ gauss.T
    image = image[pad:pad + fine, pad:pad + fine]
    return image.reshape(res, supersample, res, supersample).mean(axis=(1, 3))


def _oblique_plane():
    """A plane 0.25 m below the flame, tilted about both axes and off the axis: its own mirror image in no plane
    through the lamp axis."""
    normal = np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0])
    u = np.cross([0.0, 1.0, 0.0], normal)
    u /= np.linalg.norm(u)
    return Plane((0.02, 0.05, -0.25), normal, u, np.cross(normal, u))


@pytest.mark.parametrize("plane", [Plane.tilted(math.radians(30.0), (0.0, 0.0, -0.3)),
                                   Plane.tilted(-math.pi / 2, (0.12, 0.0, -0.2)), _oblique_plane()],
                         ids=["tilted 30", "wall", "oblique"])
def test_the_fast_splat_is_the_direct_computation(crossing, plane):
    """The windows, apex table, direction culling and mirror images of plane_map change nothing but rounding: the
    float64 rounding of the order of the sums, and the float32 rounding of the apexes and landings (RAY_DTYPE:
    6e-8 relative, a landing moved by ~1e-5 cell, the map by ~3e-7 here; 3e-6 leaves a margin and still fails on
    any slip of a cell, an apex or a weight, which moves the map by percent)."""
    fast = splat.plane_map(crossing, 0.0, plane, 0.24, 24, 2, kept=TRAINING_KEPT)
    direct = _direct_plane_map(crossing, 0.0, plane, 0.24, 24, 2, TRAINING_KEPT)
    assert crossing.source_radius / 2 / (0.24 / 48) >= 0.3         # (the blur is part of it)
    assert_allclose(fast, direct, rtol=3e-6, atol=1e-12 * direct.max())


def test_the_apex_table_is_the_apex_function(crossing):
    """Fitted cones (offset form with skew), a single apex and depths linear between knots that are not nodes.
    (At a jump itself, the fits' depth 0 past their last knot at exactly 90 degrees, the table takes the value past
    it: a direction within 1e-9 rad of it is not tested.)"""
    from caustic_cones.lamp_profiles.cone_model import depth_function

    rng = np.random.default_rng(7)
    theta = np.r_[rng.uniform(0.0, math.pi, 20000), np.radians([0.0, 45.0, 89.99, 90.01, 179.99])]
    single = splat._apexes(_smooth(apex_offset=0.03))
    knots = np.radians([0.0, 12.3, 40.1, 77.7, 95.0])
    depths = np.array([[0.01, 0.02], [0.03, 0.0], [-0.02, 0.05], [0.0, 0.01], [0.02, 0.02]])
    linear = (lambda depth: (lambda t: (depth(t), np.zeros(np.shape(t) + (2,)))))(depth_function(knots, depths))
    for apexes in (splat._apexes(crossing), single, linear):
        a, b = apexes(theta)
        dither = 4 if a.shape[1] % 4 == 0 else 1
        table = splat._ApexTable(apexes, dither)
        reach_a, reach_b = table.reach(theta)
        for share in range(dither):
            table_a, table_b = table.at(theta, share)
            # the table is float32 (splat.RAY_DTYPE): 6e-8 rounding of each of its terms, 0.1 um of apex
            assert_allclose(table_a, a[:, share::dither], rtol=3e-7, atol=1e-7)
            assert_allclose(table_b, b[:, share::dither], rtol=3e-7, atol=1e-7)
        assert (np.abs(a).max(axis=1) <= reach_a * (1 + 1e-9) + 1e-12).all()
        assert (np.abs(b).max(axis=1) <= reach_b * (1 + 1e-9) + 1e-12).all()
