"""`python -m caustic_cones rig`: simulate the capture experiment, one folder per configuration.

For each configuration ``<fixture>-<fill>-<height>`` (TOML key names) the folder
``captures/<id>/`` gets:

- ``floor.exr``  ground-truth floor irradiance E (W/m^2 per W of flame flux, floor-map
  layout, half float), the mean of two independent light-traced halves A and B
  rendered at four times the resolution, averaged over azimuth (the level-floor
  apparatus is rotationally symmetric; see :func:`render_truth` for the check that the
  raw 2-D map agrees) and over 4 x 4 sub-pixels;
- ``floor_noise.exr``  per-pixel standard error of that mean, |A - B| / 2;
- ``photos/lamp_on_<t>s.jpg``, ``photos/lamp_off_<t>s.jpg``  for every bracketed
  exposure t (see :mod:`caustic_cones.rig.photos` for the camera and sheet model;
  the photos warp the high-resolution truth through the true camera);
- ``meta.toml``  what the photographer wrote down; ``truth.toml``  the true pose,
  seeds, sample counts, render time, noise reached, floor flux and the flame video's
  truth (``[flame_video]``);
- ``flame.mp4``  the side-view flame video (:func:`caustic_cones.rig.flame_video.write_flame_video`).

Sampling is progressive: passes of ``PASS_SPP`` samples alternate between halves
A and B (seeds derived from ``--seed`` and the configuration's index) until the
relative RMS noise of the mean on pixels >= 5 % of the peak is <= ``--target-noise``
or the per-configuration time budget is spent. Everything is written into a private
staging folder beside ``<out>/<id>/`` and renamed into place at the end with its manifest
(size and SHA-256 of every file, :mod:`caustic_cones.core.atomic`), so an interrupted run
leaves no partial folder; the next run skips a folder only if its manifest checks, and redoes
any other (a file replaced, truncated or deleted) saying why. Two runs into one ``--out``
cannot interleave: the second refuses a configuration the first is writing.
"""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
import tomli_w
from tqdm import tqdm

from ..core import checks
from ..core.apparatus import FILL_NAMES, FIXTURE_NAMES, HEIGHT_NAMES, load_apparatus
from ..core.errors import InputError
from ..core.atomic import check_outputs, redo_reason, replacing_folder

