"""The jar lamp's wick tube as one more glass annulus: inside the cavity, and a measure that can see it."""
import numpy as np
import pytest

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.data import PERIOD_LAMPS
from caustic_cones.evaluate import period_tube


def test_the_tube_stands_in_the_liquid_on_the_axis():
    configuration = load_apparatus(PERIOD_LAMPS).configuration("jar_lamp", 0.5, 0.0)
    added = period_tube.with_tube(configuration).interfaces[len(configuration.interfaces):]
    assert {i.name for i in added} == {"tube_outer_water", "tube_inner_water", "tube_outer_oil", "tube_inner_oil",
                                       "tube_top"}
    for interface in added:
        assert interface.inside == "glass" and interface.outside in ("water", "oil")
        assert interface.z.max() < configuration.oil_z
        for r, z in zip(interface.r, interface.z):
            assert r < configuration.fixture.inner_radius(z)
    # the normal points to the outside medium: away from the glass of the annulus
    outer = next(i for i in added if i.name == "tube_outer_water")
    inner = next(i for i in added if i.name == "tube_inner_water")
    assert outer.normal_r[0] == 1.0 and inner.normal_r[0] == -1.0 and inner.r[0] < outer.r[0]


def test_a_tube_wide_enough_to_matter_shows_above_the_noise(monkeypatch):
    monkeypatch.setattr(period_tube, "TUBE_OUTER", 0.03)
    monkeypatch.setattr(period_tube, "TUBE_WALL", 0.004)
    result = period_tube.measure(rays=30000, workers=1)
    assert np.isfinite(result["relative_l2_change"])
    assert result["relative_l2_change"] > 3 * result["relative_l2_noise"]
    assert result["floor_flux_ratio"] == pytest.approx(1.0, abs=0.2)
