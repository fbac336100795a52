"""The near-field table: a reference the model made itself scores 0 for the model (float32 EXR rounding aside), and the
report says so."""
import math
import os

import numpy as np
import pytest

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.planes import Plane
from caustic_cones.evaluate.validate import near_field as report
from caustic_cones.lamp_profiles.near_field import splat
from caustic_cones.lamp_profiles.near_field.coaxial import CoaxialLight
from caustic_cones.lamp_profiles.predict import ProfileSet


@pytest.fixture(scope="module")
def profiles():
    return ProfileSet.load()        # the add-on's built-in fits


@pytest.mark.slow    # (renders in Cycles and EEVEE)
def test_the_model_scores_zero_on_its_own_map_and_the_mean_apex_does_not(tmp_path, profiles):
    from caustic_cones.rig.plane_references import write_reference

    app = load_apparatus()
    configuration = app.configuration("round", 0.9, 0.2)
    flame_z = float(configuration.flame_center[2])
    profile, _ = profiles.profile("round", 0.9)
    plane = Plane.tilted(math.radians(30.0))
    truth = splat.plane_map(profile, flame_z, plane, 0.6, 16)
    write_reference(str(tmp_path), "round-0.9-0.2-tilt30", "round", 0.9, 0.2, "tilt", plane, 0.6, truth, 0.01, 2, 1.0,
                    1, 1.0, configuration)
    single = type(profile).from_dict({**profile.to_dict(), "apex_offset": 0.0})
    # the lights are given (coaxial_lights itself is tested in tests/lamp_profiles): the flame's own profile
    cache = {("round", 0.9, round(flame_z, 6)): ([CoaxialLight(0.0, single)], 0.0)}
    # the near light's table is given too (light_table is tested in tests/lamp_profiles): the far field's
    from caustic_cones.lamp_profiles.light_table import near_table

    far_field = type(profile).from_dict({k: v for k, v in single.to_dict().items() if k != "provenance"})
    near_cache = {("round", 0.9): (far_field, near_table(far_field, 0.0, rows=4), 0.0)}
    row = report.score_reference(str(tmp_path / "round-0.9-0.2-tilt30"), profiles, app, cache, near_cache)
    assert row["model"] < 1e-6 and row["mean_apex"] > 0.05 and row["k"] == 1
    # the near light of a far-field table is the single apex at the flame, in numpy and in Cycles alike
    assert row["near_light"] == pytest.approx(row["near_cycles"], abs=0.03) and row["near_light"] > 0.05
    # EEVEE's spot bundle of the lamp at the flame: the single apex too, to the bundle's 2 % tolerance and its blur
    assert row["eevee"] == pytest.approx(row["light_profile"], abs=0.05) and row["eevee"] > 0.05
    assert row["tilt_deg"] == pytest.approx(30.0) and row["label"] == "tilt 30°"
    report.write_report([row], str(tmp_path / "report"), str(tmp_path))
    text = (tmp_path / "report" / "near_field.md").read_text()
    assert "| tilt 30° | round | 0.2 |" in text and "1 of 1" in text
    assert os.path.isfile(tmp_path / "report" / "near_field.json")


def test_no_references_is_one_line(tmp_path, capsys):
    assert report.main(["--references", str(tmp_path / "none"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no plane references" in err[0] and str(tmp_path / "none") in err[0]
    assert not (tmp_path / "out").exists()


def test_from_json_without_a_json_is_one_line(tmp_path, capsys):
    assert report.main(["--from-json", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "near_field.json" in err[0]
