"""Small, valid inputs for the bad-input corpus and the kill tests; each case damages a copy.

Everything here is written into a test's temporary folder: a synthetic set of fitted profiles for
every fixture (the floor-map cases), a fits + captures pair small enough for `validate` (64 px
maps, as tests/evaluate/test_validate.py builds), one real capture's photographs for `fit`, and a
short frame folder of a drawn flame for `flicker analyze`.
"""
import math
import os
import shutil

import numpy as np

from caustic_cones.core.apparatus import FIXTURE_NAMES, load_apparatus
from caustic_cones.core.exr import write_exr
from caustic_cones.core.profile import CausticConeProfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAPTURE = os.path.join(ROOT, "captures", "round-none-six_inch")
FILL_NAMES = {0.0: "none", 0.5: "medium", 0.9: "high"}


def ring_profile(fixture="round", fill=0.5, peak_deg=30.0, captures=None):
    theta = np.linspace(0, math.pi, 361)
    intensity = 0.02 + np.exp(-0.5 * ((np.degrees(theta) - peak_deg) / 3.0) ** 2)
    provenance = {"kind": "fitted", "heights_m": [0.1524, 0.381], "source": "bad-input corpus"}
    if captures is not None:
        provenance["captures"] = captures
    return CausticConeProfile(theta=theta, intensity=intensity, fixture=fixture, fill=fill, source_radius=0.004,
                              provenance=provenance)


def profile_folder(folder):
    """Fitted-looking profiles of every fixture at fills 0 and 0.9 (enough for any floor-map question)."""
    os.makedirs(folder, exist_ok=True)
    for fixture in FIXTURE_NAMES:
        for fill in (0.0, 0.9):
            ring_profile(fixture, fill, 20 + 20 * fill).save_json(os.path.join(folder, f"{fixture}-{fill:g}.json"))
    return folder


def validation_inputs(root):
    """(captures, fits) where the truth is each profile's own map: what `validate --skip-hdr` reads."""
    from caustic_cones.evaluate.model_maps import near_field_map

    apparatus = load_apparatus()
    captures, fits = os.path.join(root, "captures"), os.path.join(root, "fits")
    for fill in (0.0, 0.5, 0.9):
        name = FILL_NAMES[fill]
        names = [f"round-{name}-{h}" for h in ("six_inch", "fifteen_inch")]
        profile = ring_profile("round", fill, 20 + 20 * fill, captures=names)
        profile.save_json(os.path.join(fits, f"round-{name}.json"))
        for height, capture in zip(("six_inch", "fifteen_inch"), names):
            flame_z = apparatus.configuration("round", fill, height).flame_center[2]
            image = near_field_map(profile, flame_z, 1.2, 64)
            write_exr(os.path.join(captures, capture, "floor.exr"), image)
            write_exr(os.path.join(fits, "measured", capture + ".exr"), image)
    return captures, fits


def capture_copy(root):
    """A captures folder holding a copy of one real capture's notes and photographs (no truth, no video)."""
    folder = os.path.join(root, "captures", os.path.basename(CAPTURE))
    os.makedirs(folder)
    shutil.copy(os.path.join(CAPTURE, "meta.toml"), folder)
    shutil.copytree(os.path.join(CAPTURE, "photos"), os.path.join(folder, "photos"))
    return os.path.dirname(folder)


def flame_frames(folder, frames=80, size=(48, 32), fps=30.0, suffix=".png"):
    """A frame folder of a flickering drawn flame (a bright ellipse on a dark background)."""
    import cv2

    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(1)
    for k in range(frames):
        image = np.full((size[1], size[0], 3), 10, np.uint8)
        height = 8 + 2 * math.sin(2 * math.pi * 8.0 * k / fps) + rng.normal(0, 0.3)
        width = 3 + int(rng.integers(0, 2))
        lean = int(rng.integers(-1, 2))
        cv2.ellipse(image, (size[0] // 2 + lean, size[1] // 2), (width, int(round(height))), lean * 5, 0, 360,
                    (200, 230, 255), -1)
        cv2.imwrite(os.path.join(folder, f"frame_{k:04d}{suffix}"), image)
    return folder
