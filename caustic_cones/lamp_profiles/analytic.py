"""Analytic TEST profiles (not lamps): flat, ring and a sharp peak at 20 degrees.

They exist so that the light's representations (Cycles node tree, EEVEE spot
bundle) can be checked against exactly known intensities before fitted lamp
profiles exist. Intensities in W/sr per W of flame flux, theta in radians from
straight down:

    flat:     I = 1 / (4 pi)                                   (isotropic, total flux 1)
    ring:     I = (0.3 + 1.7 exp(-((theta - 35 deg) / 8 deg)^2)) / (4 pi)   for theta < 90 deg,
              I = 0.3 / (4 pi)                                 above
    peak20:   I = (0.2 + 3 exp(-(theta - 20 deg)^2 / (2 (3 deg)^2))) / (4 pi)

``python -m caustic_cones.lamp_profiles.analytic`` rewrites ``test_*.json`` in ``data/profiles``.
"""
import math
import os

import numpy as np

from ..core.profile import CausticConeProfile
from ..data import PROFILES

_DEG = math.pi / 180.0


def flat(theta):
    return np.full_like(np.asarray(theta, dtype=np.float64), 1.0 / (4.0 * math.pi))


def ring(theta):
    theta = np.asarray(theta, dtype=np.float64)
    lower = 0.3 + 1.7 * np.exp(-((theta - 35 * _DEG) / (8 * _DEG)) ** 2)
    return np.where(theta < math.pi / 2, lower, 0.3) / (4.0 * math.pi)


def peak20(theta):
    theta = np.asarray(theta, dtype=np.float64)
    return (0.2 + 3.0 * np.exp(-0.5 * ((theta - 20 * _DEG) / (3 * _DEG)) ** 2)) / (4.0 * math.pi)


TEST_PROFILES = {"test_flat": (flat, "TEST profile: flat (isotropic)"),
                 "test_ring": (ring, "TEST profile: ring at 35 deg"),
                 "test_peak20": (peak20, "TEST profile: sharp peak at 20 deg")}


def test_profile(name, samples=721):
    function, label = TEST_PROFILES[name]
    return CausticConeProfile.from_function(function, samples=samples, fixture="test",
                                            provenance={"label": label, "analytic": name,
                                                        "source": "caustic_cones.lamp_profiles.analytic"})


def write_all(folder=None):
    folder = folder or PROFILES
    for name in TEST_PROFILES:
        test_profile(name).save_json(os.path.join(folder, name + ".json"))


if __name__ == "__main__":
    write_all()
