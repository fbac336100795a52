"""Near-field cone fit: recovers apex offset, source radius and I(theta) from synthetic heights."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import synthetic
from caustic_cones.fit import cone
from caustic_cones.lamp_profiles import cone_model


class _Truth:
    theta = np.linspace(0, math.radians(89), 900)
    intensity = synthetic.ring_intensity(theta)
    apex_offset = 0.03
    source_radius = 0.012


def _observations(noise=0.01, heights=(("ground", 0.05), ("six_inch", 0.2), ("fifteen_inch", 0.43))):
    rng = np.random.default_rng(1)
    radius = (np.arange(360) + 0.5) * 0.00234
    out = []
    for name, flame_z in heights:
        e = cone_model.predict_radial(_Truth, radius, flame_z)
        out.append(cone_model.Observation(name, flame_z, radius, e * (1 + noise * rng.normal(size=radius.size)),
                                    noise * e, np.ones(radius.size, dtype=bool)))
    return out


def test_blur_matrix_preserves_a_constant_and_matches_a_2d_gaussian():
    radius = (np.arange(200) + 0.5) * 0.002
    b = cone_model.blur_matrix(radius, 0.01)
    assert_allclose(b @ np.ones(200), 1.0, rtol=1e-12)
    # a narrow disc of radius 2 cm blurred by sigma = 1 cm: at the centre, 1 - exp(-R^2 / (2 sigma^2))
    disc = (radius < 0.02).astype(float)
    assert_allclose((b @ disc)[0], 1 - math.exp(-0.02 ** 2 / (2 * 0.01 ** 2)), rtol=0.03)


@pytest.fixture(scope="module")
def near_fit():
    return cone.fit_cone(_observations(), "near_field")


def test_near_field_fit_recovers_apex_source_and_intensity(near_fit):
    fit = near_fit
    assert abs(fit.apex_offset - 0.03) < 0.003
    assert abs(fit.source_radius - 0.012) < 0.004
    truth = np.interp(fit.theta, _Truth.theta, _Truth.intensity)
    ring = (fit.theta > math.radians(20)) & (fit.theta < math.radians(40))
    assert np.linalg.norm(fit.intensity[ring] - truth[ring]) / np.linalg.norm(truth[ring]) < 0.08
    assert max(fit.residuals.values()) < 0.03


def test_ideal_cone_cannot_explain_several_heights_of_an_offset_apex(near_fit):
    # the ideal cone is the near-field model at a = 0, s = 0 (fit_cone refuses it: residual > 0.6)
    _, _, ideal, _ = cone.solve_intensity(_observations(), near_fit.theta, 0.0, 0.0)
    assert max(ideal.values()) > 5 * max(near_fit.residuals.values())


def test_inconsistent_heights_do_not_converge():
    obs = _observations(heights=(("six_inch", 0.2), ("fifteen_inch", 0.43)))
    # the higher floor shows the ring at a quarter of the radius: no cone does that
    obs[1].mean = np.interp(obs[1].radius * 4, obs[1].radius, obs[1].mean, right=0.0) * 16
    with pytest.raises(cone.ConvergenceError, match="did not converge"):
        cone.fit_cone(obs, "ideal")
