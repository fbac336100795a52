"""The hall's output operators write only where the user chose: Lux Map and Compare Set-ups refuse a path relative
to an unsaved file (Blender would resolve it against the process's working folder) or any other relative path, in
one ERROR line, with nothing written and the file unchanged; in a saved file ``//`` is beside it."""
import os

import pytest

from tests.conftest import datablock_counts


@pytest.fixture
def hall(addon, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)           # where an unchosen relative path would land
    addon.ops.caustic_cones.build_mosque(section="test")
    return addon


def _refused(bpy, operator, fragment, tmp_path):
    before = datablock_counts(bpy)
    with pytest.raises(RuntimeError) as caught:
        operator()
    message = str(caught.value)
    assert fragment in message and "Traceback" not in message, message
    assert datablock_counts(bpy) == before
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("out, fragment", [("//lux_map", "not saved yet"), ("lux", "relative path"),
                                           ("", "no path given")])
def test_lux_map_writes_only_where_the_user_chose(hall, tmp_path, out, fragment):
    bpy = hall
    _refused(bpy, lambda: bpy.ops.caustic_cones.lux_map(samples=2, pixel_size=1.0, out=out), fragment, tmp_path)


@pytest.mark.parametrize("out, fragment", [("//compare", "not saved yet"), ("cmp", "relative path")])
def test_compare_setups_writes_only_where_the_user_chose(hall, tmp_path, out, fragment):
    bpy = hall
    bpy.context.scene.caustic_cones_lux.out = out
    _refused(bpy, bpy.ops.caustic_cones.compare_setups, fragment, tmp_path)


@pytest.mark.slow
def test_lux_map_in_a_saved_file_writes_beside_it(hall, tmp_path):
    bpy = hall
    from caustic_cones.blender.lamps import place
    place.place_jar_lamps(bpy.context.scene, spacing=6.0, models=False, eevee_max_spots=1)
    saved = tmp_path / "saved"
    saved.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(saved / "hall.blend"))
    assert bpy.ops.caustic_cones.lux_map(samples=2, pixel_size=1.0, out="//lux") == {"FINISHED"}
    assert (saved / "lux.exr").is_file() and (saved / "lux.png").is_file()
    assert sorted(os.listdir(tmp_path)) == ["saved"]


def test_compare_setups_never_replaces_the_files_folder_or_a_users_folder(hall, tmp_path):
    """The comparison replaces its folder whole: never the saved .blend's own folder, never one of the user's."""
    bpy = hall
    saved = tmp_path / "saved"
    saved.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(saved / "hall.blend"))
    users = tmp_path / "users"
    users.mkdir()
    (users / "notes.txt").write_text("a user's notes")
    before = {folder: sorted(os.listdir(folder)) for folder in (saved, users)}
    for out, fragment in (("//", "holds the input the open file"), (str(users), "will not replace the folder")):
        bpy.context.scene.caustic_cones_lux.out = out
        with pytest.raises(RuntimeError) as caught:
            bpy.ops.caustic_cones.compare_setups()
        assert fragment in str(caught.value), str(caught.value)
    assert {folder: sorted(os.listdir(folder)) for folder in (saved, users)} == before
