"""The capture dataset: markers and pose, HDR merge against the truth, noise, files, CLI.

The committed captures (captures/<config>/) are read where useful; the CLI tests run
the quick rig into a temporary folder.
"""
import glob
import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import DEFAULT_PATH, load_apparatus
from caustic_cones.core.exr import read_exr

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(DEFAULT_PATH))
CAPTURES = os.path.join(ROOT, "captures")
CONFIGS = sorted(d for d in glob.glob(os.path.join(CAPTURES, "*-*-*")) if os.path.isfile(os.path.join(d, "truth.toml")))
cv2 = pytest.importorskip("cv2")


def _toml(path):
    with open(path, "rb") as handle:
        return tomllib.load(handle)


def _detect(image):
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                       cv2.aruco.DetectorParameters())
    params = detector.getDetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector.setDetectorParameters(params)
    corners, ids, _ = detector.detectMarkers(image)
    return {} if ids is None else {int(i): c[0] for i, c in zip(ids.ravel(), corners)}


def _project(H, xy):
    p = np.c_[np.asarray(xy, float), np.ones(len(xy))] @ H.T
    return p[:, :2] / p[:, 2:]


def _marker_world_corners(cx, cy, side):
    # read from below: OpenCV corner order in world coordinates (x to the left in the photo)
    h = side / 2
    return [[cx + h, cy + h], [cx - h, cy + h], [cx - h, cy - h], [cx + h, cy - h]]


needs_captures = pytest.mark.skipif(not CONFIGS, reason="no committed captures")


def test_all_configurations_are_committed():
    from caustic_cones.rig.captures import all_config_ids, is_complete
    missing = [c for c in all_config_ids() if not is_complete(os.path.join(CAPTURES, c))]
    assert not missing, f"captures missing: {missing}"


@needs_captures
@pytest.mark.parametrize("folder", CONFIGS, ids=os.path.basename)
def test_markers_detected_and_homography_matches_true_pose(folder):
    app = load_apparatus()
    rig = app.photo_rig
    truth = _toml(os.path.join(folder, "truth.toml"))
    H_true = np.array(truth["camera"]["homography_sheet_to_pixel"])
    K, R, t = (np.array(truth["camera"][k]) for k in ("K", "R_world_to_camera", "t_world_to_camera"))
    assert_allclose(H_true / H_true[2, 2], (K @ np.c_[R[:, 0], R[:, 1], t]) / (K @ t)[2], atol=1e-9)
    # a marker must be found wherever the sheet around it is well exposed: linear value of the
    # surrounding sheet (room light + lamp from floor.exr) between 0.05 and 0.9 (the 8 s frames
    # always qualify through the room light); it may be found elsewhere too
    floor = read_exr(os.path.join(folder, "floor.exr"))
    n = floor.shape[0]
    frames = [("lamp_off_8s", 8.0, False)] + [
        (f"lamp_on_{e:.6f}".rstrip("0").rstrip(".") + "s", e, True) for e in rig["exposures_s"]]
    checked = 0
    for frame, exposure, lamp in frames:
        image = cv2.imread(os.path.join(folder, "photos", f"{frame}.jpg"), cv2.IMREAD_GRAYSCALE)
        found = _detect(image)
        expected = []
        for marker_id, (cx, cy) in zip(rig["marker_ids"], rig["marker_centers"]):
            # the quiet zone just inside the sheet edge, toward the axis from the marker
            col = int((cx * 0.86 + 0.6) / 1.2 * n)
            row = int((0.6 - cy * 0.86) / 1.2 * n)
            e = rig["room_irradiance"] + (floor[row, col] if lamp else 0.0)
            value = rig["gain"] * rig["sheet_transmittance"] * e / math.pi * exposure
            if 0.05 < value < 0.9:
                expected.append(marker_id)
        assert set(expected) <= set(found), (frame, expected, sorted(found))
        if len(found) < 4:
            continue
        checked += 1
        world, pixels = [], []
        for marker_id, (cx, cy) in zip(rig["marker_ids"], rig["marker_centers"]):
            corners = _marker_world_corners(cx, cy, rig["marker_side"])
            world += corners
            pixels += found[marker_id].tolist()
            # every corner within 3 px of where the true pose puts it (dim frames are noisy)
            assert np.abs(found[marker_id] - _project(H_true, corners)).max() < 3.0, (frame, marker_id)
        H_fit, _ = cv2.findHomography(np.array(world), np.array(pixels), 0)
        # the fitted homography maps the whole sheet onto the true one: sub-pixel in the well-exposed
        # 8 s frames, within 1.5 px RMS in any other frame where all four were found
        grid = np.stack(np.meshgrid(np.linspace(-0.6, 0.6, 13), np.linspace(-0.6, 0.6, 13)), -1).reshape(-1, 2)
        error = np.linalg.norm(_project(H_fit, grid) - _project(H_true, grid), axis=1)
        if exposure == 8.0:
            assert np.sqrt(np.mean(error ** 2)) < 0.5 and error.max() < 1.0, frame
        else:
            assert np.sqrt(np.mean(error ** 2)) < 1.5, frame
    assert checked >= 2


