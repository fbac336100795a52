import errno
import json
import os
import subprocess
import sys

import pytest

from caustic_cones.core import atomic
from caustic_cones.core.atomic import (MANIFEST, check_outputs, locked, manifest_problem, replacing_file,
                                       replacing_folder, staged_files, write_text)
from caustic_cones.core.errors import InputError


def _listing(folder):
    return sorted(os.listdir(folder))


# --- replacing_folder: a folder the tool wrote is replaced whole, any other is refused --------------------------

def test_a_folder_the_tool_wrote_is_replaced_whole(tmp_path):
    final = tmp_path / "capture"
    with replacing_folder(final) as temporary:
        (tmp_path / temporary / "old.txt").write_text("old")
    assert _listing(final) == [MANIFEST, "old.txt"] and manifest_problem(str(final)) is None
    with replacing_folder(final) as temporary:
        assert os.listdir(temporary) == [] and (final / "old.txt").exists()    # readers still see the old one
        assert os.path.basename(temporary).startswith(".tmp-capture-")        # private, beside the target
        (tmp_path / temporary / "new.txt").write_text("new")
    assert _listing(final) == [MANIFEST, "new.txt"]
    assert _listing(tmp_path) == ["capture"]
    assert oct(final.stat().st_mode & 0o777) == oct(0o777 & ~atomic._umask())


def test_a_folder_holding_a_file_the_tool_did_not_write_is_refused_and_kept(tmp_path):
    final = tmp_path / "out"
    final.mkdir()
    (final / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="notes.txt, which this tool did not write"):
        with replacing_folder(final) as temporary:
            (tmp_path / temporary / "new.txt").write_text("new")
    assert _listing(final) == ["notes.txt"] and _listing(tmp_path) == ["out"]


def test_a_file_added_to_a_folder_the_tool_wrote_is_not_deleted(tmp_path):
    final = tmp_path / "out"
    with replacing_folder(final) as temporary:
        (tmp_path / temporary / "map.exr").write_text("map")
    (final / "added.txt").write_text("a user's")
    with pytest.raises(InputError, match="added.txt"):
        with replacing_folder(final):
            pass
    assert (final / "added.txt").read_text() == "a user's"


def test_an_empty_folder_is_replaced(tmp_path):
    final = tmp_path / "out"
    final.mkdir()
    with replacing_folder(final) as temporary:
        (tmp_path / temporary / "x.txt").write_text("x")
    assert _listing(final) == [MANIFEST, "x.txt"]


def test_failure_leaves_the_old_folder_and_no_temporary(tmp_path):
    final = tmp_path / "capture"
    with replacing_folder(final) as temporary:
        (tmp_path / temporary / "old.txt").write_text("old")
    with pytest.raises(RuntimeError, match="render failed"):
        with replacing_folder(str(final)) as temporary:
            (tmp_path / temporary / "half.txt").write_text("half")
            raise RuntimeError("render failed")
    assert _listing(final) == [MANIFEST, "old.txt"]
    assert _listing(tmp_path) == ["capture"]


def test_a_stale_staging_folder_of_a_killed_run_is_neither_used_nor_deleted(tmp_path):
    stale = tmp_path / ".tmp-capture"
    stale.mkdir()
    (stale / "partial.exr").write_text("x")
    with replacing_folder(str(tmp_path / "capture")) as temporary:
        assert os.listdir(temporary) == [] and os.path.abspath(temporary) != str(stale)
    assert _listing(tmp_path) == [".tmp-capture", "capture"] and (stale / "partial.exr").exists()


# --- manifests -------------------------------------------------------------------------------------------------

@pytest.fixture
def written(tmp_path):
    final = tmp_path / "capture"
    with replacing_folder(final) as temporary:
        os.makedirs(os.path.join(temporary, "photos"))
        (tmp_path / temporary / "floor.exr").write_bytes(b"floor" * 100)
        (tmp_path / temporary / "photos" / "a.jpg").write_bytes(b"photo")
    return final


def test_the_manifest_lists_size_and_hash_of_every_file(written):
    files = json.loads((written / MANIFEST).read_text())["files"]
    assert sorted(files) == ["floor.exr", "photos/a.jpg"]
    assert files["floor.exr"]["bytes"] == 500 and len(files["floor.exr"]["sha256"]) == 64
    assert manifest_problem(str(written)) is None


@pytest.mark.parametrize("damage, reason", [
    (lambda f: (f / "floor.exr").write_bytes(b"junk"), "floor.exr has another size"),
    (lambda f: (f / "floor.exr").write_bytes(b"x" * 500), "floor.exr has changed"),
    (lambda f: (f / "photos" / "a.jpg").unlink(), "photos/a.jpg is missing"),
    (lambda f: (f / "extra.txt").write_text("x"), "extra.txt was not written with it"),
    (lambda f: (f / MANIFEST).unlink(), f"no {MANIFEST}"),
    (lambda f: (f / MANIFEST).write_text("{"), "unreadable"),
])
def test_a_damaged_folder_fails_its_manifest(written, damage, reason):
    damage(written)
    assert reason in manifest_problem(str(written))


