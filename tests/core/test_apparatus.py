"""The apparatus geometry: liquid formulas, flame placement, interfaces, meshes, bad files."""
import math
import os
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import DEFAULT_PATH, FILL_NAMES, FIXTURE_NAMES, load_apparatus, parse_apparatus, revolve
from caustic_cones.core.errors import InputError
from caustic_cones.data import APPARATUS

SHARED = os.path.join(os.path.dirname(DEFAULT_PATH), "..", "..", "shared", "apparatus.toml")


def test_project_copy_matches_shared():
    if not os.path.isfile(SHARED):
        pytest.skip("../shared/apparatus.toml not present (user clone)")
    with open(SHARED, "rb") as a, open(DEFAULT_PATH, "rb") as b:
        assert a.read() == b.read()


def test_shipped_copy_matches_the_project_copy():
    """The add-on reads its own copy (it never reads outside its folder); the rig and the fit read captures/."""
    assert os.path.abspath(APPARATUS) != os.path.abspath(DEFAULT_PATH)
    with open(APPARATUS, "rb") as shipped, open(DEFAULT_PATH, "rb") as project:
        assert shipped.read() == project.read(), "copy captures/apparatus.toml to caustic_cones/data/apparatus.toml"


def test_liquid_levels_and_flame_round_high():
    app = load_apparatus()
    c = app.configuration("round", "high", "fifteen_inch")
    # by hand: inner_depth = 0.145 - 0.003; water column 0.9 * (0.142 - 0.030) = 0.1008
    assert_allclose(c.water_z, 0.381 + 0.003 + 0.1008, atol=1e-12)
    assert_allclose(c.oil_z, c.water_z + 0.005, atol=1e-12)
    assert_allclose(c.flame_center, (0, 0, c.oil_z + 0.012), atol=1e-12)
    assert_allclose(c.holder_center, (0, 0, c.oil_z + 0.001), atol=1e-12)
    assert_allclose(c.flame_radiance, 1.0 / (4 * math.pi ** 2 * 0.005 ** 2))


def test_fill_zero_puts_oil_on_the_bottom():
    app = load_apparatus()
    c = app.configuration("flat", "none", "ground")
    assert not c.has_water
    assert_allclose(c.oil_z, 0.0001 + 0.005 + 0.005, atol=1e-12)
    names = [i.name for i in c.interfaces]
    assert "water_surface" not in names
    media = {(i.inside, i.outside) for i in c.interfaces}
    assert ("oil", "glass") in media and ("water", "glass") not in media


def test_interfaces_have_expected_media_and_iors():
    app = load_apparatus()
    c = app.configuration("cone", 0.5, 0.2)
    by = {i.name: i for i in c.interfaces}
    assert (by["water_surface"].ior_inside, by["water_surface"].ior_outside) == (1.333, 1.47)
    assert (by["oil_surface"].ior_inside, by["oil_surface"].ior_outside) == (1.47, 1.0)
    assert (by["inner_wall_water"].ior_inside, by["inner_wall_water"].ior_outside) == (1.333, 1.52)
    assert (by["rim"].inside, by["rim"].outside) == ("glass", "air")
    # liquid surfaces span the inner radius at their height; cone inner radius is linear in z
    zl = c.water_z - 0.2
    assert_allclose(by["water_surface"].r.max(), 0.020 + 0.050 * zl / 0.160 - 0.003)


@pytest.mark.parametrize("fixture", FIXTURE_NAMES)
@pytest.mark.parametrize("fill", FILL_NAMES)
def test_meshes_wind_with_their_normals_and_are_watertight(fixture, fill):
    app = load_apparatus()
    c = app.configuration(fixture, fill, "six_inch")
    for interface in c.interfaces:
        v, f, n = interface.mesh(48)
        tri = v[f]
        geometric = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area = np.linalg.norm(geometric, axis=1)
        assert (area > 0).all(), interface.name
        assert (np.einsum("ij,ij->i", geometric, n[f].mean(axis=1)) > 0).all(), interface.name
        assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    # outer glass normals point away from the axis / downward; liquid surfaces point up
    for interface in c.interfaces:
        if interface.name in ("oil_surface", "water_surface", "rim"):
            assert (interface.normal_z > 0.99).all()


def test_revolved_sphere_area():
    app = load_apparatus()
    c = app.configuration("round", "none", "ground")
    outer = c.interfaces[0]
    v, f, _ = outer.mesh(512)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    # spherical zone from the bottom to the rim: 2 pi R h, h = rim_z
    assert_allclose(area, 2 * math.pi * 0.080 * 0.145, rtol=2e-3)


def _data():
    with open(DEFAULT_PATH, "rb") as handle:
        return tomllib.load(handle)


@pytest.mark.parametrize("path, value, message", [
    (("fixtures", "round", "outer_sphere_radius"), -0.08,
     "fixtures.round.outer_sphere_radius must be a finite number in (0, 1000], got -0.08"),
    (("liquid", "levels", "high"), 1.5, "liquid.levels.high must be a finite number in [0, 1], got 1.5"),
    (("flame", "radius"), "big", "flame.radius must be a number"),
    (("photo_rig", "sheet_transmittance"), 2.0, "photo_rig.sheet_transmittance must be a finite number in [0, 1]"),
    (("materials", "glass_ior"), 1e300, "materials.glass_ior must be a finite number in [1, 4], got 1e+300"),
    (("flame", "radius"), 10 ** 401, "flame.radius must be a number within the float range, got an integer of 402"),
    (("floor_map", "resolution"), 256.5, "floor_map.resolution must be an integer, got 256.5"),
    (("fixtures", "round", "outer"), 5, "fixtures.round: gives both a drawing (outer) and the sphere shorthand keys"),
    (("fixtures", "round", "colour"), "amber", "fixtures.round: unknown key 'colour'"),
    (("fixtures", "flat", "inner_radius"), 0.06, "fixtures.flat.inner_radius must be < outer_radius"),
])
def test_bad_values_name_the_key(path, value, message):
    data = _data()
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.").replace("(", r"\(")
                       .replace(")", r"\)").replace("+", r"\+")):
        parse_apparatus(data)


def test_missing_key_is_named():
    data = _data()
    del data["fixtures"]["cone"]["wall"]
    with pytest.raises(InputError, match=r"missing key fixtures\.cone\.wall"):
        parse_apparatus(data)


def test_bad_configuration_arguments():
    app = load_apparatus()
    with pytest.raises(InputError, match="fill"):
        app.configuration("round", 1.2, "ground")
    with pytest.raises(InputError, match="fixture"):
        app.configuration("square", 0.5, "ground")


def test_to_dict_round_trip():
    app = load_apparatus()
    c = app.configuration("round", "medium", "ground")
    from caustic_cones.core.apparatus import Apparatus, Configuration
    c2 = Configuration.from_dict(c.to_dict())
    assert c2.flame_center == c.flame_center and len(c2.interfaces) == len(c.interfaces)
    assert Apparatus.from_dict(app.to_dict()).configuration("round", "medium", "ground").oil_z == c.oil_z


def test_revolve_apex_is_single_vertex():
    v, f, n = revolve([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [-1.0, -1.0], 8)
    assert len(v) == 9 and len(f) == 8
