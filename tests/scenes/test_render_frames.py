"""The `render` verb: a baked file's frames spread over a LocalCluster through scenes/render.py, each frame one
atomic file equal to render.py's own, frames already there skipped, bad arguments refused before any render."""
import os
import subprocess
import sys

import numpy as np
import pytest

from caustic_cones.core.exr import read_exr

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RENDER = ["--engine", "cycles", "--samples", "2", "--resolution", "24x16", "--format", "exr"]


def _run(*args, module=True):
    command = [sys.executable, "-m", "caustic_cones", *args] if module else [sys.executable, *args]
    return subprocess.run([*command], cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    path = tmp_path_factory.mktemp("hall") / "hall.blend"
    result = _run("mosque", "--section", "test", "--jar-lamps", "--bake", "--out", str(path))
    assert result.returncode == 0, result.stderr
    return path


def test_frames_on_workers_are_render_py_frames_written_once(baked, tmp_path):
    out = tmp_path / "frames"
    result = _run("render", str(baked), "--frames", "1-3", "--out", str(out), "--workers", "2", *RENDER)
    assert result.returncode == 0, result.stderr
    assert "3 of 3 frames" in result.stdout and "(3 rendered, 0 already there)" in result.stdout
    assert sorted(os.listdir(out)) == ["hall_0001.exr", "hall_0002.exr", "hall_0003.exr"]
    direct = tmp_path / "direct"
    reference = _run(os.path.join(ROOT, "scenes", "render.py"), str(baked), "--frames", "2", "--out", str(direct),
                     *RENDER, module=False)
    assert reference.returncode == 0, reference.stderr
    expected = read_exr(str(direct / "hall_0002.exr"))
    assert expected[..., :3].mean() > 0
    np.testing.assert_allclose(read_exr(str(out / "hall_0002.exr")), expected, rtol=1e-5, atol=1e-7)
    (out / "hall_0002.exr").unlink()
    again = _run("render", str(baked), "--frames", "1-3", "--out", str(out), "--workers", "1", *RENDER)
    assert again.returncode == 0, again.stderr
    assert "(1 rendered, 2 already there)" in again.stdout
    np.testing.assert_allclose(read_exr(str(out / "hall_0002.exr")), expected, rtol=1e-5, atol=1e-7)
    assert not [name for name in os.listdir(tmp_path) if name.startswith(".")]


@pytest.mark.parametrize("args, fragment", [
    (["--frames", "3-1"], "--frames: range '3-1' ends before it starts"),
    (["--frames", "1", "--engine", "povray"], "--engine: expected one of"),
    (["--frames", "1", "--chunk", "0"], "--chunk must be in"),
    (["--frames", "1", "--workers", "0"], "--workers must be in"),
])
def test_bad_arguments_are_one_line_before_any_render(baked, tmp_path, args, fragment):
    result = _run("render", str(baked), "--out", str(tmp_path / "frames"), *args)
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: ") and fragment in result.stderr
    assert os.listdir(tmp_path) == []
