"""The single-apex light profile reproduces the crossing cone on the level floor it was made for."""
import math

import numpy as np
import pytest

from caustic_cones.core import planes
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate import model_maps
from caustic_cones.lamp_profiles import predict

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)


@pytest.fixture(scope="module")
def profile_set():
    return predict.ProfileSet.load()


@pytest.mark.parametrize("fixture, fill, height", [("round", 0.9, 0.381), ("flat", 0.9, 0.1524), ("cone", 0.5, 3.0)])
def test_light_profile_reproduces_the_crossing_cone(profile_set, fixture, fill, height):
    fitted, _ = profile_set.profile(fixture, fill)
    assert predict.profile_depth(fitted) is not None
    single_apex, flame_z = profile_set.apex_height(fitted, fixture, fill, height)
    extent = 1.2 if height < 1 else 8.0
    crossing = model_maps.crossing_map(fitted, flame_z, extent, 128)
    light = predict.light_profile(fitted, flame_z)
    assert light.apex_offset == 0.0 and light.source_radius == 0.0
    as_light = planes.profile_floor_map(light, flame_z, extent, 128, supersample=2)
    error = np.linalg.norm(as_light - crossing) / np.linalg.norm(crossing)
    assert error < 0.01
    # the fitted profile from its single mean apex does not reproduce it (why the light profile exists)
    as_fitted = planes.profile_floor_map(fitted, single_apex, extent, 128, supersample=2)
    assert np.linalg.norm(as_fitted - crossing) / np.linalg.norm(crossing) > 3 * error


def test_a_single_apex_profile_is_its_own_light_profile():
    profile = CausticConeProfile(theta=[0, math.pi], intensity=[0.1, 0.0], apex_offset=0.01)
    assert predict.light_profile(profile, 0.5) is profile


def test_predicted_lamp_profile_carries_its_fits_band():
    """The fitted band (intensity_low/high) reaches the light: at a captured fill its relative width is the fit's,
    between fills the neighbours' blend; a tray's occlusion removes band and light alike."""
    import math

    import numpy as np

    from caustic_cones.lamp_profiles.lamp import _PROFILE_SETS, predicted_profile
    from caustic_cones.scene.tray_occlusion import occluded_profile

    profile = predicted_profile("round", 0.5, 3.0)
    fitted = _PROFILE_SETS["set"].profiles["round"][0.5]
    assert profile.provenance["band"]["from_fills"] == [0.5]
    down = (profile.theta < math.radians(80)) & (profile.intensity > 0)
    half = 0.5 * (profile.intensity_high - profile.intensity_low)[down] / profile.intensity[down]
    fit_half = 0.5 * (fitted.intensity_high - fitted.intensity_low) / np.maximum(fitted.intensity, 1e-300)
    expected = np.interp(profile.theta[down], fitted.theta, np.where(fitted.intensity > 0, fit_half, 0.0))
    np.testing.assert_allclose(half, expected, rtol=1e-9, atol=1e-12)
    between = predicted_profile("cone", 0.7, 3.0)
    assert between.provenance["band"]["from_fills"] == [0.5, 0.9]
    tray = occluded_profile(profile, lambda theta: np.where(theta < 0.3, 0.5, 0.0), "test")
    np.testing.assert_allclose(tray.intensity_high - tray.intensity,
                               np.interp(tray.theta, profile.theta,
                                         profile.intensity_high - profile.intensity) * np.where(tray.theta < 0.3, 0.5, 1.0),
                               rtol=1e-9, atol=1e-15)
