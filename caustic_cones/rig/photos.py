"""Simulated photographs of the translucent floor sheet, taken from below.

The sheet is a Lambertian transmitter, so its radiance seen from below is the same
in every direction:

    L(x, y) = T * (E_lamp(x, y) + E_room) / pi     [W/(m^2 sr)]

with T the sheet transmittance, E_lamp the floor irradiance from the lamp (the
light-traced ground truth, W/m^2 per W) and E_room the uniform room light. Markers
printed on the sheet are opaque: L = 0 there. Because L does not depend on the
viewing direction, a photograph is exactly a projective warp of L through the
camera: each photo pixel's ray (pinhole K, pose R, t) is intersected with the plane
z = 0 and L is looked up there (bilinear on the high-resolution truth map, 3 x 3
sub-samples per pixel as the pixel's box footprint). Outside the sheet the photo
sees nothing (L = 0). Measured against Mitsuba rendering the photo camera directly
(round-high-fifteen_inch, 96 px, 4.7 M paths): ratio 0.9994 median, 0.96 % RMS
deviation against 0.79 % RMS render noise; the direct render would cost a light
tracing per photo instead of one per configuration. ``tests/rig/test_captures.py``
repeats the comparison with an off-axis flame (it also pins the camera conventions).

Sensor model (linear value v, exposure t seconds, gain g):

    v = g * L * t + n,   n ~ N(0, shot * (g L t) + read^2),   clipped to [0, 1],

then sRGB-encoded, quantised to 8 bits and written as JPEG (quality 95) with no
metadata. Camera convention: OpenCV (x right, y down, z forward), pixel centres at
integer coordinates, principal point ((W-1)/2, (H-1)/2), world -> camera
X_c = R X_w + t.

Markers (ArUco DICT_4X4_*) are printed so that they read correctly from below, the
side the camera is on (as seen from above they are mirrored). With world +y up in
the photo and +x to the left, a marker's OpenCV corner order (top-left, top-right,
bottom-right, bottom-left in the marker's own frame) is, in world coordinates,
(cx + s/2, cy + s/2), (cx - s/2, cy + s/2), (cx - s/2, cy - s/2), (cx + s/2, cy - s/2).
"""
from __future__ import annotations

import math

import numpy as np

from ..core import srgb

SUBSAMPLES = 3


def marker_corners_world(center, side):
    """World (x, y) of a marker's four corners in OpenCV order (see module docstring)."""
    cx, cy = center
    h = 0.5 * side
    return [[cx + h, cy + h], [cx - h, cy + h], [cx - h, cy - h], [cx + h, cy - h]]


def marker_patterns(dictionary_name, ids):
    """{id: (n+2, n+2) bool array, True = black} including the one-cell black border."""
    import cv2
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
    cells = dictionary.markerSize + 2
    return {i: cv2.aruco.generateImageMarker(dictionary, int(i), cells) == 0 for i in ids}


def camera_pose(rng, distance, yaw_deg, tilt_deg):
    """Jittered pose of a camera ``distance`` below the sheet centre, looking up.

    Base orientation: optical axis +z (world), image x = world -x, image y = world -y
    (world +y is up in the photo, the mirror view from below). Jitter: yaw uniform in
    +-yaw_deg about the optical axis, then tilt uniform in +-tilt_deg about a horizontal
    world axis of uniform random azimuth. Returns (R world->camera, t, centre, parameters).
    """
    yaw = math.radians(rng.uniform(-yaw_deg, yaw_deg))
    tilt = math.radians(rng.uniform(-tilt_deg, tilt_deg))
    axis_azimuth = rng.uniform(0.0, 2.0 * math.pi)
    base = np.array([[-1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]])   # columns: camera axes in world
    cy, sy = math.cos(yaw), math.sin(yaw)
    yaw_cam = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    a = np.array([math.cos(axis_azimuth), math.sin(axis_azimuth), 0.0])
    skew = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    tilt_world = np.eye(3) + math.sin(tilt) * skew + (1 - math.cos(tilt)) * skew @ skew
    camera_to_world = tilt_world @ base @ yaw_cam
    R = camera_to_world.T
    centre = np.array([0.0, 0.0, -distance])
    t = -R @ centre
    return R, t, centre, {"yaw_deg": math.degrees(yaw), "tilt_deg": math.degrees(tilt),
                          "tilt_axis_azimuth_deg": math.degrees(axis_azimuth)}


