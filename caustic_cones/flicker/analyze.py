"""Flame video -> per-frame flame measurements -> spectra (the flicker analysis).

Per frame (8-bit BGR, converted to Rec.601 luma Y = 0.299 R + 0.587 G + 0.114 B):

- background level bg = median(Y), noise sigma = 1.4826 * median|Y - bg| over every
  second row and column (the flame covers a small part of the frame, so both are the
  background's);
- Y' = Gaussian blur of Y (sigma 1 px) against pixel noise; the flame is the largest
  8-connected component of Y' > bg + max(0.25 (max Y' - bg), 5 sigma): a threshold
  relative to the frame's own peak, so the measured shape does not grow with brightness;
- a frame has no flame when max Y' - bg < max(12, 10 sigma) levels or the component has
  fewer than 12 pixels;
- brightness = sum of (Y - bg) over the component dilated by a 9 px disc (the soft
  edge's light), reported relative to its mean over the video;
- height = the component's row extent (px, base to tip), width = its widest row (px),
  lean = x of the tip (luma-weighted mean column of its top 10 % of rows) minus x of
  the base (same over the bottom 30 %), px, positive to the right.

Spectra of the relative brightness, relative height (height / mean), relative width
and lean: Welch and a Burg AR fit each (see spectrum.py); the dominant frequency and
the PSD peak height come from the brightness AR spectrum.  Frames without a flame are filled by linear interpolation when they
are at most 2 % of the video; more than that is an error (a video with no flame).
"""
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..core import checks
from ..core.atomic import write_text
from ..core.errors import InputError
from . import spectrum
from .video import open_video

CHANNELS = ("brightness", "height_px", "width_px", "lean_px")
MAX_MISSING_FRACTION = 0.02
MIN_FRAMES = 64
MAX_FRAMES = 10 ** 9        # frames of one video: a day at 10 000 fps


