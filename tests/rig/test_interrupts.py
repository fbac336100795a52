"""`rig` interrupted by SIGINT or SIGTERM at several moments: nothing half-written, nothing half-trusted.

Mitsuba catches SIGINT while it renders (it cancels the pass and returns a partial image),
and a process started as a background job inherits SIGINT ignored; both once made an
interrupted run exit 0 with a partial capture in place of the previous folder. Each case
runs the real command in a subprocess on a small apparatus (32 px map, 1 s flame video)
so a run lasts seconds, and interrupts it at a moment read from its own progress output.
"""
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from caustic_cones.core.apparatus import DEFAULT_PATH
from caustic_cones.core.atomic import MANIFEST, replacing_folder
from caustic_cones.rig.captures import is_complete
from interrupting import ROOT, error_lines, finish, start, wait_for

pytestmark = pytest.mark.slow    # (runs rig in subprocesses, light tracing: `make check` leaves it out)

CONFIG = "round-high-fifteen_inch"
SECOND = "cone-none-ground"


def _small_apparatus(folder):
    text = Path(DEFAULT_PATH).read_text()
    text, n_res = re.subn(r"(?m)^resolution = 256", "resolution = 32", text)
    text, n_sec = re.subn(r"(?m)^seconds = 10\b", "seconds = 1", text)
    assert n_res == 1 and n_sec == 1, "captures/apparatus.toml changed: update this test's edits"
    path = folder / "apparatus.toml"
    path.write_text(text)
    return path


def _previous_folder(out):
    """An earlier, unfinished capture of the tool's in the way of the run (the rig re-renders it); must survive."""
    folder = out / CONFIG
    with replacing_folder(folder) as temporary:
        Path(temporary, "sentinel.txt").write_text("previous capture")
    return folder


def _start(apparatus, out, *configs, budget, ignore_sigint=False):
    args = ["rig", "--apparatus", apparatus, "--out", out, "--budget", budget, "--target-noise", "1e-6"]
    for config in configs:
        args += ["--config", config]
    return start(*args, ignore_sigint=ignore_sigint)


@pytest.fixture
def small(tmp_path):
    pytest.importorskip("mitsuba")
    return _small_apparatus(tmp_path), tmp_path / "captures"


# (what to wait for before the signal, the signal, the exit status, the tracing budget in seconds)
MOMENTS = {
    "before the renderer is loaded": (rb"start", signal.SIGINT, 130, 600),
    "during light tracing": (rb"pass \d+ noise", signal.SIGINT, 130, 600),
    "during light tracing, SIGTERM": (rb"pass \d+ noise", signal.SIGTERM, 143, 600),
    "while the photographs are made": (rb"photographs and flame video", signal.SIGINT, 130, 1),
}


@pytest.mark.parametrize("moment", MOMENTS)
def test_an_interrupt_leaves_the_previous_folder_untouched_and_exits_non_zero(small, moment):
    apparatus, out = small
    previous = _previous_folder(out)
    pattern, signum, status, budget = MOMENTS[moment]
    process = _start(apparatus, out, CONFIG, budget=budget)
    seen = wait_for(process, pattern)
    process.send_signal(signum)
    code, stderr = finish(process, seen)
    assert code == status, stderr[-800:]
    assert len(error_lines(stderr)) == 1 and "interrupted" in error_lines(stderr)[0], stderr[-800:]
    assert sorted(os.listdir(out)) == [CONFIG], "a temporary folder was left behind"
    assert sorted(os.listdir(previous)) == [MANIFEST, "sentinel.txt"]
    assert (previous / "sentinel.txt").read_text() == "previous capture"


def test_sigint_stops_a_run_started_with_sigint_ignored(small):
    apparatus, out = small
    process = _start(apparatus, out, CONFIG, budget=600, ignore_sigint=True)
    seen = wait_for(process, rb"start")
    process.send_signal(signal.SIGINT)
    code, stderr = finish(process, seen)
    assert code == 130, stderr[-800:]
    assert os.listdir(out) == []


