"""A real camera's flaws recovered from the photographs against known synthetic truths: EXIF exposure times,
the response and the frames' true times from a bracket, vignetting from an evenly lit frame, radial
distortion from marker corners and the sheet's edges; and the exposure-time rules of a capture folder."""
import dataclasses
import math

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.errors import InputError
from caustic_cones.fit import calibrate, exif, hdr, markers, photos
from caustic_cones.rig import photos as rig_photos

CAMERA = rig_photos.RealCamera()
TIMES = [0.015625, 0.125, 1.0, 8.0]


def true_log_inverse(camera, channel_rgb):
    """ln of the raw value per code of a channel (RGB index), 0 at code 128."""
    y = (np.arange(256) / 255.0) ** camera.tone_gamma
    s = camera.tone_shoulder
    raw = s * y / (1 + s - y) / camera.white_balance[channel_rgb]
    log = np.log(np.maximum(raw, 1e-300))
    return log - log[128]


def smooth_scene(size=256):
    """A smooth radiance over four decades (a bright blob on a gradient), raw value per second at gain 1."""
    v, u = np.mgrid[0:size, 0:size] / size
    return 10 ** (-3.5 + 3.0 * u + 1.5 * np.exp(-((u - 0.3) ** 2 + (v - 0.5) ** 2) / 0.02))


def test_exif_exposure_time_round_trip(tmp_path):
    codes = np.full((16, 16, 3), 128, np.uint8)
    for seconds, expected in ((0.015625, 1 / 64), (0.125, 1 / 8), (1.0, 1.0), (8.0, 8.0), (2.5, 2.5)):
        path = tmp_path / f"{seconds}.jpg"
        path.write_bytes(rig_photos.encode_jpeg_rgb(codes, seconds))
        assert exif.exposure_time(path) == pytest.approx(expected, rel=1e-12)
        assert cv2.imread(str(path)).shape == (16, 16, 3)       # still a JPEG every reader decodes
    bare = tmp_path / "bare.jpg"
    bare.write_bytes(cv2.imencode(".jpg", codes)[1].tobytes())
    assert exif.exposure_time(bare) is None
    damaged = bytearray(rig_photos.encode_jpeg_rgb(codes, 1.0))
    start = damaged.index(b"Exif\x00\x00") + 6
    damaged[start:start + 2] = b"XX"                             # no byte order
    (tmp_path / "damaged.jpg").write_bytes(bytes(damaged))
    with pytest.raises(InputError, match="damaged.jpg: damaged EXIF"):
        exif.exposure_time(tmp_path / "damaged.jpg")


def _bracket(camera, times, seed=4):
    rng = np.random.default_rng(seed)
    scene = smooth_scene()
    frames, true_times = [], []
    for t in times:
        codes, true_t = rig_photos.expose_real(scene / camera.gain, 0.0 * scene, t, camera, np.zeros_like(scene),
                                               0.0005, 0.002, rng)
        frames.append(cv2.imdecode(np.frombuffer(rig_photos.encode_jpeg_rgb(codes, t), np.uint8), cv2.IMREAD_COLOR))
        true_times.append(true_t)
    return scene, frames, true_times


def test_response_is_recovered_from_a_bracket():
    scene, frames, true_times = _bracket(CAMERA, TIMES)
    inverse, times = hdr.recover_response([frames], TIMES)
    for bgr, rgb in enumerate((2, 1, 0)):
        log = np.log(inverse[:, bgr])
        log -= log[128]
        # above code 60 within 15 % (measured: 13 % at worst; below, the read noise clipped at 0 biases the pairs);
        # sRGB's curve is 0.3 to 1.1 away from this camera's there
        assert_allclose(log[60:245], true_log_inverse(CAMERA, rgb)[60:245], atol=0.15)
    # the merge through that response is linear in the scene: the median ratio per half decade within 8 % (measured 3 %)
    radiance, _, saturated = hdr.merge_recovered(frames, times, inverse)
    ok = ~saturated[..., 1]
    ratio = radiance[..., 1][ok] / scene[ok]
    decade = np.floor(2 * np.log10(scene[ok]))
    medians = np.array([np.median(ratio[decade == d]) for d in np.unique(decade) if -5 <= d < 0])
    assert len(medians) >= 4
    assert_allclose(medians / np.median(medians), 1.0, atol=0.08)


