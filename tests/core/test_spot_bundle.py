"""EEVEE spot bundle fit (bpy-free): Blender's spot falloff, tolerance, fewest lights, files."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.core.spot_bundle import (BundleLight, SpotBundle, fit_spot_bundle, influence_distance,
                                            influence_window, shadowless_lights, spot_attenuation)
from caustic_cones.lamp_profiles import analytic


def test_spot_attenuation_is_blenders_smoothstep_in_cos_theta():
    half, blend = math.radians(30), 0.5
    cos_edge = math.cos(half)
    width = (1 - cos_edge) * blend
    # x = 0.5 -> smoothstep 0.5; x = 0.25 -> 3/16 - 2/64 = 0.15625
    theta = np.arccos([cos_edge + 0.5 * width, cos_edge + 0.25 * width, 1.0, math.cos(math.radians(31))])
    assert_allclose(spot_attenuation(theta, half, blend), [0.5, 0.15625, 1.0, 0.0], atol=1e-12)
    assert_allclose(spot_attenuation(np.radians([29.9, 30.1]), half, 0.0), [1.0, 0.0])
    up = BundleLight("UP", 1.0, half, 0.0)
    assert_allclose(up.attenuation(np.radians([10.0, 160.0, 175.0])), [0.0, 1.0, 1.0])


def test_flat_profile_is_one_point_light():
    bundle = fit_spot_bundle(analytic.test_profile("test_flat"), tolerance=0.001)
    assert [light.kind for light in bundle.lights] == ["POINT"]
    assert bundle.lights[0].intensity == pytest.approx(1 / (4 * math.pi), rel=1e-9)
    assert bundle.lights[0].blender_energy(2.0) == pytest.approx(2.0, rel=1e-9)   # P = 4 pi I


def _independent_error(profile, bundle, lo, hi):
    """Relative L2 of floor/ceiling irradiance with adaptive quadrature (weight |cos|^3 sin)."""
    weight = lambda t: abs(math.cos(t)) ** 3 * math.sin(t)
    points = [math.radians(d) for d in range(1, 180) if lo < math.radians(d) < hi]
    num = quad(lambda t: weight(t) * (bundle.evaluate(t) - profile.evaluate(t)) ** 2, lo, hi, points=points,
               limit=400)[0]
    den = quad(lambda t: weight(t) * profile.evaluate(t) ** 2, lo, hi, points=points, limit=400)[0]
    return math.sqrt(num / den)


@pytest.mark.parametrize("name", ["test_ring", "test_peak20"])
def test_bundle_is_within_tolerance_and_fewest(name):
    profile = analytic.test_profile(name)
    tolerance = 0.02
    bundle = fit_spot_bundle(profile, tolerance=tolerance, max_spots=16)
    assert bundle.error <= tolerance
    assert _independent_error(profile, bundle, 0.0, math.pi / 2) == pytest.approx(bundle.error_down, rel=0.05,
                                                                                abs=1e-4)
    fewer = fit_spot_bundle(profile, tolerance=tolerance, max_spots=len(bundle.lights) - 1)
    assert len(fewer.lights) == len(bundle.lights) - 1 and fewer.error > tolerance
    loose = fit_spot_bundle(profile, tolerance=0.08, max_spots=16)
    assert len(loose.lights) < len(bundle.lights) and loose.error <= 0.08
    for light in bundle.lights:
        assert 0.0 <= light.blend <= 1.0 and math.radians(0.5) <= light.half_angle <= math.pi


def test_upward_light_uses_upward_spots():
    up_only = CausticConeProfile.from_function(
        lambda t: np.where(t > math.radians(120), 0.2, 0.0) + 0.001, samples=721)
    bundle = fit_spot_bundle(up_only, tolerance=0.05, max_spots=12)
    assert bundle.error_up <= 0.05 and any(light.kind == "UP" for light in bundle.lights)
    assert _independent_error(up_only, bundle, math.pi / 2, math.pi) == pytest.approx(bundle.error_up, rel=0.1,
                                                                                   abs=1e-3)


def test_round_trip_and_bad_arguments():
    bundle = fit_spot_bundle(analytic.test_profile("test_ring"), tolerance=0.03)
    again = SpotBundle.from_dict(bundle.to_dict())
    theta = np.linspace(0, math.pi, 50)
    assert_allclose(again.evaluate(theta), bundle.evaluate(theta), rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="tolerance"):
        fit_spot_bundle(analytic.test_profile("test_ring"), tolerance=0.0)
    with pytest.raises(ValueError, match="max_spots"):
        fit_spot_bundle(analytic.test_profile("test_ring"), max_spots=0)
    with pytest.raises(ValueError, match="lights"):
        SpotBundle.from_dict({})
    with pytest.raises(ValueError, match="kind"):
        BundleLight.from_dict({"kind": "AREA", "intensity": 1.0})


def test_influence_distance_bounds_the_eevee_window_loss_by_the_threshold():
    # Brute force: the irradiance EEVEE's window w = clamp(1 - (d/R)^4)^2 removes, I(theta) P (1 - w) / d^2,
    # maximised over a fine grid of distances and directions, equals the threshold.
    bundle = fit_spot_bundle(analytic.test_profile("test_ring"), tolerance=0.05)
    power, threshold = 0.0146, 2e-5
    radius = influence_distance(bundle, power, threshold)
    theta = np.linspace(0.0, math.pi, 20001)
    peak = np.abs(bundle.evaluate(theta)).max()
    d = np.linspace(1e-3, 3.0, 300001) * radius
    w = np.clip(1.0 - (d / radius) ** 4, 0.0, 1.0) ** 2
    loss = (peak * power * (1.0 - w) / d ** 2).max()
    assert_allclose(loss, threshold, rtol=1e-4)
    # R grows as the square root of power / threshold
    assert_allclose(influence_distance(bundle, 4 * power, threshold), 2 * radius, rtol=1e-12)
    assert influence_distance(bundle, 0.0, threshold) == 0.0
    with pytest.raises(ValueError, match="threshold_irradiance"):
        influence_distance(bundle, power, 0.0)


def test_influence_window_is_eevees_clamped_quartic():
    # (1 - x^4)^2 written out at a few points: 1 at the light, 0 from the reach on
    assert_allclose(influence_window([0.0, 0.5, 0.9, 1.0, 1.5]),
                    [1.0, (15 / 16) ** 2, (1 - 0.6561) ** 2, 0.0, 0.0], rtol=1e-12, atol=0)


def test_shadowless_lights_are_the_weakest_within_the_fraction_of_the_peak():
    # I_peak = 1.004 at theta = 0 (every light is on there): 0.004 + 0.55 + 0.5 - 0.05
    bundle = SpotBundle(lights=[BundleLight("POINT", 0.004), BundleLight("DOWN", 0.55, math.radians(30), 0.0),
                                BundleLight("DOWN", 0.5, math.radians(60), 0.0),
                                BundleLight("DOWN", -0.05, math.radians(80), 0.0)])
    # weakest first: 0.004 (sum 0.004), then -0.05 (0.054), then 0.5 (0.554)
    assert shadowless_lights(bundle, 0.0) == []
    assert shadowless_lights(bundle, 0.01) == [0]
    assert shadowless_lights(bundle, 0.06) == [0, 3]
    assert shadowless_lights(bundle, 0.6) == [0, 2, 3]
    with pytest.raises(ValueError, match="shadow fraction"):
        shadowless_lights(bundle, -1.0)
