"""The rig's plane tracer (tilted floors, walls) against the bare flame's closed form.

A uniform Lambertian sphere of flux Phi wholly on the lit side of a plane lights it as a point at its
centre of intensity Phi/(4 pi): E = Phi/(4 pi) cos(incidence) / d^2. This pins the calibration E = pi L,
the sensor behind any plane and the map layout (column 0 at -u, row 0 at +v) through an off-axis flame.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.slow    # (light tracing: `make check` leaves it out)

mi = pytest.importorskip("mitsuba")

from caustic_cones.core.planes import Plane  # noqa: E402
from caustic_cones.rig import tracer  # noqa: E402


def _analytic(plane, source, extent, n, sub=4):
    s = (np.arange(n * sub) + 0.5) / (n * sub) * extent - extent / 2
    points = (np.array(plane.origin) + s[None, :, None] * np.array(plane.u)
              + (-s)[:, None, None] * np.array(plane.v))
    offset = points - np.asarray(source)
    d = np.linalg.norm(offset, axis=-1)
    cos_incidence = np.maximum(0.0, -(offset / d[..., None]) @ np.array(plane.normal))
    e = cos_incidence / (4 * math.pi * d ** 2)
    return e.reshape(n, sub, n, sub).mean(axis=(1, 3))


@pytest.mark.parametrize("plane, source", [
    (Plane.tilted(math.radians(30.0)), (0.1, 0.05, 0.25)),
    (Plane.tilted(math.radians(60.0)), (0.0, -0.08, 0.2)),
    (Plane.tilted(-math.pi / 2, (0.3, 0.0, 0.1)), (0.05, 0.1, 0.15)),     # a wall facing -x
])
def test_bare_flame_on_a_plane_is_the_point_source_formula(plane, source):
    m = tracer._mi()
    extent, n, radius = 0.8, 32, 0.004
    scene = m.load_dict({
        "type": "scene", "integrator": {"type": "ptracer", "max_depth": 4, "hide_emitters": True},
        "sensor": tracer.plane_sensor_dict(m, plane, extent, n, 0, 64),
        "sheet": tracer.plane_sheet_dict(m, plane, extent),
        "flame": tracer.flame_dict(m, source, radius, 1 / (4 * math.pi ** 2 * radius ** 2))})
    a, b = tracer.render_irradiance(scene, 3), tracer.render_irradiance(scene, 4)
    expected = _analytic(plane, source, extent, n)
    block = lambda img: img.reshape(8, 4, 8, 4).sum(axis=(1, 3))
    bright = block(expected) > 0.2 * block(expected).max()
    sigma = np.sqrt(np.mean((np.abs(block(a) - block(b))[bright] / 2 / block(expected)[bright]) ** 2))
    assert_allclose(block(0.5 * (a + b))[bright] / block(expected)[bright], 1.0, atol=5 * sigma + 0.01)
    # the layout: the bright spot's centroid (u, v) is where the closed form has it (off-axis flame, not mirrored)
    centres = (np.arange(n) + 0.5) / n * extent - extent / 2
    cu, cv = np.meshgrid(centres, centres[::-1])
    mask = expected > 0.5 * expected.max()

    def centroid(image):
        weight = image * mask
        return [(weight * cu).sum() / weight.sum(), (weight * cv).sum() / weight.sum()]
    assert_allclose(centroid(0.5 * (a + b)), centroid(expected), atol=0.005)


def test_a_plane_through_the_lamp_is_refused():
    from caustic_cones.core.apparatus import load_apparatus

    configuration = load_apparatus().configuration("round", 0.9, 0.05)
    with pytest.raises(ValueError, match="through the plane"):
        tracer.build_plane_scene(configuration, Plane.tilted(math.radians(80.0)), 0.4, 8, 1, 0)
    assert tracer.lamp_clear_of(configuration, Plane.tilted(0.0)) == pytest.approx(0.05, abs=1e-6)
