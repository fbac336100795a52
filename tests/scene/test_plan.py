"""The Córdoba hall plan (bpy-free): naves, bays, sections, the dict round trip."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.scene.plan import HallPlan, plan_for_section


def test_nave_bounds_put_the_wide_axial_nave_in_the_middle():
    plan = HallPlan()
    bounds = np.array(plan.nave_bounds())
    widths = np.diff(bounds)
    assert len(widths) == 11
    assert_allclose(widths[5], 8.2)
    assert_allclose(np.delete(widths, 5), 6.7)
    assert_allclose(bounds[5] + bounds[6], 0.0, atol=1e-12)     # axial nave centred on x = 0
    assert_allclose(bounds[-1] - bounds[0], 10 * 6.7 + 8.2)


def test_sections_select_naves_and_bays():
    full = plan_for_section("full")
    assert (full.first_nave, full.last_nave, full.first_bay, full.bays) == (0, 10, 0, 12)
    assert len(full.bay_cells()) == 11 * 12
    test = plan_for_section("test")
    assert (test.first_nave, test.last_nave, test.bays) == (5, 6, 2)
    x0, x1, y0, y1 = test.section_extent()
    assert_allclose((x0, x1, y0, y1), (-4.1, 4.1 + 6.7, 0.0, 6.2))
    deep = plan_for_section("full", total_bays=36)
    assert deep.bays == 36


@pytest.mark.parametrize("kwargs, word", [
    ({"naves": "9-3"}, "naves"), ({"naves": "x"}, "naves"), ({"naves": "0-11"}, "naves"),
    ({"bays": 20}, "bays"), ({"roof_height": 14.0}, "roof_height"), ({"first_bay": 11, "bays": 3}, "bays"),
])
def test_bad_sections_are_refused_by_name(kwargs, word):
    with pytest.raises(InputError, match=word):
        plan_for_section("full", **kwargs)


def test_plan_round_trips_through_a_dict():
    plan = plan_for_section("maqsura", roof_height=11.0)
    assert HallPlan.from_dict(plan.to_dict()) == plan
    with pytest.raises(InputError, match="unknown keys"):
        HallPlan.from_dict({**plan.to_dict(), "spire": 1})
