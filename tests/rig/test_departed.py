"""The departed-lamp set (rig.departed): deterministic departures within their ranges, committed as generated."""
import os
import tomllib

import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import DEFAULT_PATH, load_apparatus
from caustic_cones.rig import departed

COMMITTED = departed.DEFAULT_FOLDER


@pytest.fixture(scope="module")
def nominal():
    with open(DEFAULT_PATH, "rb") as handle:
        return tomllib.load(handle)


def test_the_table_is_deterministic_and_departs_in_every_way_within_its_range(nominal):
    first, second = departed.lamp_table(nominal), departed.lamp_table(nominal)
    assert [row[3] for row in first] == [row[3] for row in second]
    assert {row[1] for row in first} == {"round", "cone", "flat"}
    assert {row[2] for row in first} == {"none", "medium", "high"}
    for _, _, _, departures, _ in first:
        for key, span in departed.RANGES.items():
            size = abs(departures[key] - 1.0) if key.endswith("_scale") else abs(departures[key])
            assert 0.5 * span - 1e-12 <= size <= span + 1e-12, (key, departures[key])


def test_a_departed_description_changes_what_it_says_and_nothing_else(nominal):
    departures = {"glass_ior": 0.03, "wall_m": 0.001, "size_scale": 1.05, "flame_radius_scale": 1.2,
                  "flame_height_m": -0.004, "water_level": 0.1}
    data = departed.departed_description(nominal, "flat", departures)
    p = data["fixtures"]["flat"]
    assert_allclose([p["outer_radius"], p["inner_radius"], p["rim_z"], p["inner_bottom_z"]],
                    [0.055 * 1.05, 0.055 * 1.05 - (0.003 * 1.05 + 0.001), 0.15 * 1.05, 0.005 * 1.05 + 0.001])
    assert_allclose(data["flame"]["radius"], 0.006)
    assert_allclose(data["flame"]["center_above_oil"], 0.008)
    assert_allclose(data["materials"]["glass_ior"], 1.55)
    assert data["fixtures"]["round"] == nominal["fixtures"]["round"]
    assert data["liquid"]["levels"] == nominal["liquid"]["levels"]   # the photographer's notes stay nominal
    lamp = departed.parse_apparatus(data, "lamp.toml")
    described = load_apparatus()
    for fill in ("medium", "high"):
        column = lambda app: app.configuration("flat", fill, 0.0).water_z - app.fixtures["flat"].inner_bottom_z
        assert_allclose(column(lamp), 1.1 * fill_value(described, fill) * (
            lamp.fixtures["flat"].inner_depth - described.liquid.headroom), rtol=1e-9)


def fill_value(app, name):
    return app.liquid.fill(name)


@pytest.mark.skipif(not os.path.isdir(COMMITTED), reason="no committed departed set")
def test_the_committed_lamps_are_the_generated_ones(nominal):
    for name, fixture, fill, departures, description in departed.lamp_table(nominal):
        folder = os.path.join(COMMITTED, name)
        committed = load_apparatus(os.path.join(folder, "apparatus.toml"))
        generated = departed.parse_apparatus(description, name)
        assert committed.materials == generated.materials and committed.flame == generated.flame
        assert committed.fixtures[fixture].params == generated.fixtures[fixture].params
        assert_allclose(committed.liquid.headroom, generated.liquid.headroom)
        for height in ("ground", "six_inch", "fifteen_inch"):
            assert os.path.isfile(os.path.join(folder, "captures", f"{fixture}-{fill}-{height}", "floor.exr"))
        with open(os.path.join(folder, "departures.toml"), "rb") as handle:
            assert tomllib.load(handle)["departures"] == pytest.approx(departures)
        references = sorted(os.listdir(os.path.join(folder, "references")))
        assert len(references) == 2
