"""Meridional ray optics: energy bookkeeping and the direct light through the open top."""
import math

import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.lamp_profiles import rayoptics


def test_open_top_is_the_bare_flame_and_flux_is_conserved():
    configuration = load_apparatus().configuration("round", "high", 0.0)
    theta, weight, _ = rayoptics.trace(configuration, rays=600)
    # no more flux leaves than the flame emits; the wick holder and dropped weak branches take a little
    assert 0.85 < weight.sum() <= 1.0 + 1e-9
    # straight up, within the rim's opening, the direct rays meet nothing: I = 1/(4 pi), plus what the liquid
    # surfaces below reflect back up (Fresnel at near-normal incidence, a few per cent)
    rim = configuration.fixture.rim_z
    flame_local = configuration.flame_center[2] - configuration.height
    opening = math.atan2(configuration.fixture.inner_radius(rim), rim - flame_local)
    cone = theta > math.pi - 0.8 * opening
    solid = 2 * math.pi * (1 - math.cos(0.8 * opening))
    intensity = weight[cone].sum() / solid
    assert 1 / (4 * math.pi) * 0.995 <= intensity <= 1.1 / (4 * math.pi)


def test_quantiles_of_a_uniform_sphere():
    theta = np.linspace(0, math.pi, 20001)
    weight = np.sin(theta)
    q, total = rayoptics.quantiles(theta, weight, np.array([0.5, 0.25]))
    # median of an isotropic emitter is the horizon; the lower quarter ends where cos(theta) = 1/2
    assert_allclose(q, [math.pi / 2, math.pi / 3], atol=1e-3)
