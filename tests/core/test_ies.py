import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.core.ies import edition, ies_text, parse_ies, read_ies, write_ies
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.core.units import LUMENS_PER_WATT

GOLDEN = Path(__file__).parent / "golden"


def golden_profile():
    """The profile behind golden/ring_round_high.ies (a ring at 30 degrees on a faint floor)."""
    return CausticConeProfile(
        theta=np.radians(np.arange(0, 181, 15)),
        intensity=[0.01, 0.02, 0.5, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0],
        fixture="round", fill=0.9, height=0.381, apex_offset=0.015, source_radius=0.005)


def test_writer_matches_golden_file():
    expected = (GOLDEN / "ring_round_high.ies").read_bytes()
    assert ies_text(golden_profile(), flame_power_w=0.015).encode("ascii") == expected


def test_golden_file_layout():
    lines = (GOLDEN / "ring_round_high.ies").read_bytes().decode("ascii").split("\r\n")
    assert lines[0] == "IESNA:LM-63-2002"
    tilt = lines.index("TILT=NONE")
    assert all(line.startswith("[") for line in lines[1:tilt])
    counts = lines[tilt + 1].split()
    assert counts[3:7] == ["13", "1", "1", "2"]  # 13 vertical angles, 1 horizontal, type C, metres


def test_round_trip_is_byte_identical(tmp_path):
    first = tmp_path / "a.ies"
    second = tmp_path / "b.ies"
    write_ies(golden_profile(), first, flame_power_w=0.015)
    write_ies(read_ies(first), second, flame_power_w=0.015)
    assert first.read_bytes() == second.read_bytes()


def test_read_back_gives_the_profile():
    profile = read_ies(GOLDEN / "ring_round_high.ies")
    reference = golden_profile()
    assert_allclose(profile.theta, reference.theta, atol=1e-12)
    assert_allclose(profile.intensity, reference.intensity, rtol=1e-6)
    assert (profile.fixture, profile.fill, profile.height) == ("round", 0.9, 0.381)
    assert_allclose([profile.apex_offset, profile.source_radius], [0.015, 0.005])


def test_hand_written_file_with_three_planes_and_multiplier():
    # Multiplier 2; planes 0, 90, 180 deg get trapezoid weights 1/4, 1/2, 1/4 (worked by hand):
    # 0 deg: 2*(10/4 + 30/2 + 20/4) = 45 cd; 45 deg: 40 cd; 90 deg: 2*(30/4 + 10/2 + 20/4) = 35 cd.
    profile = read_ies(GOLDEN / "hand_written_type_c.ies")
    assert_allclose(profile.evaluate(np.radians([0, 45, 90])), np.array([45, 40, 35]) / LUMENS_PER_WATT)
    assert_allclose(profile.evaluate(np.radians([90.01, 135, 180])), 0.0, atol=1e-12)
    assert ["MANUFAC", "nobody"] in profile.provenance["ies_keywords"]


GOOD = "IESNA:LM-63-2002\r\n[TEST] x\r\nTILT=NONE\r\n1 -1 1 2 1 1 2 0 0 0\r\n1 1 1\r\n0 180\r\n0\r\n5 5\r\n"


