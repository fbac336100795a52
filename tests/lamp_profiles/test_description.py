"""The cone of a vessel nobody photographed, from its description alone (lamp_profiles.description, floor-map)."""
import json
import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones import cli
from caustic_cones.core.apparatus import DEFAULT_PATH, load_apparatus, parse_apparatus
from caustic_cones.lamp_profiles import description

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VESSELS = os.path.join(ROOT, "captures", "vessels", "vessels.toml")
REPORT = os.path.join(ROOT, "reports", "validation", "vessels.json")


def _transparent():
    """A jar whose glass, water and oil all have index 1: only the wick holder and the flame stand in the way."""
    with open(DEFAULT_PATH, "rb") as handle:
        data = tomllib.load(handle)
    data["materials"] = {"glass_ior": 1.0, "water_ior": 1.0, "oil_ior": 1.0}
    data["fixtures"]["clear"] = {"outer": [[0, 0], [0.05, 0], [0.05, 0.12]],
                                 "inner": [[0, 0.004], [0.047, 0.004], [0.047, 0.12]]}
    return parse_apparatus(data, "clear.toml")


def test_a_transparent_vessel_lights_the_floor_as_the_bare_flame():
    """Past the wick holder's shadow (atan((r_h + r_f)/d) = 45 deg) E = Phi/(4 pi) cos^3(theta)/h^2."""
    app = _transparent()
    profile, configuration = description.described_profile(app, "clear", 0.5, 1.0, rays=65536, workers=1)
    assert profile.provenance["source"] == "description" and profile.provenance["validated_by_photographs"] is False
    theta = np.radians(np.arange(50.0, 76.0, 1.0))
    assert_allclose(profile.evaluate(theta), 1 / (4 * math.pi), rtol=0.08)
    h = configuration.flame_center[2]
    radius = h * np.tan(theta)
    image, _ = description.apparatus_floor_map(app, "clear", 0.5, 1.0, extent=4 * radius[-1], res=64, rays=65536, workers=1)
    pixel = 4 * radius[-1] / 64
    centres = (np.arange(64) + 0.5) * pixel - 2 * radius[-1]
    x, y = np.meshgrid(centres, -centres)
    r = np.hypot(x, y)
    band = (r > radius[0]) & (r < radius[-1])
    expected = np.cos(np.arctan(r[band] / h)) ** 3 / (4 * math.pi * h ** 2)
    assert abs(np.mean(image[band] / expected) - 1) < 0.03


def test_the_same_rays_for_a_seed_and_a_split_over_processes_that_adds_up():
    app = load_apparatus(VESSELS)
    configuration = app.configuration("beaker", 0.5, 0.0)
    one = description.trace_rays(configuration, 8192, 5, workers=2)
    two = description.trace_rays(configuration, 8192, 5, workers=2)
    assert np.array_equal(one.position, two.position)
    assert_allclose(one.weight, configuration.flame_flux / 8192)
    assert one.weight.sum() + one.lost <= configuration.flame_flux + 1e-12


def _floor_map(argv, capsys):
    status = cli.main(["floor-map", *argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_floor_map_of_a_described_vessel_says_where_its_cone_comes_from(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(description, "RAYS", 16384)
    out = tmp_path / "tulip.exr"
    status, stdout, _ = _floor_map(["--apparatus", VESSELS, "--fixture", "tulip", "--fill", "0.5", "--height", "2",
                                    "--res", "32", "--out", str(out)], capsys)
    assert status == 0 and out.is_file()
    line = json.loads(stdout.strip())
    for key in ("engine", "seconds", "fixture", "fill", "height", "extrapolated"):
        assert key in line
    assert line["source"] == "description" and line["validated_by_photographs"] is False
    assert line["extrapolated"] is True and "departed" in line["uncertainty"]["meaning"]


@pytest.mark.parametrize("edit, message", [
    ({"inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.05], [0.031, 0.05], [0.02, 0.05], [0.035, 0.09]]},
     "fixtures.tulip.inner"),
    ({"inner": [[0, 0.004], [0.07, 0.004], [0.07, 0.14]]}, "inner wall is outside the outer one"),
])
def test_floor_map_refuses_a_bad_vessel_with_one_line_and_writes_nothing(edit, message, tmp_path, capsys):
    with open(VESSELS, encoding="utf-8") as handle:
        text = handle.read()
    data = tomllib.loads(text)
    data["fixtures"]["tulip"].update(edit)
    from caustic_cones.rig.captures import toml_dumps

    bad = tmp_path / "my_lamps.toml"
    bad.write_text(toml_dumps(data))
    out = tmp_path / "map.exr"
    status, stdout, stderr = _floor_map(["--apparatus", str(bad), "--fixture", "tulip", "--fill", "0.5",
                                         "--height", "2", "--out", str(out)], capsys)
    lines = stderr.strip().splitlines()
    assert status == 2 and stdout == "" and len(lines) == 1
    assert lines[0].startswith("error: ") and "my_lamps.toml: fixtures.tulip" in lines[0] and message in lines[0]
    assert not out.exists()


def test_an_unknown_vessel_names_the_file(tmp_path, capsys):
    status, _, stderr = _floor_map(["--fixture", "tulip", "--fill", "0.5", "--height", "2",
                                    "--out", str(tmp_path / "x.exr")], capsys)
    assert status == 2 and "apparatus.toml: unknown fixture 'tulip'" in stderr


def test_the_uncertainty_is_the_reports_numbers():
    if not os.path.isfile(REPORT):
        pytest.skip("reports/validation/vessels.json not generated (make vessels)")
    with open(REPORT, encoding="utf-8") as handle:
        drawing = json.load(handle)["provisional_uncertainty_rel_l2"]
    with open(os.path.join(os.path.dirname(REPORT), "results.json"), encoding="utf-8") as handle:
        departed = json.load(handle)["departed_summary"]
    numbers = description.DESCRIPTION_UNCERTAINTY
    assert numbers["drawing_tolerance_relative_l2"] == pytest.approx(drawing, abs=5e-4)
    assert numbers["relative_l2"] == pytest.approx(departed["far_description_median"], abs=5e-4)
    assert numbers["captured_heights_relative_l2"] == pytest.approx(departed["captured_description_median"], abs=5e-4)
