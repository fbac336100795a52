import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.core.profile import CausticConeProfile


def ring_profile():
    return CausticConeProfile.from_function(
        lambda t: 0.01 + np.exp(-((t - math.radians(30)) / math.radians(4)) ** 2),
        samples=361, fixture="round", fill=0.5, height=0.1524, apex_offset=0.02, source_radius=0.004,
        provenance={"captures": ["round-medium-six_inch"]})


def test_isotropic_flux_is_one():
    profile = CausticConeProfile(theta=[0, math.pi / 3, math.pi], intensity=[1 / (4 * math.pi)] * 3)
    assert_allclose(profile.total_flux(), 1.0, rtol=1e-12)


def test_flux_of_linear_ramp_matches_closed_form():
    # I = 1 - theta/pi: 2 pi * integral (1 - t/pi) sin t dt = 2 pi * (2 - 1) = 2 pi
    profile = CausticConeProfile(theta=[0, math.pi], intensity=[1, 0])
    assert_allclose(profile.total_flux(), 2 * math.pi, rtol=1e-12)


def test_flux_of_sampled_profile_matches_quadrature():
    profile = ring_profile()
    theta = np.linspace(0, math.pi, 200001)
    numeric = 2 * math.pi * np.trapz(profile.evaluate(theta) * np.sin(theta), theta)
    assert_allclose(profile.total_flux(), numeric, rtol=1e-8)


def test_evaluate_is_linear_between_samples():
    profile = CausticConeProfile(theta=[0, 1, math.pi], intensity=[2, 4, 0])
    assert_allclose(profile.evaluate([0, 0.25, 1, 1 + (math.pi - 1) / 2]), [2, 2.5, 4, 2])


def test_dict_and_json_round_trip(tmp_path):
    profile = ring_profile()
    again = CausticConeProfile.from_dict(json.loads(json.dumps(profile.to_dict())))
    assert_allclose(again.theta, profile.theta, rtol=0, atol=1e-15)
    assert_allclose(again.intensity, profile.intensity)
    assert (again.fixture, again.fill, again.height) == ("round", 0.5, 0.1524)
    path = tmp_path / "p.json"
    profile.save_json(path)
    loaded = CausticConeProfile.load_json(path)
    assert_allclose(loaded.intensity, profile.intensity)
    assert loaded.provenance == {"captures": ["round-medium-six_inch"]}


def test_scaled_scales_flux():
    profile = ring_profile()
    assert_allclose(profile.scaled(3.0).total_flux(), 3.0 * profile.total_flux())


@pytest.mark.parametrize("change, message", [
    (dict(intensity=[1.0, float("nan")]), "finite"),
    (dict(intensity=[1.0, -1.0]), "negative"),
    (dict(theta=[0.0]), "at least 2"),
    (dict(theta=[0.0, 2.0, 1.0, math.pi], intensity=[1, 1, 1, 1]), "increase"),
    (dict(theta=[0.0, math.pi / 2]), "span 0 to 180"),
    (dict(intensity=[1.0, 1.0, 1.0]), "samples"),
    (dict(fill=1.5), "fill"),
    (dict(source_radius=-0.1), "source_radius"),
])
def test_invalid_profiles_are_refused(change, message):
    fields = dict(theta=[0.0, math.pi], intensity=[1.0, 1.0])
    fields.update(change)
    with pytest.raises(ValueError, match=message):
        CausticConeProfile(**fields)


def test_missing_keys_are_named():
    with pytest.raises(ValueError, match=r"missing keys \['intensity'\]"):
        CausticConeProfile.from_dict({"theta_deg": [0, 180]})


def test_bad_json_file_names_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(InputError, match="broken.json"):
        CausticConeProfile.load_json(path)
    path.write_text(json.dumps({"theta_deg": [0, 180], "intensity": [1, "NaN"]}))     # a string is not a number
    with pytest.raises(InputError, match="intensity must be an array of numbers"):
        CausticConeProfile.load_json(path)
    with pytest.raises(InputError, match="absent.json: no such file"):
        CausticConeProfile.load_json(tmp_path / "absent.json")
