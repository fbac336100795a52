import os

import pytest

from caustic_cones.core.atomic import replacing_file, replacing_folder, write_text


def test_success_replaces_the_old_folder_whole(tmp_path):
    final = tmp_path / "capture"
    final.mkdir()
    (final / "old.txt").write_text("old")
    with replacing_folder(str(final)) as temporary:
        assert os.listdir(temporary) == [] and (final / "old.txt").exists()    # readers still see the old one
        (tmp_path / temporary / "new.txt").write_text("new")
    assert sorted(os.listdir(final)) == ["new.txt"]
    assert sorted(os.listdir(tmp_path)) == ["capture"]


def test_failure_leaves_the_old_folder_and_no_temporary(tmp_path):
    final = tmp_path / "capture"
    final.mkdir()
    (final / "old.txt").write_text("old")
    with pytest.raises(RuntimeError, match="render failed"):
        with replacing_folder(str(final)) as temporary:
            (tmp_path / temporary / "half.txt").write_text("half")
            raise RuntimeError("render failed")
    assert sorted(os.listdir(final)) == ["old.txt"]
    assert sorted(os.listdir(tmp_path)) == ["capture"]


def test_a_stale_temporary_from_a_killed_run_is_cleared(tmp_path):
    stale = tmp_path / ".tmp-capture"
    stale.mkdir()
    (stale / "partial.exr").write_text("x")
    with replacing_folder(str(tmp_path / "capture")) as temporary:
        assert os.listdir(temporary) == []
    assert sorted(os.listdir(tmp_path)) == ["capture"]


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
    assert sorted(os.listdir(path.parent)) == ["result.json"]


def test_a_failed_file_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "map.exr"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="render failed"):
        with replacing_file(path) as temporary:
            assert temporary.endswith(".exr") and os.path.dirname(temporary) == str(tmp_path)
            assert not os.path.exists(temporary)           # the writer makes it
            with open(temporary, "w") as stream:
                stream.write("half")
            raise RuntimeError("render failed")
    assert path.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["map.exr"]
