import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.core import srgb


def test_iec_61966_2_1_values_worked_by_hand():
    # 0.5 linear -> 1.055 * 0.5^(1/2.4) - 0.055 = 0.735357; code 128/255 -> 0.2158605 linear; the knee
    assert_allclose(srgb.encode([0.0, 0.0031308, 0.5, 1.0, 2.0]), [0.0, 0.04044994, 0.7353570, 1.0, 1.0], rtol=1e-6)
    assert_allclose(srgb.decode([0.0, 128 / 255, 1.0]), [0.0, 0.21586050, 1.0], rtol=1e-6)


def test_decode_inverts_encode_and_its_slope_is_the_derivative():
    linear = np.linspace(0.0, 1.0, 1001)
    assert_allclose(srgb.decode(srgb.encode(linear)), linear, atol=1e-12)
    codes = np.linspace(0.05, 0.95, 19)
    step = 1e-6
    numeric = (srgb.decode(codes + step) - srgb.decode(codes - step)) / (2 * step)
    assert_allclose(srgb.decode_slope(codes), numeric, rtol=1e-6)
