"""Built-in profiles: data-driven from caustic_cones/profiles/*.json; the analytic TEST ones are exact."""
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.lamp_profiles import builtins as profiles
from caustic_cones.core.errors import InputError
from caustic_cones.lamp_profiles import analytic


def test_test_profiles_are_shipped_labelled_and_current(tmp_path):
    names = profiles.builtin_names()
    assert {"test_flat", "test_ring", "test_peak20"} <= set(names)
    analytic.write_all(tmp_path)
    for name in analytic.TEST_PROFILES:
        assert profiles.describe(name).startswith("TEST profile")
        shipped = json.loads(open(profiles.builtin_path(name)).read())
        regenerated = json.loads((tmp_path / f"{name}.json").read_text())
        # floats regenerated on another CPU or numpy may differ in the last bits: compare those with a tolerance
        for key in ("theta_deg", "intensity"):
            assert_allclose(shipped.pop(key), regenerated.pop(key), rtol=1e-12, atol=0.0)
        assert shipped == regenerated


def test_analytic_values():
    deg = math.pi / 180
    theta = np.array([0.0, 20 * deg, 35 * deg, 60 * deg, 120 * deg])
    four_pi = 4 * math.pi
    assert_allclose(profiles.load_builtin("test_flat").evaluate(theta), np.full(5, 1 / four_pi), rtol=1e-12)
    ring = [0.3 + 1.7 * math.exp(-((t - 35 * deg) / (8 * deg)) ** 2) if t < math.pi / 2 else 0.3 for t in theta]
    assert_allclose(profiles.load_builtin("test_ring").evaluate(theta), np.array(ring) / four_pi, rtol=1e-4)
    peak = [0.2 + 3.0 * math.exp(-0.5 * ((t - 20 * deg) / (3 * deg)) ** 2) for t in theta]
    assert_allclose(profiles.load_builtin("test_peak20").evaluate(theta), np.array(peak) / four_pi, rtol=1e-4)
    assert profiles.load_builtin("test_flat").total_flux() == pytest.approx(1.0, rel=1e-9)


def test_a_dropped_in_file_becomes_a_builtin(tmp_path, monkeypatch):
    monkeypatch.setattr(profiles, "FOLDER", str(tmp_path))
    assert profiles.builtin_names() == []
    analytic.test_profile("test_ring").save_json(tmp_path / "round-high-fifteen_inch.json")
    assert profiles.builtin_names() == ["round-high-fifteen_inch"]
    assert profiles.load_builtin("round-high-fifteen_inch").provenance["analytic"] == "test_ring"
    with pytest.raises(InputError, match="'teapot' does not exist"):
        profiles.load_builtin("teapot")


def test_the_fitted_builtins_are_the_projects_fits():
    """Lamp placement predicts from the shipped copies; `fit --export-builtins` writes them beside captures/fits."""
    import glob
    import os

    fits = os.path.join(os.path.dirname(__file__), "..", "..", "captures", "fits")
    fitted = sorted(os.path.basename(p)[:-5] for p in glob.glob(os.path.join(fits, "*-*.json")))
    assert len(fitted) == 9 and set(fitted) <= set(profiles.builtin_names())
    for name in fitted:
        with open(os.path.join(fits, name + ".json"), "rb") as project, open(profiles.builtin_path(name), "rb") as shipped:
            assert project.read() == shipped.read(), f"{name}: run `python -m caustic_cones fit --export-builtins`"
