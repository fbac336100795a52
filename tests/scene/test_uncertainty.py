"""Uncertain lux figures: the band's sigma, the blur, and the coverage of the claimed intervals on known truths."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.scene.lux import gaussian_blur
from caustic_cones.scene.uncertainty import LuxEnsemble, blur_stack, figures, profile_sigma


def test_profile_sigma_of_a_flat_four_percent_band_is_two_percent():
    theta = np.linspace(0.0, math.pi, 181)
    intensity = 0.1 + 0.05 * np.cos(theta) ** 2
    profile = CausticConeProfile(theta=theta, intensity=intensity, intensity_low=0.96 * intensity,
                                 intensity_high=1.04 * intensity)
    assert_allclose(profile_sigma(profile), 0.02, rtol=1e-12)
    # a band only above the horizon says nothing about the floor
    up = theta > math.pi / 2
    upper = CausticConeProfile(theta=theta, intensity=intensity, intensity_low=np.where(up, 0.5, 1.0) * intensity,
                               intensity_high=np.where(up, 1.5, 1.0) * intensity)
    assert_allclose(profile_sigma(upper), 0.0, atol=1e-15)
    assert profile_sigma(CausticConeProfile(theta=theta, intensity=intensity)) is None


def test_blur_stack_is_the_lux_maps_blur():
    rng = np.random.default_rng(1)
    images = rng.random((3, 17, 23))
    for sigma in (0.0, 0.7, 2.5):
        expected = np.stack([gaussian_blur(image, sigma) for image in images])
        assert_allclose(blur_stack(images, sigma), expected, rtol=1e-12, atol=1e-14)


def _truth(shape=(24, 40)):
    y, x = np.mgrid[0:shape[0], 0:shape[1]]
    lamp = 30.0 * np.exp(-((x - 12) ** 2 + (y - 12) ** 2) / 60.0)
    other = 8.0 * np.exp(-((x - 30) ** 2 + (y - 10) ** 2) / 200.0) + 0.5
    return np.stack([lamp, other])


def _cells(shape, size=8):
    cells = {}
    for i in range(0, shape[0], size):
        for j in range(0, shape[1], size):
            mask = np.zeros(shape, dtype=bool)
            mask[i:i + size, j:j + size] = True
            cells[f"{i},{j}"] = mask
    return cells


def test_noise_intervals_cover_the_truth_at_their_claimed_rate():
    """Half-sample maps with known pixel noise (larger where it is brighter, as in a render): the 95 % intervals
    of region means and readable shares hold the noise-free truth in about 95 % of regions and trials."""
    rng = np.random.default_rng(7)
    truth = _truth()
    cells = _cells(truth.shape[1:])
    groups = [{"band_key": "lamp", "sigma": None}, {"band_key": "other", "sigma": None}]
    exact = LuxEnsemble(np.repeat(truth[:, None], 2, axis=1), groups, cells, smooth_px=1.0)
    true_means, true_shares = exact.nominal()
    hits_mean, hits_share, trials = [], [], 30
    for _ in range(trials):
        noise = rng.normal(0.0, 1.0, (2, 2) + truth.shape[1:]) * (0.3 + 0.5 * np.sqrt(truth))[:, None]
        ensemble = LuxEnsemble(truth[:, None] + noise, groups, cells, smooth_px=1.0)
        result = figures([ensemble], rng, count=300, flame_range=(1.0, 1.0))["a"]
        mean, share = result["mean"], result["share"]
        hits_mean.append((mean["low"] <= true_means) & (true_means <= mean["high"]))
        # shares that are exactly 0 or 1 in truth and in the render are trivially covered: count the others
        inside = (share["low"] <= true_shares + 1e-12) & (true_shares - 1e-12 <= share["high"])
        moving = (true_shares > 0) & (true_shares < 1)
        hits_share.append(inside[moving])
        assert result["mean"]["dominant"] == "noise"
    rate_mean = np.mean(np.concatenate([h.ravel() for h in hits_mean]))
    rate_share = np.mean(np.concatenate([h.ravel() for h in hits_share]))
    assert 0.91 <= rate_mean <= 0.99, rate_mean
    assert 0.90 <= rate_share <= 1.0, rate_share


def test_profile_intervals_cover_a_lamp_whose_true_intensity_departs_within_its_band():
    """Truth = k * rendered map with k ~ N(1, s) (a lamp whose real intensity departs from the fit as its band
    says): the claimed interval holds the truth at the claimed rate; a shared profile cancels in a difference."""
    rng = np.random.default_rng(11)
    truth = _truth()
    cells = _cells(truth.shape[1:], size=40)
    groups = [{"band_key": "lamp", "sigma": 0.05}, {"band_key": "other", "sigma": None}]
    exact = np.repeat(truth[:, None], 2, axis=1)
    ensemble = LuxEnsemble(exact, groups, cells, smooth_px=1.0)
    result = figures([ensemble], rng, count=2000, flame_range=(1.0, 1.0))["a"]["mean"]
    hits = []
    for _ in range(400):
        k = rng.normal(1.0, 0.05)
        true = LuxEnsemble(np.stack([exact[0] * k, exact[1]]), groups, cells, smooth_px=1.0).nominal()[0]
        hits.append((result["low"] <= true) & (true <= result["high"]))
    assert 0.92 <= np.mean(hits) <= 0.98
    # B changes only the "other" group: the lamp's profile term is common and cancels in B - A
    other = LuxEnsemble(np.stack([exact[0], 2.0 * exact[1]]), groups, cells, smooth_px=1.0)
    both = figures([ensemble, other], rng, count=500, flame_range=(1.0, 1.0))
    assert_allclose(both["difference"]["mean"]["u_profile"], 0.0, atol=1e-9)
    assert both["a"]["mean"]["u_profile"].min() > 0


def test_flame_range_scales_every_figure_and_dominates_when_wide():
    truth = _truth()
    cells = _cells(truth.shape[1:])
    groups = [{"band_key": "lamp", "sigma": 0.02}, {"band_key": "other", "sigma": 0.02}]
    ensemble = LuxEnsemble(np.repeat(truth[:, None], 2, axis=1), groups, cells, smooth_px=1.0)
    result = figures([ensemble], np.random.default_rng(3), count=4000, flame_range=(0.5, 1.3))["a"]["mean"]
    # a rectangular flame factor on [0.5, 1.3]: 95 % of it lies in [0.52, 1.28]; sd 0.8 / sqrt(12)
    assert_allclose(result["low"] / result["value"], 0.52, rtol=0.02)
    assert_allclose(result["high"] / result["value"], 1.28, rtol=0.02)
    assert_allclose(result["u_flame"] / result["value"], 0.8 / math.sqrt(12), rtol=0.05)
    assert result["dominant"] == "flame"


def test_ensemble_refuses_bad_maps():
    cells = {"all": np.ones((4, 4), bool)}
    with pytest.raises(ValueError, match="groups, 2, H, W"):
        LuxEnsemble(np.zeros((1, 3, 4, 4)), [{"band_key": "a"}], cells, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        LuxEnsemble(np.full((1, 2, 4, 4), np.nan), [{"band_key": "a"}], cells, 1.0)
    with pytest.raises(ValueError, match="no pixel"):
        LuxEnsemble(np.zeros((1, 2, 4, 4)), [{"band_key": "a"}], {"none": np.zeros((4, 4), bool)}, 1.0)


def test_a_hall_without_lamps_has_dark_figures_with_no_uncertainty():
    """No light group (a hall built without lamps): every figure is 0 lx, 0 % readable, with u = 0."""
    ensemble = LuxEnsemble(np.zeros((0, 2, 8, 8)), [], {"floor": np.ones((8, 8), bool)}, 1.0)
    result = figures([ensemble], np.random.default_rng(0), count=20)["a"]
    for kind in ("mean", "share"):
        assert np.all(result[kind]["value"] == 0) and np.all(result[kind]["u"] == 0)
        assert np.all(result[kind]["low"] == 0) and np.all(result[kind]["high"] == 0)
