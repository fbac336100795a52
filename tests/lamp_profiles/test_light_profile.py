"""The single-apex light profile reproduces the crossing cone on the level floor it was made for."""
import math

import numpy as np
import pytest

from caustic_cones.core import planes
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.fit import floor_maps
from caustic_cones.lamp_profiles import predict


@pytest.fixture(scope="module")
def profile_set():
    return predict.ProfileSet.load()


@pytest.mark.parametrize("fixture, fill, height", [("round", 0.9, 0.381), ("flat", 0.9, 0.1524), ("cone", 0.5, 3.0)])
def test_light_profile_reproduces_the_crossing_cone(profile_set, fixture, fill, height):
    fitted, _ = profile_set.profile(fixture, fill)
    assert predict.profile_depth(fitted) is not None
    single_apex, flame_z = profile_set.apex_height(fitted, fixture, fill, height)
    extent = 1.2 if height < 1 else 8.0
    crossing = floor_maps.crossing_map(fitted, flame_z, extent, 128)
    light = predict.light_profile(fitted, flame_z)
    assert light.apex_offset == 0.0 and light.source_radius == 0.0
    as_light = planes.floor_map(light, flame_z, extent, 128, supersample=2)
    error = np.linalg.norm(as_light - crossing) / np.linalg.norm(crossing)
    assert error < 0.01
    # the fitted profile from its single mean apex does not reproduce it (why the light profile exists)
    as_fitted = planes.floor_map(fitted, single_apex, extent, 128, supersample=2)
    assert np.linalg.norm(as_fitted - crossing) / np.linalg.norm(crossing) > 3 * error


def test_a_single_apex_profile_is_its_own_light_profile():
    profile = CausticConeProfile(theta=[0, math.pi], intensity=[0.1, 0.0], apex_offset=0.01)
    assert predict.light_profile(profile, 0.5) is profile
