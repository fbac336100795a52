"""core.interrupts and core.atomic.staged_files: a signal never lands where it would half-write or crash, and
ends a block Python cannot interrupt (a render) at once.

Each test installs the CLI's handlers in this process and sends itself the signal, so the moment
is exact (the kill tests of the verbs, in tests/bad_input/test_kills.py, cannot choose it so finely).
"""
import os
import signal
import sys
import time

import pytest

from caustic_cones.core import atomic, interrupts


@pytest.fixture
def handlers():
    previous = interrupts.install()
    yield
    interrupts.restore(previous)


def test_a_signal_in_a_held_block_is_raised_when_the_block_has_run_to_its_end(handlers):
    steps = []
    with pytest.raises(interrupts.Interrupted) as caught:
        with interrupts.held():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
            steps.append("after the signal")
    assert steps == ["after the signal"] and caught.value.signum == signal.SIGTERM


def test_outside_a_held_block_the_signal_is_raised_at_once(handlers):
    with pytest.raises(interrupts.Interrupted) as caught:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)
        pytest.fail("not interrupted")
    assert caught.value.signum == signal.SIGINT


def test_a_signal_during_an_import_is_delivered_again_once_the_import_is_done(handlers, tmp_path, monkeypatch):
    (tmp_path / "slow_extension.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(0.2)\nLOADED = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(interrupts.Interrupted):
        import slow_extension  # noqa: F401
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            time.sleep(0.01)
        pytest.fail("the interrupt was lost")
    assert sys.modules["slow_extension"].LOADED


def _files(folder):
    return {os.path.relpath(os.path.join(d, f), folder): open(os.path.join(d, f)).read()
            for d, _, names in os.walk(folder) for f in names}


def _previous(tmp_path):
    final = tmp_path / "fits"
    (final / "measured").mkdir(parents=True)
    (final / "round-none.json").write_text("previous")
    (final / "measured" / "a.exr").write_text("previous map")
    (final / "other-group.json").write_text("not this run's")
    return final


def _stage(stage):
    os.makedirs(os.path.join(stage, "measured"))
    for name in ("round-none.json", "round-none.ies", os.path.join("measured", "a.exr")):
        with open(os.path.join(stage, name), "w") as stream:
            stream.write("new")


def test_staged_files_replace_the_run_s_files_and_keep_the_others(tmp_path):
    final = _previous(tmp_path)
    with atomic.staged_files(final) as (stage,):
        _stage(stage)
        assert _files(final)["round-none.json"] == "previous"
    assert _files(final) == {"round-none.json": "new", "round-none.ies": "new", "measured/a.exr": "new",
                             "other-group.json": "not this run's"}
    assert sorted(os.listdir(tmp_path)) == ["fits"]


def test_a_failure_before_the_move_leaves_the_previous_files(tmp_path):
    final = _previous(tmp_path)
    before = _files(final)
    with pytest.raises(RuntimeError):
        with atomic.staged_files(final) as (stage,):
            _stage(stage)
            raise RuntimeError("the run failed")
    assert _files(final) == before and sorted(os.listdir(tmp_path)) == ["fits"]


def test_a_signal_while_the_files_are_moved_leaves_the_complete_new_set(handlers, tmp_path, monkeypatch):
    final = _previous(tmp_path)
    replace = os.replace
    moved = []

    def replace_then_signal(source, target):
        if not moved:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
        moved.append(target)
        replace(source, target)

    monkeypatch.setattr(atomic.os, "replace", replace_then_signal)
    with pytest.raises(interrupts.Interrupted):
        with atomic.staged_files(final) as (stage,):
            _stage(stage)
    assert len(moved) == 3
    assert _files(final)["round-none.json"] == _files(final)["measured/a.exr"] == "new"
    assert sorted(os.listdir(tmp_path)) == ["fits"]


AT_ONCE = """
import os, sys, time
from caustic_cones.core import interrupts
interrupts.install()
folder, stray = sys.argv[1], sys.argv[2]
os.makedirs(os.path.join(folder, "deep"))
open(os.path.join(folder, "deep", "half.exr"), "w").close()
open(stray, "w").close()
with interrupts.exits_at_once(folder, stray):
    print("blocked", flush=True)
    time.sleep(30)       # stands for a render: the main thread in C code, the GIL released
print("the block ran to its end", flush=True)
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_an_exits_at_once_block_ends_the_process_at_once_without_its_temporaries(tmp_path, signum):
    import subprocess

    folder, stray = tmp_path / "render", tmp_path / "file.blend@"
    process = subprocess.Popen([sys.executable, "-c", AT_ONCE, str(folder), str(stray)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "blocked\n"
    sent = time.monotonic()
    process.send_signal(signum)
    out, err = process.communicate(timeout=20)
    assert time.monotonic() - sent < 2.0
    assert process.returncode == 128 + signum, err
    assert err == interrupts.message(signum) + "\n" and out == ""
    assert sorted(os.listdir(tmp_path)) == []


def test_an_exits_at_once_block_without_a_signal_runs_and_leaves_the_wakeup_descriptor_as_it_was(handlers, tmp_path):
    before = signal.set_wakeup_fd(-1)
    signal.set_wakeup_fd(before)
    with interrupts.exits_at_once(str(tmp_path)):
        (tmp_path / "kept").write_text("written inside the block")
    assert (tmp_path / "kept").read_text() == "written inside the block"
    assert signal.set_wakeup_fd(before) == before



def test_the_process_ends_even_when_its_stderr_has_gone(tmp_path):
    """A caller that has gone (its end of the stderr pipe closed) must not keep a render going: the line cannot be
    written, the process still ends."""
    import subprocess

    folder, stray = tmp_path / "render", tmp_path / "file.blend@"
    process = subprocess.Popen([sys.executable, "-c", AT_ONCE, str(folder), str(stray)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "blocked\n"
    process.stderr.close()
    process.send_signal(signal.SIGTERM)
    try:
        status = process.wait(timeout=5)
    finally:
        process.kill()
    assert status == 128 + signal.SIGTERM
    assert sorted(os.listdir(tmp_path)) == []


def test_a_signal_while_a_temporary_folder_is_made_does_not_leave_it(handlers, tmp_path, monkeypatch):
    made = []
    mkdtemp = interrupts.tempfile.mkdtemp

    def mkdtemp_then_signal(prefix):
        made.append(mkdtemp(prefix=prefix, dir=tmp_path))
        os.kill(os.getpid(), signal.SIGINT)      # after the folder exists, before the caller knows its name
        time.sleep(0.01)
        return made[-1]

    monkeypatch.setattr(interrupts.tempfile, "mkdtemp", mkdtemp_then_signal)
    with pytest.raises(interrupts.Interrupted):
        with interrupts.temporary_folder("render-"):
            pytest.fail("the block ran after the signal")
    assert made and os.listdir(tmp_path) == []


def test_the_line_reaches_the_command_s_stderr_while_a_block_has_captured_descriptor_2(tmp_path):
    import subprocess

    captured_mid_block = AT_ONCE.replace("with interrupts.exits_at_once(folder, stray):",
                                         "from caustic_cones.core.stdio import captured\n"
                                         "with captured(2), interrupts.exits_at_once(folder, stray):")
    process = subprocess.Popen([sys.executable, "-c", captured_mid_block, str(tmp_path / "render"),
                                str(tmp_path / "stray")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "blocked\n"
    process.send_signal(signal.SIGINT)
    try:
        out, err = process.communicate(timeout=5)
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGINT
    assert err == interrupts.message(signal.SIGINT) + "\n"


INSIDE_AN_OUTPUT = """
import os, sys, time
from caustic_cones.core import atomic, interrupts
interrupts.install()
out = sys.argv[1]
with atomic.replacing_file(out) as temporary:
    open(temporary + "@", "w").close()          # as Blender's save begins
    with interrupts.exits_at_once(temporary, temporary + "@"):
        print("blocked", flush=True)
        time.sleep(30)
"""


def test_an_exit_at_once_inside_an_output_removes_its_lock_and_staging_and_keeps_the_previous_file(tmp_path):
    import subprocess

    out = tmp_path / "hall.blend"
    out.write_text("the previous hall")
    process = subprocess.Popen([sys.executable, "-c", INSIDE_AN_OUTPUT, str(out)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "blocked\n"
    assert len(os.listdir(tmp_path)) == 3            # the file, its lock, the staged save
    process.send_signal(signal.SIGTERM)
    try:
        process.communicate(timeout=5)
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGTERM
    assert os.listdir(tmp_path) == ["hall.blend"] and out.read_text() == "the previous hall"


ARMING = """
import os, signal, sys, threading, time
from caustic_cones.core import interrupts
interrupts.install()
start = threading.Thread.start

def start_then_a_signal(thread):       # the signal lands as the watcher has just started
    start(thread)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(0.05)

threading.Thread.start = start_then_a_signal
try:
    with interrupts.exits_at_once():
        time.sleep(30)
except interrupts.Interrupted as error:      # as the CLI does
    print("the command's own line", flush=True)
    print(interrupts.message(error.signum), file=sys.stderr, flush=True)
    sys.exit(128 + error.signum)
"""


def test_a_signal_while_the_watcher_is_armed_ends_the_run_once():
    """The watcher ends it, alone: the command does not also take the signal (two lines, two endings)."""
    import subprocess

    result = subprocess.run([sys.executable, "-c", ARMING], capture_output=True, text=True, timeout=20)
    assert result.returncode == 128 + signal.SIGTERM
    assert result.stderr == interrupts.message(signal.SIGTERM) + "\n" and result.stdout == ""
