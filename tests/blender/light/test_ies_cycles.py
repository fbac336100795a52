"""A Caustic Cone read from a real IES file lights a floor as Cycles' own IES Texture node does.

Four tiny Cycles renders a file (caustic_cones.blender.measure.ies_check: the lamp and the
plain IES light, each hanging and upside down; radius-0 lights, so one sample per
pixel is exact). Done when, for every file of tests/core/ies_corpus: shape error
<= 3 % and flux agreement <= 1 % (issue 18). The full table, for any folder of files:
``python -m caustic_cones.blender.measure.ies_check tests/core/ies_corpus tests/core/ies_corpus/derived``.
"""
from pathlib import Path

import pytest

from caustic_cones.core.errors import InputError
from caustic_cones.core.ies import read_ies

pytestmark = pytest.mark.slow    # (renders: `make check` leaves it out)

CORPUS = Path(__file__).parents[2] / "core" / "ies_corpus"
RES = 64


def accepted_files():
    files = []
    for path in sorted(CORPUS.glob("**/*.ies")):
        try:
            read_ies(path)
        except InputError:
            continue
        files.append(path)
    return files


def test_the_corpus_is_found():
    assert len(accepted_files()) >= 10        # else the parametrized check below would check nothing


@pytest.mark.parametrize("path", accepted_files(), ids=lambda path: path.name)
def test_caustic_cone_matches_cycles_ies_node(addon, path):
    from caustic_cones.blender.measure.ies_check import check_file, expected_ratio
    profile, ratio, shape = check_file(path, res=RES)
    assert shape <= 0.03
    assert abs(ratio / expected_ratio(profile) - 1.0) <= 0.01


def test_the_check_sees_an_ignored_ballast_factor(addon):
    # The reader before issue 18 ignored the ballast factor: such a Caustic Cone is 1 / 0.88 as bright
    # as Cycles' light of the 0.88 file (the 13.6 % the issue measured). The check must see that.
    from caustic_cones.blender.measure.ies_check import compare, render_pair
    plain = render_pair(CORPUS / "infinity_phlb32_1995.ies", res=RES)
    ballast = render_pair(CORPUS / "derived" / "infinity_phlb32_ballast_088.ies", res=RES)
    ratio, shape = compare({"cone": plain["cone"], "cycles": ballast["cycles"]})
    assert ratio == pytest.approx(1 / 0.88, rel=0.01)
    assert shape <= 0.03


def test_the_report_command_refuses_a_missing_path(tmp_path, capsys):
    from caustic_cones.blender.measure.ies_check import main
    assert main([str(tmp_path / "nothing.ies")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nothing.ies'}: no such IES file or folder"
