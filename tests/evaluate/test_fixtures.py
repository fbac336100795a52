"""The fixtures report: its numbers against closed forms, its claims against constructed rows."""
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core import planes
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate import fixtures


def _isotropic(intensity=0.1):
    return CausticConeProfile(theta=np.linspace(0, math.pi, 181), intensity=np.full(181, intensity))


def test_directional_flux_of_an_isotropic_lamp_is_the_solid_angle_times_its_intensity():
    lamp = _isotropic(0.1)
    for cap_deg in (30.0, 90.0):
        cap = math.radians(cap_deg)
        assert_allclose(fixtures.directional_flux(lamp, cap), 0.1 * 2 * math.pi * (1 - math.cos(cap)), rtol=1e-9)


def test_plane_numbers_of_an_isotropic_lamp_follow_the_inverse_square_cosine_law():
    lamp, height, extent, lumens = _isotropic(1 / (4 * math.pi)), 1.2, 4.8, 10.0
    image = planes.profile_floor_map(lamp, height, extent=extent, res=256)
    numbers = fixtures.plane_numbers(image, extent, lumens)
    # E(r) = I h / (h^2 + r^2)^1.5 per W; in lux for a flame of `lumens` lm: E * lumens
    law = lambda r: lumens * lamp.intensity[0] * height / (height ** 2 + r ** 2) ** 1.5
    assert_allclose(numbers["under_lux"], law(0.0), rtol=2e-3)
    assert_allclose(numbers["beside_lux"], law(fixtures.BESIDE_RADIUS_M), rtol=5e-3)
    assert_allclose(numbers["peak_lux"], law(0.0), rtol=2e-3)
    assert numbers["peak_radius_m"] < extent / 256


def _rows(dry_30, wet_30, dry_peak, wet_peak):
    rows = []
    for label, plane in (("ground", "floor"), ("six_inch", "floor"), ("fifteen_inch", "floor"),
                         ("2 m", "desk"), ("3 m", "desk"), ("4 m", "desk")):
        for fixture in ("round", "cone", "flat"):
            for fill in ("none", "medium", "high"):
                dry = fill == "none"
                rows.append({"height": label, "plane": plane, "fixture": fixture, "fill": fill,
                             "flux_30deg": dry_30 if dry else wet_30, "peak_lux": dry_peak if dry else wet_peak,
                             "peak_radius_m": 0.1, "under_lux": 0.5, "beside_lux": 0.2, "ring_radius_m": 0.3})
    return rows


def test_claims_follow_the_numbers_both_ways():
    little = fixtures.claims(_rows(dry_30=0.02, wet_30=0.1, dry_peak=1.0, wet_peak=20.0), 10.0)
    assert little[0][1].startswith("true for round, cone, flat")
    # the 18 filled hanging rows peak at 20 lx, the 9 empty ones at 1 lx
    assert "in 18 of 18" in little[1][1] and "18 of 27 hanging cases reach" in little[2][1]
    much = fixtures.claims(_rows(dry_30=0.09, wet_30=0.1, dry_peak=1.0, wet_peak=1.2), 10.0)
    assert much[0][1].startswith("not true for any fixture")
    assert "in 0 of 18" in much[1][1] and "0 of 27 hanging cases reach" in much[2][1]


def test_bad_lumens_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "report"
    assert fixtures.main(["--out", str(out), "--lumens", "nan"]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not out.exists()


def test_the_committed_report_is_complete():
    folder = fixtures.DEFAULT_OUT
    if not os.path.isdir(folder):
        pytest.skip("no committed reports/fixtures")
    names = set(os.listdir(folder))
    assert {"README.md", "fixtures.csv"} <= names
    assert {fixtures.figure_name(label) for label in
            ("ground", "six_inch", "fifteen_inch", "2 m", "3 m", "4 m")} <= names
    with open(os.path.join(folder, "fixtures.csv"), encoding="utf-8") as handle:
        assert len(handle.read().strip().splitlines()) == 1 + 3 * 3 * 6


@pytest.mark.slow
def test_the_report_is_written_from_the_shipped_fits(tmp_path):
    out = tmp_path / "report"
    assert fixtures.main(["--out", str(out)]) == 0
    with open(out / "fixtures.csv", encoding="utf-8") as handle:
        rows = handle.read().strip().splitlines()
    assert len(rows) == 1 + 3 * 3 * 6
    assert {fixtures.figure_name("ground"), "README.md"} <= set(os.listdir(out))


def test_a_folder_of_the_users_is_refused_before_the_maps(tmp_path, capsys):
    out = tmp_path / "report"
    out.mkdir()
    (out / "notes.md").write_text("mine")
    assert fixtures.main(["--out", str(out)]) == 2
    assert "notes.md, which this tool did not write" in capsys.readouterr().err
    assert os.listdir(out) == ["notes.md"]
