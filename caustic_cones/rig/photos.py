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
from dataclasses import dataclass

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


def marker_opacity(x, y, patterns, marker_centers, marker_side):
    """True where a marker's black cell covers the sheet point (x, y) (printed readable from below)."""
    opaque = np.zeros(np.shape(x), dtype=bool)
    for marker_id, (mx, my) in zip(patterns, marker_centers):
        pattern = patterns[marker_id]
        cells = pattern.shape[0]
        col = np.floor((mx + marker_side / 2 - x) / marker_side * cells).astype(int)
        row = np.floor((my + marker_side / 2 - y) / marker_side * cells).astype(int)
        inside = (col >= 0) & (col < cells) & (row >= 0) & (row < cells)
        opaque[inside] |= pattern[row[inside], col[inside]]
    return opaque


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
            opaque = marker_opacity(x, y, patterns, marker_centers, marker_side)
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


# ---------------------------------------------------------------- a real camera
@dataclass(frozen=True)
class RealCamera:
    """The flaws of a real camera, on for the ``rig --camera real`` captures (seeded; values typical of a
    consumer camera with a standard zoom at its wide end).

    Lens (OpenCV model, normalized coordinates x = X_c / Z_c, r^2 = x^2 + y^2):

        x_d = x (1 + k1 r^2 + k2 r^4)                       radial distortion
        V   = cos^4(atan r) (1 + falloff r^2)               natural cos^4 vignetting times the lens' own falloff

    Sensor, per channel c (linear raw value in [0, 1], exposure t_true = t (1 + delta), delta uniform in
    +-``exposure_error``, a different delta for every frame):

        raw_c  = clip(G V t_true (flame_c L_lamp + room_c L_room) + dark_i t_true + n, 0, 1)
        out_c  = clip(wb_c raw_c, 0, 1)
        code_c = round(255 tone(out_c)),  tone(v) = ((1 + s) v / (v + s))^(1 / gamma)

    with G the camera's gain (unknown to the fit: meta.toml gets none), ``flame_rgb`` / ``room_rgb`` the
    sources' colours as the raw channels see them, ``white_balance`` the per-channel gains (all >= 1, so a
    clipped channel shows as code 255), ``dark_i`` the dark current of the hot pixels (a fraction
    ``hot_fraction`` of the sensor, rates log-uniform in ``hot_rate_per_s``; zero elsewhere) and n the
    sensor noise of [photo_rig]. The JPEG is RGB, quality 95, 4:4:4, with an EXIF ExposureTime holding the
    *nominal* time t (what the camera believes)."""
    gain: float = 2.6
    k1: float = -0.06
    k2: float = 0.012
    falloff: float = -0.15
    natural_vignetting: bool = True      # the cos^4 factor (off only to study the fit without it)
    tone_shoulder: float = 1.5
    tone_gamma: float = 2.2
    exposure_error: float = 0.04
    flame_rgb: tuple = (1.0, 0.62, 0.30)
    room_rgb: tuple = (0.85, 1.0, 1.15)
    white_balance: tuple = (1.6, 1.0, 1.8)
    hot_fraction: float = 2e-4
    hot_rate_per_s: tuple = (0.02, 0.5)
    lux_meter_noise: float = 0.01        # relative, one sigma
    lux_meter_radius_m: float = 0.01     # the meter's sensor disc, averaged over
    flame_lumens: float = 10.0           # the flame's luminous flux (lm) a user states with the lux reading

    def tone(self, value):
        v = np.clip(np.asarray(value, dtype=np.float64), 0.0, 1.0)
        s = self.tone_shoulder
        return ((1 + s) * v / (v + s)) ** (1 / self.tone_gamma)

    def to_dict(self):
        return {key: (list(value) if isinstance(value, tuple) else value) for key, value in self.__dict__.items()}


def undistort_normalized(xd, yd, k1, k2, iterations=20):
    """Undistorted normalized coordinates of distorted ones (fixed-point inverse of the radial model)."""
    xu, yu = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = xu * xu + yu * yu
        scale = 1 + k1 * r2 + k2 * r2 * r2
        xu, yu = xd / scale, yd / scale
    return xu, yu


