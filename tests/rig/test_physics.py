"""The light tracer against numbers derived without it.

- bare Lambertian sphere flame over the sheet: E = Phi/(4 pi) cos^3(theta)/h^2 (exact for a
  uniform sphere fully above the plane); fixes the calibration E = pi * L and the
  left-right flip of the floor-map layout (off-axis source);
- flat glass slab at normal incidence: incoherent multiple reflections give
  T = (1-R)^2 sum_k R^(2k) = (1-R)/(1+R), R = ((n-1)/(n+1))^2;
- water ball lens: paraxial focus f = n R / (2 (n-1)) from the centre; for a source at
  distance L the image is at 1/s' = 1/f - 1/L (principal planes at the centre);
- energy: flux reaching the floor <= flame flux, and an empty (oil-only) vessel passes
  less than the open flame but most of it.

Tolerances: a few standard deviations of the measured noise of each estimator
(binomial for flux ratios, two independent halves for maps).
"""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

mi = pytest.importorskip("mitsuba")

from caustic_cones.core.apparatus import load_apparatus  # noqa: E402
from caustic_cones.rig import tracer  # noqa: E402


def _scene(extent, resolution, spp, objects, max_depth=16):
    m = tracer._mi()
    scene = {"type": "scene", "integrator": {"type": "ptracer", "max_depth": max_depth, "hide_emitters": True},
             "sensor": tracer.sensor_dict(m, extent, resolution, 0, spp), "sheet": tracer.sheet_dict(m, extent)}
    scene.update(objects)
    return m.load_dict(scene)


def _spot(m, position, target, cutoff_deg, intensity=1.0):
    return {"type": "spot", "intensity": {"type": "rgb", "value": intensity},
            "cutoff_angle": cutoff_deg, "beam_width": cutoff_deg * 0.999,
            "to_world": m.ScalarTransform4f().look_at(origin=list(position), target=list(target), up=[0, 1, 0])}


def test_bare_flame_matches_inverse_square_cosine_cubed_and_layout():
    m = tracer._mi()
    extent, n, source, radius = 1.2, 64, (0.2, 0.1, 0.3), 0.005
    scene = _scene(extent, n, 64, {"flame": tracer.flame_dict(m, source, radius, 1 / (4 * math.pi ** 2 * radius ** 2))})
    a = tracer.render_irradiance(scene, 11)
    b = tracer.render_irradiance(scene, 12)
    measured = 0.5 * (a + b)
    # analytic irradiance, averaged over each pixel with 4 x 4 sub-samples; row 0 at +y, column 0 at -x
    s = (np.arange(4 * n) + 0.5) / (4 * n) * extent - extent / 2
    x, y = np.meshgrid(s, s[::-1])
    h = source[2]
    analytic = (h / (4 * math.pi * ((x - source[0]) ** 2 + (y - source[1]) ** 2 + h * h) ** 1.5))
    analytic = analytic.reshape(n, 4, n, 4).mean(axis=(1, 3))
    # blocks of 4 x 4 pixels; noise of each block from the two halves
    block = lambda img: img.reshape(16, 4, 16, 4).sum(axis=(1, 3))
    sigma = np.abs(block(a) - block(b)) / 2
    expected = block(analytic)
    bright = expected > 0.2 * expected.max()
    relative_sigma = np.sqrt(np.mean((sigma[bright] / expected[bright]) ** 2))
    ratio = block(measured)[bright] / expected[bright]
    assert_allclose(ratio, 1.0, atol=5 * relative_sigma + 0.01)
    assert_allclose(measured.sum() / analytic.sum(), 1.0, atol=max(3 * relative_sigma / math.sqrt(bright.sum()), 0.01))
    # the layout: centroid of the bright spot sits at (+0.2, +0.1), not mirrored
    centres = (np.arange(n) + 0.5) / n * extent - extent / 2
    cx, cy = np.meshgrid(centres, centres[::-1])
    weight = measured * (analytic > 0.5 * analytic.max())
    assert_allclose([(weight * cx).sum() / weight.sum(), (weight * cy).sum() / weight.sum()], [0.2, 0.1], atol=0.01)


def _flux(scene, seed, extent, n):
    return tracer.render_irradiance(scene, seed).sum() * (extent / n) ** 2


