"""3-D ray optics of the finite flame (lamp_profiles.raytrace) against closed-form cases."""
import dataclasses
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import Interface, load_apparatus
from caustic_cones.fit import cone
from caustic_cones.lamp_profiles import raytrace


def _bare(interfaces=()):
    configuration = load_apparatus().configuration("round", "none", 0.0)
    return dataclasses.replace(configuration, interfaces=list(interfaces), holder_radius=1e-9)


def _slab(z_top, z_bottom, ior=1.52, radius=50.0):
    """A horizontal glass slab of radius ``radius`` between two flat discs (normals outwards, into air)."""
    def disc(z, up):
        r = np.array([0.0, radius] if up else [radius, 0.0])
        return Interface("top" if up else "bottom", r, np.array([z, z]), np.zeros(2),
                         np.full(2, 1.0 if up else -1.0), "glass", "air", ior, 1.0)
    return [disc(z_top, True), disc(z_bottom, False)]


def test_a_bare_lambertian_sphere_is_isotropic_and_lands_as_the_inverse_square_law():
    configuration = _bare()
    rays = raytrace.trace(configuration, 60000, seed=1)
    edges = np.radians(np.arange(0.0, 181.0, 15.0))
    assert_allclose(rays.intensity(edges), 1 / (4 * math.pi), rtol=0.05)
    assert_allclose(rays.weight.sum() + rays.lost, 1.0, atol=1e-12)
    height = 1.0
    radius = np.arange(0.05, 0.8, 0.1)
    expected = np.cos(np.arctan(radius / height)) ** 3 / (4 * math.pi * height ** 2)
    assert_allclose(rays.radial_profile(height, radius), expected, rtol=0.12)
    # a line leaving the sphere passes within r of its centre, so it crosses the flame's plane within
    # r (1 + tan(theta)) of it; on average (by symmetry) at the centre
    knots = np.radians([20.0, 40.0, 60.0])
    offsets = raytrace.offset_quantiles(rays, knots, 4)
    bound = configuration.flame_radius * (1 + np.tan(knots + np.radians(10.0)))
    assert np.all(np.abs(offsets) <= bound[:, None])
    assert_allclose(offsets.mean(axis=1), 0.0, atol=5e-4)


@pytest.mark.slow
def test_a_glass_slab_transmits_its_multiple_reflection_fraction_at_normal_incidence():
    flame_z = _bare().flame_center[2]
    configuration = _bare(_slab(flame_z - 0.02, flame_z - 0.03))
    rays = raytrace.trace(configuration, 400000, seed=2)
    edges = np.radians([0.0, 15.0])   # 1.2 % Monte Carlo noise; R changes by < 1e-3 over these angles
    assert_allclose(rays.intensity(edges)[0] * 4 * math.pi, cone.slab_transmittance(1.52), rtol=0.03)
    # light reflected by the slab goes up; only what falls back on the (black) flame is absorbed: the flame's
    # mirror image 4 cm below subtends (5 mm / 4 cm)^2 / 4 of the sphere, times R ~ 8 %: ~3e-4
    assert 1.0 - 1e-3 < rays.weight.sum() + rays.lost < 1.0


@pytest.mark.slow
def test_a_slab_shifts_rays_sideways_so_their_lines_cross_the_axis_below_the_flame():
    # a parallel slab of thickness t, index n moves a ray at angle theta sideways without turning it; its line
    # then crosses the axis at depth t (1 - tan(theta_glass) / tan(theta)) below the flame (paraxial: t (1 - 1/n))
    flame_z = _bare().flame_center[2]
    thickness = 0.01
    rays = raytrace.trace(_bare(_slab(flame_z - 0.02, flame_z - 0.02 - thickness)), 200000, seed=3)
    theta = math.radians(30.0)
    inside = math.asin(math.sin(theta) / 1.52)
    expected = thickness * (1 - math.tan(inside) / math.tan(theta))
    offsets = raytrace.offset_quantiles(rays, np.radians([29.0, 30.0, 31.0]), 1)
    depth = raytrace.offset_depth_function(np.radians([29.0, 30.0, 31.0]), offsets)(np.array([theta]))[0, 0]
    assert abs(depth - expected) < 1.5e-3


def test_bounding_boxes_and_merged_steps_give_the_same_rays_as_testing_every_step(monkeypatch):
    """The acceleration only skips steps a ray cannot meet: escaped rays are bit-identical."""
    import os

    vessels = load_apparatus(os.path.join(os.path.dirname(load_apparatus().source), "vessels", "vessels.toml"))
    cases = [(load_apparatus(), "round", 0.9), (load_apparatus(), "cone", 0.0), (vessels, "globe_neck", 0.5)]
    for app, fixture, fill in cases:
        configuration = app.configuration(fixture, fill, 0.0)
        fast = raytrace.trace(configuration, 3000, seed=3)
        with monkeypatch.context() as patch:
            patch.setattr(raytrace, "_boxes", lambda surf: None)
            patch.setattr(raytrace, "_merged_steps", lambda r, z, nr, nz: np.arange(len(r)))
            slow = raytrace.trace(configuration, 3000, seed=3)
        assert fast.position.shape == slow.position.shape
        assert np.array_equal(fast.position, slow.position) and np.array_equal(fast.direction, slow.direction)


def test_the_prior_cache_returns_what_a_trace_gives_and_keys_on_the_geometry(tmp_path):
    app = load_apparatus()
    configuration = app.configuration("flat", "medium", 0.0)
    cache = str(tmp_path / "priors")
    traced = raytrace.prior(configuration, rays=3000, cache=cache)
    assert len(os.listdir(cache)) == 1
    again = raytrace.prior(configuration, rays=3000, cache=cache)
    np.testing.assert_array_equal(again.intensity, traced.intensity)
    np.testing.assert_array_equal(again.offsets, traced.offsets)
    assert len(os.listdir(cache)) == 1
    raytrace.prior(app.configuration("flat", "high", 0.0), rays=3000, cache=cache)
    assert len(os.listdir(cache)) == 2


@pytest.mark.parametrize("damage", [lambda text: text[:len(text) // 2], lambda text: "", lambda text: "[1, 2]",
                                    lambda text: text.replace('"offsets"', '"offset"')])
def test_an_unreadable_cache_entry_is_a_miss_traced_again(tmp_path, capsys, damage):
    """A truncated (full disk) or edited entry: traced again, rewritten, one warning line naming it."""
    configuration = load_apparatus().configuration("flat", "medium", 0.0)
    cache = str(tmp_path / "priors")
    traced = raytrace.prior(configuration, rays=3000, cache=cache)
    (entry,) = [os.path.join(cache, name) for name in os.listdir(cache)]
    with open(entry, encoding="utf-8") as handle:
        text = handle.read()
    with open(entry, "w", encoding="utf-8") as handle:
        handle.write(damage(text))
    capsys.readouterr()
    again = raytrace.prior(configuration, rays=3000, cache=cache)
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and entry in warning[0] and "tracing it again" in warning[0]
    np.testing.assert_array_equal(again.intensity, traced.intensity)
    with open(entry, encoding="utf-8") as handle:
        assert handle.read() == text