# --- replacing_file --------------------------------------------------------------------------------------------

def test_a_replaced_file_has_the_users_umask_not_mkstemps_0600(tmp_path):
    path = tmp_path / "out" / "result.json"
    previous = os.umask(0o022)
    try:
        write_text(path, "{}\n")
        assert path.read_text() == "{}\n"
        assert oct(path.stat().st_mode & 0o777) == oct(0o644)
        os.umask(0o077)
        write_text(path, "[]\n")
        assert oct(path.stat().st_mode & 0o777) == oct(0o600)
    finally:
        os.umask(previous)
    assert _listing(path.parent) == ["result.json"]


def test_a_failed_file_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "map.exr"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="render failed"):
        with replacing_file(path) as temporary:
            assert temporary.endswith(".exr") and os.path.dirname(temporary) == str(tmp_path)
            assert os.path.basename(temporary).startswith(".tmp-map.exr-")
            assert not os.path.exists(temporary)           # the writer makes it
            with open(temporary, "w") as stream:
                stream.write("half")
            raise RuntimeError("render failed")
    assert path.read_text() == "old"
    assert _listing(tmp_path) == ["map.exr"]


def test_a_folder_where_the_file_goes_is_refused(tmp_path):
    (tmp_path / "x.exr").mkdir()
    with pytest.raises(InputError, match="x.exr: it is a folder"):
        write_text(tmp_path / "x.exr", "x")
    assert _listing(tmp_path) == ["x.exr"]


def test_an_unwritable_folder_is_one_line_naming_it():
    with pytest.raises(InputError) as caught:
        write_text("/proc/caustic-cones-test.txt", "x")
    assert str(caught.value).startswith("cannot write into /proc: ") and ".tmp" not in str(caught.value)


@pytest.mark.parametrize("code, words", [(errno.EFBIG, "File too large"), (errno.ENOSPC, "No space left")])
def test_a_full_disk_is_one_line_naming_the_output(tmp_path, code, words):
    path = tmp_path / "map.exr"
    path.write_text("old")
    with pytest.raises(InputError, match=f"cannot write {path}: {words}"):
        with replacing_file(path) as temporary:
            raise OSError(code, os.strerror(code), temporary)
    assert path.read_text() == "old" and _listing(tmp_path) == ["map.exr"]


def test_an_unreadable_input_inside_a_write_is_not_blamed_on_the_output(tmp_path):
    with pytest.raises(PermissionError):
        with replacing_file(tmp_path / "map.exr"):
            raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "input.json"))
    assert _listing(tmp_path) == []


