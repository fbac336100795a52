"""The lux maps' figures: they are written, carry the plan, and hatch the bays whose difference is not told from 0."""
import numpy as np
import pytest

from caustic_cones.scene import lux_figure
from caustic_cones.scene.plan import plan_for_section

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


def _section():
    plan = plan_for_section("test")
    x0, x1, y0, y1 = plan.section_extent()
    return plan, (x0, x1, y0, y1), np.linspace(0.0, 30.0, 60 * 40).reshape(40, 60)


def test_a_lux_figure_is_a_picture(tmp_path):
    plan, extent, lux = _section()
    path = tmp_path / "lux.png"
    lux_figure.lux_figure(str(path), lux, extent, plan, "a map")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_the_difference_figure_hatches_the_bays_whose_interval_holds_zero(tmp_path):
    plan, extent, lux = _section()
    bays = [{"nave": nave, "bay": bay, "difference_mean_low": low, "difference_mean_high": high}
            for (nave, bay, _), (low, high) in zip(plan.bay_cells(), [(-1.0, 0.5), (0.1, 0.4), (-0.3, -0.1),
                                                                      (-0.2, 0.0)])]
    unclear = lux_figure.difference_figure(str(tmp_path / "d.png"), lux - 15.0, extent, plan, bays, "B − A")
    assert unclear == 2                      # (-1.0, 0.5) and (-0.2, 0.0) hold 0
    assert (tmp_path / "d.png").stat().st_size > 10_000


def test_floor_words():
    row = {"a_mean_value": 1.234, "a_mean_low": 0.5, "a_mean_high": 2.0}
    assert lux_figure.floor_words(row, "a") == "1.23 lx (95 %: 0.50–2.00)"
