"""The physical crossing cone: ray-optics prior x photo correction (cone.fit_physical) and its fill prediction."""
import math

import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.fit import cone
from caustic_cones.lamp_profiles import raytrace
from caustic_cones.lamp_profiles import cone_model, predict


def _prior(ring_deg=35.0, offsets=(-0.01, -0.03)):
    """Two equal-flux bundles per direction crossing the flame plane 1 and 3 cm before the axis (apexes
    -x0/tan(theta) below the flame)."""
    theta = np.arange(0.0, math.pi + raytrace.PRIOR_STEP / 2, raytrace.PRIOR_STEP)
    intensity = 0.01 + 0.3 * np.exp(-0.5 * ((np.degrees(theta) - ring_deg) / 4.0) ** 2)
    knots = np.radians(np.arange(0.0, 90.5, 1.0))
    return raytrace.Prior(theta, intensity, knots, np.tile(np.asarray(offsets), (knots.size, 1)), np.zeros((knots.size, 1)),
                          1000, 0.0)


def _observations(prior, scale, source_radius):
    depth = prior.depth()
    out = []
    for name, flame_z in (("low", 0.15), ("high", 0.4)):
        radius = (np.arange(240) + 0.5) * 0.0025
        obs = cone_model.Observation(name, flame_z, radius, np.zeros(radius.size), np.full(radius.size, 1e-6),
                               np.ones(radius.size, dtype=bool))
        obs.mean = cone_model.design_matrix(obs, prior.theta, 0.0, source_radius, depth, samples=20000) @ (
            scale * prior.intensity)
        out.append(obs)
    return out


def test_the_photographs_set_the_blur_and_the_scale_of_the_prior():
    prior = _prior()
    observations = _observations(prior, 1.1, 0.006)
    fit = cone.fit_physical(observations, prior, correction_weight=1e-6)
    assert_allclose(fit.source_radius, 0.006)
    measured = prior.theta <= math.radians(40.0)
    assert_allclose(fit.intensity[measured], 1.1 * prior.intensity[measured], rtol=0.03)
    assert max(fit.residuals.values()) < 0.02
    # the apex spread is the prior's: at 45 deg the two bundles' apexes lie 1 and 3 cm below the flame
    assert_allclose(fit.depth()(np.radians([45.0]))[0][0], [0.01, 0.03])
    band = (prior.theta >= math.radians(5.0)) & (prior.theta <= min(fit.theta_max, math.radians(80.0)))
    weights = fit.intensity[band] * np.sin(prior.theta[band])
    expected = np.sum(weights * 0.02 / np.tan(prior.theta[band])) / np.sum(weights)
    assert_allclose(fit.apex_offset, expected, rtol=1e-3)
    # a strong pull to 1 keeps the prior's intensity; past the measured angles c tapers to 1
    stiff = cone.fit_physical(observations, prior, correction_weight=1e6)
    assert_allclose(stiff.intensity, prior.intensity, rtol=1e-3)
    assert_allclose(fit.intensity[-1], prior.intensity[-1])


def _fitted(fill, factor, source_radius):
    theta = np.linspace(0.0, math.pi, 181)
    return CausticConeProfile(
        theta=theta, intensity=np.full(theta.size, 0.05), apex_offset=0.01, source_radius=source_radius,
        fixture="round", fill=fill,
        provenance={"kind": "fitted", "heights_m": [0.0, 0.381],
                    "ray_optics": {"correction": {"theta_deg": [0.0, 10.0, 20.0], "factor": [factor] * 3}}})


def test_an_uncaptured_fill_is_the_ray_optics_there_times_the_blended_corrections(monkeypatch):
    asked = []

    def fake_prior(self, fixture, fill):
        asked.append(fill)
        return _prior(ring_deg=30.0)

    monkeypatch.setattr(predict.ProfileSet, "ray_prior", fake_prior)
    profiles = predict.ProfileSet([_fitted(0.0, 1.0, 0.002), _fitted(0.9, 1.2, 0.006)])
    mid, outside = profiles.profile("round", 0.45)
    assert not outside and asked == [0.45]
    prior = _prior(ring_deg=30.0)
    at = prior.theta <= math.radians(20.0)
    assert_allclose(mid.intensity[at], 1.1 * prior.intensity[at])
    assert_allclose(mid.intensity[-1], prior.intensity[-1])          # c tapers to 1 past its knots
    assert_allclose(mid.source_radius, 0.004)
    assert_allclose(np.array(mid.provenance["apex_depth"]["offset_m"])[0], [-0.01, -0.03])
    # past the captured fills the correction is held at the last neighbour's, not extrapolated
    beyond, outside = profiles.profile("round", 1.0)
    assert outside
    assert_allclose(beyond.intensity[at], 1.2 * prior.intensity[at])
    # a neighbour that fell back to the free crossing cone has no correction: the other one's is used
    free = _fitted(0.0, 1.0, 0.002)
    del free.provenance["ray_optics"]
    one = predict.ProfileSet([free, _fitted(0.9, 1.2, 0.006)]).profile("round", 0.45)[0]
    assert_allclose(one.intensity[at], 1.2 * prior.intensity[at])
    assert one.provenance["ray_optics"]["corrections_from_fills"] == [0.9]
    # without ray optics in the neighbours' provenance the default falls back to quantile displacement
    plain = predict.ProfileSet([CausticConeProfile(theta=p.theta, intensity=p.intensity, fixture="round", fill=p.fill,
                                                   provenance={"kind": "fitted"})
                                for p in (_fitted(0.0, 1.0, 0.0), _fitted(0.9, 1.0, 0.0))])
    assert plain.profile("round", 0.45)[0].provenance["method"] == "displacement"
