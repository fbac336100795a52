"""Flicker analysis of flame videos against the generator's truth.

Two kinds of truth: the analytic process (dominant frequency, PSD peak, variance of
the stationary process) and the realised series that went into the video, which
`flame_video.video_series(seed, ...)` regenerates exactly.  A 10 s sample of the
process scatters around the analytic values (variance and PSD peak by ~20-30 %,
dominant frequency by ~0.25 Hz rms), so the issue's checks (dominant frequency within 0.5 Hz,
PSD peak height and brightness variance within 10 %) compare the video's analysis
with the same estimators applied to the true series: that is what the measurement
must recover.  Against the analytic process the 10 s videos are checked at the
sampling scatter (dominant frequency within SAMPLE_SCATTER_HZ), and the estimators
alone meet the issue's tolerances against the analytic values on 10^5-frame series.
"""
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.flicker import spectrum
from caustic_cones.flicker.analyze import FlickerAnalysis, analyze_video, measure_frame
from caustic_cones.rig import flame_video

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

CAPTURES = Path(__file__).resolve().parents[2] / "captures"
# The AR(16) dominant frequency of a 10 s, 120 fps sample of flame_video's process
# scatters around the analytic peak with sd 0.21 Hz (max 0.58 Hz over seeds 0..99,
# measured on the true series, no video); 1 Hz is ~5 sd.
SAMPLE_SCATTER_HZ = 1.0


def _truth_series(truth):
    _, series = flame_video.video_series(truth["seed"], truth["fps"], truth["frames"], truth["size"])
    return series


def _estimates(brightness, fps):
    """(dominant Hz, AR peak height, variance) of a relative-brightness series."""
    relative = brightness / brightness.mean()
    a, s2 = spectrum.fit_ar(relative)
    dominant, peak = spectrum.dominant_peak(a, s2, fps)
    return dominant, peak, relative.var()


def _check_against_truth(analysis, truth):
    series = _truth_series(truth)
    assert len(analysis) == truth["frames"] and analysis.fps == truth["fps"]
    dominant, peak, variance = _estimates(series["brightness"], truth["fps"])
    assert abs(analysis.dominant_frequency_hz - dominant) <= 0.5
    assert abs(analysis.dominant_frequency_hz - dominant) <= 0.05        # what it actually reaches
    assert abs(analysis.dominant_frequency_hz - truth["dominant_frequency_hz"]) <= SAMPLE_SCATTER_HZ
    assert_allclose(analysis.psd_peak_height, peak, rtol=0.10)
    assert_allclose(analysis.brightness.var(), variance, rtol=0.10)
    assert_allclose(analysis.brightness.var(), truth["sample"]["brightness_variance"], rtol=0.10)
    # the shape channels: relative height spread, brightness-height correlation, lean tracks the truth
    cv_measured = analysis.height_px.std() / analysis.height_px.mean()
    cv_true = series["height_px"].std() / series["height_px"].mean()
    assert_allclose(cv_measured, cv_true, rtol=0.10)
    assert_allclose(np.corrcoef(analysis.brightness, analysis.height_px)[0, 1],
                    truth["sample"]["brightness_height_correlation"], atol=0.05)
    assert np.corrcoef(analysis.lean_px, series["lean_px"])[0, 1] > 0.95
    assert np.corrcoef(analysis.brightness, series["brightness"])[0, 1] > 0.99


def test_video_analysis_recovers_the_truth(flame_analysis, flame_clip):
    _check_against_truth(flame_analysis, flame_clip[1])


def test_analysis_round_trips_through_json(flame_analysis, tmp_path):
    flame_analysis.save_json(tmp_path / "series.json")
    again = FlickerAnalysis.load_json(tmp_path / "series.json")
    assert again.to_dict() == flame_analysis.to_dict()
    assert again.dominant_frequency_hz == flame_analysis.dominant_frequency_hz


def _capture_truths():
    found = []
    for folder in sorted(CAPTURES.glob("*/")):
        truth_file, video = folder / "truth.toml", folder / "flame.mp4"
        if truth_file.is_file() and video.is_file():
            table = tomllib.loads(truth_file.read_text()).get("flame_video")
            if table and "dominant_frequency_hz" in table:
                found.append(pytest.param(video, table, id=folder.name))
    return found


CAPTURE_TRUTHS = _capture_truths()


@pytest.mark.skipif(not CAPTURE_TRUTHS, reason="no captures/*/flame.mp4 with a [flame_video] truth yet")
@pytest.mark.parametrize("video, truth", CAPTURE_TRUTHS)
def test_committed_capture_videos(video, truth):
    _check_against_truth(analyze_video(video), truth)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_estimators_against_the_analytic_spectrum(seed):
    """On 10^5 frames (14 min) the sample scatter is small: the AR estimates meet the analytic truth."""
    fps, frames = 120, 100_000
    params, series = flame_video.flame_series(seed, fps, frames)
    truth = {"fps": fps, "psd": {k: params[k] for k in ("brightness_sd", "pole_radius", "pole_angle_rad",
                                                         "resonant_fraction")}}
    dominant, peak, variance = _estimates(series["brightness"], fps)
    assert abs(dominant - params["dominant_frequency_hz"]) <= 0.1
    assert_allclose(peak, flame_video.brightness_psd(params["dominant_frequency_hz"], truth), rtol=0.10)
    assert_allclose(variance, params["brightness_sd"] ** 2, rtol=0.10)


def test_frame_folder_input(tmp_path):
    truth = flame_video.write_flame_video(tmp_path / "frames", fps=60, seconds=4, size=[96, 96], seed=9)
    analysis = analyze_video(tmp_path / "frames", fps=60)
    series = _truth_series(truth)
    assert len(analysis) == 240 and analysis.fps == 60
    assert_allclose(analysis.brightness, series["brightness"] / series["brightness"].mean(), atol=0.02)


def test_segmentation_is_robust_to_noise_and_a_distractor():
    """Heavy sensor noise, a bright background gradient and a small hot spot change little."""
    rng = np.random.default_rng(0)
    flame = flame_video.render_flame(90.0, 28.0, 6.0, (256, 256), 210) * 200.0
    clean = np.clip(np.rint(flame + 6.0), 0, 255).astype(np.uint8)
    noisy = flame + 30.0 + 20.0 * np.linspace(0, 1, 256)[None, :, None] + rng.normal(0, 6.0, flame.shape)
    noisy[30:34, 30:34] = 250.0                            # a 4 x 4 px hot spot (reflection, dead pixel)
    noisy = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    a, b = measure_frame(clean), measure_frame(noisy)
    assert_allclose(b["height_px"], a["height_px"], rtol=0.05)
    assert_allclose(b["width_px"], a["width_px"], rtol=0.10)
    assert_allclose(b["brightness"], a["brightness"], rtol=0.05)
    assert abs(b["lean_px"] - a["lean_px"]) < 1.5
    assert measure_frame(np.clip(rng.normal(20, 6, (128, 128, 3)), 0, 255).astype(np.uint8)) is None
