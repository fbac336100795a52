"""The hall's bpy-free solids (scene.geometry): arches by their formulas, every solid closed, each part where
the plan puts it."""
import math
from collections import Counter

import numpy as np
import pytest

from caustic_cones.scene import geometry
from caustic_cones.scene.plan import plan_for_section

PLAN = plan_for_section("full")


def _closed(parts):
    """Every edge of the faces shared by exactly two of them: closed solids (the winding is Blender's to fix:
    the build recomputes the normals)."""
    edges = Counter()
    for face in parts.faces:
        for a, b in zip(face, face[1:] + face[:1]):
            edges[frozenset((a, b))] += 1
    return set(edges.values()) == {2}


def test_a_horseshoe_arch_is_its_circle_from_springing_to_springing():
    span, springing, excess = 2.0, 3.0, 20.0
    inner, outer = geometry.arch_curve(span, springing, excess_deg=excess, ring=0.4)
    a = math.radians(excess)
    radius = (span / 2) / math.cos(a)
    centre = springing + radius * math.sin(a)
    np.testing.assert_allclose(inner[0], (-span / 2, springing), atol=1e-12)
    np.testing.assert_allclose(inner[-1], (span / 2, springing), atol=1e-12)
    np.testing.assert_allclose([math.hypot(u, z - centre) for u, z in inner], radius, rtol=1e-12)
    np.testing.assert_allclose([math.hypot(u, z - centre) for u, z in outer], radius + 0.4, rtol=1e-12)
    assert max(z for _, z in inner) == pytest.approx(centre + radius)


def test_a_lobed_intrados_scallops_inside_its_circle():
    span, depth = 2.0, 0.12
    inner, _ = geometry.arch_curve(span, 0.0, lobes=5, lobe_depth=depth, samples=401)
    radii = np.array([math.hypot(u, z) for u, z in inner])
    assert radii.max() == pytest.approx(span / 2)
    assert radii.min() == pytest.approx(span / 2 * (1 - depth), rel=1e-3)


@pytest.mark.parametrize("parts", [
    geometry.arcade_unit_parts(PLAN, "marble_grey", "standard"),
    geometry.arcade_unit_parts(PLAN, "marble_pink", "terminal"),
    geometry.arcade_unit_parts(PLAN, "marble_grey", "maqsura_interlace"),
    geometry.arcade_unit_parts(PLAN, "marble_grey", "maqsura_plain"),
    geometry.maqsura_front_parts(PLAN),
    geometry.qibla_wall_parts(PLAN, -10.0, 10.0),
    geometry.qibla_wall_parts(PLAN, 5.0, 10.0)],
    ids=["standard", "terminal", "maqsura interlace", "maqsura plain", "maqsura front", "qibla with mihrab",
         "qibla wall"])
def test_every_part_is_closed_solids_with_valid_slots(parts):
    assert parts.faces and len(parts.mats) == len(parts.faces)
    assert all(0 <= i < len(parts.verts) for face in parts.faces for i in face)
    assert set(parts.mats) <= set(range(len(geometry.SLOTS)))
    assert _closed(parts)


def test_an_arcade_unit_spans_one_bay_from_the_floor_to_the_roof():
    standard = np.array(geometry.arcade_unit_parts(PLAN, "marble_grey").verts)
    assert standard[:, 2].min() == pytest.approx(0.0)
    assert standard[:, 2].max() == pytest.approx(PLAN.roof_height)
    assert standard[:, 1].max() == pytest.approx(PLAN.bay_depth, abs=geometry.PIER_HALF)
    column = np.array(geometry.arcade_unit_parts(PLAN, "marble_grey", "terminal").verts)
    assert column[:, 2].max() == pytest.approx(PLAN.arcade_top)          # a column and its pier, no arch
    assert np.abs(column[:, :2]).max() <= max(geometry.IMPOST_HALF_U, geometry.PIER_HALF) + 1e-12


def test_the_maqsura_screen_closes_its_naves_at_its_depth():
    first, last, depth = PLAN.maqsura_range()
    bounds = PLAN.nave_bounds()
    verts = np.array(geometry.maqsura_front_parts(PLAN).verts)
    assert verts[:, 0].min() == pytest.approx(bounds[first])
    assert verts[:, 0].max() == pytest.approx(bounds[last + 1])
    assert np.median(verts[:, 1]) == pytest.approx(depth * PLAN.bay_depth, abs=geometry.WALL_T)
    assert verts[:, 2].max() == pytest.approx(PLAN.roof_height)


def test_the_qibla_wall_opens_to_the_mihrab_only_where_it_crosses_the_axis():
    t = PLAN.wall_thickness
    plain = geometry.qibla_wall_parts(PLAN, 5.0, 10.0)
    assert len(plain.faces) == 6 and set(plain.mats) == {geometry.S["stone"]}
    np.testing.assert_allclose(np.array(plain.verts)[:, 1].min(), -t)
    with_mihrab = geometry.qibla_wall_parts(PLAN, -10.0, 10.0)
    verts = np.array(with_mihrab.verts)
    assert geometry.S["gold"] in with_mihrab.mats
    assert verts[:, 1].min() < -PLAN.mihrab_depth + 1e-9        # the chamber behind the wall
