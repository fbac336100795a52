"""The crossing cone's coaxial lights: their profiles sum to the fitted I(theta) (far field exact), and on a plane
that is not in their training set they are near the crossing cone (its splat, ``near_field.splat.plane_map``).
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.core.planes import Plane
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.lamp_profiles.near_field import coaxial
from caustic_cones.lamp_profiles.near_field.splat import plane_map


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _smooth(**fields):
    return CausticConeProfile.from_function(lambda t: 0.08 + 0.05 * np.cos(2 * t) + 0.02 * np.sin(5 * t), **fields)


@pytest.fixture(scope="module")
def small_training():
    return [coaxial.Surface("level 0.3", Plane.tilted(0.0, (0, 0, -0.3)), 0.8, 24),
            coaxial.Surface("tilt 30", Plane.tilted(math.radians(30.0), (0, 0, -0.3)), 0.8, 24),
            coaxial.Surface("level 1", Plane.tilted(0.0, (0, 0, -1.0)), 2.5, 24)]


def test_coaxial_lights_keep_the_far_field_exact(crossing, small_training):
    lights = coaxial.coaxial_lights(crossing, tolerance=1e-6, max_lights=4, surfaces=small_training)
    assert 1 <= len(lights) <= 4 and all(isinstance(light, coaxial.CoaxialLight) for light in lights)
    assert any(light.offset_m == 0.0 for light in lights) or len(lights) == 1
    total = sum(light.profile.evaluate(crossing.theta) for light in lights)
    assert_allclose(total, crossing.intensity, rtol=1e-9, atol=1e-12)
    for light in lights:
        assert light.profile.apex_offset == 0.0 and light.profile.source_radius == crossing.source_radius
        assert (light.profile.intensity >= 0).all()
    again = coaxial.CoaxialLight.from_dict(lights[0].to_dict())
    assert again.offset_m == lights[0].offset_m
    assert_allclose(again.profile.intensity, lights[0].profile.intensity)


def test_a_loose_tolerance_gives_one_light_and_a_tight_one_more(crossing, small_training):
    loose = coaxial.coaxial_lights(crossing, tolerance=10.0, surfaces=small_training)
    assert len(loose) == 1
    tight = coaxial.coaxial_lights(crossing, tolerance=1e-6, max_lights=3, surfaces=small_training)
    assert len(tight) > 1


def test_coaxial_lights_are_near_the_cone_away_from_the_lamp(crossing, small_training):
    """A plane tilted 45 degrees 0.7 m below the flame (not a training surface): within 8 % of the crossing cone,
    and closer than the single light at the mean apex."""
    lights = coaxial.coaxial_lights(crossing, flame_z=0.3, tolerance=1e-6, max_lights=4, surfaces=small_training)
    plane = Plane.tilted(math.radians(45.0), (0.0, 0.0, -0.7))
    cone = plane_map(crossing, 0.0, plane, 1.6, 32)
    ours = _rel(coaxial.lights_plane_map(lights, 0.0, plane, 1.6, 32), cone)
    single = CausticConeProfile.from_dict({**crossing.to_dict(), "apex_offset": 0.0})
    mean_apex = _rel(coaxial.lights_plane_map([coaxial.CoaxialLight(crossing.apex_offset, single)], 0.0, plane,
                                                 1.6, 32), cone)
    assert ours < 0.08 and ours < mean_apex


def test_a_single_apex_profile_is_one_light_at_its_apex():
    profile = _smooth(apex_offset=0.02)
    (light,) = coaxial.coaxial_lights(profile, flame_z=0.5)
    assert light.offset_m == 0.02 and light.profile.apex_offset == 0.0
    assert_allclose(light.profile.intensity, profile.intensity)


@pytest.mark.parametrize("call, fragment", [
    (lambda p: coaxial.coaxial_lights(p, tolerance=float("nan")), "tolerance"),
    (lambda p: coaxial.coaxial_lights(p, tolerance=0.0), "tolerance"),
    (lambda p: coaxial.coaxial_lights(p, max_lights=0), "max_lights"),
    (lambda p: coaxial.coaxial_lights(p, max_lights=2.5), "max_lights"),
    (lambda p: coaxial.coaxial_lights(p, flame_z=0.0), "flame_z"),
    (lambda p: coaxial.coaxial_lights(p, flame_z=float("inf")), "flame_z"),
    (lambda p: coaxial.coaxial_lights("round-high"), "CausticConeProfile"),
])
def test_bad_input_is_one_line_naming_it(call, fragment):
    with pytest.raises(InputError, match=fragment) as error:
        call(_smooth())
    assert "\n" not in str(error.value)