def intrinsics(focal_px, size):
    width, height = size
    return np.array([[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def homography(K, R, t):
    """Sheet plane (x, y, 1) -> homogeneous pixel: H = K [r1 r2 t]."""
    return K @ np.column_stack([R[:, 0], R[:, 1], t])


def _bilinear(image, extent, x, y):
    """Sample a floor-layout map (row 0 at +y, col 0 at -x, pixel centres) at world (x, y)."""
    n_rows, n_cols = image.shape
    col = (x + extent / 2) / extent * n_cols - 0.5
    row = (extent / 2 - y) / extent * n_rows - 0.5
    c0 = np.clip(np.floor(col).astype(int), 0, n_cols - 2)
    r0 = np.clip(np.floor(row).astype(int), 0, n_rows - 2)
    fc = np.clip(col - c0, 0.0, 1.0)
    fr = np.clip(row - r0, 0.0, 1.0)
    top = image[r0, c0] * (1 - fc) + image[r0, c0 + 1] * fc
    bottom = image[r0 + 1, c0] * (1 - fc) + image[r0 + 1, c0 + 1] * fc
    return top * (1 - fr) + bottom * fr


def sheet_radiance_view(irradiance, extent, K, R, t, size, *, transmittance, room_irradiance,
                        marker_centers, marker_side, patterns, lamp_on=True):
    """Mean sheet radiance over each photo pixel (H, W), W/(m^2 sr), per W of flame flux."""
    width, height = size
    camera_to_world = R.T
    centre = -R.T @ t
    offsets = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES - 0.5
    total = np.zeros((height, width))
    v_pix, u_pix = np.mgrid[0:height, 0:width].astype(float)
    for dv in offsets:
        for du in offsets:
            dirs_cam = np.stack([(u_pix + du - K[0, 2]) / K[0, 0], (v_pix + dv - K[1, 2]) / K[1, 1],
                                 np.ones_like(u_pix)], axis=-1)
            dirs = dirs_cam @ camera_to_world.T
            lam = -centre[2] / dirs[..., 2]
            x = centre[0] + lam * dirs[..., 0]
            y = centre[1] + lam * dirs[..., 1]
            on_sheet = (lam > 0) & (np.abs(x) <= extent / 2) & (np.abs(y) <= extent / 2)
            e = np.full_like(x, room_irradiance)
            if lamp_on:
                e = e + _bilinear(irradiance, extent, x, y)
            opaque = np.zeros_like(on_sheet)
            for marker_id, (mx, my) in zip(patterns, marker_centers):
                pattern = patterns[marker_id]
                cells = pattern.shape[0]
                col = np.floor((mx + marker_side / 2 - x) / marker_side * cells).astype(int)
                row = np.floor((my + marker_side / 2 - y) / marker_side * cells).astype(int)
                inside = (col >= 0) & (col < cells) & (row >= 0) & (row < cells)
                opaque[inside] |= pattern[row[inside], col[inside]]
            total += np.where(on_sheet & ~opaque, transmittance * e / math.pi, 0.0)
    return total / SUBSAMPLES ** 2


def expose(radiance, exposure_s, gain, shot, read, rng):
    """Linear sensor value with shot + read noise, clipped to [0, 1]."""
    value = gain * radiance * exposure_s
    sigma = np.sqrt(shot * value + read ** 2)
    return np.clip(value + sigma * rng.standard_normal(value.shape), 0.0, 1.0)


def encode_jpeg(linear, quality=95):
    """8-bit sRGB grey JPEG bytes (no EXIF or other metadata: OpenCV writes a bare JFIF header)."""
    import cv2
    pixels = np.round(srgb.encode(linear) * 255.0).astype(np.uint8)
    ok, data = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise OSError("JPEG encoding failed")
    return data.tobytes()
