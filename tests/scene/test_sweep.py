"""The study file, the set-up keys and the summary of a sweep (bpy-free; no cluster, no render)."""
import csv
import json
import os

import numpy as np
import pytest

from caustic_cones.core.errors import InputError
from caustic_cones.scene import sweep
from caustic_cones.scene.plan import plan_for_section

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TEST_STUDY = os.path.join(ROOT, "scenes", "studies", "test.toml")
with open(TEST_STUDY, encoding="utf-8") as _stream:     # the test study with other axes: 3 x 2 set-ups
    STUDY = _stream.read().split("[axes]")[0] + '[axes]\njar_fill = [0.0, 0.5, 1.0]\nplane_height = ["seated", 0.8]\n'


def _study(tmp_path, text=STUDY):
    path = tmp_path / "study.toml"
    path.write_text(text)
    return sweep.load_study(str(path))


def test_the_study_is_the_product_of_its_axes_in_the_files_order(tmp_path):
    study = _study(tmp_path)
    assert [p.values for p in study.points] == [{"jar_fill": f, "plane_height": h}
                                                for f in (0.0, 0.5, 1.0) for h in ("seated", 0.8)]
    assert [p.plane_height for p in study.points[:2]] == [0.45, 0.8]
    assert all(p.setup.jar_lumens == 400.0 and not p.setup.poly for p in study.points)
    assert [p.setup.jar_fill for p in study.points[::2]] == [0.0, 0.5, 1.0]
    assert sweep.load_study(TEST_STUDY).axes == {"jar_fill": [0.0, 0.5], "jar_height": [2.5, 3.5]}
    assert study.render == {"samples": 4, "pixel_size": 0.5, "bounces": 1, "draws": 50, "plane_height": 0.8}


def test_the_issues_question_is_a_study_of_180_set_ups_of_the_full_hall():
    study = sweep.load_study(os.path.join(ROOT, "scenes", "studies", "lateral_bays.toml"))
    assert len(study.points) == 3 * 5 * 4 * 3 and study.hall == {"section": "full"}
    assert {p.plane_height for p in study.points} == {0.8}


def test_a_key_changes_with_every_input_of_the_result_and_with_nothing_else(tmp_path):
    study = _study(tmp_path)
    profiles = sweep.profiles_hash()
    keys = [p.key(study, profiles) for p in study.points]
    assert len(set(keys)) == len(keys)
    again = _study(tmp_path, STUDY.replace("[axes]", "[outputs]\nlux_map = false\n[axes]"))
    assert [p.key(again, profiles) for p in again.points] == keys          # outputs are not inputs of the numbers
    more = _study(tmp_path, STUDY.replace("samples = 4", "samples = 8"))
    assert not set(p.key(more, profiles) for p in more.points) & set(keys)
    assert study.points[0].key(study, "0" * 64) != keys[0]                 # another profile set, another key
    name = study.points[0].folder_name(study, profiles)
    assert name == f"jar_fill=0,plane_height=seated-{keys[0]}"


def test_the_profiles_hash_is_the_data_files(tmp_path, monkeypatch):
    from caustic_cones import data

    first = sweep.profiles_hash()
    assert first == sweep.profiles_hash() and len(first) == 64
    copy = tmp_path / "profiles"
    copy.mkdir()
    for name in os.listdir(data.PROFILES):
        (copy / name).write_bytes((open(os.path.join(data.PROFILES, name), "rb")).read())
    monkeypatch.setattr(data, "PROFILES", str(copy))
    assert sweep.profiles_hash() == first
    (copy / "round-medium.json").write_bytes((copy / "round-medium.json").read_bytes() + b" ")
    assert sweep.profiles_hash() != first


