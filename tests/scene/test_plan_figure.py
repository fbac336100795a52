"""The plan drawn under the hall's maps: where the builder puts the columns, the wall, mihrab and maqsura."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402
from numpy.testing import assert_allclose  # noqa: E402

from caustic_cones.scene.plan import plan_for_section  # noqa: E402
from caustic_cones.scene.plan_figure import draw_plan, plan_marks, scale_bar  # noqa: E402


def test_the_full_halls_plan():
    plan = plan_for_section("full")
    marks = plan_marks(plan)
    # 10 arcades between the 11 naves, a column at every bay line but the courtyard's end (12 of 13)
    assert marks["columns"].shape == (10 * 12, 2)
    bounds = plan.nave_bounds()
    assert set(marks["columns"][:, 0].round(6)) == {round(x, 6) for x in bounds[1:-1]}
    assert_allclose(sorted(set(marks["columns"][:, 1].round(6))), [k * plan.bay_depth for k in range(12)], atol=1e-9)
    assert marks["mihrab"] == pytest.approx((-1.8, 1.8, -4.0, 0.0))
    first, last, deep = plan.maqsura_range()
    assert marks["maqsura"] == pytest.approx((bounds[first], bounds[last + 1], 0.0, deep * plan.bay_depth))
    assert marks["qibla_wall"][2:] == pytest.approx((-plan.wall_thickness, 0.0))
    assert len(marks["bay_lines"]) == 13 and len(marks["nave_lines"]) == 10


def test_a_section_away_from_the_qibla_wall_has_no_wall_mihrab_or_maqsura():
    plan = plan_for_section("full", bays=3, first_bay=6)
    marks = plan_marks(plan)
    assert marks["qibla_wall"] is None and marks["mihrab"] is None and marks["maqsura"] is None
    assert marks["columns"].shape == (10 * 4, 2)            # bay lines 6..9, none at the courtyard's end


def test_drawing_puts_the_plan_and_a_round_scale_bar_on_the_axes():
    fig, ax = plt.subplots()
    plan = plan_for_section("test")
    before = len(ax.lines) + len(ax.patches) + len(ax.texts)
    draw_plan(ax, plan)
    assert len(ax.lines) + len(ax.patches) + len(ax.texts) > before + 5
    texts = [text.get_text() for text in ax.texts]
    assert {"qibla wall", "mihrab", "maqsura"} <= set(texts) and any(t.endswith(" m") for t in texts)
    assert ax.get_ylim()[0] < -plan.mihrab_depth
    assert scale_bar(ax, 0.0, 10.0, 75.0) == 10.0 and scale_bar(ax, 0.0, 10.0, 14.9) == 2.0
    plt.close(fig)
