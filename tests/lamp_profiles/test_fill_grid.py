"""The ray optics on a grid of fills (lamp_profiles.fill_grid): file format, errors, which apparatus, interpolation."""
import dataclasses
import json
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.errors import InputError
from caustic_cones.data import APPARATUS, FILL_GRID
from caustic_cones.lamp_profiles import fill_grid, raytrace
from caustic_cones.lamp_profiles.fill_grid import FillGrid, description_key, displace_cells
from caustic_cones.lamp_profiles.predict import PREDICT_RAYS, ProfileSet

VESSELS = os.path.join(os.path.dirname(load_apparatus().source), "vessels", "vessels.toml")


def _grid(apparatus, fixture="cone", fills=(0.0, 0.5, 1.0)):
    """A small synthetic grid: node i has I = i + 1 everywhere, offsets and skews i mm."""
    theta = np.arange(0.0, math.pi + 1e-9, math.radians(0.5))
    knots = np.arange(0.0, math.pi / 2 + 1e-9, math.radians(1.0))
    n = len(fills)
    table = {"key": description_key(apparatus, fixture),
             "intensity": np.stack([np.full(theta.size, i + 1.0) for i in range(n)]),
             "offsets": np.stack([np.full((knots.size, 4), 1e-3 * i) for i in range(n)]),
             "skew": np.stack([np.full((knots.size, 3), 1e-3 * i) for i in range(n)]),
             "lost": np.zeros(n)}
    return FillGrid(np.array(fills), theta, knots, {fixture: table}, {"rays": 1000})


def _other_glass(apparatus, ior):
    return dataclasses.replace(apparatus, materials=dataclasses.replace(apparatus.materials, glass_ior=ior))


def test_a_saved_grid_loads_back_and_interpolates_linearly_between_its_nodes(tmp_path):
    path = str(tmp_path / "grid.npz")
    _grid(load_apparatus()).save(path)
    grid = FillGrid.load(path)
    prior = grid.prior("cone", 0.25, "linear")       # halfway between the nodes 0 and 0.5
    assert_allclose(prior.intensity, 1.5)
    assert_allclose(prior.offsets, 0.5e-3, rtol=1e-3)  # float16 storage: 2^-11 relative
    assert_allclose(prior.skew, 0.5e-3, rtol=1e-3)
    assert prior.rays == 1000
    assert_allclose(grid.prior("cone", 1.0).intensity, 3.0)


def test_displacement_moves_a_lobe_halfway_and_keeps_the_flux():
    theta = np.arange(0.0, math.pi + 1e-9, math.radians(0.5))
    a = np.where(np.abs(theta - math.radians(20.0)) < math.radians(1.1), 1.0, 0.0)
    b = np.where(np.abs(theta - math.radians(40.0)) < math.radians(1.1), 2.0, 0.0)
    edges = np.r_[0.0, 0.5 * (theta[:-1] + theta[1:]), math.pi]
    solid = 2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    mid = displace_cells(theta, a, b, 0.5)
    flux = lambda i: float(np.sum(i * solid))
    assert_allclose(flux(mid), 0.5 * (flux(a) + flux(b)), rtol=1e-9)
    centroid = float(np.sum(theta * mid * solid) / flux(mid))
    assert_allclose(math.degrees(centroid), 30.0, atol=0.3)
    assert mid[np.abs(theta - math.radians(20.0)) < math.radians(1.0)].max() == 0.0     # no ghost of either lobe
    assert mid[np.abs(theta - math.radians(40.0)) < math.radians(1.0)].max() == 0.0


def test_a_missing_or_broken_grid_file_is_one_line_naming_it(tmp_path):
    missing = str(tmp_path / "none.npz")
    with pytest.raises(InputError, match="none.npz: missing"):
        FillGrid.load(missing)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip at all")
    with pytest.raises(InputError) as error:
        FillGrid.load(str(garbage))
    assert str(garbage) in str(error.value) and "\n" not in str(error.value)
    arrays = _grid(load_apparatus()).to_arrays()
    del arrays["cone.offsets"]
    partial = tmp_path / "partial.npz"
    np.savez(partial, **arrays)
    with pytest.raises(InputError, match="partial.npz: .*cone.offsets"):
        FillGrid.load(str(partial))


