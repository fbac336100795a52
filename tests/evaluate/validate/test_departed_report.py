"""Departed lamps: the photographs overrule a wrong description, and the band covers the truth as it claims.

Quick variants on the committed departed set (``captures/departed``, ``make departed`` + ``make fit``): the
measured radial profiles of one lamp (its ``fits/measured``) refitted against a small ray-optics prior of the
NOMINAL description, and the committed fits' bands scored against the lamps' far-field references."""
import glob
import json
import math
import os
import tomllib

import numpy as np
import pytest

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.exr import read_exr
from caustic_cones.evaluate.validate import departed as report
from caustic_cones.evaluate.metrics import radial_mean
from caustic_cones.evaluate import model_maps
from caustic_cones.fit import cone, photo_fit
from caustic_cones.lamp_profiles import cone_model, predict, raytrace
from caustic_cones.rig import departed

LAMP = os.path.join(departed.DEFAULT_FOLDER, "d1-round-high")
FITTED = sorted(glob.glob(os.path.join(departed.DEFAULT_FOLDER, "*", "fits", "*.json")))
needs_fits = pytest.mark.skipif(not FITTED, reason="the departed lamps are not fitted (make departed; make fit)")


def test_the_departed_section_and_summary_rows_are_spliced_into_an_existing_report():
    readme = "\n".join(["# V", "| quantity | median |", "|---|---|", "| rel. L2 of the photo measurement itself | 2 % |",
                         "", "## 7. Far", "x", "## Known limits", "- y"])
    once = report.splice(readme, [report.SECTION_TITLE, "", "table 1", ""], ["| departed lamps: a | 1 |"])
    twice = report.splice(once, [report.SECTION_TITLE, "", "table 2", ""], ["| departed lamps: a | 2 |"])
    lines = twice.split("\n")
    assert lines.count(report.SECTION_TITLE) == 1 and "table 2" in lines and "table 1" not in lines
    assert lines.index(report.SECTION_TITLE) < lines.index("## Known limits")
    assert [line for line in lines if line.startswith("| departed")] == ["| departed lamps: a | 2 |"]
    assert lines.index("| departed lamps: a | 2 |") == lines.index("| rel. L2 of the photo measurement itself | 2 % |") + 1


def _observations():
    out = []
    for path in sorted(glob.glob(os.path.join(LAMP, "fits", "measured", "*.json"))):
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
        p = data["profile"]
        radius, mean, sem = (np.asarray(p[k], dtype=np.float64) for k in ("radius", "mean", "sem"))
        valid = (np.asarray(p["count"]) >= 3) & np.isfinite(mean) & np.isfinite(sem)
        out.append(cone_model.Observation(data["name"], data["flame_z"], radius, mean, sem, valid))
    return sorted(out, key=lambda o: o.flame_z)


def _truth_error(fit, obs):
    """Relative L2 (ring-area weighted) of the fit's radial profile against the lamp's own floor.exr."""
    truth = read_exr(os.path.join(LAMP, "captures", obs.name, "floor.exr")).astype(np.float64)
    r, t = radial_mean(truth, 1.2)
    model = cone_model.predict_radial(fit, r, obs.flame_z, fit.depth())
    return math.sqrt(np.sum(r * (model - t) ** 2) / np.sum(r * t ** 2))


@needs_fits
def test_the_photographs_overrule_the_nominal_description_of_a_departed_lamp():
    observations = _observations()
    assert [o.name.split("-")[-1] for o in observations] == ["ground", "six_inch", "fifteen_inch"]
    nominal = load_apparatus()
    prior = raytrace.prior(nominal.configuration("round", "high", 0.0), rays=40000, quantiles=16)
    fit = photo_fit.fit_photo(observations, prior)
    described = photo_fit.description_residuals(observations, prior)
    stiff = cone.fit_physical(observations, prior)
    for obs in observations:
        # the description is far from this lamp's photographs; the photograph-led fit follows them
        assert described[obs.name] > 0.10
        assert fit.residuals[obs.name] < 0.6 * described[obs.name], (obs.name, fit.residuals, described)
        # and it predicts the lamp's own floor better than the description-bound fit does
        assert _truth_error(fit, obs) < _truth_error(stiff, obs), obs.name
    assert fit.warp.shift > 0.002     # the lamp's optics sit higher than described (flame +3.9 mm)


