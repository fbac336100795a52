"""The floor-map verb against the contract checker of ../shared, and its own argument checks.

The checker runs from the repository's copy (``check_floor_map.py`` beside this file), so a
user's clone runs it too; where ../shared exists, the copy must be the current one.
"""
import os
import subprocess
import sys

import pytest

from caustic_cones import cli
from caustic_cones.lamp_profiles import predict

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "check_floor_map.py")
SHARED_CHECKER = os.path.join(ROOT, "..", "shared", "tools", "check_floor_map.py")


def _fitted_fixtures():
    try:
        return set(predict.ProfileSet.load().profiles)
    except ValueError:
        return set()


@pytest.mark.skipif(not {"round", "cone"} <= _fitted_fixtures(),
                    reason="the checker asks for round and cone lamps: fit them first (make fit)")
@pytest.mark.slow
def test_model_engine_passes_the_contract_checker():
    p = subprocess.run([sys.executable, CHECKER, "--engine", "model", "--python", sys.executable],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "all checks pass" in p.stdout


@pytest.mark.skipif(not os.path.exists(SHARED_CHECKER), reason="../shared is absent (a user's clone)")
def test_the_repositorys_checker_is_the_shared_one():
    with open(CHECKER, "rb") as copy, open(SHARED_CHECKER, "rb") as shared:
        assert copy.read() == shared.read(), "copy ../shared/tools/check_floor_map.py to tests/evaluate/"


@pytest.mark.parametrize("bad, message", [
    (["--fill", "nan"], "--fill must be a finite number in [0, 1], got nan"),
    (["--fill", "1.5"], "--fill must be a finite number in [0, 1], got 1.5"),
    (["--height", "11"], "--height must be a finite number in [0, 10] m, got 11.0"),
    (["--res", "0"], "--res must be an integer in [1, 4096], got 0"),
    (["--tilt", "95"], "--tilt must be a finite number in [-89, 89] degrees, got 95.0"),
    (["--extent", "-1"], "--extent must be a finite number in (0, 1000] m, got -1.0"),
    (["--extent", "1e300"], "--extent must be a finite number in (0, 1000] m, got 1e+300"),
    (["--samples", "99999999"], "--samples must be an integer in [1, 65536], got 99999999"),
    (["--apparatus", "/no/such/lamp.toml"], "--apparatus /no/such/lamp.toml: no such file")])
def test_bad_arguments_exit_2_and_write_nothing(bad, message, tmp_path, capsys):
    out = tmp_path / "map.exr"
    args = {"--fixture": "round", "--fill": "0.5", "--height": "0.3"}
    args.update(dict(zip(bad[::2], bad[1::2])))
    argv = ["floor-map", *sum(([k, v] for k, v in args.items()), []), "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not out.exists()


def test_floor_map_defaults_to_the_profile_sets_fill_prediction():
    import argparse

    from caustic_cones.evaluate import floor_map

    parser = argparse.ArgumentParser()
    floor_map.add_arguments(parser)
    args = parser.parse_args(["--fixture", "round", "--fill", "0.7", "--height", "1", "--out", "x.exr"])
    assert args.interpolation == predict.DEFAULT_INTERPOLATION == "physical"
    assert set(predict.INTERPOLATIONS) == set(parser._option_string_actions["--interpolation"].choices)
