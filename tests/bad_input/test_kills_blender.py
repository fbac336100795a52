"""`mosque --out` and `lux-map` killed by SIGINT or SIGTERM at several moments: the previous .blend and
lux map outputs stay byte for byte, nothing temporary is left, one `error: interrupted` line.

The moments are read from the verbs' progress lines on stderr, or are the appearance of the
temporary file or staging folder their outputs are written into before they replace the old ones.
"""
import os
import signal
import subprocess
import sys

import pytest

from interrupting import ROOT, STATUS, error_lines, interrupt, start, tree, wait_for

pytestmark = pytest.mark.slow    # (runs mosque and lux-map in subprocesses: `make check` leaves it out)

pytest.importorskip("bpy")


def _check(code, output, signum, folder, before):
    assert code == STATUS[signum], output[-1500:]
    lines = error_lines(output)
    assert len(lines) == 1 and "interrupted" in lines[0], output[-1500:]
    assert "Traceback" not in output, output[-1500:]
    assert tree(folder) == before, "the previous outputs changed or a temporary file was left"
    parent = os.path.dirname(folder)
    assert not [n for n in os.listdir(parent) if n.startswith(".tmp-")], os.listdir(parent)


def _temporary_in(folder):
    return lambda: any(name.startswith(".tmp-") for name in os.listdir(folder))


MOSQUE_MOMENTS = {
    "while the hall is built, SIGINT": (rb"mosque: building the hall", None, signal.SIGINT),
    "while the jar lamps are placed, SIGTERM": (rb"mosque: placing jar lamps", None, signal.SIGTERM),
    "while the polycandela are placed, SIGINT to a background job": (rb"mosque: placing polycandela", None,
                                                                     signal.SIGINT),
    "while the .blend is written, SIGTERM": (None, "temporary", signal.SIGTERM),
}


@pytest.mark.parametrize("moment", MOSQUE_MOMENTS)
def test_mosque_interrupted_keeps_the_previous_file(tmp_path, moment):
    folder = tmp_path / "scenes"
    folder.mkdir()
    (folder / "cordoba.blend").write_bytes(b"the previous hall")
    pattern, path, signum = MOSQUE_MOMENTS[moment]
    before = tree(folder)
    process = start("mosque", "--out", folder / "cordoba.blend", "--section", "full", "--jar-lamps", "--polycandela",
                    ignore_sigint="background" in moment)
    seen = wait_for(process, pattern, path=path and _temporary_in(folder), timeout=300)
    code, output = interrupt(process, signum, seen)
    _check(code, output, signum, str(folder), before)


@pytest.fixture(scope="module")
def hall_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("hall") / "hall.blend"
    built = subprocess.run([sys.executable, "-m", "caustic_cones", "mosque", "--out", str(path), "--section", "test",
                            "--jar-lamps", "--lamp-spacing", "6"], cwd=ROOT, capture_output=True, text=True,
                           timeout=300)
    assert built.returncode == 0, built.stderr[-1500:]
    return path


LUX_MOMENTS = {
    "while the plane is rendered, SIGINT": (rb"lux-map: rendering", None, signal.SIGINT),
    "while the maps and the table are written, SIGTERM": (None, "staging", signal.SIGTERM),
}


@pytest.mark.parametrize("moment", LUX_MOMENTS)
def test_lux_map_interrupted_keeps_the_previous_maps(hall_file, tmp_path, moment):
    folder = tmp_path / "lux"
    folder.mkdir()
    for name in ("reading.exr", "reading.png", "reading_bays.csv", "reading_annotated.png"):
        (folder / name).write_bytes(b"previous " + name.encode())
    pattern, staging, signum = LUX_MOMENTS[moment]
    before = tree(folder)
    process = start("lux-map", hall_file, "--plane-height", "0.45", "--samples", "16", "--pixel-size", "0.2",
                    "--out", folder / "reading")
    seen = wait_for(process, pattern, path=staging and _temporary_in(str(tmp_path)), timeout=300)
    code, output = interrupt(process, signum, seen)
    _check(code, output, signum, str(folder), before)
