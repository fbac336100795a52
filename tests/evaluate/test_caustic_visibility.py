"""The pool-of-light study: the direct lux against a hand computation, the neighbours' reach, the contrast and
visibility numbers, and the flame at which a pool becomes visible."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.night_view import contrast_threshold
from caustic_cones.evaluate import caustic_visibility as cv
from caustic_cones.lamp_profiles.lamp import predicted_profile
from caustic_cones.scene.layout import jar_lamp_positions
from caustic_cones.scene.plan import plan_for_section


def test_direct_lux_is_the_cone_law_summed_over_lamps():
    profile = predicted_profile("cone", 0.9, 3.0)
    apex = cv.apex_height("cone", 0.9, 3.0, profile)
    lamps = np.array([[0.0, 0.0], [3.1, 0.0]])
    points = np.array([[0.0, 0.0], [1.0, 0.5]])
    lux = cv.direct_lux(points, lamps, "cone", 0.9, 3.0, 0.8, lumens=10.0)
    depth = apex - 0.8
    expected = []
    for x, y in points:
        total = 0.0
        for lx, ly in lamps:
            r = math.hypot(x - lx, y - ly)
            theta = math.atan2(r, depth)
            # W/sr per W of flame x (10/683 W) x 683 lm/W = cd per 10 lm; E = I cos^3 / d^2
            total += float(profile.evaluate(np.array([theta]))[0]) * 10.0 * math.cos(theta) ** 3 / depth ** 2
        expected.append(total)
    assert_allclose(lux, expected, rtol=1e-12)


def test_the_bay_is_lit_by_every_jar_lamp_of_the_hall():
    plan = plan_for_section("full")
    lux, inside, lamps = cv.bay_study("cone", 0.5, 4.0, 0.0, 10.0, plan=plan)
    assert len(lamps) == len(jar_lamp_positions(plan, 3.1)) == 240 and len(inside) == 2
    points, shape = cv.bay_floor(plan, *cv.DEFAULT_BAY)
    own = cv.direct_lux(points, np.array(inside), "cone", 0.5, 4.0, 0.0, 10.0).reshape(shape)
    assert (lux > own).all() and lux.max() < 3 * own.max()


def test_visibility_numbers():
    even = np.full((4, 4), 2.0)
    flat = cv.visibility(even)
    assert flat["weber_contrast"] == 0.0 and flat["visibility"] == 0.0 and flat["mean_lx"] == 2.0
    pool = np.array([[1.0, 1.0], [1.0, 5.0]])
    seen = cv.visibility(pool, reflectance=0.5)
    luminance = 0.5 * pool / math.pi
    assert seen["weber_contrast"] == pytest.approx(4.0)
    assert seen["adaptation_cd_m2"] == pytest.approx(luminance.mean())
    assert seen["visibility"] == pytest.approx((luminance.max() - luminance.min()) / contrast_threshold(luminance.mean()))
    bounced = cv.visibility(pool, bounce_fraction=1.0, reflectance=0.5)        # + the mean (2 lx) everywhere
    assert bounced["min_lx"] == pytest.approx(3.0) and bounced["weber_contrast"] == pytest.approx(4.0 / 3.0)
    assert bounced["visibility"] < seen["visibility"]


def test_the_flame_that_makes_a_pool_just_visible():
    per_lumen, inside, _ = cv.bay_study("round", 0.5, 3.0, 0.0, 1.0)
    assert len(inside) == 2 and per_lumen.shape == (62, 134)
    needed = cv.lumens_to_see(per_lumen)
    assert 1.0 < needed < 1e4
    assert cv.visibility(per_lumen * needed)["visibility"] == pytest.approx(1.0, rel=1e-6)
    assert cv.visibility(per_lumen * needed * 0.99)["visibility"] < 1.0
    assert cv.lumens_to_see(per_lumen, bounce_fraction=1.0) > needed          # bounce light hides the pool
    assert cv.lumens_to_see(np.full((3, 3), 1.0)) == math.inf                  # an even floor never shows one


def test_bounce_fraction_from_two_lux_tables(tmp_path):
    header = "nave,bay,min_lx,mean_lx,max_lx\n"
    (tmp_path / "d.csv").write_text(header + "2,6,0.1,0.40,0.9\n2,7,0.1,0.5,0.9\n")
    (tmp_path / "b.csv").write_text(header + "2,6,0.2,0.60,1.0\n")
    fraction, direct, bounced = cv.bay_bounce_fraction(tmp_path / "d.csv", tmp_path / "b.csv")
    assert fraction == pytest.approx(0.5)
    assert direct == {"min_lx": 0.1, "mean_lx": 0.4, "max_lx": 0.9} and bounced["mean_lx"] == 0.6
    with pytest.raises(ValueError, match="no row for bay"):
        cv.bay_bounce_fraction(tmp_path / "d.csv", tmp_path / "b.csv", bay=(3, 3))


def test_the_lux_map_view_of_the_model_samples_the_same_field():
    coarse = cv.as_lux_map("cone", 0.5, 3.0, 0.0, 10.0)
    fine, _, _ = cv.bay_study("cone", 0.5, 3.0, 0.0, 10.0)
    assert coarse["mean_lx"] == pytest.approx(fine.mean(), rel=0.01)
    # the blur of 0.25 m pixels flattens the pool: its extremes lie inside the fine map's
    assert fine.min() <= coarse["min_lx"] < coarse["mean_lx"] < coarse["max_lx"] <= fine.max()
