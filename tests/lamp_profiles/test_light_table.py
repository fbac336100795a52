"""The near-surfaces table I(theta, d): a single apex at the light is its far field in every row, a single apex
below it is the analytic point source on every level floor, the fitted crossing cone's level floors are the
level-floor model's at several heights, and the far field holds past the last row."""
import math

import numpy as np
import pytest

from caustic_cones.core.errors import InputError
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.lamp_profiles import light_table, predict

THETA = np.linspace(0.0, math.pi, 181)
INTENSITY = 0.1 * (1.0 + 0.8 * np.cos(3 * THETA)) * (THETA < math.radians(100)) + 0.01


def _profile(depth_m, source_radius=0.0):
    return CausticConeProfile(theta=THETA, intensity=INTENSITY, apex_offset=0.0, source_radius=source_radius,
                              provenance={"kind": "test", "apex_depth": {"theta_deg": [0.0, 90.0],
                                                                         "depth_m": [depth_m, depth_m]}})


@pytest.fixture(scope="module")
def below():
    """Every ray from one apex 5 cm below the light."""
    return light_table.near_table(_profile(0.05), 0.0)


def test_a_single_apex_at_the_light_is_its_far_field_in_every_row():
    """Every row the same (nothing depends on the distance) and the far field I(theta) to the level-floor
    model's own binning (``light_profile`` at source radius 0: 40000 angle samples into bins of h x 0.05 degrees,
    a few per cent of aliasing; the fitted profiles' source blur smooths it)."""
    table = light_table.near_table(_profile(0.0), 0.0, rows=12)
    _, relative, peak = light_table.table(_profile(0.0))
    far = relative * peak
    rows = table.relative * table.peak
    np.testing.assert_allclose(rows[:-1], np.tile(rows[0], (11, 1)), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(rows[-1], far, rtol=1e-12)
    beyond = table.theta > math.radians(81)      # past 80 degrees (and its cell) light_profile's rows are the fit
    np.testing.assert_allclose(rows[0][beyond], far[beyond], rtol=1e-9)
    # the binning aliases most at grazing floor angles (1.9 % rel-L2 to 70 degrees, 6 % to 80 measured)
    downward = table.theta < math.radians(70)
    assert np.linalg.norm(rows[0][downward] - far[downward]) / np.linalg.norm(far[downward]) < 0.025
    assert np.median(np.abs(rows[0][downward] / far[downward] - 1)) < 0.02


def test_a_profile_without_an_apex_depth_has_its_far_field_everywhere():
    profile = CausticConeProfile(theta=THETA, intensity=INTENSITY, apex_offset=0.02)
    table = light_table.near_table(profile, 0.02, rows=5)
    _, relative, peak = light_table.table(profile)
    np.testing.assert_allclose(table.relative * table.peak, np.tile(relative * peak, (5, 1)), rtol=1e-12)


@pytest.mark.parametrize("height", [0.12, 0.3, 1.5])
def test_every_level_floor_is_the_analytic_apex_below(below, height):
    """A point X on the floor h below the light is lit by the apex a below it: E = I(t') cos^3 t' / (h - a)^2 with
    tan t' = r / (h - a), derived by hand; the table reads the same through I(theta, d) cos(theta) / d^2."""
    a = 0.05
    radius = np.linspace(0.0, height * math.tan(math.radians(60)), 200)
    t_true = np.arctan2(radius, height - a)
    expected = np.interp(t_true, THETA, INTENSITY) * np.cos(t_true) ** 3 / (height - a) ** 2
    points = np.c_[radius, np.zeros_like(radius), np.full_like(radius, -height)]
    got = below.irradiance_at((0.0, 0.0, 0.0), points, (0.0, 0.0, 1.0))
    error = np.linalg.norm(got - expected) / np.linalg.norm(expected)
    assert error < 0.02
    # the far-field light alone is far off there (why the table exists)
    t_light = np.arctan2(radius, height)
    far = np.interp(t_light, THETA, INTENSITY) * np.cos(t_light) ** 3 / height ** 2
    assert np.linalg.norm(far - expected) / np.linalg.norm(expected) > 2 * error


def test_past_the_last_row_and_upward_it_is_the_far_field(below):
    _, relative, peak = light_table.table(_profile(0.05))
    theta = np.linspace(0.0, math.pi, 257)
    for distance in (8.0, 20.0, 1e4):
        np.testing.assert_allclose(below.evaluate(theta, distance), relative * peak, rtol=1e-12)
    up = theta > math.pi / 2
    np.testing.assert_allclose(below.evaluate(theta[up], 0.2), (relative * peak)[up], rtol=1e-12)


def test_the_lookup_reads_each_texel_at_its_centre(below):
    """u = (i + 1/2) / W at theta_i and v = (j + 1/2) / rows at d_j: the nodes come back exactly."""
    theta, distance = below.theta, below.distance
    values = below.evaluate(theta[None, :], distance[:, None])
    np.testing.assert_allclose(values, below.relative * below.peak, rtol=1e-9, atol=1e-12)
    su, ou = below.u_affine()
    sv, ov = below.v_affine()
    np.testing.assert_allclose(su * theta + ou, (np.arange(257) + 0.5) / 257, atol=1e-12)
    np.testing.assert_allclose(sv * np.log(distance) + ov, (np.arange(below.rows) + 0.5) / below.rows, atol=1e-12)


def test_to_dict_round_trip_and_missing_keys(below):
    again = light_table.NearTable.from_dict(below.to_dict())
    np.testing.assert_allclose(again.relative, below.relative)
    assert again.peak == pytest.approx(below.peak)
    with pytest.raises(ValueError, match="peak_w_per_sr"):
        light_table.NearTable.from_dict({"relative": [[1.0, 1.0]], "distance_min_m": 0.03, "distance_max_m": 8.0})


def test_bad_arguments_name_themselves():
    with pytest.raises(InputError, match="rows"):
        light_table.near_table(_profile(0.0), 0.0, rows=1)
    with pytest.raises(InputError, match="distances"):
        light_table.near_table(_profile(0.0), 0.0, distance_min=1.0, distance_max=0.5)


@pytest.mark.slow
def test_fitted_level_floors_are_the_level_floor_model_at_three_heights():
    """At any height (not only the mounting one) the table's level floor is ``light_profile``'s at that height,
    the level-floor crossing-cone model, to interpolation (0.7 %, 0.3 %, 0.07 % measured at these heights; a flame
    12-17 cm above the floor, the vessel almost on it, is 2-6 %: module docstring)."""
    profiles = predict.ProfileSet.load()
    fitted, _ = profiles.profile("round", 0.9)
    table = light_table.near_table(fitted, 0.0)
    for flame_z in (0.22, 0.42, 2.3):
        _, relative, peak = light_table.table(predict.light_profile(fitted, flame_z))
        down = table.theta < math.radians(75)
        theta = table.theta[down]
        got = table.evaluate(theta, flame_z / np.cos(theta))
        expected = (relative * peak)[down]
        np.testing.assert_allclose(got, expected, rtol=0.05, atol=0.03 * expected.max())
        assert np.linalg.norm(got - expected) / np.linalg.norm(expected) < 0.015


def _windowed_rows(reach, rows=40):
    """A table whose rows are far + w(d / reach) C(theta) exactly (C downward only), and its far row and C."""
    theta = np.linspace(0.0, math.pi, light_table.TABLE_NODES)
    far = 0.2 + 0.1 * np.cos(theta) ** 2
    term = 0.05 * np.sin(4 * theta) * (theta < math.pi / 2)
    layout = light_table.NearTable(np.zeros((rows, theta.size)), 1.0)
    window = np.clip(1.0 - (layout.distance / reach) ** 4, 0.0, 1.0) ** 2
    values = far[None, :] + window[:, None] * term[None, :]
    return light_table.NearTable(values / values.max(), float(values.max())), far, term


def test_a_windowed_table_gives_back_rows_made_of_its_windows():
    near, far, term = _windowed_rows(0.3)
    windowed, terms = light_table.windowed_table(near, [0.3])
    np.testing.assert_allclose(terms[0], term, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(windowed.relative * windowed.peak, near.relative * near.peak, rtol=1e-9, atol=1e-12)
    # a second, needless window gets nothing
    _, terms = light_table.windowed_table(near, [0.3, 1.5])
    np.testing.assert_allclose(terms[1], 0.0, atol=1e-9)


def test_a_windowed_table_is_the_far_field_past_its_reach_and_upward(below):
    windowed, _ = light_table.windowed_table(below, light_table.window_reaches(3))
    values, near_values = windowed.relative * windowed.peak, below.relative * below.peak
    beyond = below.distance >= light_table.window_reaches(3)[-1]
    np.testing.assert_allclose(values[beyond], np.tile(near_values[-1], (beyond.sum(), 1)), rtol=1e-12)
    upward = below.theta >= math.pi / 2
    np.testing.assert_allclose(values[:, upward], near_values[:, upward], rtol=1e-12)
    # more windows follow the distance better: the error over the rows the fit sees falls
    errors = []
    for count in (1, 3, 8):
        fitted = light_table.windowed_table(below, light_table.window_reaches(count))[0]
        seen = below.distance >= 0.05
        errors.append(np.linalg.norm((fitted.relative * fitted.peak - near_values)[seen]))
    assert errors[0] > errors[1] > errors[2]


def test_window_reaches_are_log_midpoints_and_bad_windows_name_themselves(below):
    np.testing.assert_allclose(light_table.window_reaches(1), [math.sqrt(0.08 * 4.0)], rtol=1e-12)
    np.testing.assert_allclose(light_table.window_reaches(2, 0.1, 10.0), [10 ** -0.5, 10 ** 0.5], rtol=1e-12)
    with pytest.raises(InputError, match="count"):
        light_table.window_reaches(0)
    with pytest.raises(InputError, match="reaches"):
        light_table.windowed_table(below, [0.2, -1.0])
    with pytest.raises(InputError, match="reaches"):
        light_table.windowed_table(below, [])
    with pytest.raises(InputError, match="cannot fit"):
        light_table.windowed_table(below, light_table.window_reaches(4), distance_min=7.9)
