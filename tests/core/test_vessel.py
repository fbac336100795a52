"""Vessels as half-profiles: the study's shorthand builds today's polylines, drawn vessels, bad profiles."""
import json
import math
import os
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core import vessel
from caustic_cones.core.apparatus import DEFAULT_PATH, load_apparatus, parse_apparatus
from caustic_cones.core.errors import InputError
from caustic_cones.core.vessel_mesh import body_meshes

GOLDEN = os.path.join(os.path.dirname(__file__), "golden", "study_interfaces.json")
VESSELS = os.path.join(os.path.dirname(DEFAULT_PATH), "vessels", "vessels.toml")


def _data():
    with open(DEFAULT_PATH, "rb") as handle:
        return tomllib.load(handle)


def test_study_fixtures_give_the_interfaces_they_always_had():
    """The golden file was written by the apparatus code before fixtures became profiles."""
    with open(GOLDEN, encoding="utf-8") as handle:
        golden = json.load(handle)["configurations"]
    app = load_apparatus()
    for key, expected in golden.items():
        fixture, fill = key.rsplit("-", 1)
        got = app.configuration(fixture, float(fill), 0.1524).to_dict()
        assert [i["name"] for i in got["interfaces"]] == [i["name"] for i in expected["interfaces"]], key
        for a, b in zip(got["interfaces"], expected["interfaces"]):
            for column in ("r", "z", "normal_r", "normal_z"):
                assert_allclose(a[column], b[column], rtol=0, atol=1e-12, err_msg=f"{key} {a['name']} {column}")
            assert (a["inside"], a["outside"], a["ior_inside"], a["ior_outside"]) == \
                (b["inside"], b["outside"], b["ior_inside"], b["ior_outside"])
        for column in ("water_z", "oil_z", "flame_center", "holder_center", "flame_radius", "flame_radiance"):
            assert_allclose(got[column], expected[column], rtol=0, atol=1e-12)


def _with_fixture(table, name="drawn"):
    data = _data()
    data["fixtures"][name] = table
    return parse_apparatus(data, "my_lamps.toml")


def test_a_drawn_jar_holds_its_liquids_where_the_formulas_say():
    # a truncated cone drawn by points: inner radius by hand at any height
    app = _with_fixture({"outer": [[0, 0], [0.03, 0], [0.05, 0.12]], "inner": [[0, 0.004], [0.027, 0.004],
                                                                             [0.047, 0.12]]})
    c = app.configuration("drawn", 0.5, 0.2)
    water_local = 0.004 + 0.5 * (0.116 - 0.030)
    assert_allclose(c.water_z, 0.2 + water_local, atol=1e-12)
    assert_allclose(c.oil_z, c.water_z + 0.005, atol=1e-12)
    by = {i.name: i for i in c.interfaces}
    assert_allclose(by["water_surface"].r.max(), 0.027 + 0.020 * (water_local - 0.004) / 0.116, atol=1e-12)
    assert (by["inner_bottom"].inside, by["inner_bottom"].outside) == ("water", "glass")
    assert {"inner_wall_water", "inner_wall_oil", "inner_wall_air", "rim", "oil_surface"} <= set(by)


def test_a_drawn_cylinder_matches_the_flat_shorthand():
    flat = load_apparatus().configuration("flat", 0.9, 0.381)
    app = _with_fixture({"outer": [[0, 0], [0.055, 0], [0.055, 0.150]],
                         "inner": [[0, 0.005], [0.052, 0.005], [0.052, 0.150]]})
    drawn = app.configuration("drawn", 0.9, 0.381)
    for attribute in ("water_z", "oil_z", "flame_center", "holder_center"):
        assert_allclose(getattr(drawn, attribute), getattr(flat, attribute), atol=1e-12)
    for a in flat.interfaces:
        b = next(i for i in drawn.interfaces if i.name == a.name)
        assert_allclose([a.r.min(), a.r.max(), a.z.min(), a.z.max()], [b.r.min(), b.r.max(), b.z.min(), b.z.max()],
                        atol=1e-12)
        assert (a.inside, a.outside, a.ior_inside) == (b.inside, b.outside, b.ior_inside)