def measure_frame(image):
    """dict(brightness, height_px, width_px, lean_px) of one BGR frame, or None if no flame."""
    import cv2

    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32) if image.ndim == 3 else image.astype(np.float32)
    sample = gray[::2, ::2]                 # a quarter of the pixels is plenty for two medians
    background = float(np.median(sample))
    sigma = 1.4826 * float(np.median(np.abs(sample - background)))
    blurred = cv2.GaussianBlur(gray, (0, 0), 1.0)
    contrast = float(blurred.max()) - background
    if contrast < max(12.0, 10.0 * sigma):
        return None
    mask = (blurred > background + max(0.25 * contrast, 5.0 * sigma)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count < 2:
        return None
    label = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[label, cv2.CC_STAT_AREA] < 12:
        return None
    left, top, width, height = (int(stats[label, k]) for k in
                                (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    component = labels[top:top + height, left:left + width] == label
    signal = gray[top:top + height, left:left + width] - background

    # light in the soft edge: dilate the component inside a margin around its box
    margin = 5
    r0, c0 = max(top - margin, 0), max(left - margin, 0)
    r1, c1 = min(top + height + margin, gray.shape[0]), min(left + width + margin, gray.shape[1])
    region = (labels[r0:r1, c0:c1] == label).astype(np.uint8)
    region = cv2.dilate(region, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))).astype(bool)
    brightness = float((gray[r0:r1, c0:c1][region] - background).sum())

    columns = np.arange(left, left + width, dtype=float)
    weights = np.where(component, np.maximum(signal, 0.0), 0.0)

    def centre(rows):
        w = weights[rows]
        total = w.sum()
        return float((w * columns).sum() / total) if total > 0 else float(columns.mean())

    tip_rows = slice(0, max(1, int(round(0.1 * height))))
    base_rows = slice(height - max(1, int(round(0.3 * height))), height)
    return {
        "brightness": brightness,
        "height_px": float(height),
        "width_px": float(component.sum(axis=1).max()),
        "lean_px": centre(tip_rows) - centre(base_rows),
    }


def _fill_missing(values, missing):
    index = np.arange(len(values))
    good = ~missing
    return np.interp(index, index[good], values[good])


@dataclass
class FlickerAnalysis:
    """Per-frame flame series of one video and their spectra.

    brightness is relative (mean 1); height, width, lean in pixels; fps in Hz."""
    fps: float
    brightness: np.ndarray
    height_px: np.ndarray
    width_px: np.ndarray
    lean_px: np.ndarray
    source: str = ""
    frames_without_flame: int = 0
    spectra: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in CHANNELS:
            setattr(self, name, np.asarray(getattr(self, name), dtype=float))
        lengths = {len(getattr(self, name)) for name in CHANNELS}
        if len(lengths) != 1:
            raise InputError(f"flicker analysis: channels {CHANNELS} have different lengths {sorted(lengths)}")
        self.fps = spectrum.check_fps(self.fps, "flicker analysis: fps")
        if not self.spectra:
            self.spectra = self._spectra()

    def __len__(self):
        return len(self.brightness)

    def _spectra(self):
        relative = {"brightness": self.brightness, "height": self.height_px / self.height_px.mean(),
                    "width": self.width_px / self.width_px.mean(), "lean_px": self.lean_px}
        frequency, _ = spectrum.welch_psd(self.brightness, self.fps)
        out = {"welch_frequency_hz": frequency.tolist(), "welch_nperseg": spectrum.default_nperseg(len(self))}
        for name, series in relative.items():
            out[f"welch_{name}"] = spectrum.welch_psd(series, self.fps)[1].tolist()
        for name, series in relative.items():
            a, s2 = spectrum.fit_ar(series)
            out[f"ar_{name}"] = {"coefficients": a.tolist(), "innovation_variance": s2}
        ar = out["ar_brightness"]
        dominant, peak = spectrum.dominant_peak(np.array(ar["coefficients"]), ar["innovation_variance"], self.fps)
        out.update({"dominant_frequency_hz": dominant, "psd_peak_height": peak})
        return out

    @property
    def dominant_frequency_hz(self):
        return self.spectra["dominant_frequency_hz"]

    @property
    def psd_peak_height(self):
        return self.spectra["psd_peak_height"]

    def summary(self):
        h = self.height_px
        return {
            "frames": len(self), "fps": self.fps, "seconds": len(self) / self.fps,
            "dominant_frequency_hz": self.dominant_frequency_hz, "psd_peak_height": self.psd_peak_height,
            "brightness_variance": float(self.brightness.var()),
            "height_mean_px": float(h.mean()), "height_variance_px2": float(h.var()),
            "width_mean_px": float(self.width_px.mean()), "lean_variance_px2": float(self.lean_px.var()),
            "brightness_height_correlation": float(np.corrcoef(self.brightness, h)[0, 1]),
            "frames_without_flame": self.frames_without_flame,
        }

    def to_dict(self):
        return {"kind": "caustic_cones.flicker.analysis", "version": 1, "source": self.source,
                "fps": self.fps, "frames_without_flame": self.frames_without_flame,
                "summary": self.summary(),
                "series": {name: getattr(self, name).tolist() for name in CHANNELS},
                "spectra": self.spectra}

    @classmethod
    def from_dict(cls, data):
        if data.get("kind") != "caustic_cones.flicker.analysis":
            raise InputError("flicker analysis: key 'kind' must be 'caustic_cones.flicker.analysis'")
        for key in ("fps", "series", "spectra"):
            if key not in data:
                raise InputError(f"flicker analysis: missing key {key!r}")
        for key in ("series", "spectra"):
            if not isinstance(data[key], dict):
                raise InputError(f"flicker analysis: key {key!r} must be an object, got {type(data[key]).__name__}")
        for name in CHANNELS:
            if name not in data["series"]:
                raise InputError(f"flicker analysis: missing key 'series.{name}'")
            values = data["series"][name]
            if not isinstance(values, list):
                raise InputError(f"flicker analysis: key 'series.{name}' must be a list of numbers")
            # pixels and relative brightness: a million is past any frame
            checks.array(f"flicker analysis: series.{name}", values, high=1e6)
        return cls(fps=checks.number("flicker analysis: fps", data["fps"]), source=str(data.get("source", "")),
                   frames_without_flame=checks.count("flicker analysis: frames_without_flame",
                                                     data.get("frames_without_flame", 0), 0, MAX_FRAMES),
                   spectra=dict(data["spectra"]), **{name: data["series"][name] for name in CHANNELS})

    def save_json(self, path):
        write_json_atomic(path, self.to_dict())

    @classmethod
    def load_json(cls, path):
        return cls.from_dict(read_json(path))


def read_json(path):
    return checks.load_json(path, "JSON file")


def write_json_atomic(path, data):
    write_text(path, json.dumps(data, separators=(",", ":")))


def analyze_video(path, fps=None):
    """FlickerAnalysis of a flame video file or frame folder (InputError on bad input)."""
    rate, frames, _ = open_video(path, fps)
    return analyze_frames(path, rate, frames)


def analyze_frames(path, rate, frames):
    """FlickerAnalysis of ``frames`` (uint8 BGR arrays, H x W x 3) at ``rate`` frames per second, read from ``path``
    (by OpenCV, :func:`analyze_video`, or by Blender's own movie reader inside Blender)."""
    measured = [measure_frame(image) for image in frames]
    if len(measured) < MIN_FRAMES:
        raise InputError(f"{path}: {len(measured)} frames; need at least {MIN_FRAMES}")
    missing = np.array([m is None for m in measured])
    if missing.all():
        raise InputError(f"{path}: no flame found in any of its {len(measured)} frames")
    if missing.mean() > MAX_MISSING_FRACTION:
        raise InputError(f"{path}: no flame found in {int(missing.sum())} of {len(measured)} frames "
                         f"(more than {MAX_MISSING_FRACTION:.0%})")
    series = {name: _fill_missing(np.array([m[name] if m else np.nan for m in measured]), missing)
              for name in CHANNELS}
    if not series["brightness"].mean() > 0:
        raise InputError(f"{path}: the flame has no brightness above the background")
    series["brightness"] = series["brightness"] / series["brightness"].mean()
    for name in CHANNELS:
        if np.ptp(series[name]) == 0:
            raise InputError(f"{path}: the flame's {name} is the same in all {len(measured)} frames "
                             "(a still picture has no flicker spectrum)")
    return FlickerAnalysis(fps=rate, source=os.path.basename(os.fspath(path).rstrip("/")),
                           frames_without_flame=int(missing.sum()), **series)
