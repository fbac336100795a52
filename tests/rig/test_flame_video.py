"""The flame video generator: determinism, the truth it returns, and what the frames contain."""
import hashlib
import math
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.rig import flame_video


def _toml_dump(table, prefix=""):
    """Minimal TOML writer for the truth dict (strings, numbers, lists, nested tables)."""
    lines, tables = [], []
    for key, value in table.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, str):
            lines.append(f'{key} = "{value}"')
        else:
            lines.append(f"{key} = {value!r}")
    for key, value in tables:
        lines.append(f"[{prefix}{key}]")
        lines.append(_toml_dump(value, prefix=f"{prefix}{key}."))
    return "\n".join(lines)


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    digests, truths = [], []
    for name, seed in (("a", 7), ("b", 7), ("c", 8)):
        path = tmp_path / f"{name}.mp4"
        truths.append(flame_video.write_flame_video(path, fps=60, seconds=0.5, size=[64, 64], seed=seed))
        digests.append(hashlib.sha256(path.read_bytes()).hexdigest())
    assert digests[0] == digests[1] and digests[0] != digests[2]
    assert truths[0] == truths[1]
    assert truths[0]["dominant_frequency_hz"] != truths[2]["dominant_frequency_hz"]
    assert list(tmp_path.iterdir()) and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_truth_is_toml_and_consistent(tmp_path):
    truth = flame_video.write_flame_video(tmp_path / "f.mp4", fps=120, seconds=1, size=[64, 64], seed=11)
    assert tomllib.loads(_toml_dump(truth)) == truth
    assert 5.0 <= truth["dominant_frequency_hz"] <= 15.0
    # the analytic PSD peaks at the dominant frequency and integrates to the variance
    f = np.linspace(1e-4, truth["fps"] / 2, 200001)
    s = flame_video.brightness_psd(f, truth)
    in_band = f > 2.0
    assert abs(f[in_band][np.argmax(s[in_band])] - truth["dominant_frequency_hz"]) < 1e-3
    assert_allclose(np.trapz(s, f), truth["brightness_variance"], rtol=2e-3)
    assert_allclose(truth["psd_peak_height"], s[in_band].max(), rtol=1e-6)
    assert truth["max_pixel_before_noise"] < 255


def test_series_statistics_match_the_analytic_process():
    params, series = flame_video.flame_series(seed=5, fps=120, frames=400_000)
    assert_allclose(series["brightness"].var(), params["brightness_sd"] ** 2, rtol=0.05)
    c = np.corrcoef(series["brightness"], series["height_px"])[0, 1]
    assert_allclose(c, params["brightness_height_correlation"], atol=0.01)
    assert_allclose(series["height_px"].std() / series["height_px"].mean(), params["height_sd_relative"], rtol=0.05)


def test_frames_integrate_to_the_brightness(tmp_path):
    """Frame folder output: the background-subtracted luma sum of each frame follows b(t)."""
    import cv2

    fps, seconds, seed = 60, 1, 3
    flame_video.write_flame_video(tmp_path / "frames", fps=fps, seconds=seconds, size=[96, 96], seed=seed)
    params, series = flame_video.video_series(seed, fps, fps * seconds, (96, 96))
    files = sorted((tmp_path / "frames").glob("*.png"))
    assert len(files) == fps * seconds
    sums = []
    for file in files:
        gray = cv2.cvtColor(cv2.imread(str(file)), cv2.COLOR_BGR2GRAY).astype(float)
        sums.append((gray - np.median(gray)).sum())
    relative = np.array(sums) / np.mean(sums)
    assert_allclose(relative, series["brightness"] / series["brightness"].mean(), atol=0.03)


def test_bad_arguments(tmp_path):
    with pytest.raises(InputError, match="suffix|must end"):
        flame_video.write_flame_video(tmp_path / "f.gif", fps=60, seconds=1, size=[64, 64], seed=1)
    with pytest.raises(InputError, match="fps"):
        flame_video.write_flame_video(tmp_path / "f.mp4", fps=0, seconds=1, size=[64, 64], seed=1)
    assert not list(tmp_path.iterdir())