def test_a_vessels_own_glass_index():
    app = _with_fixture({"glass_ior": 1.6, "outer": [[0, 0], [0.04, 0], [0.04, 0.1]],
                         "inner": [[0, 0.004], [0.037, 0.004], [0.037, 0.1]]})
    c = app.configuration("drawn", 0.5, 0.0)
    glass = [i.ior_inside for i in c.interfaces if i.inside == "glass"] + \
        [i.ior_outside for i in c.interfaces if i.outside == "glass"]
    assert glass and all(v == 1.6 for v in glass)
    assert app.configuration("flat", 0.5, 0.0).interfaces[0].ior_inside == 1.52


def test_spline_passes_through_the_points_and_crosses_the_axis_level():
    points = np.array([[0.0, 0.0], [0.02, 0.003], [0.04, 0.015], [0.05, 0.04]])
    r, z = vessel.spline(points[:, 0], points[:, 1], 6)
    assert len(r) == 3 * 6 + 1
    assert_allclose(np.c_[r, z][::6], points, atol=1e-15)
    piece = vessel.Smooth("s", points[:, 0], points[:, 1], 6)
    assert_allclose([piece.nr[0], piece.nz[0]], [0.0, -1.0])
    assert_allclose(np.hypot(piece.nr, piece.nz), 1.0)
    # mirrored phantom point: the curve leaves the axis horizontally
    assert abs(z[1] - z[0]) < 0.2 * (r[1] - r[0])


def test_corners_split_a_drawn_profile():
    profile = vessel.drawn_profile(np.array([[0, 0], [0.03, 0], [0.035, 0.05], [0.034, 0.1]]), "outer")
    assert [type(p).__name__ for p in profile.pieces] == ["Line", "Smooth"]
    assert profile.pieces[0].name == "outer_bottom" and profile.pieces[0].horizontal


def test_the_five_drawn_vessels_of_the_validation_file_parse():
    app = load_apparatus(VESSELS)
    assert {"round", "cone", "flat", "tulip", "bell", "globe_neck", "beaker", "stem"} <= set(app.fixtures)
    for name in ("tulip", "bell", "globe_neck", "beaker", "stem"):
        for fill in (0.0, 0.5, 0.9, 1.0):
            app.configuration(name, fill, 1.0)


@pytest.mark.parametrize("table, message", [
    ({"outer": [[0, 0], [0.04, 0], [0.02, 0.05], [0.05, 0.03], [0.06, 0.1]],
      "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.1]]}, "outer goes down at point 3"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.05], [0.01, 0.05], [0.05, 0.05], [0.05, 0.1]],
      "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.1]]}, "outer crosses itself"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.004], [0.045, 0.004], [0.045, 0.1]]},
     "inner wall is outside the outer one"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.12]]},
     "inner wall rises above the outer rim"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.0], [0.03, 0.0], [0.03, 0.1]]},
     "inner bottom"),
    ({"outer": [[0.01, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.1]]},
     "outer must start on the axis"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.03]], "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.03]]},
     "cannot hold the liquid"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.004], [0.0055, 0.004], [0.0055, 0.1]]},
     "the wick holder .* does not fit"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.013], [0.007, 0.019], [0.007, 0.1]],
      "inner": [[0, 0.004], [0.037, 0.004], [0.037, 0.012], [0.004, 0.018], [0.004, 0.1]]},
     "the flame .* touches the inner wall"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]], "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.1]],
      "wall": 0.003}, "unknown key 'wall'"),
    ({"outer": [[0, 0], [0.04, 0], [0.04, 0.1]]}, "needs an outer and an inner profile"),
    ({"outer": [[0, 0], [0.04, "x"]], "inner": [[0, 0.004], [0.03, 0.1]]}, r"outer\[1\] z must be a number, got 'x'"),
])
def test_bad_vessels_name_the_file_the_fixture_and_the_cause(table, message):
    with pytest.raises(InputError, match=message) as caught:
        _with_fixture(table)
    assert str(caught.value).startswith("my_lamps.toml: fixtures.drawn")
    assert "\n" not in str(caught.value)