PASS_SPP = 2          # samples per pixel of one pass at the render resolution
RENDER_FACTOR = 4     # render at 4x the map resolution: radial bins finer than a map pixel
CAMERAS = ("nominal", "real")
LUX_RADII_M = (0.1, 0.2, 0.3)  # where the simulated photographer may hold the lux meter (on +x)
# Mitsuba's sampler seed is 32-bit unsigned and a pass's seed is (base * 100 + index) * 1000 + pass
# (index < 100, pass < 1000): base seeds past this would wrap around (or raise inside Mitsuba)
MAX_SEED = (checks.MAX_SEED // 1000 - 99) // 100
REQUIRED = ("floor.exr", "floor_noise.exr", "meta.toml", "truth.toml", "flame.mp4")


def all_config_ids(fixtures=FIXTURE_NAMES):
    """The study's 27 ids (or every fill and height of ``fixtures``), in the order that seeds them."""
    return [f"{f}-{w}-{h}" for f in fixtures for w in FILL_NAMES for h in HEIGHT_NAMES]


def parse_config_id(config_id, fixtures=FIXTURE_NAMES):
    """(fixture, fill, height) of ``<fixture>-<fill>-<height>``; ``fixtures``: the names an apparatus file
    defines (default the study's three)."""
    parts = config_id.rsplit("-", 2)
    if len(parts) != 3 or parts[0] not in fixtures or parts[1] not in FILL_NAMES or parts[2] not in HEIGHT_NAMES:
        raise InputError(f"bad --config {config_id!r}: expected <fixture>-<fill>-<height> with fixture in "
                         f"{'/'.join(fixtures)}, fill in {'/'.join(FILL_NAMES)}, height in {'/'.join(HEIGHT_NAMES)}")
    return parts


def config_index(config_id, fixtures):
    """The seed index of a configuration: its place among the study's 27, then the file's other vessels'."""
    study = all_config_ids()
    if config_id in study:
        return study.index(config_id)
    others = [f for f in fixtures if f not in FIXTURE_NAMES]
    return len(study) + all_config_ids(others).index(config_id)


def add_arguments(parser):
    parser.add_argument("--config", action="append", metavar="ID",
                        help="configuration id <fixture>-<fill>-<height>, fixture any the apparatus file defines "
                        "(repeatable; default: the 27 of the study)")
    parser.add_argument("--quick", action="store_true",
                        help="one configuration at low resolution (CI smoke run); writes to a temporary folder "
                             "unless --out is given")
    parser.add_argument("--seed", type=int, default=2009, help=f"base seed, 0..{MAX_SEED} (default 2009)")
    parser.add_argument("--out", default=None, help="output folder (default: captures/ next to apparatus.toml)")
    parser.add_argument("--apparatus", default=None, help="apparatus TOML (default captures/apparatus.toml)")
    parser.add_argument("--target-noise", type=float, default=0.02,
                        help="stop sampling at this relative RMS noise (pixels >= 5%% of peak; default 0.02)")
    parser.add_argument("--summary", action="store_true",
                        help="print a table (time, noise, flux) of the finished configurations and exit")
    parser.add_argument("--budget", type=float, default=120.0,
                        help="max light-tracing seconds per configuration (default 120)")
    parser.add_argument("--camera", choices=CAMERAS, default="nominal",
                        help="nominal: the ideal camera of [photo_rig] (known gain, sRGB, grey); real: a real "
                             "camera's flaws (rig.photos.RealCamera: tone curve, vignetting, distortion, exposure "
                             "errors, colour, hot pixels, no known gain; a lux-meter reading for the scale)")
    parser.add_argument("--retake", metavar="FOLDER", default=None,
                        help="no light tracing: photograph again the floor.exr of each configuration's finished "
                             "capture in FOLDER through --camera, writing the capture into --out")


# ---------------------------------------------------------------- TOML writing
def _plain(value):
    """``value`` with numpy numbers and arrays as Python ones (what tomli_w writes); no NaN or infinity."""
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            raise ValueError(f"cannot write non-finite number {value} to TOML")
        return float(value)
    return value


def toml_dumps(data):
    """TOML text of nested dicts of numbers, strings, booleans, lists and numpy values (tomli_w)."""
    return tomli_w.dumps(_plain(data))


def _write_text(path, text):
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(text)


# ---------------------------------------------------------------- progress
class Progress:
    """One-line progress bar on stderr (tqdm: elapsed time, time left) in units of configurations."""

    def __init__(self, total_units):
        self.bar = tqdm(total=total_units, file=sys.stderr, unit="config", dynamic_ncols=True,
                        bar_format="{l_bar}{bar:30}| {n:.1f}/{total} [{elapsed}<{remaining}]")

    def show(self, done, label):
        self.bar.n = done
        self.bar.set_description_str(f"{label:<60.60}", refresh=False)
        self.bar.refresh()

    def finish(self):
        self.bar.close()


# ---------------------------------------------------------------- one configuration
def _downsample(image, factor):
    n = image.shape[0] // factor
    return image.reshape(n, factor, n, factor).mean(axis=(1, 3))


def render_truth(configuration, extent, resolution, config_seed, *, target_noise, budget_s, progress=None,
                 min_pairs=1, pass_spp=PASS_SPP):
    """Progressive two-halves light tracing at 4x ``resolution``, azimuthally averaged.

    The level-floor apparatus is rotationally symmetric about z (its only asymmetry is
    the 512-fold tessellation of the meshes), so the expected map is a function of r
    alone. Each half is averaged over azimuth (one-pixel radial bins of the 4x map,
    :func:`caustic_cones.rig.tracer.symmetrize`) before the noise is measured; the raw
    2-D halves are kept for the record (``raw_noise``) and for the symmetry check
    ``symmetry_chi2`` = mean((raw - sym)^2) / mean(((A_raw - B_raw)/2)^2) on pixels
    >= 5 % of the peak, which is ~1 when the raw map agrees with its azimuthal mean
    within its noise. Rendering at 4x matters where the caustic is sharp (fixtures on the
    ground): with 2x the one-pixel radial bins smear sub-pixel structure and the check
    fails (chi2 = 2.7 for round-none-ground; 0.91 at 4x).

    Returns dict with mean (resolution^2), noise, hires mean (2x, for the photos), passes,
    spp, noise reached, seconds.
    """
    from . import tracer
    start = time.perf_counter()
    hires = RENDER_FACTOR * resolution
    scene = tracer.build_scene(configuration, extent, hires, pass_spp, config_seed)
    sums = [np.zeros((hires, hires)), np.zeros((hires, hires))]
    counts = [0, 0]
    pass_index = 0
    while True:
        half = pass_index % 2
        sums[half] += tracer.render_irradiance(scene, config_seed * 1000 + pass_index)
        counts[half] += 1
        pass_index += 1
        elapsed = time.perf_counter() - start
        if half == 1:
            a = tracer.symmetrize(sums[0] / counts[0], extent, resolution, subsamples=RENDER_FACTOR)
            b = tracer.symmetrize(sums[1] / counts[1], extent, resolution, subsamples=RENDER_FACTOR)
            reached = tracer.relative_noise(a, b)
            if progress is not None:
                progress(min(1.0, max(elapsed / budget_s, (target_noise / reached) ** 2)),
                         f"pass {pass_index} noise {100 * reached:.2f}%")
            if counts[1] >= min_pairs and (reached <= target_noise or elapsed >= budget_s):
                break
    a_hi, b_hi = sums[0] / counts[0], sums[1] / counts[1]
    raw_a, raw_b = _downsample(a_hi, RENDER_FACTOR), _downsample(b_hi, RENDER_FACTOR)
    raw_mean = 0.5 * (raw_a + raw_b)
    mean = 0.5 * (a + b)
    mask = mean >= 0.05 * mean.max()
    chi2 = float(np.mean((raw_mean - mean)[mask] ** 2) / np.mean(((raw_a - raw_b)[mask] / 2) ** 2))
    hires_mean = tracer.symmetrize(0.5 * (a_hi + b_hi), extent, 2 * resolution, subsamples=RENDER_FACTOR // 2)
    return {"mean": mean, "noise": 0.5 * np.abs(a - b), "hires": hires_mean,
            "passes": pass_index, "spp_per_half": counts[0] * pass_spp,
            "paths_per_half": counts[0] * pass_spp * hires * hires, "noise_reached": reached,
            "raw_noise": tracer.relative_noise(raw_a, raw_b), "symmetry_chi2": chi2,
            "raw_flux": float(raw_mean.sum() * (extent / resolution) ** 2),
            "seconds": time.perf_counter() - start}


def _exposure_label(seconds):
    return f"{seconds:.6f}".rstrip("0").rstrip(".") + "s"


def make_photos(folder, hires, extent, rig, rng_pose, rng_noise):
    """Write lamp_on/lamp_off photos for every exposure; return the true camera (dict)."""
    from . import photos
    size = tuple(rig["image_size"])
    K = photos.intrinsics(rig["focal_px"], size)
    R, t, centre, jitter = photos.camera_pose(rng_pose, rig["camera_distance"], rig["yaw_deg"], rig["tilt_deg"])
    patterns = photos.marker_patterns(rig["marker_dictionary"], rig["marker_ids"])
    common = dict(transmittance=rig["sheet_transmittance"], room_irradiance=rig["room_irradiance"],
                  marker_centers=rig["marker_centers"], marker_side=rig["marker_side"], patterns=patterns)
    radiance = {frame: photos.sheet_radiance_view(hires, extent, K, R, t, size, lamp_on=(frame == "lamp_on"), **common)
                for frame in ("lamp_on", "lamp_off")}
    os.makedirs(os.path.join(folder, "photos"), exist_ok=True)
    names = []
    for exposure in rig["exposures_s"]:
        for frame in ("lamp_on", "lamp_off"):
            value = photos.expose(radiance[frame], exposure, rig["gain"], rig["shot"], rig["read"], rng_noise)
            name = f"photos/{frame}_{_exposure_label(exposure)}.jpg"
            with open(os.path.join(folder, name), "wb") as handle:
                handle.write(photos.encode_jpeg(value))
            names.append(name)
    H = photos.homography(K, R, t)
    return {"K": K.tolist(), "R_world_to_camera": R.tolist(), "t_world_to_camera": t.tolist(),
            "camera_center_world": centre.tolist(), "homography_sheet_to_pixel": (H / H[2, 2]).tolist(),
            **jitter}, names


def lux_point(truth, extent):
    """The simulated photographer's lux-meter point: of ``LUX_RADII_M`` on the +x axis, where the floor varies
    least within 2 cm (as a user holds the meter where the light is even, away from a caustic's edge)."""
    from .photos import _bilinear
    best = None
    for r in LUX_RADII_M:
        x = r + np.linspace(-0.02, 0.02, 9)
        values = _bilinear(truth, extent, x, np.zeros_like(x))
        variation = float(np.ptp(values) / max(np.mean(values), 1e-12))
        if best is None or variation < best[0]:
            best = (variation, [r, 0.0])
    return best[1]


def make_real_photos(folder, truth, extent, rig, rng_pose, rng_noise, camera):
    """Write lamp_on/lamp_off photos through a :class:`~.photos.RealCamera`; return (true camera, names, lux)."""
    from . import photos
    size = tuple(rig["image_size"])
    K = photos.intrinsics(rig["focal_px"], size)
    R, t, centre, jitter = photos.camera_pose(rng_pose, rig["camera_distance"], rig["yaw_deg"], rig["tilt_deg"])
    patterns = photos.marker_patterns(rig["marker_dictionary"], rig["marker_ids"])
    lamp, room = photos.lens_view(truth, extent, K, R, t, size, camera, transmittance=rig["sheet_transmittance"],
                                  room_irradiance=rig["room_irradiance"], marker_centers=rig["marker_centers"],
                                  marker_side=rig["marker_side"], patterns=patterns)
    dark = photos.hot_pixels(lamp.shape, camera, rng_noise)
    os.makedirs(os.path.join(folder, "photos"), exist_ok=True)
    names, true_times = [], {}
    for exposure in rig["exposures_s"]:
        for frame in ("lamp_on", "lamp_off"):
            codes, true_t = photos.expose_real(lamp if frame == "lamp_on" else 0.0 * lamp, room, exposure, camera,
                                               dark, rig["shot"], rig["read"], rng_noise)
            name = f"photos/{frame}_{_exposure_label(exposure)}.jpg"
            with open(os.path.join(folder, name), "wb") as handle:
                handle.write(photos.encode_jpeg_rgb(codes, exposure))
            names.append(name)
            true_times[name] = true_t
    point = lux_point(truth, extent)
    on_lux, off_lux = photos.lux_reading(truth, extent, point, camera, rig["room_irradiance"], rng_noise)
    H = photos.homography(K, R, t)
    true_camera = {"K": K.tolist(), "R_world_to_camera": R.tolist(), "t_world_to_camera": t.tolist(),
                   "camera_center_world": centre.tolist(), "homography_sheet_to_pixel": (H / H[2, 2]).tolist(),
                   **jitter, "flaws": camera.to_dict(), "true_exposures_s": true_times,
                   "hot_pixels": int(np.count_nonzero(dark))}
    lux = {"point_m": point, "lamp_on_lux": on_lux, "lamp_off_lux": off_lux, "flame_lumens": camera.flame_lumens,
           "sensor_radius_m": camera.lux_meter_radius_m}
    return true_camera, names, lux


def real_meta_dict(app, fixture, fill, height, photo_names, lux):
    """What a user with a real camera writes down: no gain, no exposure list (the JPEGs carry EXIF), a lux
    reading at a named point of the sheet and the flame's lumens."""
    meta = meta_dict(app, fixture, fill, height, photo_names)
    for key in ("exposures_s", "gain", "encoding", "focal_px", "principal_point_px", "sheet_transmittance"):
        meta.pop(key)
    meta["provenance"] = "simulated, real camera (rig.photos.RealCamera)"
    meta["camera"] = "exposure times in each JPEG's EXIF; response, vignetting and distortion unknown"
    meta["lux_meter"] = lux
    return meta


def meta_dict(app, fixture, fill, height, photo_names):
    from .photos import marker_corners_world
    rig = app.photo_rig
    return {
        "provenance": "simulated",
        "fixture": fixture, "fill": fill, "fill_value": app.liquid.fill(fill),
        "height": height, "height_m": app.height(height),
        "exposures_s": rig["exposures_s"], "focal_px": rig["focal_px"], "image_size": rig["image_size"],
        "principal_point_px": [(rig["image_size"][0] - 1) / 2, (rig["image_size"][1] - 1) / 2],
        "sheet_transmittance": rig["sheet_transmittance"], "gain": rig["gain"],
        "encoding": "sRGB, 8-bit grey JPEG quality 95, clipped at 1; linear value = gain * radiance * exposure",
        "photos": photo_names,
        "markers": {
            "dictionary": rig["marker_dictionary"], "ids": rig["marker_ids"], "side_m": rig["marker_side"],
            "centers_m": rig["marker_centers"],
            "printed": "readable from below (the camera side); mirrored as seen from above",
            "corners_world_m": {str(i): marker_corners_world(c, rig["marker_side"])
                                for i, c in zip(rig["marker_ids"], rig["marker_centers"])},
            "corner_order": "OpenCV aruco order: marker top-left, top-right, bottom-right, bottom-left",
        },
    }


def photograph(app, folder, fixture, fill, height, hires, extent, rng_pose, rng_noise, camera_name):
    """Photographs and meta.toml of one configuration through the named camera; returns the true camera."""
    if camera_name == "real":
        from .photos import RealCamera
        camera, photo_names, lux = make_real_photos(folder, hires, extent, app.photo_rig, rng_pose, rng_noise,
                                                    RealCamera())
        meta = real_meta_dict(app, fixture, fill, height, photo_names, lux)
    else:
        camera, photo_names = make_photos(folder, hires, extent, app.photo_rig, rng_pose, rng_noise)
        meta = meta_dict(app, fixture, fill, height, photo_names)
    _write_text(os.path.join(folder, "meta.toml"), toml_dumps(meta))
    return camera


def retake_config(app, config_id, source, out, base_seed, camera_name):
    """Photograph the finished capture ``source/<config_id>`` again through ``camera_name`` (its floor.exr
    as the sheet's irradiance; no light tracing) into ``out/<config_id>``, atomically."""
    import shutil
    import tomllib

    from ..core.exr import read_exr
    fixture, fill, height = parse_config_id(config_id, tuple(app.fixtures))
    index = config_index(config_id, tuple(app.fixtures))
    origin = os.path.join(source, config_id)
    with open(os.path.join(origin, "truth.toml"), "rb") as handle:
        truth_doc = tomllib.load(handle)
    truth = read_exr(os.path.join(origin, "floor.exr"))
    extent = float(truth_doc["render"]["extent_m"])
    with replacing_folder(os.path.join(out, config_id)) as temporary:
        for name in ("floor.exr", "floor_noise.exr", "flame.mp4"):
            shutil.copy(os.path.join(origin, name), temporary)
        rng_pose = np.random.default_rng([base_seed, index, 1])
        rng_noise = np.random.default_rng([base_seed, index, 2, CAMERAS.index(camera_name)])
        truth_doc["camera"] = photograph(app, temporary, fixture, fill, height, truth, extent, rng_pose, rng_noise,
                                         camera_name)
        truth_doc["render"]["photo_method"] = (f"retaken from {os.path.abspath(origin)}/floor.exr through the "
                                               f"{camera_name} camera, 3x3 sub-samples")
        _write_text(os.path.join(temporary, "truth.toml"), toml_dumps(truth_doc))


def render_config(app, config_id, out, base_seed, *, quick=False, target_noise=0.02, budget_s=120.0,
                  progress=None, camera_name="nominal"):
    """Render one configuration into ``out/<config_id>`` atomically; return a summary dict."""
    from ..core.exr import write_exr
    from .flame_video import write_flame_video
    fixture, fill, height = parse_config_id(config_id, tuple(app.fixtures))
    index = config_index(config_id, tuple(app.fixtures))
    config_seed = base_seed * 100 + index
    configuration = app.configuration(fixture, fill, height)
    extent = app.floor_map["extent"]
    resolution = 64 if quick else app.floor_map["resolution"]
    final = os.path.join(out, config_id)
    with replacing_folder(final) as temporary:
        truth = render_truth(configuration, extent, resolution, config_seed, target_noise=target_noise,
                             budget_s=(3.0 if quick else budget_s), progress=progress,
                             pass_spp=PASS_SPP)
        if progress is not None:
            progress(1.0, "photographs and flame video")
        write_exr(os.path.join(temporary, "floor.exr"), truth["mean"], half=True)
        write_exr(os.path.join(temporary, "floor_noise.exr"), truth["noise"], half=True)
        rng_pose = np.random.default_rng([base_seed, index, 1])
        rng_noise = np.random.default_rng([base_seed, index, 2])
        camera = photograph(app, temporary, fixture, fill, height, truth["hires"], extent, rng_pose, rng_noise,
                            camera_name)
        video = app.flame_video
        video_seed = config_seed
        flame_truth = write_flame_video(os.path.join(temporary, "flame.mp4"), fps=video["fps"],
                                        seconds=(1.0 if quick else video["seconds"]),
                                        size=video["image_size"], seed=video_seed)
        pixel_area = (extent / resolution) ** 2
        mean = truth["mean"]
        peak = float(mean.max())
        truth_doc = {
            "provenance": "simulated",
            "config": config_id,
            "apparatus": os.path.basename(app.source or "apparatus.toml"),
            "quick": bool(quick),
            "camera": camera,
            "render": {
                "engine": "mitsuba 3 scalar_rgb ptracer", "seed_base": base_seed, "config_seed": config_seed,
                "pass_seeds": f"config_seed * 1000 + pass (even passes half A, odd half B)",
                "passes": truth["passes"], "spp_per_half": truth["spp_per_half"],
                "paths_per_half": truth["paths_per_half"], "render_resolution": RENDER_FACTOR * resolution,
                "map_resolution": resolution, "extent_m": extent, "seconds": round(truth["seconds"], 2),
                "noise_reached": truth["noise_reached"],
                "noise_definition": "sqrt(mean(((A-B)/2)^2 / mean^2)) over pixels >= 5% of the peak",
                "azimuthal_average": "each half averaged over azimuth in one-pixel radial bins of the 4x render, "
                                     "map pixels = mean of 4 x 4 sub-pixel samples of that profile",
                "raw_noise": truth["raw_noise"], "symmetry_chi2": truth["symmetry_chi2"],
                "target_noise": target_noise,
                "photo_method": "projective warp of the 2x-resolution truth through the true camera, 3x3 sub-samples",
                "photo_noise_seed": [base_seed, index, 2], "pose_seed": [base_seed, index, 1],
            },
            "floor": {
                "flux_on_map_w": float(mean.sum() * pixel_area), "raw_flux_on_map_w": truth["raw_flux"],
                "peak_w_m2": peak,
                "flame_flux_w": configuration.flame_flux,
                "flame_center_m": list(configuration.flame_center),
                "water_z_m": configuration.water_z, "oil_z_m": configuration.oil_z,
            },
            "flame_video": {"file": "flame.mp4", "seed": video_seed, **flame_truth},
        }
        _write_text(os.path.join(temporary, "truth.toml"), toml_dumps(truth_doc))
    return {"config": config_id, "seconds": truth["seconds"], "noise": truth["noise_reached"],
            "flux": truth_doc["floor"]["flux_on_map_w"], "passes": truth["passes"]}


def is_complete(folder):
    """A finished capture: its manifest checks and it holds every file a capture has."""
    return why_incomplete(folder) is None


def why_incomplete(folder):
    """Why ``folder`` is not a finished capture to trust (one phrase), or None; refuses (InputError) a folder
    that a run may not replace."""
    problem = redo_reason(folder)
    if problem is not None:
        return problem
    missing = [name for name in REQUIRED if not os.path.isfile(os.path.join(folder, name))]
    if missing or not os.path.isdir(os.path.join(folder, "photos")):
        return f"{(missing or ['photos/'])[0]} is missing"
    return None


def run(args):
    """The ``rig`` verb. An interrupt (see :mod:`caustic_cones.cli`) ends it with a non-zero
    status: the configuration being rendered is not written (its temporary folder is removed,
    a previous folder in its place stays as it was); finished configurations are kept and the
    next run skips them. A light-tracing pass cut short by the interrupt is never used."""
    checks.count("--seed", args.seed, low=0, high=MAX_SEED)
    app = load_apparatus(args.apparatus)
    if not 0 < args.target_noise < 1:
        raise InputError(f"--target-noise must be in (0, 1), got {args.target_noise}")
    checks.positive("--budget", args.budget, unit=" s")
    ids = args.config or all_config_ids()
    for config_id in ids:
        parse_config_id(config_id, tuple(app.fixtures))
    if args.quick:
        import tempfile
        ids = ids[:1] if args.config else ["round-high-fifteen_inch"]
        out = args.out or tempfile.mkdtemp(prefix="rig-quick-")
    else:
        out = args.out or os.path.dirname(app.source)
    if args.summary:
        return print_summary(out, ids)
    if args.retake is not None:
        return _retake_all(app, ids, args)
    check_outputs([(f"--out {c}", os.path.join(out, c)) for c in ids], {"--apparatus": app.source})
    todo = []
    for config_id in ids:
        folder = os.path.join(out, config_id)
        reason = why_incomplete(folder)
        if reason is None and not args.quick:
            continue
        if reason is not None and os.path.isdir(folder):
            print(f"{config_id}: redone ({reason})", file=sys.stderr)
        todo.append(config_id)
    skipped = [c for c in ids if c not in todo]
    if skipped:
        print(f"skipping {len(skipped)} finished configuration(s)", file=sys.stderr)
    bar = Progress(len(todo))
    try:
        summaries = _render_all(app, todo, out, args, bar)
    finally:
        bar.finish()   # whatever ends the run, its next line starts on a line of its own
    print(f"out = {os.path.abspath(out)}")
    for s in summaries:
        print(f"{s['config']}\tseconds={s['seconds']:.1f}\tnoise={s['noise']:.4f}\tflux={s['flux']:.4f}")
    return 0


def _has_capture_files(folder):
    return all(os.path.isfile(os.path.join(folder, name)) for name in REQUIRED)


def _retake_all(app, ids, args):
    """``rig --retake FOLDER``: every configuration's capture in FOLDER photographed again into --out."""
    if args.out is None:
        raise InputError(f"--retake {args.retake}: give the --out folder the retaken captures go to")
    check_outputs([(f"--out {c}", os.path.join(args.out, c)) for c in ids],
                  [("--apparatus", app.source)] + [(f"--retake {c}", os.path.join(args.retake, c)) for c in ids])
    for config_id in ids:
        if not _has_capture_files(os.path.join(args.retake, config_id)):
            raise InputError(f"--retake {args.retake}: {config_id} is not a finished capture there")
    os.makedirs(args.out, exist_ok=True)
    for config_id in ids:
        retake_config(app, config_id, args.retake, args.out, args.seed, args.camera)
    print(f"out = {os.path.abspath(args.out)}")
    for config_id in ids:
        print(f"{config_id}\tretaken through the {args.camera} camera")
    return 0


def _render_all(app, todo, out, args, bar):
    summaries = []
    for k, config_id in enumerate(todo):
        def progress(fraction, label, k=k, config_id=config_id):
            bar.show(k + 0.9 * fraction, f"{k + 1}/{len(todo)} {config_id} {label}")
        progress(0.0, "start")
        summary = render_config(app, config_id, out, args.seed, quick=args.quick, target_noise=args.target_noise,
                                budget_s=args.budget, progress=progress, camera_name=args.camera)
        summaries.append(summary)
        bar.show(k + 1, f"{k + 1}/{len(todo)} {config_id} done")
        sys.stderr.write(f"\n{config_id}: {summary['seconds']:.0f} s, {summary['passes']} passes, "
                         f"noise {100 * summary['noise']:.2f}%, flux on map {summary['flux']:.4f} W\n")
    return summaries


def print_summary(out, ids):
    """Table of the finished configurations from their truth.toml files."""
    print("config\trender_s\tpasses\tpaths_per_half\tnoise\traw_noise\tsymmetry_chi2\tflux_on_map_w\tpeak_w_m2")
    total = 0.0
    for config_id in ids:
        path = os.path.join(out, config_id, "truth.toml")
        if not os.path.isfile(path):
            print(f"{config_id}\tmissing")
            continue
        truth = checks.load_toml(path, "truth.toml")
        r, f = truth["render"], truth["floor"]
        total += r["seconds"]
        print(f"{config_id}\t{r['seconds']:.1f}\t{r['passes']}\t{r['paths_per_half']}\t{r['noise_reached']:.4f}\t"
              f"{r['raw_noise']:.4f}\t{r['symmetry_chi2']:.3f}\t{f['flux_on_map_w']:.4f}\t{f['peak_w_m2']:.4g}")
    print(f"total light-tracing seconds\t{total:.0f}")
    return 0