def test_only_a_fixture_described_as_the_shipped_one_takes_the_grid(tmp_path):
    shipped = load_apparatus(APPARATUS)
    path = str(tmp_path / "grid.npz")
    _grid(shipped).save(path)
    assert fill_grid.grid_for(shipped, "cone", path) is not None
    # a described vessel, or the shipped fixture with another glass, is traced: the file is not even read
    missing = str(tmp_path / "never-read.npz")
    assert fill_grid.grid_for(load_apparatus(VESSELS), "tulip", missing) is None
    other = _other_glass(shipped, shipped.materials.glass_ior + 0.01)
    assert fill_grid.grid_for(other, "cone", missing) is None
    # a shipped fixture without its grid is an error naming the file
    with pytest.raises(InputError, match="never-read.npz: missing"):
        fill_grid.grid_for(shipped, "cone", missing)
    with pytest.raises(InputError, match="grid.npz: has no ray optics of the shipped fixture 'round'"):
        fill_grid.grid_for(shipped, "round", path)


def test_a_grid_traced_from_another_description_is_refused(tmp_path):
    shipped = load_apparatus(APPARATUS)
    grid = _grid(shipped)
    grid.fixtures["cone"]["key"] = "0" * 64
    path = str(tmp_path / "stale.npz")
    grid.save(path)
    with pytest.raises(InputError, match="stale.npz: traced from another description of 'cone'"):
        fill_grid.grid_for(shipped, "cone", path)


def test_the_profile_set_predicts_the_shipped_fixtures_from_the_grid_and_traces_other_descriptions(monkeypatch):
    traced = []
    monkeypatch.setattr(raytrace, "prior", lambda configuration, *a, **k: traced.append(configuration) or "traced")
    profiles = ProfileSet.load()
    prior = profiles.ray_prior("cone", 0.3)
    assert isinstance(prior, raytrace.Prior) and traced == []
    other = _other_glass(load_apparatus(APPARATUS), 1.6)
    assert ProfileSet.load(apparatus=other).ray_prior("cone", 0.3) == "traced" and len(traced) == 1
    assert ProfileSet.load(fill_grid=False).ray_prior("cone", 0.3) == "traced" and len(traced) == 2


def test_the_shipped_grid_is_of_the_shipped_apparatus_and_the_tracer_a_prediction_runs():
    from caustic_cones.fit.fill_grid_export import settings

    grid = FillGrid.load(FILL_GRID)
    shipped = load_apparatus(APPARATUS)
    assert set(grid.fixtures) == set(shipped.fixtures)
    for fixture, table in grid.fixtures.items():
        assert table["key"] == description_key(shipped, fixture)
    assert grid.settings == json.loads(json.dumps(settings()))
    assert grid.fills[0] == 0.0 and grid.fills[-1] == 1.0


# The cone's worst rel. L2 between grid and trace at the mid-grid fills, 4.7 % (reports/validation/fill_grid.md,
# `python -m caustic_cones.evaluate.validate.fill_grid_check`), rounded up; the trace is deterministic (fixed seed).
MEASURED_TOLERANCE = 0.05


def test_at_a_mid_grid_fill_the_grid_gives_the_traced_floor_within_the_measured_tolerance():
    from caustic_cones.evaluate import model_maps

    apparatus = load_apparatus(APPARATUS)
    grid = FillGrid.load(FILL_GRID)
    fill = float(0.5 * (grid.fills[14] + grid.fills[15]))
    from_grid = ProfileSet.load(apparatus=apparatus)
    traced = ProfileSet.load(apparatus=apparatus, fill_grid=False)
    traced.use_prior("cone", fill, raytrace.prior(apparatus.configuration("cone", fill, 0.0), PREDICT_RAYS))
    for height, extent in ((0.381, 1.2), (2.0, 5.5)):
        a = model_maps.profile_set_floor_map(from_grid, "cone", fill, height, 0.0, extent, 64)[0]
        b = model_maps.profile_set_floor_map(traced, "cone", fill, height, 0.0, extent, 64)[0]
        assert np.linalg.norm(a - b) / np.linalg.norm(b) < MEASURED_TOLERANCE