def bracket_to_truth_ratio(folder):
    """E from the photos / E from floor.exr, on well-exposed sheet pixels >= 5 % of the peak.

    Merge: exact inverse sRGB of each 8-bit code, L_i = v_i / (gain t_i) for codes in
    (10, 245), weighted by t_i; lamp = merged(lamp_on) - merged(lamp_off);
    E = pi L / T. floor.exr is warped into the photo through the true homography.
    """
    rig = load_apparatus().photo_rig
    meta = _toml(os.path.join(folder, "meta.toml"))
    truth = _toml(os.path.join(folder, "truth.toml"))
    floor = read_exr(os.path.join(folder, "floor.exr"))
    H = np.array(truth["camera"]["homography_sheet_to_pixel"])

    def merged(frame):
        total, weight = 0.0, 0.0
        for exposure in meta["exposures_s"]:
            label = f"{exposure:.6f}".rstrip("0").rstrip(".") + "s"
            code = cv2.imread(os.path.join(folder, "photos", f"{frame}_{label}.jpg"), cv2.IMREAD_GRAYSCALE) / 255.0
            linear = np.where(code <= 0.04045, code / 12.92, ((code + 0.055) / 1.055) ** 2.4)
            ok = (code > 10 / 255) & (code < 245 / 255)
            w = ok * exposure          # longer exposures: better signal to noise
            total = total + w * linear / (meta["gain"] * exposure)
            weight = weight + w
        return total / np.maximum(weight, 1e-12), weight > 0

    on, on_ok = merged("lamp_on")
    off, off_ok = merged("lamp_off")
    irradiance_photo = math.pi * (on - off) / meta["sheet_transmittance"]
    # floor pixel (col, row) -> world (x, y) -> photo pixel
    n, extent = floor.shape[0], 1.2
    A = np.array([[extent / n, 0, -extent / 2 + extent / (2 * n)], [0, -extent / n, extent / 2 - extent / (2 * n)], [0, 0, 1]])
    size = tuple(rig["image_size"])
    floor_in_photo = cv2.warpPerspective(floor, H @ A, size, flags=cv2.INTER_LINEAR, borderValue=0)
    u, v = np.meshgrid(np.arange(size[0]), np.arange(size[1]))
    world = _project(np.linalg.inv(H), np.c_[u.ravel(), v.ravel()]).reshape(size[1], size[0], 2)
    near_marker = np.zeros(u.shape, bool)
    for cx, cy in rig["marker_centers"]:
        near_marker |= (np.abs(world[..., 0] - cx) < 0.06) & (np.abs(world[..., 1] - cy) < 0.06)
    mask = (on_ok & off_ok & ~near_marker & (np.abs(world) < 0.58).all(-1)
            & (floor_in_photo > 0.05 * floor.max()))
    return irradiance_photo[mask] / floor_in_photo[mask]