def test_a_crossing_profile_is_refused():
    table = {"outer": [[0, 0], [0.04, 0], [0.04, 0.1]],
             "inner": [[0, 0.004], [0.03, 0.004], [0.03, 0.05], [0.031, 0.05], [0.02, 0.05], [0.035, 0.09]]}
    with pytest.raises(InputError, match="my_lamps.toml: fixtures.drawn.inner (crosses itself|folds back)"):
        _with_fixture(table)
    assert vessel.first_crossing(np.array([[0, 0], [1, 1], [1, 0], [0, 1]])) is not None
    assert vessel.first_crossing(np.array([[0, 0], [1, 0], [1, 1], [2, 1]])) is None


def test_a_flame_above_the_rim_at_a_high_fill_is_refused_at_that_fill():
    data = _data()
    data["liquid"]["headroom"] = 0.005          # the flame then rises 3 mm above the rim at fill 1
    data["fixtures"]["drawn"] = {"outer": [[0, 0], [0.04, 0], [0.04, 0.05]],
                                 "inner": [[0, 0.004], [0.037, 0.004], [0.037, 0.05]]}
    app = parse_apparatus(data, "my_lamps.toml")
    app.configuration("drawn", 0.0, 0.1)
    with pytest.raises(InputError, match=r"my_lamps.toml: fixtures.drawn: at fill 1 the flame .* not inside the vessel"):
        app.configuration("drawn", 1.0, 0.1)


def test_inner_from_outer_keeps_the_wall_at_a_corner():
    inner = vessel.inner_from_outer([[0, 0], [0.03, 0], [0.03, 0.1]], 0.003)
    assert_allclose(inner, [[0, 0.003], [0.027, 0.003], [0.027, 0.1]], atol=1e-15)
    sloped = vessel.inner_from_outer([[0, 0], [0.03, 0], [0.05, 0.1]], 0.002, bottom=0.004)
    # the inner wall runs parallel to the outer one at distance 0.002 and ends at the rim height
    direction = np.array([0.02, 0.1]) / math.hypot(0.02, 0.1)
    offset = sloped[1:] - np.array([[0.03, 0], [0.05, 0.1]])
    assert_allclose(np.abs(offset[:, 0] * direction[1] - offset[:, 1] * direction[0]), 0.002, atol=1e-12)
    assert sloped[-1, 1] == pytest.approx(0.1) and tuple(sloped[0]) == (0.0, 0.004)
    with pytest.raises(InputError, match="wall"):
        vessel.inner_from_outer([[0, 0], [0.03, 0]], -1.0)


def test_body_meshes_are_closed_and_hold_the_volumes_of_the_liquids():
    """Divergence theorem: V = 1/6 sum over triangles of det(v0, v1, v2) for an outward-wound closed surface;
    a 512-gon of radius r has area (n/2) r^2 sin(2 pi/n)."""
    segments = 512
    c = load_apparatus().configuration("flat", 0.5, 0.3)
    meshes = body_meshes(c, segments)
    polygon = segments / 2 * math.sin(2 * math.pi / segments)
    local_water = c.water_z - 0.3

    def volume(mesh):
        tri = mesh.vertices[mesh.faces]
        return np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6

    assert_allclose(volume(meshes["glass"]), polygon * (0.055 ** 2 * 0.150 - 0.052 ** 2 * (0.150 - 0.005)), rtol=1e-9)
    assert_allclose(volume(meshes["water"]), polygon * 0.052 ** 2 * (local_water - 0.005), rtol=1e-9)
    assert_allclose(volume(meshes["oil"]), polygon * 0.052 ** 2 * 0.005, rtol=1e-9)
    assert (meshes["glass"].ior, meshes["water"].ior, meshes["oil"].ior) == (1.52, 1.333, 1.47)
    empty = body_meshes(load_apparatus().configuration("round", 0.0, 0.0), 32)
    assert set(empty) == {"glass", "oil"}


