"""HDR merge: the sRGB linearisation against its defining formula and a synthetic bracket."""
import math

import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.fit import hdr


def test_srgb_to_linear_matches_the_standard_curve():
    # IEC 61966-2-1 at a few codes, computed by hand: 0 -> 0, 10 -> 10/255/12.92, 128 -> 0.2158605, 255 -> 1
    assert_allclose(hdr.srgb_to_linear([0, 10, 128, 255]), [0.0, 10 / 255 / 12.92, 0.21586050, 1.0], rtol=1e-6)


def _encode(value):
    value = np.clip(value, 0, 1)
    code = np.where(value <= 0.0031308, 12.92 * value, 1.055 * value ** (1 / 2.4) - 0.055)
    grey = np.round(255 * code).astype(np.uint8)
    return np.dstack([grey] * 3)


def test_merge_recovers_radiance_over_a_wide_range_and_flags_saturation():
    rng = np.random.default_rng(3)
    radiance = np.geomspace(1e-3, 20.0, 4000).reshape(40, 100)   # W/m^2/sr
    radiance[0, :5] = 1e4                                          # clipped even at the shortest exposure
    exposures = [0.015625, 0.125, 1.0, 8.0]
    gain, shot, read = 2.0, 0.0005, 0.002
    frames = []
    for t in exposures:
        value = gain * radiance * t
        value = value + rng.normal(size=value.shape) * np.sqrt(shot * value + read ** 2)
        frames.append(_encode(value))
    merged, variance, saturated = hdr.merge_srgb(frames, exposures, gain, shot, read)
    assert saturated[0, :5].all() and saturated.sum() == 5
    good = ~saturated
    # unbiased: rows of 100 neighbouring radiances average to the truth within their noise
    # (shot noise alone is sqrt(0.0005 / v), 3 % per pixel at v = 0.5, so rows hold ~0.5 %)
    ratio = (merged / radiance)[1:]
    assert_allclose(ratio.mean(axis=1)[10:], 1.0, atol=0.02)
    # the variance predicts the scatter (within a factor of 2)
    z = (merged[good] - radiance[good]) / np.sqrt(variance[good])
    assert 0.5 < np.std(z) < 2.0


def test_debevec_merge_is_monotone_in_radiance():
    exposures = [0.015625, 0.125, 1.0, 8.0]
    radiance = np.tile(np.geomspace(1e-2, 20.0, 256), (8, 1))
    frames = [_encode(2.0 * radiance * t) for t in exposures]
    relative, response = hdr.merge_debevec(frames, exposures)
    assert response.shape == (256, 1, 3)
    row = relative[4]
    assert np.all(np.isfinite(row))
    assert np.corrcoef(np.log(row[10:-10]), np.log(radiance[4, 10:-10]))[0, 1] > 0.99
    assert math.isfinite(float(row.mean()))
