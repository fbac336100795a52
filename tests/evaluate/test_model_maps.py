"""Floor maps of the fitted cones: the cone formula blurred by the source; the extrapolation flag."""
import math

import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.core.planes import level_floor_irradiance
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate import model_maps
from caustic_cones.lamp_profiles import predict


def _ring(peak_deg, fill, width_deg=2.0, flux=0.6):
    theta = np.linspace(0, math.pi, 1441)
    shape = np.exp(-0.5 * ((np.degrees(theta) - peak_deg) / width_deg) ** 2)
    profile = CausticConeProfile(theta=theta, intensity=shape, fixture="round", fill=fill,
                                 provenance={"kind": "fitted", "heights_m": [0.0001, 0.381]})
    return profile.scaled(flux / profile.total_flux())


def test_a_map_is_extrapolated_off_the_captured_heights_or_on_a_tilted_floor():
    profiles = predict.ProfileSet([_ring(20.0, 0.0), _ring(30.0, 0.5), _ring(40.0, 0.9)])
    image, extrapolated, _ = model_maps.profile_set_floor_map(profiles, "round", 0.5, 0.381, res=16)   # captured: no interpolation
    assert not extrapolated and image.shape == (16, 16)
    assert model_maps.profile_set_floor_map(profiles, "round", 0.5, 2.0, res=16)[1]
    assert model_maps.profile_set_floor_map(profiles, "round", 0.5, 0.381, tilt=0.3, res=16)[1]


def test_near_field_map_is_the_cone_formula_blurred_by_the_source():
    sharp = _ring(30.0, 0.5)
    apex = 0.4
    image = model_maps.near_field_map(sharp, apex, 1.2, 240, supersample=1)
    centres = -0.6 + (np.arange(240) + 0.5) * 0.005
    expected = level_floor_irradiance(sharp, np.hypot(centres[None, :], centres[:, None]), apex)
    assert_allclose(image, expected, rtol=1e-9)
    blurred_profile = CausticConeProfile(theta=sharp.theta, intensity=sharp.intensity, source_radius=0.02,
                                         fixture="round", fill=0.5)
    blurred = model_maps.near_field_map(blurred_profile, apex, 1.2, 240, supersample=1)
    # blur keeps the flux on the map and lowers the peak
    assert_allclose(blurred.sum(), expected.sum(), rtol=0.01)
    assert blurred.max() < 0.9 * expected.max()