@needs_fits
def test_the_committed_bands_cover_the_far_field_truth_as_claimed():
    from caustic_cones.rig.references import load_reference

    rates = []
    fitted = [folder for folder in report.lamp_folders(departed.DEFAULT_FOLDER)
              if glob.glob(os.path.join(folder, "fits", "*.json"))]
    for folder in fitted:
        with open(os.path.join(folder, "departures.toml"), "rb") as handle:
            described_by = tomllib.load(handle).get("described_by")
        apparatus = load_apparatus(os.path.join(report.ROOT, described_by) if described_by else None)
        own = predict.ProfileSet.load(os.path.join(folder, "fits"), apparatus)
        (fixture, by_fill), = own.profiles.items()
        (fill, profile), = by_fill.items()
        for ref in sorted(glob.glob(os.path.join(folder, "references", "*", "reference.toml"))):
            truth, settings = load_reference(os.path.dirname(ref))
            flame_z = apparatus.configuration(fixture, fill, settings["height_m"]).flame_center[2]
            maps = [model_maps.near_field_map(report._band_profile(profile, which), flame_z, settings["extent_m"],
                                           truth.shape[0], 0.0, flame_z=flame_z) for which in ("low", "high")]
            rates.append(report.coverage(truth, *maps, settings["extent_m"]))
    assert len(fitted) >= 6 and len(rates) == 2 * len(fitted)
    # a 2 sigma band: it claims ~95 %; the set is small (maps of correlated bins), so allow 10 points
    assert np.mean(rates) >= report.CLAIMED_COVERAGE - 0.10, rates


def test_the_departed_table_says_what_each_lamp_departs_by_and_what_the_fit_moved():
    departures = {"glass_ior": 0.02, "wall_m": -0.0005, "size_scale": 0.97, "flame_radius_scale": 0.6,
                  "flame_height_m": -0.004, "water_level": -0.1}
    row = {"captured": False, "description": 0.3, "nominal_fit": None, "fitted": 0.1, "coverage": 0.9}
    moved = {"apex_rise_m": [0.001, -0.0123, 0.004], "spread": [0.8, 1.3]}
    results = {"d9-flat-medium": {"fixture": "flat", "fill": "medium", "departures": departures, "model": "transport",
                                  "held_out": {"transport": 0.18, "physical": 0.34}, "warp": None,
                                  "transport": moved, "disagreement": {}, "targets": {"1 m": row}},
               "o9-flat-rippled": {"fixture": "flat", "fill": "high", "departures": None, "family": "outside",
                                   "departs": "a ripple", "model": "photo", "held_out": {"physical": 0.30},
                                   "warp": None, "transport": None, "disagreement": {}, "targets": {"1 m": row}}}
    lines = report.departed_lines(results)
    line = next(line for line in lines if line.startswith("| d9-flat-medium | n "))
    assert "| n +0.020, wall -0.5 mm, size x0.970, flame r x0.60, flame -4.0 mm, water -10 % |" in line
    assert "transport (transport 18.0 %, physical 34.0 %)" in line
    assert "| rise ≤ 12.3 mm, spread x0.80-1.30 |" in line
    assert any(line.startswith("| o9-flat-rippled | a ripple | photo (physical 30.0 %)") for line in lines)
    # each model's median held-out error over the lamps it ran on: the numbers the choice is argued with
    assert any("physical 32.0 % (2 lamps)" in line and "transport 18.0 % (1 lamps)" in line for line in lines)
    # a drawn vessel has no nominal fit: said, not counted
    assert "| o9-flat-rippled | 1 m | 30.0 % | n/a | 10.0 % |" in "\n".join(lines)
    assert any(line.startswith("- Outside the family (1 lamps)") for line in lines)
    assert not any("earlier fit" in line for line in lines)
    # a lamp fitted by a model the fit no longer has is named as such
    results["d9-flat-medium"]["model"] = "traced"
    assert any(line.startswith("- Fitted by an earlier fit whose model is gone (d9-flat-medium: traced)")
               for line in report.departed_lines(results))