def test_a_whole_half_section_splits_into_its_walls_and_a_chain_is_ordered_from_the_axis():
    section = [[0.0, 0.0], [0.04, 0.0], [0.04, 0.1], [0.037, 0.1], [0.037, 0.004], [0.0, 0.004]]
    shuffled = [3, 0, 5, 1, 4, 2]
    points = np.array(section)[shuffled]
    edges = [(shuffled.index(i), shuffled.index(i + 1)) for i in range(5)]
    chain = vessel.ordered_chain(points, edges)
    assert_allclose(chain, section)
    outer, inner = vessel.split_section(chain)
    assert_allclose(outer, section[:3]) and assert_allclose(inner, section[3:][::-1])
    table = vessel.drawn_fixture_table(chain, wall=0.01)
    assert_allclose(table["inner"], section[3:][::-1])
    with pytest.raises(InputError, match="one open line"):
        vessel.ordered_chain(points, edges + [(shuffled.index(0), shuffled.index(5))])


def _crossing_pair_by_pair(points, others=None):
    """The O(n m) search the vectorized one replaced: every pair of steps, in order, with the same predicates."""
    a = np.asarray(points, dtype=np.float64)
    b = a if others is None else np.asarray(others, dtype=np.float64)
    for i in range(len(a) - 1):
        for j in range(i + 2 if others is None else 0, len(b) - 1):
            if vessel._cross(a[i:i + 1], a[i + 1:i + 2], b[j:j + 1], b[j + 1:j + 2])[0] and not (
                    (np.minimum(a[i], a[i + 1]) > np.maximum(b[j], b[j + 1]) + 1e-15).any()
                    or (np.minimum(b[j], b[j + 1]) > np.maximum(a[i], a[i + 1]) + 1e-15).any()):
                return tuple(0.5 * (a[i] + a[i + 1]))
    return None


@pytest.mark.parametrize("seed", range(6))
def test_the_crossing_search_finds_what_a_pair_by_pair_search_finds(seed):
    """Random polylines (free, z-sorted, and on a coarse grid, where steps touch and overlap on flat runs), alone
    and against a second polyline: the same first crossing, or none."""
    rng = np.random.default_rng(seed)
    found = 0
    for trial in range(60):
        n = int(rng.integers(3, 30))
        if trial % 3 == 0:
            points = rng.random((n, 2))
        elif trial % 3 == 1:
            points = np.c_[rng.random(n), np.sort(rng.random(n))]
        else:
            points = np.c_[rng.integers(0, 5, n), np.sort(rng.integers(0, 6, n))] / 4.0
        others = rng.random((int(rng.integers(2, 20)), 2)) if trial % 2 else None
        expected = _crossing_pair_by_pair(points, others)
        got = vessel.first_crossing(points, others)
        assert (got is None) == (expected is None), (points.tolist(), others)
        if got is not None:
            found += 1
            np.testing.assert_allclose(got, expected)
    assert 5 < found < 60 * 6     # both answers occur


def test_a_ten_thousand_point_drawing_is_checked(capsys):
    """A drawn wall of 10 000 points, and one flat run of 10 000: checked (the time printed, not asserted)."""
    import time

    t = np.linspace(0, 1, 10000)
    wall = np.c_[np.r_[0.0, 0.03 + 0.01 * np.sin(40 * t[1:])], 0.1 * t]
    flat = np.c_[np.linspace(0, 1, 10000), np.zeros(10000)]
    start = time.perf_counter()
    vessel.check_points(wall, "bench", "outer")
    assert vessel.first_crossing(flat) is None
    assert vessel.first_crossing(np.r_[flat, [[0.5, 1.0], [0.5, -1.0]]]) is not None     # the last step goes back across
    with capsys.disabled():
        print(f"\n10 000-point drawing and flat run checked in {time.perf_counter() - start:.3f} s")