def test_finished_configurations_are_kept_and_the_one_in_progress_is_not_written(small):
    apparatus, out = small
    process = _start(apparatus, out, CONFIG, SECOND, budget=1)
    seen = wait_for(process, rf"2/2 {SECOND} pass \d+".encode())
    process.send_signal(signal.SIGINT)
    code, stderr = finish(process, seen)
    assert code == 130, stderr[-800:]
    assert sorted(os.listdir(out)) == [CONFIG] and is_complete(str(out / CONFIG))
    # the next run skips the finished one and renders the other
    again = subprocess.run([sys.executable, "-m", "caustic_cones", "rig", "--apparatus", str(apparatus),
                            "--out", str(out), "--budget", "1", "--config", CONFIG, "--config", SECOND],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "skipping 1" in again.stderr, again.stderr[-800:]
    assert is_complete(str(out / SECOND))
    # a finished capture is trusted only while its manifest checks: junk floor.exr, a deleted photo
    (out / CONFIG / "floor.exr").write_bytes(b"junk")
    next((out / SECOND / "photos").glob("*.jpg")).unlink()
    third = _run(apparatus, out, CONFIG, SECOND)
    assert third.returncode == 0, third.stderr[-800:]
    assert f"{CONFIG}: redone (floor.exr has another size" in third.stderr, third.stderr[-800:]
    assert re.search(rf"{SECOND}: redone \(photos/\S+\.jpg is missing\)", third.stderr), third.stderr[-800:]
    assert is_complete(str(out / CONFIG)) and is_complete(str(out / SECOND))


def _run(apparatus, out, *configs):
    args = [sys.executable, "-m", "caustic_cones", "rig", "--apparatus", str(apparatus), "--out", str(out),
            "--budget", "1"]
    for config in configs:
        args += ["--config", config]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_a_folder_the_rig_did_not_write_is_refused_before_the_render(small):
    apparatus, out = small
    folder = out / CONFIG
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("a user's notes")
    result = _run(apparatus, out, CONFIG)
    assert result.returncode == 2 and "pass" not in result.stderr, result.stderr[-800:]
    assert error_lines(result.stderr) == [f"error: will not replace the folder {folder}: it holds notes.txt, which "
                                          f"this tool did not write there; choose another output or move that "
                                          f"folder away"]
    assert sorted(os.listdir(out)) == [CONFIG] and os.listdir(folder) == ["notes.txt"]


def test_two_runs_into_one_capture_do_not_interleave(small):
    """The second run refuses the capture the first is writing; the finished one has no stray staging file."""
    apparatus, out = small
    first = _start(apparatus, out, CONFIG, budget=1)
    wait_for(first, rb"pass \d+ noise")
    second = _run(apparatus, out, CONFIG)
    code, stderr = finish(first, b"")
    assert code == 0, stderr[-800:]
    assert second.returncode == 2, second.stderr[-800:]
    assert "is being written by another run (pid " in error_lines(second.stderr)[0], second.stderr[-800:]
    assert sorted(os.listdir(out)) == [CONFIG] and is_complete(str(out / CONFIG))
    stray = [p for p in (out / CONFIG).rglob(".tmp-*")]
    assert not stray, stray


def test_a_cancelled_pass_is_refused_not_returned():
    """The renderer's own cancel (what its SIGINT handler does) makes the pass raise, not return."""
    pytest.importorskip("mitsuba")
    import threading

    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.rig import tracer
    scene = tracer.build_scene(load_apparatus().configuration("round", "high", "fifteen_inch"), 1.2, 256, 64, 1)
    timer = threading.Timer(0.2, scene.integrator().cancel)
    timer.start()
    with pytest.raises(tracer.RenderInterrupted):
        tracer.render_irradiance(scene, 1)
    timer.join()
    assert tracer.render_irradiance(tracer.build_scene(
        load_apparatus().configuration("round", "high", "fifteen_inch"), 1.2, 16, 1, 1), 2).max() > 0
