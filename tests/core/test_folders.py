import os

import pytest

from caustic_cones.core.folders import replacing_folder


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
