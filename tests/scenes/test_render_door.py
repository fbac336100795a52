"""scenes/render.py as a door: hostile arguments and files, a full disk, and signals.

The bad-input rows are the corpus's ``Script`` rows (tests/bad_input/corpus.py), each run as its own process
(the script installs its own signal handlers): exit 2, one ``error:`` line with the row's fragments, no
traceback, the row's folder as it was. The renders (marked slow) use the factory cube scene at 32 x 24 px or a
little larger, the add-on not importable (a farm has none):

* a file size limit (``ulimit -f``, RLIMIT_FSIZE) while a frame is written: exit 1, one line, the previous frames
  byte for byte, nothing of the run left in ``--out``;
* SIGINT or SIGTERM while a frame renders, while the .blend is opened, while the night view is measured, in
  both forms of the script: the signal's status within the bound, one line, no traceback, the previous frames
  byte for byte (none of the chunk's new ones beside them), no private folder, no Blender session folder in
  TMPDIR.
"""
import os
import re
import resource
import signal
import struct
import subprocess
import sys
import time
import zlib

import pytest

from interrupting import STATUS, error_lines, finish, tree, wait_for

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bad_input"))
import corpus  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scenes", "render.py")
STOP_BOUND_S = 10.0      # generous for a loaded 2-core machine; the report gives the measured times