def test_middle_frames_true_times_are_measured():
    # the ends exact, the middle frames 10 % long and 10 % short: the bracket says so within 5 % (measured 4 %)
    exact = dataclasses.replace(CAMERA, exposure_error=0.0)
    true = [TIMES[0], TIMES[1] * 1.1, TIMES[2] * 0.9, TIMES[3]]
    _, frames, _ = _bracket(exact, true)
    _, times = hdr.recover_response([frames], TIMES)
    assert_allclose(times, true, rtol=0.05)
    assert not np.allclose(TIMES, true, rtol=0.05)


def test_one_exposure_or_a_clipped_bracket_is_refused():
    frame = np.full((64, 64, 3), 255, np.uint8)
    with pytest.raises(InputError, match="one exposure"):
        hdr.recover_response([[frame]], [1.0], "photos")
    with pytest.raises(InputError, match="cannot be recovered.*clipped"):
        hdr.recover_response([[frame, frame]], [1.0, 8.0], "photos")


def test_vignetting_from_an_evenly_lit_frame():
    size = 384
    v, u = np.mgrid[0:size, 0:size].astype(float)
    r2 = ((u - (size - 1) / 2) ** 2 + (v - (size - 1) / 2) ** 2) / 230.0 ** 2
    truth = (1 + CAMERA.falloff * r2) / (1 + r2) ** 2
    rng = np.random.default_rng(1)
    grey = 40.0 * truth * (1 + 0.05 * rng.standard_normal(truth.shape))
    usable = np.ones_like(grey, dtype=bool)
    grey[100:140, 100:140] = 0.0                                 # a marker: black, left out
    usable[100:140, 100:140] = False
    fitted, _ = calibrate.fit_vignetting(grey, usable)
    inside = r2 < 0.9                                             # where the sheet is
    assert_allclose(fitted[inside], truth[inside] / truth[size // 2, size // 2], rtol=0.01)


def _world_to_pixels(h, k1, points, size):
    return markers.distort(markers._apply(h, points), k1, size)


def test_distortion_from_marker_corners_and_sheet_edges():
    from caustic_cones.core.apparatus import load_apparatus

    rig = load_apparatus().photo_rig
    size = (768, 768)
    K = rig_photos.intrinsics(460.0, size)
    R, t, _, _ = rig_photos.camera_pose(np.random.default_rng(3), 1.1, 15.0, 3.0)
    h = rig_photos.homography(K, R, t)
    h /= h[2, 2]
    k1 = -0.04
    rng = np.random.default_rng(0)
    half = rig["marker_side"] / 2
    offsets = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    detection = {i: _world_to_pixels(h, k1, np.array(c) + offsets, size) + 0.05 * rng.standard_normal((4, 2))
                 for i, c in zip(rig["marker_ids"], rig["marker_centers"])}
    s = np.linspace(-0.45, 0.45, 48)
    edges = []
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        world = np.zeros((48, 2))
        world[:, axis], world[:, 1 - axis] = sign * 0.6, s
        edges.append(_world_to_pixels(h, k1, world, size) + 0.1 * rng.standard_normal((48, 2)))
    args = ([detection], rig["marker_ids"], rig["marker_centers"], rig["marker_side"], size)
    fitted_h, fitted_k1, residual = markers.distorted_homography(*args, edges)
    assert fitted_k1 == pytest.approx(k1, abs=0.003)
    grid = np.array([[x, y] for x in np.linspace(-0.55, 0.55, 9) for y in np.linspace(-0.55, 0.55, 9)])
    error = np.linalg.norm(_world_to_pixels(fitted_h, fitted_k1, grid, size) - _world_to_pixels(h, k1, grid, size),
                           axis=1)
    assert error.max() < 0.3, error.max()
    assert residual < 0.2
    # the corners alone hardly see k1 (all at one radius): the edges are what fixes it
    _, corners_only_k1, _ = markers.distorted_homography(*args)
    assert abs(corners_only_k1 - k1) > abs(fitted_k1 - k1)


# ---------------------------------------------------------------- exposure times of a capture folder
def _bracket_folder(tmp_path, *, with_exif=True, names=None, listed=None):
    """A tiny capture folder of a camera without gain: lamp_on/off brackets of a smooth scene, a lux reading."""
    folder = tmp_path / "round-none-six_inch"
    (folder / "photos").mkdir(parents=True)
    scene = smooth_scene(64)
    for k, t in enumerate(TIMES):
        for frame, lamp in (("lamp_on", 1.0), ("lamp_off", 0.3)):
            codes = np.clip(np.round(255 * CAMERA.tone(np.clip(lamp * scene * t / 50, 0, 1))), 0, 255).astype(np.uint8)
            codes = np.repeat(codes[..., None], 3, axis=-1)
            name = (names or {}).get((frame, k), f"{frame}_{k}.jpg")
            data = (rig_photos.encode_jpeg_rgb(codes, t) if with_exif
                    else cv2.imencode(".jpg", codes)[1].tobytes())
            (folder / "photos" / name).write_bytes(data)
    (folder / "meta.toml").write_text('fixture = "round"\nfill = "none"\nheight = "six_inch"\n[lux_meter]\n'
                                      'point_m = [0.3, 0.0]\nlamp_on_lux = 2.0\nlamp_off_lux = 0.2\n'
                                      'flame_lumens = 10.0\n')
    if listed is not None:
        (folder / "photos" / "exposures.toml").write_text(listed)
    return folder


def test_times_come_from_exif(tmp_path):
    capture = photos.load_capture(str(_bracket_folder(tmp_path)))
    assert not capture.known_gain
    assert_allclose(capture.exposures, TIMES)
    assert capture.meta["lux_meter"]["point_m"] == [0.3, 0.0]


def test_times_come_from_the_list_without_exif(tmp_path):
    listed = "".join(f'"{frame}_{k}.jpg" = "1/{round(1 / t)}"\n' if t < 1 else f'"{frame}_{k}.jpg" = {t}\n'
                     for k, t in enumerate(TIMES) for frame in ("lamp_on", "lamp_off"))
    capture = photos.load_capture(str(_bracket_folder(tmp_path, with_exif=False, listed=listed)))
    assert_allclose(capture.exposures, TIMES)


def test_no_time_anywhere_is_refused(tmp_path):
    folder = _bracket_folder(tmp_path, with_exif=False)
    with pytest.raises(InputError, match=r"lamp_off_0.jpg: no exposure time|lamp_on_0.jpg: no exposure time"):
        photos.load_capture(str(folder))


def test_exif_contradicting_the_list_is_refused(tmp_path):
    listed = '"lamp_on_2.jpg" = 0.125\n'      # its EXIF says 1 s
    folder = _bracket_folder(tmp_path, listed=listed)
    with pytest.raises(InputError, match=r"lamp_on_2.jpg: EXIF ExposureTime 1 s contradicts.*0.125 s"):
        photos.load_capture(str(folder))


def test_a_lux_point_off_the_sheet_is_refused(tmp_path):
    reading = {"point_m": [0.8, 0.0], "lamp_on_lux": 2.0, "lamp_off_lux": 0.2, "flame_lumens": 10.0,
               "sensor_radius_m": 0.01}
    with pytest.raises(InputError, match=r"meta.toml: lux_meter.point_m = \[0.8, 0\] is outside the sheet"):
        calibrate.lux_scale(reading, np.ones((64, 64)), np.eye(3), 0.0, 1.2, [[-0.55, 0.55]], 0.08, "meta.toml")
    with pytest.raises(InputError, match="is on the marker"):
        calibrate.lux_scale(dict(reading, point_m=[-0.55, 0.56]), np.ones((64, 64)), np.eye(3), 0.0, 1.2,
                            [[-0.55, 0.55]], 0.08, "meta.toml")
