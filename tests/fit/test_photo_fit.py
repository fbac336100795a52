"""The photograph-led crossing cone (fit.photo_fit) on synthetic lamps whose departure from the prior is known.

The photographs of each case are made by the independent floor model of ``cone_model.design_matrix`` (the crossing
cone of a warped prior, I = I_prior c), not by ``photo_fit.TrackModel``."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.fit import cone, photo_fit, pipeline
from caustic_cones.lamp_profiles import cone_model, raytrace

HEIGHTS = (("ground", 0.12), ("six_inch", 0.27), ("fifteen_inch", 0.5))


def _prior(ring_deg=30.0):
    """A ring at ``ring_deg`` and four equal-flux bundles per direction crossing the flame plane 5-35 mm before
    the axis (a lens below the flame), no skew."""
    theta = np.arange(0.0, math.pi + raytrace.PRIOR_STEP / 2, raytrace.PRIOR_STEP)
    intensity = 0.02 + 0.25 * np.exp(-0.5 * ((np.degrees(theta) - ring_deg) / 4.0) ** 2)
    knots = np.radians(np.arange(0.0, 90.5, 1.0))
    offsets = -np.tile([0.005, 0.015, 0.025, 0.035], (knots.size, 1)) * np.sin(knots)[:, None]
    return raytrace.Prior(theta, intensity, knots, offsets, np.zeros((knots.size, 1)), 1000, 0.0)


def _photographs(prior, warp, factor, noise=0.0, seed=1):
    """Radial profiles at the three heights of the prior warped by ``warp`` with I = I_prior factor(theta)."""
    offsets, skew = photo_fit.warped_tables(prior, warp)
    depth = raytrace.offset_depth_function(prior.depth_theta, offsets, skew)
    rng = np.random.default_rng(seed)
    out = []
    for name, flame_z in HEIGHTS:
        radius = (np.arange(260) + 0.5) * 0.0023
        obs = cone_model.Observation(name, flame_z, radius, np.zeros(radius.size), np.full(radius.size, 1e-6),
                               np.ones(radius.size, dtype=bool))
        top = np.radians(80.0)
        nodes = prior.theta[prior.theta <= top]
        mean = cone_model.design_matrix(obs, nodes, 0.0, warp.source_radius, depth, samples=20000) @ (
            prior.intensity[:nodes.size] * factor(nodes))
        obs.mean = mean * (1 + noise * rng.standard_normal(mean.size))
        obs.sem = np.maximum(noise * mean / math.sqrt(20), 1e-9)
        out.append(obs)
    return out


def test_warped_tables_move_the_offsets_by_the_shift_and_scale_their_spread():
    prior = _prior()
    offsets, skew = photo_fit.warped_tables(prior, photo_fit.Warp(0.01, 2.0, 0.0))
    k = 45   # 45 degrees: tan = 1
    mean = prior.offsets[k].mean()
    assert_allclose(offsets[k], mean + 2.0 * (prior.offsets[k] - mean) + 0.01, atol=1e-12)
    assert_allclose(skew, 0.0)
    same, _ = photo_fit.warped_tables(prior, photo_fit.Warp())
    assert_allclose(same, prior.offsets)


def test_a_warp_round_trips_and_names_missing_keys():
    warp = photo_fit.Warp(0.003, 1.2, 0.004)
    assert photo_fit.Warp.from_dict(warp.to_dict()) == warp
    with pytest.raises(ValueError, match="spread"):
        photo_fit.Warp.from_dict({"shift_m": 0.0, "source_radius_m": 0.0})


def test_track_model_agrees_with_the_reference_floor_model():
    prior = _prior()
    warp = photo_fit.Warp(0.004, 1.3, 0.003)
    obs = _photographs(prior, warp, lambda t: np.ones_like(t))
    top, knots, _ = photo_fit.fit_span(prior, obs)
    model = photo_fit.TrackModel(prior, top, knots, samples=20000)
    for o in obs:
        predicted = model.matrix(o, warp) @ np.ones(model.size)
        assert np.linalg.norm(predicted - o.mean) / np.linalg.norm(o.mean) < 0.03


def test_the_photographs_recover_a_lamp_that_departs_from_its_description():
    prior = _prior()
    truth = photo_fit.Warp(0.008, 1.4, 0.004)

    def factor(t):
        return 1.0 + 0.3 * np.sin(t * 3.0)

    observations = _photographs(prior, truth, factor)
    fit = photo_fit.fit_photo(observations, prior)
    assert abs(fit.warp.shift - truth.shift) < 0.002
    assert abs(fit.warp.spread - truth.spread) < 0.15
    assert abs(fit.warp.source_radius - truth.source_radius) < 0.002
    photographed = (prior.theta > math.radians(5.0)) & (prior.theta < math.radians(60.0))
    assert_allclose(fit.intensity[photographed], (prior.intensity * factor(prior.theta))[photographed], rtol=0.06)
    assert max(fit.residuals.values()) < 0.03
    # the description alone is far off, and the report says so
    described = photo_fit.description_residuals(observations, prior)
    assert min(described.values()) > 3 * max(fit.residuals.values())
    # the held-out scores were computed for every candidate and the kept one is the best
    scores = fit.correction["held_out_by_smoothness"]
    kept = f"{fit.smoothness:g}"
    assert scores[kept] == min(scores.values())


def test_a_lamp_as_described_keeps_the_description():
    prior = _prior()
    observations = _photographs(prior, photo_fit.Warp(0.0, 1.0, 0.002), lambda t: np.ones_like(t))
    fit = photo_fit.fit_photo(observations, prior)
    assert abs(fit.warp.shift) < 0.001 and abs(fit.warp.spread - 1.0) < 0.1
    assert_allclose(fit.correction["factor"][2:25], 1.0, atol=0.05)


def test_the_band_adds_the_measured_terms_in_quadrature():
    theta = np.radians([0.0, 10.0, 20.0, 30.0])
    fit = cone.ConeFit(theta, np.full(4, 0.1), 0.0, 0.0, "photo", {"a": 0.03, "b": 0.04}, math.radians(15.0))
    sigma = np.array([0.002, 0.001, 0.0, 0.0])
    low, high, parts = pipeline.uncertainty_band(fit, sigma, held_out=0.05, residuals=fit.residuals, disagreement=0.2)
    cal = pipeline.CALIBRATION_UNCERTAINTY
    inside = np.sqrt((sigma[:2] / 0.1) ** 2 + cal ** 2 + 0.05 ** 2)
    beyond = math.sqrt(cal ** 2 + 0.05 ** 2 + 0.2 ** 2)
    assert_allclose(high, 0.1 * (1 + 2 * np.r_[inside, beyond, beyond]))
    assert_allclose(low, 0.1 * (1 - 2 * np.r_[inside, beyond, beyond]))
    assert parts["model"] == pytest.approx(0.05)