@pytest.mark.parametrize("change, fragment", [
    ("[axes]\nmoon = [1]", "unknown axis 'moon'"),
    ("[axes]\njar_fill = []", "axis 'jar_fill' is empty"),
    ("[axes]\njar_fill = [0.5, 1.5]", "set-up jar_fill=1.5: lamp set-up: jar_fill must be a finite number in [0, 1]"),
    ("[axes]\njar_height = [9.0]", "jar_height must be a finite number in [2, 4]"),
    ("[axes]\nplane_height = [5.0]", "plane_height must be in (0, 4.2) m"),
    ("[axes]\nplane_height = [\"kneeling\"]", "seated, standing"),
    ("[axes]\njar_fill = 0.5", "must be a list"),
    ("[axes]\njar_fill = [0.5, 0.5]", "repeats a value"),
    ("[axes]\njar_fixture = [\"square\"]", "jar_fixture must be one of"),
    ("[axes]", "names no axis"),
    ("[axes]\nplane_height = [\"standing\", 0.8]", "plane_height=standing and plane_height=0.8 are the same set-up"),
    ("[render]\nsamples = 1\n[axes]\njar_fill = [0.5]", "[render] samples must be in [2,"),
    ("[render]\npixel_size = nan\n[axes]\njar_fill = [0.5]", "[render] pixel_size must be in"),
    ("[render]\nspeed = 2\n[axes]\njar_fill = [0.5]", "[render] unknown key 'speed'"),
    ("[hall]\nsection = \"nowhere\"\n[axes]\njar_fill = [0.5]", "[hall] section"),
    ("[setup]\njar_colour = 1\n[axes]\njar_fill = [0.5]", "[setup] unknown key 'jar_colour'"),
    ("[outputs]\nlux_map = 1\n[axes]\njar_fill = [0.5]", "[outputs] lux_map must be true or false"),
    ("[grid]\n[axes]\njar_fill = [0.5]", "unknown table 'grid'"),
    ("axes = 3", "[axes] must be a table"),
    ("[axes\njar_fill = [0.5]", "not valid TOML"),
])
def test_a_bad_study_is_one_line_naming_the_file_and_the_cause(tmp_path, change, fragment):
    path = tmp_path / "study.toml"
    path.write_text(change + "\n")
    with pytest.raises(InputError) as caught:
        sweep.load_study(str(path))
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and fragment in message and "\n" not in message, message


def test_the_bay_groups_split_the_floor_into_the_axial_nave_and_the_others():
    plan = plan_for_section("test")
    x0, x1, y0, y1 = plan.section_extent()
    cells = sweep.region_cells((20, 30), (x0, x1, y0, y1), plan)
    names = [name for name, *_ in cells]
    assert names[-3:] == ["axial", "lateral", "floor"]
    masks = {name: mask for name, _, _, mask in cells}
    bays = [(nave, mask) for name, nave, _, mask in cells if nave is not None]
    assert np.array_equal(masks["axial"] | masks["lateral"], masks["floor"])
    assert not (masks["axial"] & masks["lateral"]).any()
    assert masks["axial"].sum() == sum(m.sum() for nave, m in bays if nave == plan.axial_nave) > 0


def _answer(share, shape=(4, 6)):
    """A worker's answer of made-up figures (the layout of ``scene.compare.rows``, label 'a')."""
    rows = []
    for region in ("5.0", "6.0", "axial", "lateral", "floor"):
        row = {"region": region, "nave": "", "bay": ""}
        for prefix, value in (("a_mean", 10 * share), ("a_share10", share)):
            row.update({f"{prefix}_value": value, f"{prefix}_u": 0.01, f"{prefix}_low": value - 0.02,
                        f"{prefix}_high": value + 0.02})
        rows.append(row)
    lux = np.full(shape, 10 * share, dtype=np.float32)
    return {"lux": lux, "smoothed": lux, "rows": rows, "groups": [], "seconds": 1.0, "cpu_seconds": 0.5}


def test_results_are_trusted_only_complete_and_of_the_same_key_and_the_summary_uses_what_is_complete(tmp_path):
    study = _study(tmp_path)
    profiles = sweep.profiles_hash()
    out = tmp_path / "out"
    results = []
    for index, point in enumerate(study.points):
        folder = out / "setups" / point.folder_name(study, profiles)
        key = point.key(study, profiles)
        if index in (1, 4):
            results.append(None)                      # not run yet
            continue
        results.append(sweep.write_setup(str(folder), key, point, _answer(0.1 * index), study.outputs))
        assert sweep.completed(str(folder), key) == json.loads((folder / "result.json").read_text())
        assert sweep.completed(str(folder), "another") is None
        assert sorted(os.listdir(folder)) == ["bays.csv", "lux.exr", "lux.png", "result.json"]
    broken = out / "setups" / study.points[1].folder_name(study, profiles)
    broken.mkdir(parents=True)
    (broken / "lux.exr").write_bytes(b"half a file")             # a killed writer's leftovers, no result.json
    assert sweep.completed(str(broken), study.points[1].key(study, profiles)) is None
    (broken / "result.json").write_text('{"key": ')
    assert sweep.completed(str(broken), study.points[1].key(study, profiles)) is None
    table = sweep.write_summary(str(out), study, results)
    assert len(table) == 4
    with open(out / "summary.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["jar_fill"], r["plane_height"]) for r in rows] == [("0", "seated"), ("0.5", "seated"),
                                                                   ("0.5", "0.8"), ("1", "0.8")]
    assert [float(r["lateral_readable_value"]) for r in rows] == pytest.approx([0.0, 0.2, 0.3, 0.5])
    page = (out / "summary.md").read_text()
    assert "4 of 6 set-ups complete" in page and "(plots/readable_jar_fill.png)" in page
    assert sorted(os.listdir(out / "plots")) == ["readable_jar_fill.png", "readable_plane_height.png"]
    assert not [n for n in os.listdir(out) if n.startswith(".tmp")]
