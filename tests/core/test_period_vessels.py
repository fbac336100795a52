"""The period's lamps drawn for the any-vessel path (data/period_lamps.toml): closed, valid vessels with the flame
inside, a jar lamp with handles on a shoulder, and the hall's fit checks."""
import math
import re
import tomllib

import numpy as np
import pytest

from caustic_cones.core import lamp_model
from caustic_cones.core.apparatus import load_apparatus, parse_apparatus
from caustic_cones.core.errors import InputError
from caustic_cones.core.vessel_mesh import body_meshes
from caustic_cones.data import APPARATUS, PERIOD_LAMPS
from caustic_cones.scene.layout import check_cup_fits, check_jar_fits
from caustic_cones.scene.plan import plan_for_section

FIXTURES = ("jar_lamp", "polycandelon_cup")
FILLS = (0.0, 0.5, 0.9)


def _tables(path):
    with open(path, "rb") as stream:
        return tomllib.load(stream)


def test_the_period_file_shares_every_section_but_its_fixtures_with_the_shipped_apparatus():
    period, shipped = _tables(PERIOD_LAMPS), _tables(APPARATUS)
    assert set(period["fixtures"]) == set(FIXTURES)
    assert {k: v for k, v in period.items() if k != "fixtures"} == {k: v for k, v in shipped.items() if k != "fixtures"}


def test_every_period_dimension_is_marked_an_estimate_with_its_basis():
    text = open(PERIOD_LAMPS, encoding="utf-8").read()
    assert "EVERY DIMENSION BELOW IS AN ESTIMATE" in text and "Kider et al., VAST 2009" in text
    for name in FIXTURES:
        block = text[text.index(f"[fixtures.{name}]"):]
        block = block[:block.index("\nouter")]
        assert "estimate" in block.lower(), name


@pytest.mark.parametrize("fixture", FIXTURES)
@pytest.mark.parametrize("fill", FILLS)
def test_period_vessels_are_closed_and_hold_the_flame(fixture, fill):
    apparatus = load_apparatus(PERIOD_LAMPS)
    configuration = apparatus.configuration(fixture, fill, 0.0)
    fx = configuration.fixture
    flame_z = configuration.flame_center[2]
    assert configuration.oil_z < flame_z - configuration.flame_radius
    assert flame_z + configuration.flame_radius < fx.rim_z
    assert fx.inner_radius(flame_z) > configuration.flame_radius
    for medium, body in body_meshes(configuration, 48).items():
        v, f = body.vertices, body.faces
        cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        # a closed surface: its area vectors sum to nothing; outward normals: a positive volume
        assert np.linalg.norm(cross.sum(axis=0)) < 1e-6 * np.abs(cross).sum(), medium
        volume = np.einsum("ij,ij->i", v[f[:, 0]], cross).sum() / 6.0
        assert volume > 0, medium


def test_a_broken_period_drawing_is_refused_by_the_vessel_checks():
    data = _tables(PERIOD_LAMPS)
    inner = data["fixtures"]["jar_lamp"]["inner"]
    inner[5] = [0.07, inner[5][1]]               # the inner wall pushed out through the outer one
    with pytest.raises(InputError, match="fixtures.jar_lamp"):
        parse_apparatus(data, "period_lamps.toml")


def test_the_jar_lamp_hangs_from_three_handles_on_its_shoulder_and_its_chains_clear_the_neck():
    configuration = load_apparatus(PERIOD_LAMPS).configuration("jar_lamp", 0.5, 0.0)
    fx = configuration.fixture
    r, z = lamp_model.shoulder(fx)
    assert 0.0 < z < fx.rim_z and fx.outer_radius(z) == pytest.approx(r, abs=1e-6)
    handles = lamp_model.handle_parts(configuration)
    assert [p.material for p in handles] == ["handle"]
    radius = np.hypot(handles[0].vertices[:, 0], handles[0].vertices[:, 1])
    # outside the glass, fused into its wall by the rod it is drawn from
    assert r - lamp_model.HANDLE_WIRE - 1e-6 <= radius.min() < r
    assert radius.max() > r + lamp_model.HANDLE_RADIUS
    anchors = lamp_model.chain_anchors(configuration)
    assert len(anchors) == 3
    ring_z = fx.rim_z + lamp_model.JAR_CHAIN_RISE
    for x, y, az in anchors:
        ar = math.hypot(x, y)
        at_rim = ar + (lamp_model.RING_RADIUS - ar) * (fx.rim_z - az) / (ring_z - az)
        assert at_rim > fx.outer_radius(fx.rim_z)
    parts = lamp_model.jar_suspension(configuration, 5.0)
    assert sum(p.material == "chain" for p in parts) == 5            # ring, three chains, the hanging chain
    assert any(p.material == "handle" for p in parts)


def test_the_studys_vessels_keep_their_rim_hooks():
    for fixture in ("round", "cone", "flat"):
        configuration = load_apparatus(APPARATUS).configuration(fixture, 0.5, 0.0)
        assert lamp_model.shoulder(configuration.fixture) is None
        assert lamp_model.handle_parts(configuration) == []
        assert lamp_model.chain_anchors(configuration)[0][2] == pytest.approx(configuration.fixture.rim_z)


def _drawn(radius):
    table = {"outer": [[0.0, 0.0], [radius, 0.0], [radius, 0.2]],
             "inner": [[0.0, 0.004], [radius - 0.003, 0.004], [radius - 0.003, 0.2]]}
    return load_apparatus(PERIOD_LAMPS).with_fixture("wide", table).fixtures["wide"]


def test_the_hall_refuses_vessels_too_wide_for_a_bay_or_for_the_trays_holes():
    plan = plan_for_section("test")
    period = load_apparatus(PERIOD_LAMPS)
    check_jar_fits(period.fixtures["jar_lamp"], plan, 3.1, "jar")
    with pytest.raises(InputError, match="too wide for a bay"):
        check_jar_fits(_drawn(0.3), plan, 0.5, "jar")
    plane, hole = check_cup_fits(period.fixtures["polycandelon_cup"], "cup")
    assert hole == pytest.approx(period.fixtures["polycandelon_cup"].outer_radius(plane))
    with pytest.raises(InputError, match="too wide for the tray's holes"):
        check_cup_fits(_drawn(0.09), "cup")
    check_cup_fits(load_apparatus(APPARATUS).fixtures["round"], "cup")        # the study's globes still hang