def _script_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("render_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _env(temporary):
    # the add-on must not be importable by accident; Blender's session folder goes into a folder of the test's own
    return dict(os.environ, PYTHONPATH="", TMPDIR=str(temporary))


def _command(argv, blender_form):
    if not blender_form:
        return [sys.executable, SCRIPT, *argv]
    # as ``blender -b FILE -P render.py -- ARGS`` runs it: the file open, Blender's arguments before ``--``
    blend, *rest = argv
    code = (f"import runpy, sys, bpy; bpy.ops.wm.open_mainfile(filepath={blend!r}); "
            f"sys.argv = {['blender', '-b', blend, '-P', SCRIPT, '--', *rest]!r}; "
            f"runpy.run_path({SCRIPT!r}, run_name='__main__')")
    return [sys.executable, "-c", code]


@pytest.mark.parametrize("row", corpus.SCRIPT_CASES, ids=[f"{row.kind}-{row.name}".replace(" ", "_")
                                                           for row in corpus.SCRIPT_CASES])
def test_bad_input_is_one_line_and_writes_nothing(row, tmp_path_factory, request):
    if row.needs == "bpy":
        request.getfixturevalue("blender")
    tmp, temporary = tmp_path_factory.mktemp("row"), tmp_path_factory.mktemp("tmpdir")
    argv, fragments = row.build(tmp)
    before = tree(tmp), sorted(os.listdir(tmp))
    result = subprocess.run([sys.executable, SCRIPT, *map(str, argv)], cwd=tmp, capture_output=True, text=True,
                            timeout=300, env=_env(temporary))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == row.status, result.stderr[-2000:]
    assert "Traceback" not in result.stderr + result.stdout
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr[-2000:]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    assert (tree(tmp), sorted(os.listdir(tmp))) == before, "the run wrote, changed or left something"
    assert os.listdir(temporary) == []


def test_frame_lists_are_bounded_before_they_are_made():
    render = _script_module()
    assert render.parse_frames("1-3,7,2") == [1, 2, 3, 7]
    assert len(render.parse_frames(f"1-{render.MAX_FRAMES}")) == render.MAX_FRAMES
    started = time.perf_counter()
    for text in ("1-999999999999", f"0-{render.MAX_FRAMES}", "-1048575-0"):
        with pytest.raises(render.ArgumentError, match="--frames"):
            render.parse_frames(text)
    assert time.perf_counter() - started < 0.1
    assert f"at most {render.MAX_FRAMES}" in " ".join(render.build_parser(True).format_help().split())


def test_a_prefix_is_a_plain_file_name():
    render = _script_module()
    assert render.check_prefix("shot_010.v2") == "shot_010.v2"
    for bad in ("../x", "/abs", "a/b", "a\\b", "..", ".", "", "a\0b"):
        with pytest.raises(render.ArgumentError, match="--prefix"):
            render.check_prefix(bad)


def _png(width=3, height=2):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    rows = b"".join(b"\0" + bytes(3 * width) for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def test_a_cut_or_damaged_png_or_jpeg_is_not_whole():
    render = _script_module()
    png = _png()
    assert render.png_problem(png) is None
    for cut in (len(png) - 1, len(png) - 12, 40, 8):
        assert render.png_problem(png[:cut]) is not None, cut
    damaged = bytearray(png)
    damaged[40] ^= 0xFF
    assert "CRC" in render.png_problem(bytes(damaged))
    assert render.jpeg_problem(b"\xff\xd8" + bytes(50) + b"\xff\xd9") is None
    assert render.jpeg_problem(b"\xff\xd8" + bytes(50)) is not None


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """The factory scene (cube, camera, light) as a .blend."""
    pytest.importorskip("bpy")
    folder = tmp_path_factory.mktemp("scene")
    return corpus.small_scene(folder / "cube.blend")


@pytest.mark.slow
def test_a_cut_exr_is_not_whole(scene_file, tmp_path):
    render = _script_module()
    result = subprocess.run([sys.executable, SCRIPT, str(scene_file), "--format", "exr", "--frames", "1",
                             "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
                            env=_env(tmp_path))
    assert result.returncode == 0, result.stderr
    path = tmp_path / "cube_0001.exr"
    data = path.read_bytes()
    assert render.image_problem(str(path), "exr") is None
    for cut in (len(data) - 1, len(data) // 2, 700, 40, 6):
        path.write_bytes(data[:cut])
        assert render.image_problem(str(path), "exr") is not None, cut


def _previous_frames(out, extension):
    out.mkdir(exist_ok=True)
    for frame in (1, 2, 3):
        (out / f"cube_000{frame}{extension}").write_bytes(b"previous frame %d" % frame)
    (out / "notes.txt").write_text("not the script's\n")
    return tree(out)


def _limit_file_size(limit_bytes):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))


@pytest.mark.slow
@pytest.mark.parametrize("file_format, extension", [("png", ".png"), ("exr", ".exr"), ("jpeg", ".jpg")])
def test_a_full_disk_keeps_the_previous_frames(scene_file, tmp_path, file_format, extension):
    out = tmp_path / "frames"
    before = _previous_frames(out, extension)
    result = subprocess.run([sys.executable, SCRIPT, str(scene_file), "--format", file_format, "--frames", "1-3",
                             "--resolution", "64x48", "--out", str(out)], capture_output=True, text=True,
                            timeout=300, env=_env(tmp_path), preexec_fn=_limit_file_size(1024))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 1, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: frame 1 "), result.stderr
    assert "--out holds what it held before" in lines[0]
    assert tree(out) == before and sorted(os.listdir(out)) == sorted(before)
    assert sorted(os.listdir(tmp_path)) == ["frames"]


@pytest.mark.slow
def test_a_chunk_replaces_the_previous_frames_together(scene_file, tmp_path):
    out = tmp_path / "frames"
    _previous_frames(out, ".png")
    result = subprocess.run([sys.executable, SCRIPT, str(scene_file), "--frames", "2-3", "--out", str(out)],
                            capture_output=True, text=True, timeout=300, env=_env(tmp_path))
    assert result.returncode == 0, result.stderr
    after = tree(out)
    assert after["cube_0001.png"] == b"previous frame 1" and after["notes.txt"] == b"not the script's\n"
    _script = _script_module()
    for frame in (2, 3):
        assert _script.png_problem(after[f"cube_000{frame}.png"]) is None
    assert sorted(after) == ["cube_0001.png", "cube_0002.png", "cube_0003.png", "notes.txt"]
    progress = [line for line in result.stdout.splitlines() if line.startswith("frame ")]
    assert [line.split(" -> ")[1] for line in progress] == [str(out / "cube_0002.png"), str(out / "cube_0003.png")]


# name -> (what to wait for: a bytes pattern on the run's output, or None for its private folder in --out, made
# before the .blend is opened; seconds to wait after it; signal; the Blender form?; extra arguments)
MOMENTS = {
    "while the second frame renders, SIGINT": (rb"frame 1 \(1/3\)", 0.3, signal.SIGINT, False, ()),
    "while the second frame renders, SIGTERM": (rb"frame 1 \(1/3\)", 0.3, signal.SIGTERM, False, ()),
    "while the second frame renders in Blender's form, SIGTERM": (rb"frame 1 \(1/3\)", 0.3, signal.SIGTERM, True,
                                                                   ()),
    "while the first frame renders in Blender's form, SIGINT": (None, 0.2, signal.SIGINT, True, ()),
    "while the night view is measured, SIGINT": (None, 1.5, signal.SIGINT, False, ("--night-view",)),
    "while bpy loads and the .blend is opened, SIGTERM": (None, 0.0, signal.SIGTERM, False, ()),
}


@pytest.mark.slow
@pytest.mark.parametrize("moment", MOMENTS)
def test_a_signal_stops_the_run_at_once_and_keeps_the_previous_frames(scene_file, tmp_path, moment):
    pattern, delay, signum, blender_form, extra = MOMENTS[moment]
    out, temporary = tmp_path / "frames", tmp_path / "tmpdir"
    temporary.mkdir()
    before = _previous_frames(out, ".png")
    argv = [str(scene_file), "--frames", "1-3", "--samples", "4000", "--resolution", "160x120", "--out", str(out),
            *extra]
    process = subprocess.Popen(_command(argv, blender_form), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               env=_env(temporary))
    if pattern is None:
        seen = wait_for(process, path=lambda: any(name.startswith(".tmp-render-") for name in os.listdir(out)),
                        timeout=120)
    else:
        seen = wait_for(process, pattern, timeout=300)
    time.sleep(delay)
    sent = time.monotonic()
    process.send_signal(signum)
    try:
        code, output = finish(process, seen, timeout=120)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        raise AssertionError("the run did not stop within 120 s of the signal") from None
    stopped = time.monotonic() - sent
    assert code == STATUS[signum], output[-2000:]
    assert stopped < STOP_BOUND_S
    lines = error_lines(output)
    assert len(lines) == 1 and "interrupted" in lines[0] and "--out holds what it held before" in lines[0], output
    for word in ("Traceback", "ReferenceError", "Segmentation"):
        assert word not in output, output[-2000:]
    assert tree(out) == before and sorted(os.listdir(out)) == sorted(before)
    assert os.listdir(temporary) == [], "Blender's session folder or another temporary was left"


@pytest.mark.slow
def test_a_signal_ends_the_run_even_when_its_caller_has_gone(scene_file, tmp_path):
    """A farm manager that has died (the run's stdout and stderr pipes closed) and then the signal: the line
    cannot be written, the run still ends and leaves nothing."""
    out, temporary = tmp_path / "frames", tmp_path / "tmpdir"
    temporary.mkdir()
    before = _previous_frames(out, ".png")
    process = subprocess.Popen(_command([str(scene_file), "--frames", "1-3", "--samples", "4000", "--resolution",
                                         "160x120", "--out", str(out)], False),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(temporary))
    wait_for(process, rb"frame 1 \(1/3\)", timeout=300)
    process.stdout.close()
    process.stderr.close()
    process.send_signal(signal.SIGTERM)
    try:
        status = process.wait(timeout=STOP_BOUND_S)
    finally:
        process.kill()
    assert status == STATUS[signal.SIGTERM]
    assert tree(out) == before and sorted(os.listdir(out)) == sorted(before)
    assert os.listdir(temporary) == []
