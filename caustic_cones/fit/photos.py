"""Read one capture folder: the photographer's notes and the bracketed photographs.

A capture folder ``captures/<fixture>-<fill>-<height>/`` holds ``meta.toml``
(fixture, fill, height, exposures, focal length, sheet transmittance, gain) and
``photos/lamp_on_<exposure>.jpg`` / ``photos/lamp_off_<exposure>.jpg``. The true
pose (``truth.toml``) is never read here.

Every problem is an :class:`InputError` whose message starts with the capture's
name and says what is wrong (missing file, unreadable JPEG, missing key,
saturated or black bracket, frames of different sizes).
"""
import glob
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from ..core import checks
from ..core.errors import InputError
from ..core.images import read_image

FRAMES = ("lamp_on", "lamp_off")
SATURATED_FRACTION = 0.995   # a frame this much clipped holds no information
BLACK_CODE_P99 = 3           # ... nor one whose 99th percentile code is this dark


@dataclass
class Capture:
    name: str
    folder: str
    meta: dict
    exposures: list
    frames: dict = field(default_factory=dict)   # "lamp_on"/"lamp_off" -> list of uint8 (H, W, 3), by exposure
    files: list = field(default_factory=list)

    @property
    def fixture(self):
        return str(self.meta["fixture"])

    def to_dict(self):
        return {"name": self.name, "folder": self.folder, "meta": self.meta, "exposures": self.exposures,
                "files": self.files}


def _meta_value(meta, name, keys, capture):
    for key in keys:
        if key in meta:
            return meta[key]
        for table in meta.values():
            if isinstance(table, dict) and key in table:
                return table[key]
    raise InputError(f"{capture}: has no {keys[0]!r}")


def read_meta(folder):
    name = os.path.basename(os.path.normpath(folder))
    path = os.path.join(folder, "meta.toml")
    if not os.path.isfile(path):
        raise InputError(f"{path}: meta.toml is missing")
    raw = checks.load_toml(path, "meta.toml")
    meta = {
        "fixture": _meta_value(raw, "fixture", ("fixture",), path),
        "fill": _meta_value(raw, "fill", ("fill", "fill_level"), path),
        "height": _meta_value(raw, "height", ("height", "height_name", "mount_height"), path),
        "exposures_s": _meta_value(raw, "exposures", ("exposures_s", "exposures"), path),
        "sheet_transmittance": _meta_value(raw, "transmittance", ("sheet_transmittance", "transmittance"), path),
        "gain": _meta_value(raw, "gain", ("gain",), path),
    }
    for optional, keys in (("focal_px", ("focal_px", "focal")), ("shot", ("noise_shot", "shot")),
                           ("read", ("noise_read", "read")), ("fill_value", ("fill_value",)),
                           ("height_m", ("height_m",)), ("provenance", ("provenance",))):
        try:
            meta[optional] = _meta_value(raw, optional, keys, name)
        except InputError:
            pass
    noise = raw.get("noise") if isinstance(raw.get("noise"), dict) else {}
    meta.setdefault("shot", noise.get("shot"))
    meta.setdefault("read", noise.get("read"))
    for key in ("sheet_transmittance", "gain"):
        checks.positive(key, meta[key], path)
    exposures = meta["exposures_s"]
    if not isinstance(exposures, list) or len(exposures) < 2 or not all(
            isinstance(t, (int, float)) and t > 0 for t in exposures):
        raise InputError(f"{path}: exposures must list at least two positive exposure times")
    return name, meta


def _exposure_of(path, frame):
    match = re.fullmatch(rf"{frame}_([0-9.eE+-]+?)s?\.jpg", os.path.basename(path))
    return float(match.group(1)) if match else None


def load_capture(folder):
    """Read and check one capture folder; returns a :class:`Capture`."""
    name, meta = read_meta(folder)
    exposures = sorted(float(t) for t in meta["exposures_s"])
    capture = Capture(name, os.path.abspath(folder), meta, exposures)
    shape = None
    for frame in FRAMES:
        by_exposure = {}
        for path in glob.glob(os.path.join(folder, "photos", f"{frame}_*.jpg")):
            t = _exposure_of(path, frame)
            if t is not None:
                by_exposure[t] = path
        images = []
        for t in exposures:
            match = [p for tt, p in by_exposure.items() if math.isclose(tt, t, rel_tol=1e-3)]
            if not match:
                raise InputError(f"{os.path.join(folder, 'photos')}: photo {frame} at exposure {t:g} s is missing")
            image = read_image(match[0], "photograph")
            if shape is None:
                shape = image.shape
            elif image.shape != shape:
                raise InputError(f"{match[0]}: photo is {image.shape[1]}x{image.shape[0]}, "
                                 f"the others {shape[1]}x{shape[0]}")
            images.append(image)
            capture.files.append(os.path.relpath(match[0], folder))
        check_bracket(os.path.join(folder, "photos"), frame, images, exposures)
        capture.frames[frame] = images
    return capture


def check_bracket(name, frame, images, exposures):
    """Refuse brackets that cannot be merged: a fully saturated or fully black frame where it matters."""
    shortest, longest = images[0], images[-1]
    if (shortest.max(axis=-1) >= 250).mean() >= SATURATED_FRACTION:
        raise InputError(f"{name}: {frame} bracket is saturated (the {exposures[0]:g} s frame is clipped white)")
    if np.percentile(longest.max(axis=-1), 99) < BLACK_CODE_P99:
        raise InputError(f"{name}: {frame} bracket is black (the {exposures[-1]:g} s frame has no signal)")
    means = [float(image.mean()) for image in images]
    for (m0, t0), (m1, t1) in zip(zip(means, exposures), zip(means[1:], exposures[1:])):
        if m1 + 1.0 < m0:
            raise InputError(f"{name}: {frame} frame at {t1:g} s is darker than the one at {t0:g} s "
                             "(bracket out of order or a frame is black)")