@needs_captures
@pytest.mark.parametrize("folder", CONFIGS[:: max(1, len(CONFIGS) // 6)], ids=os.path.basename)
def test_bracket_merge_is_proportional_to_floor_truth(folder):
    ratio = bracket_to_truth_ratio(folder)
    assert ratio.size > 1000
    assert_allclose(np.median(ratio), 1.0, atol=0.03)
    assert np.percentile(np.abs(ratio - 1), 75) < 0.1


@needs_captures
def test_noise_target_reached_and_noise_map_consistent():
    for folder in CONFIGS:
        truth = _toml(os.path.join(folder, "truth.toml"))
        if truth.get("quick"):
            continue
        floor = read_exr(os.path.join(folder, "floor.exr"))
        noise = read_exr(os.path.join(folder, "floor_noise.exr"))
        assert floor.shape == (256, 256) and noise.shape == (256, 256)
        assert np.isfinite(floor).all() and (floor >= 0).all()
        mask = floor >= 0.05 * floor.max()
        relative = float(np.sqrt(np.mean((noise[mask] / floor[mask]) ** 2)))
        assert relative <= 0.03, folder
        assert_allclose(relative, truth["render"]["noise_reached"], rtol=0.02, atol=1e-4)
        # the symmetry check: the raw 2-D map agrees with its azimuthal mean within its own noise
        # (measured 0.94-1.29; the sharpest ground caustics keep a little sub-pixel structure)
        assert 0.7 < truth["render"]["symmetry_chi2"] < 1.5, folder
        flux = floor.sum() * (1.2 / 256) ** 2
        assert_allclose(flux, truth["floor"]["flux_on_map_w"], rtol=2e-3)
        assert 0 < flux < 0.5


@needs_captures
def test_photos_and_meta_reveal_no_pose():
    for folder in CONFIGS:
        meta = _toml(os.path.join(folder, "meta.toml"))
        assert meta["provenance"] == "simulated"
        flat = repr(meta).lower()
        for secret in ("yaw", "tilt", "rotation", "translation", "homography", "seed", "pose", "camera_center"):
            assert secret not in flat, (folder, secret)
        for path in glob.glob(os.path.join(folder, "photos", "*.jpg")):
            with open(path, "rb") as handle:
                data = handle.read()
            assert data[:2] == b"\xff\xd8"
            # walk the JPEG segments up to the scan: only JFIF APP0, tables, frame and scan headers
            i, markers = 2, []
            while i < len(data) and data[i] == 0xFF:
                marker = data[i + 1]
                markers.append(marker)
                if marker == 0xDA:
                    break
                i += 2 + int.from_bytes(data[i + 2:i + 4], "big")
            assert not {m for m in markers if 0xE1 <= m <= 0xEF or m == 0xFE}, (path, [hex(m) for m in markers])


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "caustic_cones", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


@pytest.mark.parametrize("edit, key", [
    (('outer_sphere_radius = 0.080', 'outer_sphere_radius = -0.080'), "fixtures.round.outer_sphere_radius must be a finite number in (0, 1000]"),
    (('levels = { none = 0.0, medium = 0.5, high = 0.9 }', 'levels = { none = 0.0, medium = 0.5, high = 1.9 }'),
     "liquid.levels.high"),
    (('wall = 0.003', ''), "missing key fixtures.cone.wall"),
    (('glass_ior = 1.52', 'glass_ior = "glass"'), "materials.glass_ior must be a number"),
])
def test_bad_apparatus_file_exits_2_with_one_line_naming_the_key(tmp_path, edit, key):
    with open(DEFAULT_PATH, encoding="utf-8") as handle:
        text = handle.read()
    assert edit[0] in text
    bad = tmp_path / "apparatus.toml"
    bad.write_text(text.replace(edit[0], edit[1], 1), encoding="utf-8")
    result = _cli("rig", "--quick", "--apparatus", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and key in lines[0], result.stderr
    assert not (tmp_path / "out").exists() or not os.listdir(tmp_path / "out")


def test_bad_config_id_exits_2(tmp_path):
    result = _cli("rig", "--config", "round-full-ground", "--out", str(tmp_path))
    assert result.returncode == 2 and "round-full-ground" in result.stderr


def test_quick_rig_run_writes_a_complete_folder_and_resumes(tmp_path):
    pytest.importorskip("mitsuba")
    out = tmp_path / "caps"
    result = _cli("rig", "--quick", "--out", str(out))
    assert result.returncode == 0, result.stderr
    folder = out / "round-high-fifteen_inch"
    from caustic_cones.rig.captures import is_complete
    assert is_complete(str(folder))
    assert not [p for p in os.listdir(out) if p.startswith(".tmp-")]
    floor = read_exr(str(folder / "floor.exr"))
    assert floor.shape == (64, 64) and floor.max() > 0
    truth = _toml(folder / "truth.toml")
    assert truth["quick"] is True and 5 <= truth["flame_video"]["dominant_frequency_hz"] <= 15
    assert len(list((folder / "photos").glob("lamp_on_*.jpg"))) == 4
    photo = cv2.imread(str(folder / "photos" / "lamp_on_8s.jpg"), cv2.IMREAD_UNCHANGED)
    assert photo.shape == (768, 768)
    # a finished configuration is skipped
    stamp = os.path.getmtime(folder / "floor.exr")
    again = _cli("rig", "--config", "round-high-fifteen_inch", "--out", str(out))
    assert again.returncode == 0 and "skipping 1" in again.stderr
    assert os.path.getmtime(folder / "floor.exr") == stamp


def test_interrupted_render_leaves_no_partial_folder(tmp_path, monkeypatch):
    pytest.importorskip("mitsuba")
    from caustic_cones.rig import captures

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(captures, "make_photos", boom)
    # a stale staging folder of an earlier killed run is neither used nor deleted (no run deletes what it did not make)
    stale = tmp_path / ".tmp-flat-none-ground"
    stale.mkdir()
    (stale / "floor.exr").write_bytes(b"partial")
    with pytest.raises(KeyboardInterrupt):
        captures.render_config(load_apparatus(), "flat-none-ground", str(tmp_path), 1, quick=True)
    assert os.listdir(tmp_path) == [".tmp-flat-none-ground"] and os.listdir(stale) == ["floor.exr"]


def test_light_tracing_is_deterministic_for_a_seed():
    pytest.importorskip("mitsuba")
    from caustic_cones.rig.captures import render_truth
    configuration = load_apparatus().configuration("cone", "medium", "six_inch")
    first = render_truth(configuration, 1.2, 32, 5, target_noise=0.5, budget_s=1, pass_spp=8)
    second = render_truth(configuration, 1.2, 32, 5, target_noise=0.5, budget_s=1, pass_spp=8)
    other = render_truth(configuration, 1.2, 32, 6, target_noise=0.5, budget_s=1, pass_spp=8)
    # identical up to the order of Mitsuba's multi-threaded float accumulation
    assert_allclose(first["mean"], second["mean"], rtol=1e-5, atol=1e-9)
    assert np.abs(first["mean"] - other["mean"]).max() > 1e-3 * first["mean"].max()


def test_photo_warp_equals_a_direct_render_through_the_photo_camera():
    """The photos are a projective warp of the sheet radiance (Lambertian sheet); check that warp,
    and the camera conventions (K, R, t, OpenCV axes, the mirror view from below), against
    Mitsuba rendering the same camera directly, with an off-axis bare flame (not symmetric)."""
    pytest.importorskip("mitsuba")
    from caustic_cones.rig import photos, tracer
    m = tracer._mi()
    size, focal, extent = 64, 460.0 * 64 / 768, 1.2
    R, t, centre, _ = photos.camera_pose(np.random.default_rng(3), 1.1, 15.0, 3.0)
    K = photos.intrinsics(focal, (size, size))
    # Mitsuba's camera frame is +x = image left, +y = image up, +z forward; OpenCV's is x right, y down
    to_world = np.eye(4)
    to_world[:3, :3] = R.T @ np.diag([-1.0, -1.0, 1.0])
    to_world[:3, 3] = centre
    source, radius = (0.25, 0.1, 0.3), 0.005
    scene = m.load_dict({
        "type": "scene", "integrator": {"type": "ptracer", "max_depth": 4, "hide_emitters": True},
        "sensor": {"type": "perspective", "fov_axis": "x", "fov": 2 * math.degrees(math.atan(size / 2 / focal)),
                   "to_world": m.ScalarTransform4f(to_world.tolist()),
                   "sampler": {"type": "independent", "sample_count": 64},
                   "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}}},
        "sheet": tracer.sheet_dict(m, extent),
        "flame": tracer.flame_dict(m, source, radius, 1 / (4 * math.pi ** 2 * radius ** 2))})
    a = np.asarray(m.render(scene, seed=1))[:, :, 0]
    b = np.asarray(m.render(scene, seed=2))[:, :, 0]
    # analytic floor irradiance on a fine floor-layout grid, warped through the same camera
    fine = 512
    s = (np.arange(fine) + 0.5) / fine * extent - extent / 2
    x, y = np.meshgrid(s, s[::-1])
    h = source[2]
    floor = h / (4 * math.pi * ((x - source[0]) ** 2 + (y - source[1]) ** 2 + h * h) ** 1.5)
    warp = photos.sheet_radiance_view(floor, extent, K, R, t, (size, size), transmittance=1.0, room_irradiance=0.0,
                                      marker_centers=[], marker_side=0.08, patterns={})
    block = lambda img: img.reshape(16, 4, 16, 4).mean(axis=(1, 3))
    inside = block(warp) > 0.2 * warp.max()
    ratio = block(0.5 * (a + b))[inside] / block(warp)[inside]
    sigma = (np.abs(block(a) - block(b)) / 2)[inside] / block(warp)[inside]
    assert_allclose(ratio, 1.0, atol=5 * np.sqrt(np.mean(sigma ** 2)) + 0.01)
    # the bright spot sits at the same photo pixel (a mirrored or rotated convention would move it)
    v, u = np.mgrid[0:size, 0:size]
    rendered = 0.5 * (a + b) * (warp > 0.5 * warp.max())
    target = warp * (warp > 0.5 * warp.max())
    assert_allclose([(rendered * u).sum() / rendered.sum(), (rendered * v).sum() / rendered.sum()],
                    [(target * u).sum() / target.sum(), (target * v).sum() / target.sum()], atol=0.3)


@pytest.mark.parametrize("name", ["meta.toml", "truth.toml"])
def test_toml_writer_keeps_what_the_committed_captures_say(name):
    """The rig's TOML (tomli_w) reads back to exactly what the committed files, written before, hold."""
    from caustic_cones.rig.captures import toml_dumps
    for folder in CONFIGS:
        data = _toml(os.path.join(folder, name))
        assert tomllib.loads(toml_dumps(data)) == data


def test_toml_writer_takes_numpy_and_refuses_non_finite():
    from caustic_cones.rig.captures import toml_dumps
    data = {"n": np.int64(3), "x": np.float32(0.5), "flag": np.bool_(True), "a": np.arange(3), "t": {"m": np.eye(2)}}
    assert tomllib.loads(toml_dumps(data)) == {"n": 3, "x": 0.5, "flag": True, "a": [0, 1, 2],
                                               "t": {"m": [[1.0, 0.0], [0.0, 1.0]]}}
    with pytest.raises(ValueError, match="non-finite"):
        toml_dumps({"x": float("nan")})


def test_progress_bar_writes_one_line_to_stderr(capsys):
    from caustic_cones.rig.captures import Progress
    bar = Progress(2)
    bar.show(0.5, "1/2 round-high-ground trace")
    bar.show(2, "2/2 round-high-ground done")
    bar.finish()
    err = capsys.readouterr().err
    assert "2/2 round-high-ground done" in err and "2.0/2" in err
