"""The generative flicker model: spectrum, statistics, seeds, frame rates, serialisation."""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.flicker import spectrum
from caustic_cones.flicker.model import FlickerModel, _shutter_average


@pytest.fixture(scope="module")
def model(flame_analysis):
    return FlickerModel.from_analysis(flame_analysis)


def test_model_keeps_the_analysis_spectrum_and_statistics(model, flame_analysis):
    dominant, peak = model.dominant_peak()
    assert abs(dominant - flame_analysis.dominant_frequency_hz) < 0.01
    assert_allclose(peak, flame_analysis.psd_peak_height, rtol=1e-6)
    # AR(Burg) spectra integrate to the sample variance
    assert_allclose(model.variances()[0], flame_analysis.brightness.var(), rtol=1e-3)
    covariance = model.covariance()
    correlation = covariance[0, 1] / np.sqrt(covariance[0, 0] * covariance[1, 1])
    assert_allclose(correlation, np.corrcoef(flame_analysis.brightness, flame_analysis.height_px)[0, 1], atol=0.03)


@pytest.mark.slow
def test_long_synthesized_series_has_the_model_spectrum(model):
    frames = 100_000
    series = model.synthesize(frames, [123])
    b = series["brightness"][0]
    assert b.shape == (frames,)
    # independent estimate of the synthesized spectrum: Welch, compared band by band
    f, welch = spectrum.welch_psd(b, model.fps, nperseg=512)
    target = model.brightness_psd(f)
    edges = np.arange(1.0, model.fps / 2 - 1.0, 4.0)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (f >= lo) & (f < hi)
        assert_allclose(welch[band].mean(), target[band].mean(), rtol=0.10, err_msg=f"band {lo}-{hi} Hz")
    a, s2 = spectrum.fit_ar(b)
    dominant, peak = spectrum.dominant_peak(a, s2, model.fps)
    model_dominant, model_peak = model.dominant_peak()
    assert abs(dominant - model_dominant) < 0.15
    assert_allclose(peak, model_peak, rtol=0.10)
    assert_allclose(b.mean(), model.means[0], atol=0.005)
    assert_allclose(b.var(), model.variances()[0], rtol=0.05)
    covariance = model.covariance()
    assert_allclose(np.corrcoef(b, series["height_px"][0])[0, 1],
                    covariance[0, 1] / np.sqrt(covariance[0, 0] * covariance[1, 1]), atol=0.02)
    assert_allclose(series["height_px"][0].mean(), model.height_mean_px * model.means[1], rtol=0.01)


def test_seeds_reproduce_bit_for_bit_and_differ_between_lamps(model):
    one = model.synthesize(700, [5, 6, 7])
    again = model.synthesize(700, [7, 5])
    for key in one:
        assert np.array_equal(one[key][0], again[key][1]) and np.array_equal(one[key][2], again[key][0])
    serialised = FlickerModel.from_dict(json.loads(json.dumps(model.to_dict())))
    assert np.array_equal(serialised.synthesize(700, [6])["brightness"][0], one["brightness"][1])
    assert abs(np.corrcoef(one["brightness"][0], one["brightness"][1])[0, 1]) < 0.2
    assert np.all(one["brightness"] >= 0)


def test_slower_frame_rate_is_shutter_averaged(model):
    fine = model.synthesize(2400, [3])["brightness"][0]
    coarse = model.synthesize(480, [3], fps=24)["brightness"][0]
    # 24 fps frames are means of 5 consecutive 120 fps samples of the same realisation
    assert_allclose(coarse, fine[:2400].reshape(480, 5).mean(axis=1), rtol=1e-9)
    # sample m (value m) held over [m, m + 1): integral of floor(t) from 0 to p is k(k-1)/2 + k(p-k), k = floor p
    ramp = np.arange(12.0)[None, :, None]
    p = np.arange(9) * 4.0 / 3.0
    k = np.floor(p)
    integral = k * (k - 1) / 2 + k * (p - k)
    assert_allclose(_shutter_average(ramp, 4.0, 3.0, 8)[0, :, 0], np.diff(integral) / (4.0 / 3.0))
    with pytest.raises(InputError, match="faster"):
        model.synthesize(10, [1], fps=240)


@pytest.mark.parametrize("change, key", [
    (lambda d: d.pop("marginals"), "marginals"),
    (lambda d: d.update(kind="other"), "kind"),
    (lambda d: d.update(coefficients=[[1, 2]]), "coefficients"),
    (lambda d: d.update(innovation_covariance=np.zeros((4, 4)).tolist()), "innovation_covariance"),
    (lambda d: d.update(fps=-1), "fps"),
])
def test_bad_model_dicts_name_the_key(model, change, key):
    data = json.loads(json.dumps(model.to_dict()))
    change(data)
    with pytest.raises(InputError, match=key):
        FlickerModel.from_dict(data)
