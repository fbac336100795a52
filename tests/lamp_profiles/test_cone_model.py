"""The cone's forward model needs numpy only: its Bessel function and blur against scipy's; its crossing-cone
prediction taken a few hundred angle cells at a time is the one taken all at once."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.lamp_profiles import cone_model


def test_i0e_is_scipys_exponentially_scaled_bessel_function():
    special = pytest.importorskip("scipy.special")
    x = np.concatenate([np.linspace(0.0, 20.0, 2001), np.geomspace(1e-6, 1e6, 500), -np.geomspace(1e-3, 50.0, 50)])
    assert_allclose(cone_model.i0e(x), special.i0e(x), rtol=1e-14, atol=0.0)
    # closed forms: I0(0) = 1; exp(-x) I0(x) -> 1 / sqrt(2 pi x) (1 + 1/(8x)) for large x
    assert_allclose(cone_model.i0e(np.array([0.0])), [1.0], rtol=1e-15)
    big = np.array([1e4, 1e5])
    assert_allclose(cone_model.i0e(big), (1 + 1 / (8 * big)) / np.sqrt(2 * math.pi * big), rtol=1e-8)


def test_the_banded_blur_is_the_sparse_matrix_it_replaces():
    sparse = pytest.importorskip("scipy.sparse")
    radius = (np.arange(400) + 0.5) * 0.001
    values = np.random.default_rng(3).random((400, 7))
    for sigma in (0.0002, 0.004):          # below 0.3 bins: the identity; else a band of 6 sigma
        blur = cone_model.blur_matrix(radius, sigma)
        dense = np.stack([blur @ column for column in np.eye(400)], axis=1)
        reference = sparse.csr_matrix(dense)
        assert_allclose(blur @ values, reference @ values, rtol=1e-13, atol=0.0)
        assert_allclose(blur @ values[:, 0], reference @ values[:, 0], rtol=1e-13, atol=0.0)
        assert_allclose(dense.sum(axis=1), 1.0, rtol=1e-12)
    assert_allclose(cone_model.blur_matrix(radius, 0.0002) @ values, values, rtol=0.0)


def test_the_crossing_prediction_in_pieces_is_the_prediction_at_once(monkeypatch):
    from caustic_cones.lamp_profiles.builtins import load_builtin
    from caustic_cones.lamp_profiles.predict import profile_depth

    profile = load_builtin("round-high")
    radius = (np.arange(300) + 0.5) * 0.002
    pieces = cone_model.predict_radial(profile, radius, 0.4, profile_depth(profile))
    assert cone_model.PREDICTION_SAMPLES > cone_model.PREDICTION_PIECES_AT_ONCE // 96    # (in pieces, above)
    monkeypatch.setattr(cone_model, "PREDICTION_PIECES_AT_ONCE", 1 << 40)
    at_once = cone_model.predict_radial(profile, radius, 0.4, profile_depth(profile))
    assert_allclose(pieces, at_once, rtol=1e-12, atol=1e-14 * at_once.max())
    assert at_once.max() > 0


@pytest.mark.slow
def test_the_forward_model_runs_without_scipy():
    import subprocess
    import sys

    script = ("import sys\n"
              "sys.modules['scipy'] = None\n"
              "import numpy as np\n"
              "from caustic_cones.lamp_profiles import cone_model, lamp\n"
              "radius = (np.arange(200) + 0.5) * 0.002\n"
              "blurred = cone_model.blur_matrix(radius, 0.005) @ np.ones(200)\n"
              "assert np.allclose(blurred, 1.0)\n"
              "profile = lamp.predicted_profile('round', 0.5, 3.0)\n"
              "assert profile.provenance['predicted_by'] and np.isfinite(profile.intensity).all()\n"
              "print('ok')\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr[-2000:]
