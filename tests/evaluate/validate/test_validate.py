"""The validation report on a small hand-made fits folder whose truth is known exactly."""
import json
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones import cli
from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.exr import write_exr
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate.validate import compute as validate_compute
from caustic_cones.evaluate.validate import report as validate_report
from caustic_cones.evaluate.validate import run as validate
from caustic_cones.evaluate import model_maps
from caustic_cones.lamp_profiles import predict


def _profile(fill, peak_deg):
    theta = np.linspace(0, math.pi, 721)
    intensity = 0.02 + np.exp(-0.5 * ((np.degrees(theta) - peak_deg) / 3.0) ** 2)
    names = {0.0: "none", 0.5: "medium", 0.9: "high"}
    captures = [f"round-{names[fill]}-{h}" for h in ("six_inch", "fifteen_inch")]
    return CausticConeProfile(theta=theta, intensity=intensity, fixture="round", fill=fill,
                              provenance={"kind": "fitted", "captures": captures, "heights_m": [0.1524, 0.381],
                                          "apex_offset_m": 0.0, "source_radius_m": 0.0,
                                          "residual_rel_l2": {c: 0.0 for c in captures}})


@pytest.mark.slow
def test_report_scores_a_perfect_prediction_and_the_fill_leave_one_out(tmp_path, monkeypatch):
    monkeypatch.setattr(predict, "RAY_COUNT", 400)   # the guided column only needs to run here
    apparatus = load_apparatus()
    captures, fits, out = tmp_path / "captures", tmp_path / "fits", tmp_path / "report"
    profiles = {0.0: _profile(0.0, 20.0), 0.9: _profile(0.9, 40.0)}
    # the medium fill's truth is the displacement interpolation itself: its leave-one-out is exact
    w = 0.5 / 0.9
    medium = predict.displacement_interpolate(profiles[0.0], profiles[0.9], w, fixture="round", fill=0.5,
                                              provenance=_profile(0.5, 30.0).provenance)
    profiles[0.5] = medium
    for fill, profile in profiles.items():
        name = {0.0: "none", 0.5: "medium", 0.9: "high"}[fill]
        profile.save_json(str(fits / f"round-{name}.json"))
        for height in ("six_inch", "fifteen_inch"):
            flame_z = apparatus.configuration("round", fill, height).flame_center[2]
            image = model_maps.near_field_map(profile, flame_z, 1.2, 64)
            write_exr(str(captures / f"round-{name}-{height}" / "floor.exr"), image)
            write_exr(str(fits / "measured" / f"round-{name}-{height}.exr"), image)
    results = validate.run_validation(str(captures), str(fits), str(out), skip_hdr=True, progress=lambda *_: None)
    assert_allclose(results["summary"]["captured_rel_l2"]["median"], 0.0, atol=1e-6)
    loo = results["loo_fill"]["round-medium-fifteen_inch"]
    assert loo["displacement"]["rel_l2"] < 0.02
    assert loo["linear"]["rel_l2"] > 5 * loo["displacement"]["rel_l2"]
    text = (out / "README.md").read_text()
    assert "| rel. L2, captured configurations" in text and "met" in text
    for png in ("intensity_curves.png", "side_by_side_round.png", "loo_fill_profiles.png"):
        assert (out / png).stat().st_size > 1000
    saved = json.loads((out / "results.json").read_text())
    assert saved["summary"]["captured_rel_l2"]["n"] == 6


def test_missing_fits_exit_2(tmp_path, capsys):
    status = cli.main(["validate", "--captures", str(tmp_path), "--out", str(tmp_path / "r"), "--skip-hdr"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "no fitted profiles" in err[0]
    assert not os.path.exists(tmp_path / "r")


def test_missing_apparatus_file_exits_2(tmp_path, capsys):
    status = cli.main(["validate", "--captures", str(tmp_path), "--out", str(tmp_path / "r"), "--skip-hdr",
                       "--apparatus", str(tmp_path / "lamp.toml")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "lamp.toml: no such file" in err[0], err
    assert not os.path.exists(tmp_path / "r")


# ---------------------------------------------------------------- far field against the committed references
# Flux-on-map tolerance of `floor-map --engine model` against the Mitsuba references at 1 m and 3 m
# (fills 0.9 and 0.7): set from the measured worst case (reports/validation section 7) with a margin.
FAR_FIELD_FLUX_TOLERANCE = 0.10
REFERENCE_COUNT = 12


@pytest.mark.slow
def test_far_field_references_load_and_predictions_keep_their_flux():
    from caustic_cones.rig.references import DEFAULT_FOLDER, all_references, load_reference

    # (fill 0.7 comes from the shipped fill grid: nothing is traced)
    ids = [r[0] for r in all_references()]
    assert len(ids) == REFERENCE_COUNT
    for ident in ids:
        truth, settings = load_reference(os.path.join(DEFAULT_FOLDER, ident))
        assert truth.shape == (settings["resolution"],) * 2 and np.isfinite(truth).all() and truth.min() >= 0
        assert settings["render"]["noise_reached"] <= 0.03
        assert_allclose(truth.sum() * (settings["extent_m"] / truth.shape[0]) ** 2,
                        settings["floor"]["flux_on_map_w"], rtol=1e-3)
    rows = validate_compute.far_field_results(DEFAULT_FOLDER, predict.ProfileSet.load(), progress=lambda *_: None)
    assert sorted(rows) == sorted(ids)
    for ident, row in rows.items():
        assert row["finite"], ident
        assert abs(row["flux_error"]) <= FAR_FIELD_FLUX_TOLERANCE, (ident, row["flux_error"])


def test_far_field_section_is_spliced_before_the_known_limits():
    row = {"rel_l2": 0.25, "flux_error": -0.02, "ring_radius_truth": 0.5, "ring_radius_error": 0.01,
           "ring_width_error": -0.02, "ssim": 0.9, "reference_noise": 0.012, "fixture": "round", "fill": 0.9,
           "height_m": 1.0}
    readme = "# R\n\n## 5. x\n\nrow\n\n## Known limits\n\n- y\n"
    once = validate_report.splice_far_field(readme, {"round-0.9-1": row})
    assert once.index(validate_report.FAR_FIELD_TITLE) < once.index("## Known limits") and "| round-0.9-1 | 25.0 % |" in once
    twice = validate_report.splice_far_field(once, {"round-0.9-1": dict(row, rel_l2=0.5)})
    assert twice.count(validate_report.FAR_FIELD_TITLE) == 1 and "| round-0.9-1 | 50.0 % |" in twice
    assert "| round-0.9-1 | 25.0 % |" not in twice


def test_a_reference_without_its_floor_map_is_named(tmp_path):
    import pytest

    from caustic_cones.core.errors import InputError
    from caustic_cones.rig.references import load_reference

    folder = tmp_path / "round-0.9-3"
    folder.mkdir()
    (folder / "reference.toml").write_text('fixture = "round"\n')
    with pytest.raises(InputError, match="round-0.9-3: missing floor.exr"):
        load_reference(str(folder))
