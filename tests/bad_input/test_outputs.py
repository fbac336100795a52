"""Outputs through real processes: `--out .` in a folder full of files, a folder as `--out`, and the
lux-map prefix rule. Cheap verbs only (`compare` and `lux-map` refuse before Blender loads; `flicker
synthesize`, `floor-map --engine model`); two concurrent rig runs are in tests/rig/test_interrupts.py.
"""
import json
import os
import subprocess
import sys

import pytest

import corpus
import inputs
from interrupting import error_lines, tree

from caustic_cones.core.errors import InputError
from caustic_cones.scene.lux import output_paths, output_prefix


def _run(cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(inputs.ROOT)}
    return subprocess.run([sys.executable, "-m", "caustic_cones", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env=env)


@pytest.fixture
def working_folder(tmp_path):
    """A user's working folder: files and a subfolder the tool did not write."""
    (tmp_path / "notes.md").write_text("notes\n")
    (tmp_path / "hall.blend").write_bytes(b"BLENDER-v405" + bytes(64))
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "table.csv").write_text("1,2\n")
    return tmp_path


@pytest.mark.parametrize("args, fragment", [
    (["compare", "--section", "test", "--b", "jar_fill=0", "--out", "."], "will not replace the folder"),
    (["compare", "--blend", "hall.blend", "--b", "jar_fill=0", "--out", "."], "holds the input --blend"),
    (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8", "--out", "."], ".exr"),
])
def test_out_dot_in_a_folder_full_of_files_deletes_nothing(working_folder, args, fragment):
    before = tree(working_folder)
    result = _run(working_folder, *args)
    assert result.returncode == 2, result.stderr[-1500:]
    lines = error_lines(result.stderr)
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in result.stderr, result.stderr[-1500:]
    assert tree(working_folder) == before


def test_synthesis_into_a_folder_of_other_files_keeps_them(working_folder):
    analysis = working_folder / "data" / "analysis.json"
    analysis.write_text(json.dumps(corpus.analysis_dict()))
    before = tree(working_folder)
    result = _run(working_folder, "flicker", "synthesize", analysis, "--frames", "64", "--out", "series.json")
    assert result.returncode == 0, result.stderr[-1500:]
    after = tree(working_folder)
    assert {k: v for k, v in after.items() if k != "series.json"} == before
    assert sorted(os.listdir(working_folder)) == ["data", "hall.blend", "notes.md", "series.json"]


# --- the lux-map prefix rule ------------------------------------------------------------------------------------

def test_a_prefix_names_its_files_in_its_folder(tmp_path):
    assert output_prefix(str(tmp_path / "lux" / "reading"), "d") == (str(tmp_path / "lux"), "reading")
    assert output_prefix("reading", "d") == (".", "reading")
    assert output_paths("lux", "reading") == {"exr": "lux/reading.exr", "png": "lux/reading.png",
                                              "csv": "lux/reading_bays.csv"}


def test_a_folder_gets_the_default_name_inside_it(tmp_path):
    """`--out sub/` once wrote sub.exr beside the folder while the JSON named sub/sub.exr."""
    assert output_prefix(str(tmp_path / "sub") + "/", "hall_lux_0.80m") == (str(tmp_path / "sub"), "hall_lux_0.80m")
    (tmp_path / "existing").mkdir()
    assert output_prefix(str(tmp_path / "existing"), "lux_map") == (str(tmp_path / "existing"), "lux_map")
    assert output_prefix(".", "lux_map") == (".", "lux_map")


def test_an_empty_output_is_refused_not_the_parent_of_the_working_folder():
    """The operator's `out=""` once wrote `<parent of the working folder>.exr`."""
    with pytest.raises(InputError, match="the output path is empty"):
        output_prefix("", "lux_map")
    with pytest.raises(InputError, match="the output path is empty"):
        output_prefix("  ", "lux_map")
