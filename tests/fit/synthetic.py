"""Synthetic capture folders for the fit tests: an analytic floor caustic seen through a known camera.

The floor irradiance is a point-apex Caustic Cone E = I(theta) cos^3(theta)/H^2
(optionally blurred by nothing: the tests that need blur build it themselves).
The photographs follow the camera model of ``caustic_cones.fit.hdr`` exactly:
sheet radiance L = T (E + room) / pi, value = gain L t + Gaussian noise with
sigma^2 = shot value + read^2, clipped to [0, 1], sRGB encoded, JPEG quality 95.
Markers (black = opaque) are drawn on the sheet as seen from above; the camera
below sees them mirrored. Pixels are 2 x 2 supersampled.
"""
import math
import os

import cv2
import numpy as np

from caustic_cones.core.exr import write_exr

MARKER_CENTRES = [[-0.55, 0.55], [0.55, 0.55], [0.55, -0.55], [-0.55, -0.55]]
SIDE = 0.08
EXPOSURES = [0.015625, 0.125, 1.0, 8.0]


def camera_homography(yaw_deg=7.0, tilt_deg=2.0, tilt_axis_deg=30.0, distance=1.1, focal=460.0, size=768):
    """Floor (x, y, 0) -> pixel homography of a camera below the sheet looking up."""
    yaw, tilt, axis = map(math.radians, (yaw_deg, tilt_deg, tilt_axis_deg))
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    k = np.array([math.cos(axis), math.sin(axis), 0.0])
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rt = np.eye(3) + math.sin(tilt) * kx + (1 - math.cos(tilt)) * kx @ kx
    rotation = rz @ rt
    centre = np.array([0.0, 0.0, -distance])
    t = -rotation @ centre
    intrinsics = np.array([[focal, 0, (size - 1) / 2], [0, focal, (size - 1) / 2], [0, 0, 1]])
    return intrinsics @ np.c_[rotation[:, 0], rotation[:, 1], t]


def ring_intensity(theta, peak_deg=30.0, width_deg=3.0, base=1 / (4 * math.pi), amplitude=1.0):
    """A test profile: bare-flame level plus a Gaussian caustic ring (W/sr per W)."""
    return base + amplitude * np.exp(-0.5 * ((np.degrees(theta) - peak_deg) / width_deg) ** 2)


def floor_irradiance(x, y, intensity, apex_height):
    r = np.hypot(x, y)
    theta = np.arctan2(r, apex_height)
    return intensity(theta) * np.cos(theta) ** 3 / apex_height ** 2


def _marker_opacity(x, y):
    """1 where a marker's black cell covers the floor point (x, y)."""
    opaque = np.zeros_like(x, dtype=bool)
    for marker_id, (cx, cy) in enumerate(MARKER_CENTRES):
        pattern = cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                                marker_id, 6)   # 6 x 6 cells, 1 px per cell
        col = np.floor((x - (cx - SIDE / 2)) / SIDE * 6).astype(int)
        row = np.floor(((cy + SIDE / 2) - y) / SIDE * 6).astype(int)
        inside = (col >= 0) & (col < 6) & (row >= 0) & (row < 6)
        cells = pattern[np.clip(row, 0, 5), np.clip(col, 0, 5)]
        opaque |= inside & (cells == 0)
    return opaque


def render_photo(irradiance_fn, h, exposure, rng, lamp=True, size=768, gain=2.0, transmittance=0.5,
                 room=0.02, shot=0.0005, read=0.002):
    """One 8-bit sRGB frame (size, size, 3) of the sheet."""
    inverse = np.linalg.inv(h)
    sub = (np.arange(2) + 0.5) / 2 - 0.5
    total = np.zeros((size, size))
    for dy in sub:
        for dx in sub:
            v, u = np.mgrid[0:size, 0:size].astype(np.float64)
            pts = np.stack([u + dx, v + dy, np.ones_like(u)], axis=-1) @ inverse.T
            x, y = pts[..., 0] / pts[..., 2], pts[..., 1] / pts[..., 2]
            irradiance = room + (irradiance_fn(x, y) if lamp else 0.0)
            radiance = transmittance * irradiance / math.pi * ~_marker_opacity(x, y)
            total += radiance / 4
    value = gain * total * exposure
    value = value + rng.normal(size=value.shape) * np.sqrt(shot * value + read ** 2)
    value = np.clip(value, 0, 1)
    code = np.where(value <= 0.0031308, 12.92 * value, 1.055 * value ** (1 / 2.4) - 0.055)
    grey = np.round(255 * code).astype(np.uint8)
    ok, jpeg = cv2.imencode(".jpg", np.dstack([grey] * 3), [cv2.IMWRITE_JPEG_QUALITY, 95])
    return cv2.imdecode(jpeg, cv2.IMREAD_COLOR), jpeg


def write_capture(folder, intensity, apex_height, *, fixture="round", fill="none", height="six_inch",
                  seed=0, yaw_deg=7.0, tilt_deg=2.0, lamp_scale=1.0, extent=1.2, res=128):
    """A complete capture folder (photos, meta.toml, floor.exr); returns the homography used."""
    rng = np.random.default_rng(seed)
    h = camera_homography(yaw_deg, tilt_deg)
    os.makedirs(os.path.join(folder, "photos"), exist_ok=True)

    def irradiance_fn(x, y):
        return lamp_scale * floor_irradiance(x, y, intensity, apex_height)

    for exposure in EXPOSURES:
        for frame, lamp in (("lamp_on", True), ("lamp_off", False)):
            _, jpeg = render_photo(irradiance_fn, h, exposure, rng, lamp=lamp)
            with open(os.path.join(folder, "photos", f"{frame}_{exposure:g}.jpg"), "wb") as out:
                out.write(jpeg.tobytes())
    with open(os.path.join(folder, "meta.toml"), "w") as out:
        out.write(f'fixture = "{fixture}"\nfill = "{fill}"\nheight = "{height}"\n'
                  f'exposures_s = {EXPOSURES}\nfocal_px = 460.0\nsheet_transmittance = 0.5\n'
                  f'gain = 2.0\nprovenance = "synthetic test"\n')
    centres = -extent / 2 + (np.arange(res * 4) + 0.5) * extent / (res * 4)
    x, y = np.meshgrid(centres, -centres)
    truth = floor_irradiance(x, y, intensity, apex_height).reshape(res, 4, res, 4).mean(axis=(1, 3))
    write_exr(os.path.join(folder, "floor.exr"), truth)
    return h
