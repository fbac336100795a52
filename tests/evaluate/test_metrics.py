"""Metrics against numbers derived by hand."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.evaluate import metrics


def _ring_map(radius, width, res=240, extent=1.2):
    c = -extent / 2 + (np.arange(res) + 0.5) * extent / res
    r = np.hypot(c[None, :], c[:, None])
    # E = g(r) / (2 pi r) makes the radial flux density 2 pi r E a Gaussian of the given FWHM
    sigma = width / (2 * math.sqrt(2 * math.log(2)))
    return np.exp(-0.5 * ((r - radius) / sigma) ** 2) / (2 * math.pi * r)


def test_relative_l2_and_flux_error_by_hand():
    truth = np.ones((4, 4))
    pred = truth.copy()
    pred[0, 0] = 3.0            # one pixel off by 2: |P - T| = 2, |T| = 4
    assert_allclose(metrics.relative_l2(pred, truth), 0.5)
    assert_allclose(metrics.flux_error(pred, truth), 2 / 16)
    pred[1, 1] = np.nan          # ignored in both
    assert_allclose(metrics.flux_error(pred, truth), 2 / 15)


def test_ring_radius_and_width_of_a_gaussian_annulus():
    image = _ring_map(0.25, 0.04)
    radius, width = metrics.ring(image, 1.2)
    assert_allclose(radius, 0.25, atol=0.001)
    assert_allclose(width, 0.04, atol=0.003)
    shifted = _ring_map(0.26, 0.04)
    assert_allclose(metrics.ring_radius_error(shifted, image, 1.2), 0.01, atol=0.001)


def test_ssim_is_one_for_identical_maps_and_lower_for_a_shift():
    image = _ring_map(0.25, 0.04)
    assert_allclose(metrics.ssim(image, image), 1.0)
    assert metrics.ssim(_ring_map(0.3, 0.04), image) < 0.9
    out = metrics.compare(image, image, 1.2)
    assert out["rel_l2"] == 0 and out["ring_radius_error"] == 0


def test_shape_mismatch_is_refused():
    with pytest.raises(ValueError, match="shape"):
        metrics.relative_l2(np.ones((3, 3)), np.ones((4, 4)))