@pytest.mark.parametrize("text, message", [
    (GOOD.replace("TILT=NONE\r\n", ""), "TILT"),
    (GOOD.replace("TILT=NONE", "TILT=INCLUDE"), "TILT=INCLUDE number of tilt angles"),
    (GOOD.replace("1 1 1\r\n0 180", "1 1 1\r\n0 180\r\n0 5"), "wrong count"),
    (GOOD.replace("5 5", "5 5 5"), "wrong count"),
    (GOOD.replace("5 5", "5 five"), "'five' is not a number"),
    (GOOD.replace("5 5", "5 -5"), "negative"),
    (GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 2 1 3 2"), "type 3 \\(A\\) is not supported; only type C"),
    (GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 2 2 1 2").replace("0\r\n5 5", "45 90\r\n5 5 5 5"),
     "horizontal angles must start at 0 or 90"),
    (GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 2 2 1 2").replace("0\r\n5 5", "0 100\r\n5 5 5 5"),
     "cover neither"),
    (GOOD.replace("0 180", "180 0"), "increase"),
    ("", "empty"),
])
def test_malformed_files_are_refused(text, message):
    assert isinstance(parse_ies(GOOD), CausticConeProfile)
    with pytest.raises(InputError, match=message):
        parse_ies(text)


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(InputError, match="nothing.ies"):
        read_ies(tmp_path / "nothing.ies")


def test_candela_conversion_uses_the_flame_power():
    text = ies_text(CausticConeProfile(theta=[0, math.pi], intensity=[0.1, 0.1]), flame_power_w=2.0)
    assert text.split("\r\n")[-2] == f"{0.1 * 2.0 * LUMENS_PER_WATT:.7g} {0.1 * 2.0 * LUMENS_PER_WATT:.7g}"


# --- the LM-63 variants Blender's IES node renders (real files: tests/core/ies_corpus/README.md) ---------------

CORPUS = Path(__file__).parent / "ies_corpus"
REFUSED = {"ael_acp_type_b.ies": "type 2 \\(B\\)", "bega_50988_type_a.ies": "type 3 \\(A\\)"}


def corpus_files():
    return sorted(CORPUS.glob("**/*.ies"))


def test_the_corpus_manifest_lists_every_file():
    manifest = (CORPUS / "README.md").read_text(encoding="utf-8")
    files = corpus_files()
    assert len(files) >= 12
    for path in files:
        assert f"`{path.relative_to(CORPUS).as_posix()}`" in manifest, path.name


@pytest.mark.parametrize("path", corpus_files(), ids=lambda path: path.name)
def test_every_corpus_file_parses_or_is_refused_by_name(path):
    if path.name in REFUSED:
        with pytest.raises(InputError, match=REFUSED[path.name] + ".*only type C"):
            read_ies(path)
        return
    profile = read_ies(path)
    assert profile.total_flux() > 0 and np.isfinite(profile.intensity).all()
    assert profile.provenance["ies_standard"].startswith("LM-63-")


def test_fluxes_match_the_lumens_the_files_state():
    # Independent numbers: the manufacturers' own lumen figures in the header text.
    # GRSL: [_TOTALLUMINAIRELUMENS] 7108.8 (30 planes over 0..180 deg, candela multiplier 1.3599);
    # BEGA 50988: [LAMP] "1218 lm" (absolute photometry, one plane, 0..90 deg).
    grsl = read_ies(CORPUS / "ael_grsl_2002.ies")
    bega = read_ies(CORPUS / "bega_50988_1995.ies")
    assert_allclose(grsl.total_flux() * LUMENS_PER_WATT, 7108.8, rtol=2e-3)
    assert_allclose(bega.total_flux() * LUMENS_PER_WATT, 1218.0, rtol=2e-3)


def test_ballast_and_ballast_lamp_factors_scale_candela_as_cycles_does():
    base = read_ies(CORPUS / "infinity_phlb32_1995.ies")
    ballast = read_ies(CORPUS / "derived" / "infinity_phlb32_ballast_088.ies")
    assert_allclose(ballast.intensity, 0.88 * base.intensity, rtol=1e-12, atol=1e-12)
    assert ballast.provenance["ies_factors"]["applied"] == pytest.approx(0.88)
    bega = read_ies(CORPUS / "bega_50988_1995.ies")
    lamp_factor = read_ies(CORPUS / "derived" / "bega_50988_ballast_lamp_095.ies")
    assert_allclose(lamp_factor.intensity, 0.95 * bega.intensity, rtol=1e-12, atol=1e-12)


def test_lm63_2019_file_generation_type_is_a_code_not_a_factor():
    bega = read_ies(CORPUS / "bega_50988_1995.ies")
    newer = read_ies(CORPUS / "derived" / "bega_50988_lm63_2019.ies")
    assert_allclose(newer.intensity, bega.intensity, rtol=1e-12, atol=1e-12)
    assert newer.provenance["ies_standard"] == "LM-63-2019"
    assert newer.provenance["ies_factors"]["file_generation_type"] == pytest.approx(1.1)


def test_lm63_2002_example_with_tilt_include():
    profile = read_ies(CORPUS / "lm63_2002_example.ies")
    tilt = profile.provenance["ies_tilt"]
    assert tilt["lamp_to_luminaire_geometry"] == 1 and not tilt["applied"]
    assert_allclose(tilt["angles_deg"], np.arange(0, 181, 15))
    assert_allclose(tilt["factors"][:4], [1.0, 0.95, 0.94, 0.90])
    # Planes 0, 45, 90 (a quadrant, mirrored to the circle): trapezoid weights 1/4, 1/2, 1/4, worked by hand:
    # 22.5 deg: 50000/4 + 35000/2 + 20000/4 = 35000 cd; 90 deg: 5000/4 + 3000/2 + 1000/4 = 3000 cd; dark below.
    assert_allclose(profile.evaluate(np.radians([0, 22.5, 90])), np.array([100000, 35000, 3000]) / LUMENS_PER_WATT)
    assert profile.evaluate(np.radians(91.0)) == 0.0


def test_1986_free_text_header_and_trailing_end_are_read_and_kept():
    profile = read_ies(CORPUS / "erco_double_focus_1986.ies")
    assert profile.provenance["ies_standard"] == "LM-63-1986"
    keywords = profile.provenance["ies_keywords"]
    assert keywords[0] == ["OTHER", "ERCO Leuchten GmbH"] and keywords[1] == ["MORE", "3399_0 - IES format"]
    assert len(keywords) == 9
    # candela multiplier 2.2 times the first value
    assert_allclose(profile.evaluate(0.0), 2.2 * 681.879276637 / LUMENS_PER_WATT)
    back = parse_ies(ies_text(profile))
    assert back.provenance["ies_keywords"] == keywords
    assert_allclose(back.intensity, profile.intensity, rtol=1e-6)


def test_radiance_header_lines_and_tilt_file():
    profile = read_ies(CORPUS / "radiance_examp1.ies")
    assert ["OTHER", 'SCCSid "$SunId$ LBL"'] in profile.provenance["ies_keywords"]
    assert ["OTHER", "GEOM=examp1.mgf"] in profile.provenance["ies_keywords"]
    tilted = read_ies(CORPUS / "derived" / "radiance_examp1_tilt_file.ies")
    assert tilted.provenance["ies_tilt_file"] == "examp1_tilt.dat"
    assert_allclose(tilted.intensity, profile.intensity)


@pytest.mark.parametrize("first_line, year", [
    ("IESNA:LM-63-2002", "2002"), ("IESNA: LM-63-2002 ", "2002"), ("IESNA:LM-63-1995", "1995"),
    ("IESNA91", "1991"), ("IESNA94", "1994"), ("IES:LM-63-2019", "2019"), (" IESNA:LM-63-1995", "1995"),
    ("ERCO Leuchten GmbH  BY: ERCO/LUM650/8701", "1986"), ("[TEST] x", "1986")])
def test_edition_of_the_first_line(first_line, year):
    assert edition(first_line) == year


def test_planes_to_345_degrees_are_closed_to_the_circle():
    # 0, 120, 240: Cycles closes the circle (360 - 240 = the step); the mean weights each plane 1/3.
    text = GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 2 3 1 2").replace("0\r\n5 5", "0 120 240\r\n3 3 6 6 9 9")
    assert_allclose(parse_ies(text).evaluate(0.0), 6.0 / LUMENS_PER_WATT)


def test_foreign_files_follow_cycles_cubic_between_their_angles():
    # One plane, angles 0, 30, 60, 90, values 8, 4, 2, 0 (Cycles' Catmull-Rom, worked by hand):
    # segment 30..60 at t = 1/2 uses a, b, c, d = 8, 4, 2, 0:
    # 0.5 * (((0 + 3 * 2 - 8) / 2 + (16 - 20 + 8 - 0)) / 2 + (2 - 8)) / 2 + 4 = 2.875
    # segment 0..30 at t = 1/2 uses a = the value at index 1 (4), b, c, d = 8, 4, 2:
    # 0.5 * (((2 + 12 - 4) / 2 + (8 - 40 + 16 - 2)) / 2 + (4 - 4)) / 2 + 8 = 6.375
    text = GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 4 1 1 2").replace("0 180\r\n0\r\n5 5", "0 30 60 90\r\n0\r\n8 4 2 0")
    profile = parse_ies(text)
    assert profile.provenance["ies_interpolation"] == "cubic (Cycles)"
    assert_allclose(profile.evaluate(np.radians([0, 15, 30, 45, 60])) * LUMENS_PER_WATT, [8, 6.375, 4, 2.875, 2])
    own = read_ies(GOLDEN / "ring_round_high.ies")
    assert own.provenance["ies_interpolation"] == "linear" and own.theta.size == 13