def test_glass_slab_transmits_the_multiple_reflection_fresnel_fraction():
    m = tracer._mi()
    n_glass = 1.52
    extent, n, spp = 0.1, 16, 8192     # 2.1M paths
    spot = _spot(m, (0, 0, 0.3), (0, 0, 0), 5.0)
    slab = {"type": "cube", "bsdf": {"type": "dielectric", "int_ior": n_glass, "ext_ior": 1.0},
            "to_world": m.ScalarTransform4f().translate([0, 0, 0.15]).scale([0.5, 0.5, 0.002])}
    bare = _flux(_scene(extent, n, spp, {"spot": spot}), 1, extent, n)
    through = _flux(_scene(extent, n, spp, {"spot": spot, "slab": slab}), 2, extent, n)
    R = ((n_glass - 1) / (n_glass + 1)) ** 2
    expected = (1 - R) / (1 + R)
    paths = n * n * spp
    sigma = math.sqrt(expected * (1 - expected) / paths)   # each path is transmitted or not (binomial)
    assert_allclose(through / bare, expected, atol=4 * sigma + 2e-4)
    # and it is distinguishable from a single pass (1 - R)^2 (no inter-reflections)
    assert abs(through / bare - (1 - R) ** 2) > 4 * sigma


def _rms_radius(image, extent):
    n = image.shape[0]
    c = (np.arange(n) + 0.5) / n * extent - extent / 2
    x, y = np.meshgrid(c, c[::-1])
    return math.sqrt((image * (x * x + y * y)).sum() / image.sum())


def test_water_ball_lens_focuses_at_the_paraxial_focus():
    m = tracer._mi()
    n_water, radius, distance, aperture = 1.333, 0.02, 5.0, 0.002   # aperture = 0.1 R: near-paraxial
    f = n_water * radius / (2 * (n_water - 1))
    image_distance = 1.0 / (1.0 / f - 1.0 / distance)
    cutoff = math.degrees(math.atan(aperture / distance))
    extent, n, spp = 0.004, 64, 64   # 262k paths

    def spot_radius(d, seed):
        # ball centre at height d above the sheet, source 5 m above the centre
        objects = {"spot": _spot(m, (0, 0, d + distance), (0, 0, 0), cutoff),
                   "ball": {"type": "sphere", "center": [0, 0, d], "radius": radius,
                            "bsdf": {"type": "dielectric", "int_ior": n_water, "ext_ior": 1.0}}}
        return _rms_radius(tracer.render_irradiance(_scene(extent, n, spp, objects), seed), extent)

    d1, d2 = 0.85 * image_distance, 1.15 * image_distance
    r1, r2 = spot_radius(d1, 3), spot_radius(d2, 4)
    # the converging cone's rms radius is linear in |d - focus|: solve for the crossing
    focus = (r1 * d2 + r2 * d1) / (r1 + r2)
    # spherical aberration of a 0.1 R zone is -0.34 % (exact ray trace), so allow 1 %
    assert_allclose(focus, image_distance, rtol=0.01)
    # a plain geometric-optics sanity check: much smaller spot at the focus than off it
    assert spot_radius(image_distance, 5) < 0.3 * min(r1, r2)


def test_energy_is_conserved_and_empty_vessel_passes_less_than_open_flame():
    m = tracer._mi()
    app = load_apparatus()
    extent, n, spp = 4.0, 32, 256   # 262k paths; the 4 m sheet catches nearly all downward light
    fluxes = {}
    for fill in ("none", "high"):
        configuration = app.configuration("round", fill, "fifteen_inch")
        scene = tracer.build_scene(configuration, extent, n, spp, 0, azimuth_segments=128)
        fluxes[fill] = _flux(scene, 7, extent, n)
    configuration = app.configuration("round", "none", "fifteen_inch")
    open_flame = tracer.build_scene(dataclasses.replace(configuration, interfaces=[]), extent, n, spp, 0)
    fluxes["open"] = _flux(open_flame, 8, extent, n)
    paths = n * n * spp
    sigma = 1.0 / math.sqrt(paths)    # upper bound on the relative binomial noise of a flux near 0.5
    for name, value in fluxes.items():
        assert 0 < value <= configuration.flame_flux * (1 + 4 * sigma), name
    # open flame with its wick holder: the sheet's solid angle seen from the flame
    # (4 arcsin(a^2 / (a^2 + h^2)) for a square of half-side a at distance h) minus the holder disk's
    # 2 pi (1 - cos alpha), over 4 pi; a uniform sphere radiates like a point, the holder's penumbra
    # makes the shadow term approximate, hence 2 %
    h = configuration.flame_center[2]
    a = extent / 2
    d = configuration.flame_center[2] - configuration.holder_center[2]
    sheet = 4 * math.asin(a * a / (a * a + h * h))
    shadow = 2 * math.pi * (1 - d / math.hypot(d, configuration.holder_radius))
    assert_allclose(fluxes["open"], (sheet - shadow) / (4 * math.pi), rtol=0.02)
    # the oil-only vessel reflects part of it away at its surfaces, but passes most of it
    assert 0.6 * fluxes["open"] < fluxes["none"] < fluxes["open"] * (1 + 4 * sigma)