def test_a_real_file_size_limit_names_the_output(tmp_path):
    """`ulimit -f` in a child: the kernel's EFBIG becomes one line naming the file, the old one is kept."""
    path = tmp_path / "big.txt"
    path.write_text("old")
    script = ("import resource, sys\n"
              "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
              "from caustic_cones.core.atomic import write_text\n"
              "from caustic_cones.core.errors import InputError\n"
              "try:\n"
              f"    write_text({str(path)!r}, 'x' * 100000)\n"
              "except InputError as error:\n"
              "    print(error)\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == f"cannot write {path}: File too large", result.stdout + result.stderr
    assert path.read_text() == "old" and _listing(tmp_path) == ["big.txt"]


# --- locks -----------------------------------------------------------------------------------------------------

def test_a_second_writer_of_one_output_is_refused_naming_the_first(tmp_path):
    path = tmp_path / "map.exr"
    with locked(path):
        with pytest.raises(InputError, match=rf"map.exr is being written by another run \(pid {os.getpid()}\)"):
            write_text(path, "second")
        with pytest.raises(InputError, match="being written by another run"):
            with replacing_folder(tmp_path / "folder"), replacing_folder(tmp_path / "folder"):
                pass
    assert not path.exists()
    write_text(path, "after")       # the lock is released and its file removed
    assert _listing(tmp_path) == ["map.exr"]


def test_a_second_run_into_one_shared_folder_is_refused(tmp_path):
    with staged_files(tmp_path / "out"):
        with pytest.raises(InputError, match="being written by another run"):
            with staged_files(tmp_path / "out"):
                pass


# --- check_outputs ---------------------------------------------------------------------------------------------

def test_an_output_that_is_an_input_is_refused(tmp_path):
    video = tmp_path / "v.mp4"
    video.write_bytes(b"v")
    with pytest.raises(InputError, match="--out .*v.mp4 is the input video"):
        check_outputs({"--out": video}, {"video": video})
    os.link(video, tmp_path / "hard.mp4")
    os.symlink(video, tmp_path / "soft.mp4")
    for other in ("hard.mp4", "soft.mp4", "./v.mp4"):
        with pytest.raises(InputError, match="is the input"):
            check_outputs({"--out": tmp_path / other}, {"video": video})
    check_outputs({"--out": tmp_path / "analysis.json"}, {"video": video})


def test_an_output_folder_holding_an_input_and_two_equal_outputs_are_refused(tmp_path):
    (tmp_path / "hall.blend").write_bytes(b"b")
    with pytest.raises(InputError, match="--out .* holds the input --blend"):
        check_outputs({"--out": tmp_path}, {"--blend": tmp_path / "hall.blend"})
    with pytest.raises(InputError, match="--model-out .*x.json is also --out"):
        check_outputs([("--out", tmp_path / "x.json"), ("--model-out", tmp_path / "x.json")])
    check_outputs({"--out": tmp_path / "lux"}, {"--blend": tmp_path / "hall.blend", "absent": None})


def test_an_output_inside_a_sealed_input_folder_is_refused(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    with pytest.raises(InputError, match="is inside the input folder video"):
        check_outputs({"--out": frames / "analysis.json"}, {"video": frames}, sealed=("video",))
    check_outputs({"--out": frames / "fits"}, {"--captures": frames})      # an ordinary input folder may hold it


# --- staged_files: the run's own files, all or none ------------------------------------------------------------

def test_staged_files_keep_other_files_and_replace_the_runs_own(tmp_path):
    out = tmp_path / "fits"
    out.mkdir()
    (out / "other.json").write_text("another group's")
    (out / "mine.json").write_text("old")
    with staged_files(out) as (stage,):
        (tmp_path / stage / "mine.json").write_text("new")
        os.makedirs(os.path.join(stage, "measured"))
        (tmp_path / stage / "measured" / "m.json").write_text("m")
    assert (out / "other.json").read_text() == "another group's" and (out / "mine.json").read_text() == "new"
    assert (out / "measured" / "m.json").read_text() == "m"
    assert _listing(tmp_path) == ["fits"]


def test_a_target_that_cannot_take_its_file_stops_before_the_first_move(tmp_path):
    out = tmp_path / "lux"
    out.mkdir()
    (out / "a.png").write_text("old a")
    (out / "x.exr").mkdir()                         # a folder where a file goes
    with pytest.raises(InputError, match="x.exr: it is a folder"):
        with staged_files(out) as (stage,):
            for name in ("a.png", "b.csv", "x.exr"):
                (tmp_path / stage / name).write_text("new")
    assert _listing(out) == ["a.png", "x.exr"] and (out / "a.png").read_text() == "old a"
    assert _listing(tmp_path) == ["lux"]


def test_a_move_that_fails_half_way_puts_back_every_moved_file(tmp_path, monkeypatch):
    out = tmp_path / "lux"
    out.mkdir()
    (out / "a.png").write_text("old a")
    real = os.replace
    calls = []

    def failing(source, target):
        calls.append(target)
        if len(calls) == 3:
            raise OSError(errno.EIO, "I/O error", source)
        return real(source, target)

    monkeypatch.setattr(atomic.os, "replace", failing)
    with pytest.raises(OSError):
        with staged_files(out) as (stage,):
            for name in ("a.png", "b.csv", "c.exr"):
                (tmp_path / stage / name).write_text("new " + name)
    monkeypatch.setattr(atomic.os, "replace", real)
    assert _listing(out) == ["a.png"] and (out / "a.png").read_text() == "old a"
    assert _listing(tmp_path) == ["lux"]


def test_a_failed_run_removes_the_output_folder_it_made(tmp_path):
    with pytest.raises(RuntimeError):
        with staged_files(tmp_path / "new" / "report") as (stage,):
            (tmp_path / stage / "x").write_text("x")
            raise RuntimeError("boom")
    assert _listing(tmp_path) == []


def test_files_go_into_a_folder_whose_parent_is_not_writable(tmp_path, monkeypatch):
    """`--out ~/lux` as a normal user: /home is not writable, the staging falls back to the folder itself."""
    home = tmp_path / "home"
    home.mkdir()
    (home / "notes.txt").write_text("mine")
    real = atomic.tempfile.mkdtemp

    def refusing(prefix="", suffix="", dir=None):
        if os.path.abspath(dir) == str(tmp_path):
            raise PermissionError(errno.EACCES, "Permission denied", dir)
        return real(prefix=prefix, suffix=suffix, dir=dir)

    monkeypatch.setattr(atomic.tempfile, "mkdtemp", refusing)
    with staged_files(home) as (stage,):
        assert os.path.dirname(stage) == str(home)
        (tmp_path / stage / "lux.exr").write_text("map")
    assert _listing(home) == ["lux.exr", "notes.txt"] and _listing(tmp_path) == ["home"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError) as caught:       # a folder replaced whole needs its parent
        with replacing_folder(tmp_path / "empty"):
            pass
    assert str(caught.value) == f"cannot write into {tmp_path}: Permission denied"
    assert _listing(tmp_path) == ["empty", "home"]
