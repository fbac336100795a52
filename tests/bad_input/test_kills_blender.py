"""`mosque --out`, `lux-map` and `floor-map --engine cycles` killed by SIGINT or SIGTERM at several moments:
the previous .blend, lux map and floor map stay byte for byte, nothing temporary is left (beside the outputs
or in TMPDIR, where the renders and Blender's session folder go), one `error: interrupted` line, and a
signal during a render or a save stops the run within STOP_BOUND_S (Blender runs no Python while it renders:
caustic_cones.core.interrupts ends the process from a thread).

The moments are read from the verbs' progress lines on stderr, or are the appearance of the
temporary file, render folder or staging folder their outputs are written into before they replace the old ones.
"""
import glob
import os
import signal
import subprocess
import sys
import time

import pytest

from interrupting import ROOT, STATUS, error_lines, interrupt, start, tree, wait_for

pytestmark = pytest.mark.slow    # (runs mosque and lux-map in subprocesses: `make check` leaves it out)

pytest.importorskip("bpy")

STOP_BOUND_S = 10.0      # generous for a loaded 2-core machine; measured: tens of milliseconds


def _check(code, output, signum, folder, before, temporary=None):
    assert code == STATUS[signum], output[-1500:]
    lines = error_lines(output)
    assert len(lines) == 1 and "interrupted" in lines[0], output[-1500:]
    assert "Traceback" not in output, output[-1500:]
    assert tree(folder) == before, "the previous outputs changed or a temporary file was left"
    parent = os.path.dirname(folder)
    assert not [n for n in os.listdir(parent) if n.startswith(".tmp-")], os.listdir(parent)
    if temporary is not None:
        assert os.listdir(temporary) == [], "a render folder or Blender's session folder was left in TMPDIR"


def _timed_interrupt(process, signum, seen):
    sent = time.monotonic()
    try:
        code, output = interrupt(process, signum, seen)
    except subprocess.TimeoutExpired:
        process.kill()          # (a render that did not stop would run on for minutes)
        process.communicate()
        raise AssertionError(f"the run did not stop within {time.monotonic() - sent:.0f} s of the signal") from None
    stopped = time.monotonic() - sent
    assert stopped < STOP_BOUND_S, (stopped, output[-1500:])
    return code, output


def _appears(pattern):
    return lambda: bool(glob.glob(pattern))


def _folders(tmp_path, name, previous):
    """(the outputs' folder holding the ``previous`` {name: bytes}, a TMPDIR of the run's own)."""
    folder, temporary = tmp_path / name, tmp_path / "tmpdir"
    folder.mkdir()
    temporary.mkdir()
    for file, content in previous.items():
        (folder / file).write_bytes(content)
    return folder, temporary


def _temporary_in(folder):
    return lambda: any(name.startswith(".tmp-") for name in os.listdir(folder))


MOSQUE_MOMENTS = {
    "while the hall is built, SIGINT": (rb"mosque: building the hall", None, signal.SIGINT),
    "while the jar lamps are placed, SIGTERM": (rb"mosque: placing jar lamps", None, signal.SIGTERM),
    "while the polycandela are placed, SIGINT to a background job": (rb"mosque: placing polycandela", None,
                                                                     signal.SIGINT),
    "while the .blend is written, SIGTERM": (None, "temporary", signal.SIGTERM),
    "while the .blend is written, SIGINT": (None, "temporary", signal.SIGINT),
}


@pytest.mark.parametrize("moment", MOSQUE_MOMENTS)
def test_mosque_interrupted_keeps_the_previous_file(tmp_path, moment):
    folder, temporary = _folders(tmp_path, "scenes", {"cordoba.blend": b"the previous hall"})
    pattern, path, signum = MOSQUE_MOMENTS[moment]
    before = tree(folder)
    process = start("mosque", "--out", folder / "cordoba.blend", "--section", "full", "--jar-lamps", "--polycandela",
                    ignore_sigint="background" in moment, env={"TMPDIR": str(temporary)})
    seen = wait_for(process, pattern, path=path and _temporary_in(folder), timeout=300)
    code, output = (_timed_interrupt if path else interrupt)(process, signum, seen)
    _check(code, output, signum, str(folder), before, temporary)


@pytest.fixture(scope="module")
def hall_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("hall") / "hall.blend"
    built = subprocess.run([sys.executable, "-m", "caustic_cones", "mosque", "--out", str(path), "--section", "test",
                            "--jar-lamps", "--lamp-spacing", "6"], cwd=ROOT, capture_output=True, text=True,
                           timeout=300)
    assert built.returncode == 0, built.stderr[-1500:]
    return path


LUX_MOMENTS = {
    "while the plane is set up, SIGINT": (rb"lux-map: rendering", None, signal.SIGINT),
    "while Cycles renders the plane, SIGINT": (None, "caustic-cones-lux-*", signal.SIGINT),
    "while Cycles renders the plane, SIGTERM": (None, "caustic-cones-lux-*", signal.SIGTERM),
    "while the maps and the table are written, SIGTERM": (None, "staging", signal.SIGTERM),
}


@pytest.mark.parametrize("moment", LUX_MOMENTS)
def test_lux_map_interrupted_keeps_the_previous_maps(hall_file, tmp_path, moment):
    folder, temporary = _folders(tmp_path, "lux", {name: b"previous " + name.encode() for name in (
        "reading.exr", "reading.png", "reading_bays.csv", "reading_annotated.png")})
    pattern, path, signum = LUX_MOMENTS[moment]
    before = tree(folder)
    rendering = path not in (None, "staging")
    # a render that would run for minutes if the signal did not stop it; the other moments quick
    samples, pixel = ("20000", "0.1") if rendering else ("16", "0.2")
    process = start("lux-map", hall_file, "--plane-height", "0.45", "--samples", samples, "--pixel-size", pixel,
                    "--out", folder / "reading", env={"TMPDIR": str(temporary)})
    watched = (_appears(str(temporary / path)) if rendering else path and _temporary_in(str(tmp_path)))
    seen = wait_for(process, pattern, path=watched, timeout=300)
    code, output = (_timed_interrupt if rendering else interrupt)(process, signum, seen)
    _check(code, output, signum, str(folder), before, temporary)


FLOOR_MOMENTS = {
    "as Blender starts (its factory reset runs the add-ons' code), SIGTERM": ("blender_*", 0.0, signal.SIGTERM),
    "while Cycles renders the floor, SIGTERM": ("caustic-cones-floor-*", 0.5, signal.SIGTERM),
    "while Cycles renders the floor, SIGINT": ("caustic-cones-floor-*", 0.5, signal.SIGINT),
}


@pytest.mark.parametrize("moment", FLOOR_MOMENTS)
def test_floor_map_with_cycles_interrupted_keeps_the_previous_map(tmp_path, moment):
    folder, temporary = _folders(tmp_path, "maps", {"round.exr": b"the previous map"})
    pattern, delay, signum = FLOOR_MOMENTS[moment]
    before = tree(folder)
    process = start("floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.6", "--engine", "cycles",
                    "--samples", "65536", "--res", "192", "--out", folder / "round.exr", env={"TMPDIR": str(temporary)})
    seen = wait_for(process, path=_appears(str(temporary / pattern)), timeout=300)
    time.sleep(delay)
    code, output = _timed_interrupt(process, signum, seen)
    _check(code, output, signum, str(folder), before, temporary)
