import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.core.ies import ies_text, parse_ies, read_ies, write_ies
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
    (GOOD.replace("TILT=NONE", "TILT=INCLUDE"), "only TILT=NONE"),
    (GOOD.replace("5 5", "5 5 5"), "wrong count"),
    (GOOD.replace("5 5", "5 five"), "'five' is not a number"),
    (GOOD.replace("5 5", "5 -5"), "negative"),
    (GOOD.replace("1 -1 1 2 1 1 2", "1 -1 1 2 1 3 2"), "type C"),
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
