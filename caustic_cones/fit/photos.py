"""Read one capture folder: the photographer's notes and the bracketed photographs.

A capture folder ``captures/<fixture>-<fill>-<height>/`` holds ``meta.toml``
(fixture, fill, height; for a camera of known gain: exposures, sheet transmittance,
gain; else a ``[lux_meter]`` reading) and ``photos/lamp_on_*.jpg`` /
``photos/lamp_off_*.jpg`` (optionally ``photos/flat_*.jpg``, a flat field). The true
pose (``truth.toml``) is never read here.

Exposure time of each photograph, first found of: its EXIF ExposureTime
(:mod:`.exif`); ``photos/exposures.toml`` (``"lamp_on_a.jpg" = 0.125`` or ``"1/8"``);
the time in its name ``<frame>_<t>s.jpg`` when meta.toml's ``exposures_s`` lists it.
EXIF and a listed time more than ``EXIF_TOLERANCE`` apart contradict each other: refused.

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
from . import exif

FRAMES = ("lamp_on", "lamp_off")
FLAT = "flat"
EXIF_TOLERANCE = 0.10        # a camera's 1/60 is 1/64 to another's; a third of a stop is not the same setting
SATURATED_FRACTION = 0.995   # a frame this much clipped holds no information
BLACK_CODE_P99 = 3           # ... nor one whose 99th percentile code is this dark


@dataclass
class Capture:
    name: str
    folder: str
    meta: dict
    exposures: list
    frames: dict = field(default_factory=dict)   # "lamp_on"/"lamp_off"(/"flat") -> list of uint8 (H, W, 3), by exposure
    files: list = field(default_factory=list)
    flat_exposures: list = field(default_factory=list)

    @property
    def known_gain(self):
        """True when meta.toml gives the camera's gain (the ideal camera of [photo_rig]); else the camera's
        response, vignetting and distortion are recovered from the photographs and the scale from a lux reading."""
        return self.meta.get("gain") is not None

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
    }
    known_gain = "gain" in raw or "lux_meter" not in raw
    if known_gain:
        meta["exposures_s"] = _meta_value(raw, "exposures", ("exposures_s", "exposures"), path)
        meta["sheet_transmittance"] = _meta_value(raw, "transmittance", ("sheet_transmittance", "transmittance"),
                                                  path)
        meta["gain"] = _meta_value(raw, "gain", ("gain",), path)
    else:
        meta["lux_meter"] = read_lux_meter(raw["lux_meter"], path)
        if "exposures_s" in raw:
            meta["exposures_s"] = raw["exposures_s"]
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
        if key in meta:
            checks.positive(key, meta[key], path)
    exposures = meta.get("exposures_s")
    if exposures is not None and (not isinstance(exposures, list) or len(exposures) < 2 or not all(
            isinstance(t, (int, float)) and t > 0 for t in exposures)):
        raise InputError(f"{path}: exposures must list at least two positive exposure times")
    return name, meta


def _positive(table, key, path):
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise InputError(f"{path}: lux_meter.{key} = {value!r} must be a number >= 0")
    return float(value)


def read_lux_meter(table, path):
    """The ``[lux_meter]`` table: a reading at ``point_m`` (x, y on the sheet, m) with the lamp on and off
    (lux) and the flame's luminous flux (lm); ``sensor_radius_m`` the meter's sensor (default 1 cm)."""
    if not isinstance(table, dict):
        raise InputError(f"{path}: lux_meter must be a table")
    point = table.get("point_m")
    if (not isinstance(point, list) or len(point) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in point)):
        raise InputError(f"{path}: lux_meter.point_m must be [x, y] in metres on the sheet")
    reading = {"point_m": [float(v) for v in point], "lamp_on_lux": _positive(table, "lamp_on_lux", path),
               "lamp_off_lux": _positive(table, "lamp_off_lux", path),
               "flame_lumens": _positive(table, "flame_lumens", path),
               "sensor_radius_m": _positive({"sensor_radius_m": table.get("sensor_radius_m", 0.01)},
                                            "sensor_radius_m", path)}
    if reading["flame_lumens"] <= 0:
        raise InputError(f"{path}: lux_meter.flame_lumens must be > 0 (the flame's luminous flux)")
    if reading["lamp_on_lux"] <= reading["lamp_off_lux"]:
        raise InputError(f"{path}: lux_meter.lamp_on_lux {reading['lamp_on_lux']:g} is not above lamp_off_lux "
                         f"{reading['lamp_off_lux']:g} (the lamp adds no light at the meter)")
    return reading


def _exposure_of(path, frame):
    match = re.fullmatch(rf"{frame}_([0-9.eE+-]+?)s?\.jpg", os.path.basename(path))
    return float(match.group(1)) if match else None


def listed_exposures(folder):
    """{file name: seconds} of ``photos/exposures.toml`` (empty when there is none)."""
    path = os.path.join(folder, "photos", "exposures.toml")
    if not os.path.isfile(path):
        return {}
    raw = checks.load_toml(path, "exposures.toml")
    listed = {}
    for name, value in raw.items():
        if isinstance(value, str) and re.fullmatch(r"\s*\d+\s*/\s*\d+\s*", value):
            numerator, denominator = (float(v) for v in value.split("/"))
            value = numerator / denominator if denominator else float("nan")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise InputError(f"{path}: {name} = {value!r} is not a positive exposure time (seconds or \"1/N\")")
        listed[name] = float(value)
    return listed


def exposure_of(path, listed, meta_exposures, frame):
    """The exposure time of one photograph (see the module docstring); InputError naming the file."""
    name = os.path.basename(path)
    from_exif = exif.exposure_time(path)
    source, from_list = "photos/exposures.toml", listed.get(name)
    if from_list is None:
        in_name = _exposure_of(path, frame)
        if in_name is not None and any(math.isclose(in_name, t, rel_tol=1e-3) for t in meta_exposures):
            source, from_list = "time in its name (meta.toml exposures_s)", in_name
    if from_exif is not None and from_list is not None and abs(from_exif / from_list - 1) > EXIF_TOLERANCE:
        raise InputError(f"{path}: EXIF ExposureTime {from_exif:g} s contradicts the {source}: {from_list:g} s")
    if from_exif is not None:
        return from_exif
    if from_list is not None:
        return from_list
    raise InputError(f"{path}: no exposure time (no EXIF ExposureTime, not in photos/exposures.toml, "
                     "no <frame>_<t>s.jpg name listed in meta.toml exposures_s)")


def load_capture(folder):
    """Read and check one capture folder; returns a :class:`Capture`."""
    name, meta = read_meta(folder)
    listed = listed_exposures(folder)
    meta_exposures = [float(t) for t in meta.get("exposures_s", [])]
    photos_folder = os.path.join(folder, "photos")
    capture = Capture(name, os.path.abspath(folder), meta, sorted(meta_exposures))
    shape = None
    times = {}
    for frame in FRAMES + (FLAT,):
        by_exposure = {}
        for path in sorted(glob.glob(os.path.join(photos_folder, f"{frame}_*.jpg"))):
            in_name = _exposure_of(path, frame)
            if capture.known_gain:
                # the ideal camera's bracket: the times meta.toml lists, found by name (other files ignored)
                if in_name is None or not any(math.isclose(in_name, m, rel_tol=1e-3) for m in meta_exposures):
                    continue
                exposure_of(path, listed, meta_exposures, frame)     # an EXIF that contradicts it is refused
                t = in_name
            else:
                t = exposure_of(path, listed, meta_exposures, frame)
            if any(math.isclose(t, other, rel_tol=1e-3) for other in by_exposure):
                raise InputError(f"{path}: a second {frame} photograph at {t:g} s")
            by_exposure[t] = path
        if frame == FLAT and not by_exposure:
            continue
        if capture.known_gain:
            for t in meta_exposures:
                if not any(math.isclose(tt, t, rel_tol=1e-3) for tt in by_exposure):
                    raise InputError(f"{photos_folder}: photo {frame} at exposure {t:g} s is missing")
        elif len(by_exposure) < 2:
            raise InputError(f"{photos_folder}: the {frame} bracket has {len(by_exposure)} exposure(s): the camera's "
                             "response cannot be recovered from fewer than two")
        images = []
        for t in sorted(by_exposure):
            path = by_exposure[t]
            image = read_image(path, "photograph")
            if shape is None:
                shape = image.shape
            elif image.shape != shape:
                raise InputError(f"{path}: photo is {image.shape[1]}x{image.shape[0]}, "
                                 f"the others {shape[1]}x{shape[0]}")
            images.append(image)
            capture.files.append(os.path.relpath(path, folder))
        times[frame] = sorted(by_exposure)
        check_bracket(photos_folder, frame, images, times[frame])
        capture.frames[frame] = images
    if not capture.known_gain:
        capture.exposures = times["lamp_on"]
        off = times["lamp_off"]
        if len(off) != len(capture.exposures) or not all(
                math.isclose(a, b, rel_tol=1e-3) for a, b in zip(off, capture.exposures)):
            raise InputError(f"{photos_folder}: the lamp_off bracket ({', '.join(f'{t:g}' for t in off)} s) is not "
                             f"taken at the lamp_on times ({', '.join(f'{t:g}' for t in capture.exposures)} s)")
        capture.flat_exposures = times.get(FLAT, [])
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
