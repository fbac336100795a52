"""A placed lamp of a drawn fixture: its cone from the description, traced once per description, fill and height."""
import pytest

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.data import PERIOD_LAMPS
from caustic_cones.lamp_profiles import description, lamp


def test_a_drawn_fixture_is_traced_once_per_fill_and_height_and_says_where_its_cone_comes_from(monkeypatch):
    calls = []
    real = description.described_profile

    def counting(*args, **kwargs):
        calls.append(args[1:4])
        return real(*args, **kwargs)

    monkeypatch.setattr(description, "described_profile", counting)
    monkeypatch.setattr(lamp, "_DESCRIBED", {})
    period = load_apparatus(PERIOD_LAMPS)
    first = lamp.described_lamp_profile(period, "polycandelon_cup", 0.5, 3.4, rays=4000)
    again = lamp.described_lamp_profile(load_apparatus(PERIOD_LAMPS), "polycandelon_cup", 0.5, 3.4, rays=4000)
    assert calls == [("polycandelon_cup", 0.5, 3.4)]
    assert first.provenance["source"] == "description" and first.provenance["validated_by_photographs"] is False
    assert first.fixture == "polycandelon_cup" and first.height == pytest.approx(3.4)
    first.intensity[:] = 0.0                                    # a copy: the cached cone is not the caller's
    assert again.intensity.max() > 0
    lamp.described_lamp_profile(period, "polycandelon_cup", 0.5, 2.4, rays=4000)
    lamp.described_lamp_profile(period, "jar_lamp", 0.5, 3.4, rays=4000)
    assert len(calls) == 3