def lens_view(irradiance, extent, K, R, t, size, camera, *, transmittance, room_irradiance, marker_centers,
              marker_side, patterns):
    """(lamp, room) radiance (H, W) each pixel sees through the real lens, times its vignetting V.

    As :func:`sheet_radiance_view` but every pixel's ray is undistorted first (``camera.k1``, ``k2``) and
    the result is multiplied by V of that ray; ``lamp`` has no room light, ``room`` is the room light alone.
    """
    width, height = size
    camera_to_world = R.T
    centre = -R.T @ t
    offsets = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES - 0.5
    lamp = np.zeros((height, width))
    room = np.zeros((height, width))
    v_pix, u_pix = np.mgrid[0:height, 0:width].astype(float)
    for dv in offsets:
        for du in offsets:
            xu, yu = undistort_normalized((u_pix + du - K[0, 2]) / K[0, 0], (v_pix + dv - K[1, 2]) / K[1, 1],
                                          camera.k1, camera.k2)
            r2 = xu * xu + yu * yu
            vignetting = (1 + camera.falloff * r2) / ((1 + r2) ** 2 if camera.natural_vignetting else 1.0)
            # cos^4(atan r) = 1 / (1 + r^2)^2
            dirs = np.stack([xu, yu, np.ones_like(xu)], axis=-1) @ camera_to_world.T
            lam = -centre[2] / dirs[..., 2]
            x = centre[0] + lam * dirs[..., 0]
            y = centre[1] + lam * dirs[..., 1]
            on_sheet = (lam > 0) & (np.abs(x) <= extent / 2) & (np.abs(y) <= extent / 2)
            opaque = marker_opacity(x, y, patterns, marker_centers, marker_side)
            seen = np.where(on_sheet & ~opaque, transmittance * vignetting / math.pi, 0.0)
            lamp += seen * _bilinear(irradiance, extent, x, y)
            room += seen * room_irradiance
    return lamp / SUBSAMPLES ** 2, room / SUBSAMPLES ** 2


def hot_pixels(shape, camera, rng):
    """Dark current (H, W) in raw value per second: zero except on the hot pixels."""
    dark = np.zeros(shape)
    count = max(1, int(round(camera.hot_fraction * dark.size)))
    where = rng.choice(dark.size, size=count, replace=False)
    low, high = camera.hot_rate_per_s
    dark.flat[where] = np.exp(rng.uniform(math.log(low), math.log(high), size=count))
    return dark


def expose_real(lamp, room, exposure_s, camera, dark, shot, read, rng):
    """8-bit RGB codes (H, W, 3) of one real-camera frame and its true exposure time."""
    true_t = exposure_s * (1 + rng.uniform(-camera.exposure_error, camera.exposure_error))
    codes = []
    for c in range(3):
        value = camera.gain * true_t * (camera.flame_rgb[c] * lamp + camera.room_rgb[c] * room) + dark * true_t
        sigma = np.sqrt(shot * value + read ** 2)
        raw = np.clip(value + sigma * rng.standard_normal(value.shape), 0.0, 1.0)
        out = np.clip(camera.white_balance[c] * raw, 0.0, 1.0)
        codes.append(np.round(255.0 * camera.tone(out)))
    return np.stack(codes, axis=-1).astype(np.uint8), true_t


def _rational(seconds):
    """(numerator, denominator) of an exposure time as cameras write it: 1/N below a second, else N/1 or N/10."""
    if seconds < 1.0:
        return 1, int(round(1.0 / seconds))
    if abs(seconds - round(seconds)) < 1e-9:
        return int(round(seconds)), 1
    return int(round(seconds * 10)), 10


def exif_segment(exposure_s):
    """A JPEG APP1 Exif segment holding one tag, ExposureTime (0x829A, RATIONAL) in the Exif sub-IFD.

    Layout (TIFF, big-endian "MM"): header, IFD0 with the ExifIFD pointer (0x8769), the Exif IFD with
    ExposureTime, then its rational value."""
    import struct

    numerator, denominator = _rational(exposure_s)
    ifd0 = 8
    exif_ifd = ifd0 + 2 + 12 + 4
    value = exif_ifd + 2 + 12 + 4
    tiff = (b"MM" + struct.pack(">HI", 42, ifd0)
            + struct.pack(">H", 1) + struct.pack(">HHII", 0x8769, 4, 1, exif_ifd) + struct.pack(">I", 0)
            + struct.pack(">H", 1) + struct.pack(">HHII", 0x829A, 5, 1, value) + struct.pack(">I", 0)
            + struct.pack(">II", numerator, denominator))
    payload = b"Exif\x00\x00" + tiff
    return b"\xff\xe1" + struct.pack(">H", len(payload) + 2) + payload


def encode_jpeg_rgb(codes, exposure_s, quality=95):
    """RGB JPEG bytes (4:4:4) of uint8 codes (H, W, 3, RGB order) with an EXIF ExposureTime."""
    import cv2

    ok, data = cv2.imencode(".jpg", np.ascontiguousarray(codes[..., ::-1]),
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality),
                             cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444])
    if not ok:
        raise OSError("JPEG encoding failed")
    data = data.tobytes()
    return data[:2] + exif_segment(exposure_s) + data[2:]


def lux_reading(irradiance, extent, point, camera, room_irradiance, rng):
    """(lamp_on, lamp_off) lux at ``point`` (x, y) m: the flame's lumens times the floor irradiance per W
    averaged over the meter's sensor disc, plus the room light, each with the meter's noise, to 0.01 lux."""
    rho = camera.lux_meter_radius_m * np.sqrt((np.arange(64) + 0.5) / 64)
    phi = np.arange(64) * 2.399963229728653       # golden-angle spiral: even samples of the disc
    x, y = point[0] + rho * np.cos(phi), point[1] + rho * np.sin(phi)
    lamp = float(np.mean(_bilinear(irradiance, extent, x, y)))
    readings = []
    for e in (lamp + room_irradiance, room_irradiance):
        readings.append(round(camera.flame_lumens * e * (1 + camera.lux_meter_noise * rng.standard_normal()), 2))
    return readings
