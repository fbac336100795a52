"""Prediction: displacement interpolation moves a caustic; the extrapolation flag."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.lamp_profiles import predict


def _ring(peak_deg, fill, width_deg=2.0, flux=0.6):
    theta = np.linspace(0, math.pi, 1441)
    shape = np.exp(-0.5 * ((np.degrees(theta) - peak_deg) / width_deg) ** 2)
    profile = CausticConeProfile(theta=theta, intensity=shape, fixture="round", fill=fill,
                                 provenance={"kind": "fitted", "heights_m": [0.0001, 0.381]})
    return profile.scaled(flux / profile.total_flux())


def _peaks(profile):
    theta = np.linspace(0, math.radians(90), 3601)
    density = profile.evaluate(theta) * np.sin(theta)
    inner = (density[1:-1] > density[:-2]) & (density[1:-1] >= density[2:]) & (density[1:-1] > 0.05 * density.max())
    return np.degrees(theta[1:-1][inner])


def test_displacement_interpolation_moves_the_ring_and_linear_blend_makes_two():
    a, b = _ring(20.0, 0.0), _ring(40.0, 0.9)
    moved = predict.displacement_interpolate(a, b, 0.5, fixture="round", fill=0.45)
    assert_allclose(_peaks(moved), [30.0], atol=0.5)
    assert_allclose(moved.total_flux(), 0.6, rtol=2e-3)
    blended = predict.linear_blend(a, b, 0.5, fixture="round", fill=0.45)
    assert len(_peaks(blended)) == 2


def test_profile_set_interpolates_between_captured_fills_and_flags_extrapolation():
    profiles = predict.ProfileSet([_ring(20.0, 0.0), _ring(30.0, 0.5), _ring(40.0, 0.9)])
    mid, outside = profiles.profile("round", 0.25, "displacement")
    assert not outside
    assert_allclose(_peaks(mid), [25.0], atol=0.5)
    captured, outside = profiles.profile("round", 0.5)
    assert captured.fill == 0.5 and not outside
    _, outside = profiles.profile("round", 1.0, "displacement")
    assert outside


def test_a_fill_blender_kept_as_float32_is_the_captured_one():
    # a lamp's fill property is a 32-bit float: 0.9 comes back as 0.89999998, still the fill photographed
    profiles = predict.ProfileSet([_ring(20.0, 0.0), _ring(30.0, 0.5), _ring(40.0, 0.9)])
    fill = float(np.float32(0.9))
    assert fill != 0.9
    captured, outside = profiles.profile("round", fill)
    assert captured is profiles.profiles["round"][0.9] and not outside
    # a fill a thousandth away is not: it is interpolated
    near, _ = profiles.profile("round", 0.899, "displacement")
    assert near.provenance["kind"] == "interpolated"


def test_unknown_fixture_is_an_input_error():
    profiles = predict.ProfileSet([_ring(20.0, 0.0)])
    with pytest.raises(ValueError, match="no fitted profile for fixture 'cone'"):
        profiles.profile("cone", 0.5)


def test_guided_interpolation_follows_the_ray_model_shift(monkeypatch):
    # with a guide that moves every quantile by +5 degrees from either captured fill, the result moves too
    a, b = _ring(20.0, 0.0), _ring(40.0, 0.9)
    u = np.linspace(0.0, 1.0, predict.QUANTILES)
    qa, _ = predict.quantile_function(a, u)
    qb, _ = predict.quantile_function(b, u)
    shift = math.radians(5.0)
    guide = (((1 - 0.5) * qa + 0.5 * qb + shift, 0.5), (qa, 0.5), (qb, 0.5))
    guided = predict.displacement_interpolate(a, b, 0.5, guide=guide, fixture="round", fill=0.45)
    plain = predict.displacement_interpolate(a, b, 0.5, fixture="round", fill=0.45)
    assert_allclose(_peaks(plain), [30.0], atol=0.5)
    assert_allclose(_peaks(guided), [35.0], atol=0.7)


def test_physical_interpolation_moves_the_apexes_by_the_neighbours_blended_warp(monkeypatch):
    # two photo fits whose photographs moved the optics 4 mm up (spread 1.2) and not at all (spread 1, no warp
    # recorded: a physical fit): a quarter of the way from the first, the ray optics at that fill get
    # shift 3 mm and spread 1.15, I(theta) the ray optics' times the blended correction
    from caustic_cones.lamp_profiles import raytrace

    knots = np.radians(np.arange(0.0, 90.5, 1.0))
    theta = np.linspace(0.0, math.pi, 721)
    prior = raytrace.Prior(theta, 0.1 + 0.05 * np.cos(theta) ** 2, knots,
                           -np.tile([0.01, 0.02, 0.04], (knots.size, 1)) * np.sin(knots)[:, None],
                           np.tile([0.001, 0.003], (knots.size, 1)), 1000, 0.0)
    correction = {"theta_deg": [0.0, 40.0, 80.0]}

    def fitted(fill, factor, warp):
        profile = _ring(30.0, fill)
        profile.provenance["ray_optics"] = {"correction": {**correction, "factor": [factor] * 3}}
        if warp is not None:
            profile.provenance["ray_optics"]["warp"] = {"shift_m": warp[0], "spread": warp[1], "source_radius_m": 0.0}
        return profile

    profiles = predict.ProfileSet([fitted(0.0, 2.0, (0.004, 1.2)), fitted(0.8, 1.0, None)])
    monkeypatch.setattr(profiles, "ray_prior", lambda fixture, fill: prior)
    middle, _ = profiles.profile("round", 0.2)
    moved = prior.warped(0.003, 1.15)
    k = 45                                           # tan(45 deg) = 1: the shift adds to every offset as it is
    mean = prior.offsets[k].mean()
    assert_allclose(moved.offsets[k], mean + 1.15 * (prior.offsets[k] - mean) + 0.003, rtol=1e-12)
    assert_allclose(middle.provenance["apex_depth"]["offset_m"], moved.offsets, rtol=1e-12)
    assert_allclose(middle.provenance["apex_depth"]["skew_m"], 1.15 * prior.skew, rtol=1e-12)
    inside = theta <= math.radians(80.0)
    assert_allclose(middle.intensity[inside], 1.75 * prior.intensity[inside], rtol=1e-12)
    assert middle.provenance["ray_optics"]["warp"]["shift_m"] == pytest.approx(0.003)
    # without a warp on either side the ray optics' own apexes stand
    plain = predict.ProfileSet([fitted(0.0, 1.0, None), fitted(0.8, 1.0, None)])
    monkeypatch.setattr(plain, "ray_prior", lambda fixture, fill: prior)
    unmoved, _ = plain.profile("round", 0.2)
    assert_allclose(unmoved.provenance["apex_depth"]["offset_m"], prior.offsets, rtol=1e-12)
