"""`python -m caustic_cones bench [--quick]`: speed against error of every way to light the floor.

One configuration of the apparatus (default ``round-high-fifteen_inch``: the round
globe, fill 0.9, floor 0.381 m below it) is rendered by every method on the
floor-map grid of APPARATUS.md and compared with the ground truth
``captures/<id>/floor.exr`` (Mitsuba light tracing, ~1 % noise, averaged 2 x 2 to the
bench resolution):

* brute force, the physical lamp (:mod:`caustic_cones.blender.bench.physical_lamp`):
  Cycles path tracing at a sweep of samples, plain (``pt``, emissive-mesh flame),
  ``pt_light`` (the flame as a sphere light), ``filter_glossy`` (Filter Glossy 1.0),
  ``no_caustics`` (Cycles' refractive and reflective caustics off: the floor goes dark),
  ``mnee`` (shadow caustics: glass = casters, floor = receiver, flame = caustics
  light); path guiding is left out: with ``use_guiding`` on, this bpy build rendered
  bit-identical maps to plain path tracing at 16, 64 and 256 samples; and Mitsuba 3 ``ptracer`` (``scalar_rgb``) at a
  sweep of samples per pixel, through the rig's tracer;
* the Caustic Cone light (:func:`caustic_cones.blender.light.lights.add_caustic_cone`) in
  Cycles at samples 1 ... 1024, in EEVEE with spot bundles of 1 ... 12 lights, and
  the analytic model (the profile's irradiance, :func:`caustic_cones.core.planes.profile_floor_map`);
* any fill (:mod:`.anyfill`): `floor-map --engine model` as a process at fills no capture saw (wall and
  process time, target ≤ 1 s of process time), and a lamp predicted at a new fill against one at a captured
  fill in Blender;
* naive baselines: a plain Blender spot (half-angle containing 95 % of the true
  floor flux, power matching the true floor flux) and a spot projecting the
  photograph as a texture (:mod:`caustic_cones.blender.bench.baseline_lights`).

Every Blender method renders the same calibrated floor and camera
(:func:`caustic_cones.blender.bench.physical_lamp.add_floor_receiver`). Wall time is the
median of ``--repeats`` (3) runs of scene building + rendering + read-back (a point
whose first run takes over 30 s is run once; its ``repeats`` column says so)
(:mod:`caustic_cones.evaluate.bench.jobs`; the Blender render jobs: :mod:`caustic_cones.blender.bench.render_jobs`);
the machine (``nproc``, CPU model, load averages before/after and per job) is recorded, because several
engineers share it.

Errors (:mod:`caustic_cones.evaluate.metrics`): relative L2 ||E - T|| / ||T||,
flux error (sum E - sum T) / sum T, ring radius error |r_peak(E) - r_peak(T)|.

Brute force is not run to convergence (Cycles would need hours). Each noisy method's
sweep is fitted with the Monte Carlo law

    err^2(t) = a / t + b        (a >= 0, b >= 0: variance ~ 1/t, plus a bias floor)

by non-negative least squares on (1/t, err^2), with b at least the bias bound
that the flux error of the slowest point gives (:func:`flux_bias_floor`): a biased
method (Filter Glossy, MNEE here) then never reaches an error below its bias, however
long it runs. The time it needs to reach an error
e is t(e) = a / (e^2 - b) (never if e^2 <= b). Times read off the fit beyond the
measured sweep are labelled *extrapolated*.

Headline: e* = the Caustic Cone's error in Cycles (at the cheapest sample count
within 5 % of its best error), t* = its time; the speed-ups are t_method(e*) / t*.
The cost relative to a plain spot is t_cone(S) / t_spot(S) at equal samples S, of the
render call (``cost_vs_spot``) and of the whole scene build + render (``cost_vs_spot_total``:
it includes the Caustic Cone's node-tree curve and EEVEE bundle fit, made when the light is created).
Scaling: wall time against the number of lamps (1 ... 1000) and the map resolution.

Outputs in ``--out`` (default ``reports/bench``; ``--quick`` writes to a temporary
folder unless ``--out`` is given): ``bench.csv``, ``scaling.csv``, ``fits.csv``,
``machine.json``, ``bench.md`` and the plots ``error_vs_time.png``, ``scaling.png``.
"""
import csv
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import types

import numpy as np

from ...core.atomic import check_outputs, replacing_file, staged_files
from ...core.errors import InputError
from .. import ROOT

DEFAULT_CONFIG = "round-high-fifteen_inch"
EXTENT = 1.2

CSV_FIELDS = ["method", "variant", "engine", "param", "value", "res", "lamps", "repeats", "seconds_median",
              "seconds_min", "seconds_max", "render_seconds_median", "rel_l2", "flux_error", "ring_radius_error_m", "bias_floor", "load1",
              "note"]
SCALING_FIELDS = ["method", "axis", "lamps", "res", "extent", "samples", "repeats", "seconds_median", "seconds_min",
                  "seconds_max", "render_seconds_median", "flux_on_map_w", "rel_l2", "load1", "note"]
FIT_FIELDS = ["method", "variant", "points", "a", "b", "error_floor", "target_error", "seconds_to_target",
              "extrapolated", "note"]


def plan(quick):
    """The sweeps: full run, or the CI smoke run (tiny maps, one repeat, short sweeps)."""
    if quick:
        return {"res": 32, "repeats": 1, "mitsuba": [2, 8], "physical": {"pt": [4, 16], "mnee": [4]},
                "cone_samples": [1, 16], "spot_samples": [1, 16], "projector_samples": [4],
                "eevee_spots": [], "eevee_samples": 8, "lamps": [1, 10], "lamp_samples": 4,
                "resolutions": [16, 32], "res_samples": 4}
    return {"res": 128, "repeats": 3, "mitsuba": [4, 16, 64, 256],
            # MNEE costs ~4x a plain path per sample and finds almost none of this lamp's light: two points
            "physical": {"pt": [16, 64, 256, 1024], "pt_light": [16, 64, 256], "filter_glossy": [16, 64, 256],
                         "mnee": [16, 64], "no_caustics": [16, 64]},
            "cone_samples": [1, 4, 16, 64, 256, 1024], "spot_samples": [1, 4, 16, 64, 256, 1024],
            "projector_samples": [1, 16, 256], "eevee_spots": [1, 2, 4, 8, 12], "eevee_samples": 16,
            "lamps": [1, 10, 100, 1000], "lamp_samples": 16, "resolutions": [64, 128, 256, 512], "res_samples": 16}


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true",
                        help="CI smoke run (< 2 min): tiny maps, short sweeps, one repeat; checks the outputs' "
                             "shape, not the numbers; writes to a temporary folder unless --out is given")
    parser.add_argument("--out", help="output folder (default reports/bench)")
    parser.add_argument("--config", default=DEFAULT_CONFIG, help=f"capture id (default {DEFAULT_CONFIG})")
    parser.add_argument("--captures", default=os.path.join(ROOT, "captures"), help="captures folder")
    parser.add_argument("--profile", help="Caustic Cone profile JSON (default: the fit's profile for this fixture "
                        "and fill from captures/fits, else an ideal-cone inversion of the truth, labelled)")
    parser.add_argument("--repeats", type=int, help="timing repeats per point (default 3, quick 1)")
    parser.add_argument("--only", action="append", metavar="FAMILY",
                        choices=["mitsuba", "physical", "cone", "eevee", "model", "anyfill", "spot", "projector",
                                 "scaling"],
                        help="run only these method families (repeatable)")


def machine_info():
    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as stream:
            cpu = next((line.split(":", 1)[1].strip() for line in stream if line.startswith("model name")), "")
    except OSError:
        pass
    versions = {}
    from importlib import metadata
    for package in ("bpy", "mitsuba", "numpy"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {"nproc": os.cpu_count(), "cpu": cpu, "platform": platform.platform(), "python": platform.python_version(),
            "versions": versions, "loadavg_start": list(os.getloadavg()),
            "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}


def downsample(image, res):
    """Block mean of a (N, N) map to (res, res); N must be a multiple of res."""
    n = image.shape[0]
    if image.shape != (n, n) or n % res:
        raise InputError(f"cannot average a {image.shape[0]}x{image.shape[1]} map to {res}x{res}")
    k = n // res
    return image.reshape(res, k, res, k).mean(axis=(1, 3))


def load_truth(captures, config_id, res):
    from ...core.exr import read_exr
    path = os.path.join(captures, config_id, "floor.exr")
    if not os.path.isfile(path):
        raise InputError(f"{path}: no ground truth (run `python -m caustic_cones rig --config {config_id}`)")
    truth = read_exr(path).astype(np.float64)
    return downsample(truth, res), path


def oracle_profile(truth, extent, flame_height, configuration):
    """Ideal-cone inversion of the truth, I = E F^2 / cos^3(theta): used only when no fitted profile exists."""
    from ...core.profile import CausticConeProfile
    from ...fit.cone import extend_profile
    res = truth.shape[0]
    centres = (np.arange(res) + 0.5) / res * extent - extent / 2
    radius = np.hypot(*np.meshgrid(centres, centres))
    edges = np.arange(0.0, extent / math.sqrt(2) + extent / res, extent / res)   # out to the map's corners
    index = np.digitize(radius.ravel(), edges) - 1
    valid = index < len(edges) - 1
    sums = np.bincount(index[valid], truth.ravel()[valid], len(edges) - 1)
    counts = np.bincount(index[valid], minlength=len(edges) - 1)
    r = 0.5 * (edges[:-1] + edges[1:])
    keep = counts > 0
    r, e = r[keep], sums[keep] / counts[keep]
    theta = np.arctan2(r, flame_height)
    intensity = e * flame_height ** 2 / np.cos(theta) ** 3
    theta = np.r_[0.0, theta]
    intensity = np.r_[intensity[0], intensity]

    class _Fit:
        pass
    fit = _Fit()
    fit.theta, fit.intensity, fit.apex_offset, fit.source_radius = theta, intensity, 0.0, 0.0
    fit.theta_max = float(theta[-1])
    from ...core.apparatus import load_apparatus
    profile = extend_profile(fit, configuration, load_apparatus().materials.glass_ior,
                             fixture=configuration.fixture.name, fill=configuration.fill,
                             provenance={"method": "bench oracle: ideal-cone inversion of the ground truth"})
    return CausticConeProfile.from_dict(profile.to_dict())


def fitted_profiles():
    """The fit's ProfileSet (captures/fits), or None with the reason."""
    try:
        from ...lamp_profiles.predict import ProfileSet
        from ..floor_map import FITTED_FOLDERS
        return ProfileSet.load(FITTED_FOLDERS), ""
    except (InputError, ImportError, OSError, ValueError) as error:
        return None, str(error)


def run_jobs(jobs, folder, label):
    """Run ``jobs`` in a child process; returns ({id: result}, warmup seconds)."""
    if not jobs:
        return {}, {}
    jobs_path = os.path.join(folder, f"jobs-{label}.json")
    results_path = os.path.join(folder, f"results-{label}.json")
    with open(jobs_path, "w", encoding="utf-8") as stream:
        json.dump(jobs, stream)
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    start = time.perf_counter()
    process = subprocess.run([sys.executable, "-m", "caustic_cones.evaluate.bench.jobs", jobs_path, results_path],
                             cwd=ROOT, env=env, capture_output=True, text=True)
    print(f"bench: {label}: {len(jobs)} jobs in {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    results = {}
    warmup = {}
    if os.path.isfile(results_path):
        with open(results_path, encoding="utf-8") as stream:
            data = json.load(stream)
        warmup = data.get("warmup_seconds", {})
        results = {r["id"]: r for r in data["results"]}
    for job in jobs:
        if job["id"] not in results:
            tail = (process.stderr.strip().splitlines() or ["no output"])[-1]
            results[job["id"]] = {"id": job["id"], "error": f"worker exited {process.returncode}: {tail[:200]}"}
    return results, warmup


SINGLE_RUN_ABOVE_S = 30.0   # a sweep point slower than this is timed once, not three times


def job(job_id, kind, params, repeats, seed=1):
    return {"id": job_id, "kind": kind, "params": params, "repeats": repeats, "seed": seed,
            "single_run_above_s": SINGLE_RUN_ABOVE_S}


def radial_flux_radius(truth, extent, fraction):
    """Radius (m) of the disc about the axis holding ``fraction`` of the map's flux."""
    res = truth.shape[0]
    centres = (np.arange(res) + 0.5) / res * extent - extent / 2
    radius = np.hypot(*np.meshgrid(centres, centres)).ravel()
    order = np.argsort(radius)
    cumulative = np.cumsum(truth.ravel()[order])
    return float(radius[order][np.searchsorted(cumulative, fraction * cumulative[-1])])


def spot_baseline(truth, extent, apex_height):
    """Plain spot: half-angle holding 95 % of the true floor flux; power so its floor flux equals the truth's."""
    from ...core.planes import profile_floor_map
    from ...core.profile import CausticConeProfile
    alpha = math.atan2(radial_flux_radius(truth, extent, 0.95), apex_height)
    theta = np.array([0.0, alpha, min(alpha + 1e-4, math.pi - 1e-4), math.pi])
    unit = CausticConeProfile(theta=theta, intensity=[1 / (4 * math.pi)] * 2 + [0.0, 0.0])   # 1 W spot
    flux_of_one_watt = profile_floor_map(unit, apex_height, extent, truth.shape[0], supersample=4).sum()
    return alpha, float(truth.sum() / flux_of_one_watt)


def projector_baseline(truth, extent, apex_height, photo):
    """Strength that gives the projected photo (with its cos^3 falloff) the true floor flux at power 1 W."""
    res = truth.shape[0]
    centres = (np.arange(res) + 0.5) / res * extent - extent / 2
    x, y = np.meshgrid(centres, centres)
    cos3 = (apex_height / np.sqrt(x * x + y * y + apex_height ** 2)) ** 3
    floor_of_unit_strength = 1.0 / (4 * math.pi) * photo * cos3 / apex_height ** 2
    return float(truth.sum() / floor_of_unit_strength.sum())


def photo_map(captures, config_id, res, extent, truth):
    """The floor as the photographer measured it (fit's HDR + markers chain); the truth if that fails."""
    try:
        from ...core.apparatus import load_apparatus
        from ...fit.calibrate import measure_floor
        from ...fit.photos import load_capture
        measurement = measure_floor(load_capture(os.path.join(captures, config_id)), load_apparatus().photo_rig,
                                    extent=extent, res=res)
        image = np.nan_to_num(np.asarray(measurement.irradiance, dtype=np.float64), nan=0.0)
        return np.maximum(image, 0.0), "photographs (fit.calibrate.measure_floor, markers as 0)"
    except Exception as error:  # noqa: BLE001 - any failure of the photo chain falls back, and says so
        return truth.copy(), f"ground truth as a perfect photo (photo chain failed: {type(error).__name__}: {error})"


def error_metrics(image, truth, extent):
    from .. import metrics
    return {"rel_l2": metrics.relative_l2(image, truth),
            "flux_error": metrics.flux_error(image, truth),
            "ring_radius_error_m": metrics.ring_radius_error(image, truth, extent)}


def fit_error_law(seconds, errors, floor=0.0):
    """Non-negative least squares of err^2 = a/t + b with b >= ``floor``; returns (a, b)."""
    from scipy.optimize import nnls
    t = np.asarray(seconds, dtype=np.float64)
    e2 = np.asarray(errors, dtype=np.float64) ** 2
    # relative residuals: every point counts alike whatever its error
    design = np.c_[1.0 / t, np.ones_like(t)] / e2[:, None]
    (a, b_extra), _ = nnls(design, 1.0 - floor / e2)
    return float(a), float(floor + b_extra)


def flux_bias_floor(flux_error, truth):
    """A lower bound on a method's bias in relative L2 from its (low-noise) flux error.

    Cauchy-Schwarz: |sum(E - T)| <= sqrt(N) ||E - T||, so
    rel_L2 >= |flux error| * sum(T) / (sqrt(N) ||T||). The flux of a map averages every
    pixel, so its noise is far below the per-pixel noise and what is left is bias
    (Filter Glossy loses half the flux; MNEE nearly all of it)."""
    t = np.asarray(truth, dtype=np.float64)
    return abs(flux_error) * t.sum() / (math.sqrt(t.size) * np.linalg.norm(t))


def time_to_error(points, a, b, target):
    """(seconds, extrapolated) to reach ``target``: measured if the sweep got there, else from the fit."""
    points = sorted(points)
    for (t0, e0), (t1, e1) in zip(points, points[1:]):
        if e0 > target >= e1:
            f = math.log(e0 / target) / math.log(e0 / e1)
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))), False
    if points and points[0][1] <= target:
        return points[0][0], False
    if target ** 2 <= b:
        return math.inf, True
    return a / (target ** 2 - b), True


def median(values):
    return float(np.median(values)) if values else math.nan


def _write_csv(path, fields, rows):
    with replacing_file(path) as temporary, open(temporary, "w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(row.get(k, "")) for k in fields})


def _fmt(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def run(args):
    work = tempfile.mkdtemp(prefix="bench-work-")
    try:
        return _run(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run(args, work):
    """The bench in its stages: inputs, the jobs' plan, the jobs, their rows, the summary, the outputs."""
    start_all = time.perf_counter()
    from ...rig.captures import parse_config_id
    fixture, fill_name, height_name = parse_config_id(args.config)
    sweep = plan(args.quick)
    repeats = sweep["repeats"] if args.repeats is None else args.repeats
    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")
    res = sweep["res"]
    out = args.out or (None if args.quick else os.path.join(ROOT, "reports", "bench"))
    check_outputs({"--out": out}, {"--captures": args.captures, "--profile": args.profile})
    families = set(args.only or ["mitsuba", "physical", "cone", "eevee", "model", "anyfill", "spot", "projector",
                                 "scaling"])
    machine = machine_info()
    given = _inputs(args, work, fixture, fill_name, height_name, res)
    mitsuba_jobs, blender_jobs, rows_meta, scaling_meta = _plan_jobs(given, sweep, families, repeats, res)
    results, warmups = _run_all_jobs(mitsuba_jobs, blender_jobs, work)
    rows = _method_rows(rows_meta, results, given.truth, res)
    if "model" in families:
        rows.append(model_row(given.profile_set, given.profile, (fixture, given.fill_value, given.height_value),
                              given.apex_height, res, repeats, given.truth))
    if "anyfill" in families:
        from . import anyfill

        rows += anyfill.rows(repeats, args.quick)
    scaling_rows = _scaling_rows(scaling_meta, results, args)
    if "scaling" in families:
        scaling_rows += model_scaling(given.profile, given.apex_height, sweep, repeats, res)

    fits, headline = summarize(rows)
    machine["loadavg_end"] = list(os.getloadavg())
    machine["warmup_seconds"] = warmups
    machine["bench_seconds"] = time.perf_counter() - start_all
    machine.update(config=args.config, truth=os.path.relpath(given.truth_path, ROOT), profile=given.profile_note,
                   projector_photo=given.photo_note, spot_half_angle_deg=math.degrees(given.alpha),
                   spot_power_w=given.spot_power, projector_strength=given.strength, res=res, repeats=repeats, quick=bool(args.quick),
                   command="python -m caustic_cones bench" + (" --quick" if args.quick else ""))
    _write_outputs(out or tempfile.mkdtemp(prefix="bench-quick-"), rows, scaling_rows, fits, headline, machine)
    return 0


def _inputs(args, work, fixture, fill_name, height_name, res):
    """What every method is scored on and lit by: the truth, the profile (fitted, given or the oracle), the
    baselines' spot and projected photograph; files the jobs read go into ``work``."""
    from ...core.apparatus import load_apparatus
    app = load_apparatus()
    configuration = app.configuration(fixture, fill_name, height_name)
    flame_height = configuration.flame_center[2]
    truth, truth_path = load_truth(args.captures, args.config, res)
    fill_value, height_value = app.liquid.fill(fill_name), app.height(height_name)
    profile_set, no_fit = (None, "--profile given") if args.profile else fitted_profiles()
    if args.profile:
        from ...core.profile import CausticConeProfile
        profile = CausticConeProfile.load_json(args.profile)
        profile_note = args.profile
    elif profile_set is not None:
        from ...lamp_profiles.predict import light_profile
        fitted, _ = profile_set.profile(fixture, fill_value)
        # A Blender light has one apex: it gets the single-apex profile that reproduces the
        # fitted crossing cone at this flame height, as the mosque's placed lamps do.
        profile = light_profile(fitted, flame_height)
        profile_note = (f"fitted ({fitted.provenance.get('kind', 'fit')}, captures/fits), as the light profile "
                        f"at the flame height {flame_height:.3f} m (lamp_profiles.predict.light_profile)")
    else:
        profile = oracle_profile(truth, EXTENT, flame_height, configuration)
        profile_note = f"oracle: ideal-cone inversion of the truth (no fitted profile: {no_fit})"
    profile_path = os.path.join(work, "profile.json")
    profile.save_json(profile_path)
    apex_height = flame_height - profile.apex_offset
    alpha, spot_power = spot_baseline(truth, EXTENT, flame_height)
    photo, photo_note = photo_map(args.captures, args.config, res, EXTENT, truth)
    photo_path = os.path.join(work, "photo.npy")
    np.save(photo_path, photo)
    strength = projector_baseline(truth, EXTENT, flame_height, photo)
    return types.SimpleNamespace(
        fixture=fixture, fill_name=fill_name, height_name=height_name, flame_height=flame_height, truth=truth,
        truth_path=truth_path, fill_value=fill_value, height_value=height_value, profile_set=profile_set,
        profile=profile, profile_note=profile_note, profile_path=profile_path, apex_height=apex_height, alpha=alpha,
        spot_power=spot_power, photo_note=photo_note, photo_path=photo_path, strength=strength)


def _plan_jobs(given, sweep, families, repeats, res):
    """(Mitsuba jobs, Blender jobs, method rows' fields by job id, scaling rows' fields by job id) of the
    families asked for."""
    fixture, fill_name, height_name = given.fixture, given.fill_name, given.height_name
    flame_height, apex_height, profile_path = given.flame_height, given.apex_height, given.profile_path
    base = {"extent": EXTENT, "res": res}
    cfg = {"config": [fixture, fill_name, height_name]}
    cone = {**base, "profile": profile_path, "apex_height": apex_height}
    spot = {**base, "apex_height": flame_height, "power": given.spot_power, "half_angle": given.alpha}
    photo_path, strength = given.photo_path, given.strength
    rows_meta = {}   # job id -> row fields
    mitsuba_jobs, blender_jobs = [], []

    def add(jobs, job_id, kind, params, meta, reps=repeats):
        jobs.append(job(job_id, kind, params, reps))
        rows_meta[job_id] = meta

    if "mitsuba" in families:
        for spp in sweep["mitsuba"]:
            add(mitsuba_jobs, f"mitsuba-{spp}", "mitsuba", {**base, **cfg, "spp": spp},
                {"method": "Mitsuba ptracer (physical lamp)", "variant": "ptracer", "engine": "mitsuba",
                 "param": "spp", "value": spp, "kind": "brute"})
    if "physical" in families:
        for variant, samples in sweep["physical"].items():
            for s in samples:
                add(blender_jobs, f"physical-{variant}-{s}", "cycles_physical",
                    {**base, **cfg, "samples": s, "variant": variant},
                    {"method": "Cycles path tracing (physical lamp)", "variant": variant, "engine": "cycles",
                     "param": "samples", "value": s, "kind": "brute"})
    if "cone" in families:
        for s in sweep["cone_samples"]:
            add(blender_jobs, f"cone-cycles-{s}", "cycles_cone", {**cone, "samples": s},
                {"method": "Caustic Cone (Cycles)", "variant": "curve", "engine": "cycles", "param": "samples",
                 "value": s, "kind": "cone"})
    if "spot" in families:
        for s in sweep["spot_samples"]:
            add(blender_jobs, f"spot-{s}", "cycles_spot", {**spot, "samples": s},
                {"method": "plain spot (Cycles)", "variant": "spot", "engine": "cycles", "param": "samples",
                 "value": s, "kind": "baseline"})
    if "projector" in families:
        for s in sweep["projector_samples"]:
            add(blender_jobs, f"projector-{s}", "cycles_projector",
                {**base, "apex_height": flame_height, "image": photo_path, "image_extent": EXTENT,
                 "image_depth": flame_height, "power": 1.0, "strength": strength, "samples": s},
                {"method": "spot projecting the photo (Cycles)", "variant": "projector", "engine": "cycles",
                 "param": "samples", "value": s, "kind": "baseline"})
    if "eevee" in families:
        for n in sweep["eevee_spots"]:
            add(blender_jobs, f"cone-eevee-{n}", "eevee_cone",
                {**cone, "samples": sweep["eevee_samples"], "max_spots": n, "tolerance": 1e-6},
                {"method": "Caustic Cone (EEVEE)", "variant": "bundle", "engine": "eevee", "param": "max_spots",
                 "value": n, "kind": "cone"})
    scaling_meta = {}
    if "scaling" in families:
        spacing = 0.4

        def scaling_job(job_id, kind, params, method, axis, lamps, extent, samples):
            blender_jobs.append(job(job_id, kind, params, repeats))
            scaling_meta[job_id] = {"method": method, "axis": axis, "lamps": lamps, "res": params["res"],
                                    "extent": extent, "samples": samples}

        for n in sweep["lamps"]:
            side = int(math.ceil(math.sqrt(n)))
            extent = max(EXTENT, side * spacing)
            grid = {"extent": extent, "res": res, "lamps": n, "spacing": spacing}
            cone_grid = {**grid, "profile": profile_path, "apex_height": apex_height}
            samples = sweep["lamp_samples"]
            scaling_job(f"lamps-cone-{n}", "cycles_cone", {**cone_grid, "samples": samples},
                        "Caustic Cone (Cycles)", "lamps", n, extent, samples)
            if sweep["eevee_spots"]:
                scaling_job(f"lamps-eevee-{n}", "eevee_cone", {**cone_grid, "samples": sweep["eevee_samples"]},
                            "Caustic Cone (EEVEE)", "lamps", n, extent, sweep["eevee_samples"])
            scaling_job(f"lamps-spot-{n}", "cycles_spot",
                        {**grid, "samples": samples, **{k: spot[k] for k in ("apex_height", "power", "half_angle")}},
                        "plain spot (Cycles)", "lamps", n, extent, samples)
        for r in sweep["resolutions"]:
            scaling_job(f"res-cone-{r}", "cycles_cone", {**cone, "res": r, "samples": sweep["res_samples"]},
                        "Caustic Cone (Cycles)", "res", 1, EXTENT, sweep["res_samples"])
        # EEVEE with many lamps last: the slowest jobs, and a crash there loses nothing else
        blender_jobs.sort(key=lambda j: j["id"].startswith("lamps-eevee-"))

    return mitsuba_jobs, blender_jobs, rows_meta, scaling_meta


def _run_all_jobs(mitsuba_jobs, blender_jobs, work):
    """(results by job id, warm-up seconds by engine family): Mitsuba's child process, then Blender's."""
    results = {}
    warmups = {}
    for label, jobs in (("mitsuba", mitsuba_jobs), ("blender", blender_jobs)):
        got, warm = run_jobs(jobs, work, label)
        results.update(got)
        warmups[label] = warm
    return results, warmups


def _method_rows(rows_meta, results, truth, res):
    """One row per method job: its times and its errors against the truth (median over the repeats)."""
    from .. import metrics   # noqa: F401 - fail early and clearly if the metrics module is missing
    rows = []
    for job_id, meta in rows_meta.items():
        result = results[job_id]
        row = {k: v for k, v in meta.items() if k != "kind"}
        row.update(res=res, lamps=1)
        if "error" in result:
            row.update(repeats=0, note=f"did not run: {result['error']}")
        else:
            images = [np.load(p) for p in result["maps"]]
            errs = [error_metrics(im, truth, EXTENT) for im in images]
            row["bias_floor"] = flux_bias_floor(median([e["flux_error"] for e in errs]), truth)
            row.update(repeats=len(images), seconds_median=median(result["seconds"]),
                       seconds_min=min(result["seconds"]), seconds_max=max(result["seconds"]),
                       render_seconds_median=median(result["render_seconds"]),
                       load1=result.get("load1", math.nan),
                       **{k: median([e[k] for e in errs]) for k in errs[0]})
            if not all(np.isfinite(im).all() for im in images):
                row["note"] = "non-finite pixels"
        rows.append(row)
    return rows


def _scaling_rows(scaling_meta, results, args):
    """One row per scaling job: its times and the flux on its map (and, per resolution, its error)."""
    scaling_rows = []
    for job_id, meta in scaling_meta.items():
        result = results[job_id]
        row = dict(meta)
        if "error" in result:
            row.update(repeats=0, note=f"did not run: {result['error']}")
        else:
            row.update(repeats=len(result["seconds"]), seconds_median=median(result["seconds"]),
                       seconds_min=min(result["seconds"]), seconds_max=max(result["seconds"]),
                       render_seconds_median=median(result["render_seconds"]),
                       flux_on_map_w=float(np.load(result["maps"][0]).sum() * (meta["extent"] / meta["res"]) ** 2),
                       load1=result.get("load1", math.nan))
            if meta["axis"] == "res" and args.captures:
                try:
                    truth_r, _ = load_truth(args.captures, args.config, meta["res"])
                    row["rel_l2"] = error_metrics(np.load(result["maps"][0]), truth_r, EXTENT)["rel_l2"]
                except InputError as error:
                    row["note"] = f"no truth at this resolution ({error})"
        scaling_rows.append(row)
    return scaling_rows


def _write_outputs(out, rows, scaling_rows, fits, headline, machine):
    """The tables, machine.json, bench.md and the plots into ``out`` together."""
    from . import figures, report
    # the tables, machine.json, bench.md and the plots replace the previous ones together; the folder's other
    # files (hard_cases.md) stay
    with staged_files(out) as (stage,):
        _write_csv(os.path.join(stage, "bench.csv"), CSV_FIELDS, rows)
        _write_csv(os.path.join(stage, "scaling.csv"), SCALING_FIELDS, scaling_rows)
        _write_csv(os.path.join(stage, "fits.csv"), FIT_FIELDS, fits)
        with open(os.path.join(stage, "machine.json"), "w", encoding="utf-8") as stream:
            json.dump(_json_safe({**machine, "headline": headline}), stream, indent=1, default=str)
            stream.write("\n")
        report.write_markdown(os.path.join(stage, "bench.md"), rows, scaling_rows, fits, headline, machine)
        figures.plot_error_vs_time(os.path.join(stage, "error_vs_time.png"), rows, fits, headline)
        figures.plot_scaling(os.path.join(stage, "scaling.png"), scaling_rows)
    print(json.dumps(_json_safe({"out": out, "rows": len(rows), "scaling_rows": len(scaling_rows),
                                 "seconds": round(machine["bench_seconds"], 1),
                                 **{k: v for k, v in headline.items() if not isinstance(v, dict)}})))


def _json_safe(value):
    """Strict JSON: non-finite numbers become strings ("inf": a method that never reaches the error)."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def model_row(profile_set, profile, config, apex_height, res, repeats, truth):
    """The analytic model: the fit's near-field prediction (what `floor-map --engine model` runs), else the
    ideal cone of the profile (core.planes.profile_floor_map)."""
    from ...core.planes import profile_floor_map
    from .. import model_maps
    if profile_set is not None:
        variant = "evaluate.model_maps.profile_set_floor_map (near field)"

        def predict():
            return model_maps.profile_set_floor_map(profile_set, *config, extent=EXTENT, res=res)[0]
    else:
        variant = "core.planes.profile_floor_map 4x4 (ideal cone)"

        def predict():
            return profile_floor_map(profile, apex_height, EXTENT, res, supersample=4)
    seconds, image = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        image = predict()
        seconds.append(time.perf_counter() - t0)
    return {"method": "Caustic Cone (analytic model)", "variant": variant, "engine": "numpy", "param": "",
            "value": "", "res": res, "lamps": 1, "repeats": repeats, "seconds_median": median(seconds),
            "seconds_min": min(seconds), "seconds_max": max(seconds), "render_seconds_median": median(seconds),
            "load1": os.getloadavg()[0], **error_metrics(image, truth, EXTENT)}


def model_scaling(profile, apex_height, sweep, repeats, res):
    """Analytic model: cost of N lamps (sum of N maps) and of the resolution."""
    from ...core.planes import floor_frame, floor_points, irradiance_at
    rows = []
    spacing = 0.4
    for n in sweep["lamps"]:
        side = int(math.ceil(math.sqrt(n)))
        extent = max(EXTENT, side * spacing)
        offsets = (np.arange(side) - (side - 1) / 2) * spacing
        apexes = [(x, y, apex_height) for y in offsets for x in offsets][:n]
        seconds = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            points = floor_points(extent, res)
            normal = floor_frame(0.0)[0]
            total = np.zeros((res, res))
            for apex in apexes:
                total += irradiance_at(profile, apex, points, normal).mean(axis=-1)
            seconds.append(time.perf_counter() - t0)
        rows.append({"method": "Caustic Cone (analytic model)", "axis": "lamps", "lamps": n, "res": res,
                     "extent": extent, "flux_on_map_w": float(total.sum() * (extent / res) ** 2), "samples": 1, "repeats": repeats, "seconds_median": median(seconds),
                     "seconds_min": min(seconds), "seconds_max": max(seconds), "load1": os.getloadavg()[0]})
    from ...core.planes import profile_floor_map
    for r in sweep["resolutions"]:
        seconds = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            profile_floor_map(profile, apex_height, EXTENT, r, supersample=4)
            seconds.append(time.perf_counter() - t0)
        rows.append({"method": "Caustic Cone (analytic model)", "axis": "res", "lamps": 1, "res": r, "extent": EXTENT,
                     "samples": 16,
                     "repeats": repeats, "seconds_median": median(seconds), "seconds_min": min(seconds),
                     "seconds_max": max(seconds), "load1": os.getloadavg()[0]})
    return rows


def summarize(rows):
    """Fits of err^2 = a/t + b per noisy method and the headline ratios.

    Times are the whole scene build + render (``seconds_median``); the same ratios on
    the render call alone (``render_seconds_median``) are under ``headline["render_call"]``.
    """
    fits, headline = _summarize(rows, "seconds_median")
    headline["render_call"] = {k: v for k, v in _summarize(rows, "render_seconds_median")[1].items()
                               if k.startswith(("speedup", "cone_seconds", "model"))}
    spot_rows = [r for r in rows if (r["method"], r.get("variant")) == ("plain spot (Cycles)", "spot")
                 and r.get("repeats")]
    cone = [r for r in rows if (r["method"], r.get("variant")) == ("Caustic Cone (Cycles)", "curve") and r.get("repeats")]
    if "cone_samples" in headline:
        for key, column in (("cost_vs_spot", "render_seconds_median"), ("cost_vs_spot_total", "seconds_median")):
            spots = {r["value"]: r[column] for r in spot_rows}
            cost = {r["value"]: r[column] / spots[r["value"]] for r in cone if r["value"] in spots}
            headline[f"{key}_by_samples"] = cost
            if headline["cone_samples"] in cost:
                headline[key] = cost[headline["cone_samples"]]
    return fits, headline


def _summarize(rows, column):
    groups = {}
    for row in rows:
        if row.get("repeats") and math.isfinite(row.get("rel_l2", math.nan)) and \
                math.isfinite(row.get(column, math.nan)) and row[column] > 0:
            groups.setdefault((row["method"], row["variant"]), []).append(row)
    cone = groups.get(("Caustic Cone (Cycles)", "curve"), [])
    headline = {}
    target = math.nan
    if cone:
        best = min(r["rel_l2"] for r in cone)
        pick = min((r for r in cone if r["rel_l2"] <= 1.05 * best), key=lambda r: r[column])
        target = pick["rel_l2"]
        headline.update(cone_error=target, cone_seconds=pick[column], cone_samples=pick["value"])
    fits, sweeps = [], {}
    for (method, variant), members in groups.items():
        # the law is for Monte Carlo noise: sweeps over samples only (not EEVEE's bundle size)
        if len(members) < 2 or members[0].get("param") not in ("samples", "spp"):
            continue
        points = [(r[column], r["rel_l2"]) for r in members]
        sweeps[(method, variant)] = points
        longest = max(members, key=lambda r: r[column])
        floor = min(longest.get("bias_floor", 0.0), min(e for _, e in points)) ** 2
        a, b = fit_error_law(*zip(*points), floor=floor)
        seconds, extrapolated = time_to_error(points, a, b, target) if math.isfinite(target) else (math.nan, False)
        fits.append({"method": method, "variant": variant, "points": len(points), "a": a, "b": b,
                     "error_floor": math.sqrt(b), "target_error": target, "seconds_to_target": seconds,
                     "extrapolated": extrapolated if math.isfinite(target) else "",
                     "note": "extrapolated from err^2 = a/t + b" if extrapolated else "measured (interpolated)"})
    if cone:
        ratios = {}
        for fit in fits:
            if fit["method"].startswith(("Cycles path tracing", "Mitsuba")):
                ratios[f"{fit['method']} [{fit['variant']}]"] = {
                    "seconds_to_target": fit["seconds_to_target"],
                    "speedup": fit["seconds_to_target"] / headline["cone_seconds"],
                    "extrapolated": fit["extrapolated"]}
        headline["speedups"] = ratios
        cycles = [v["speedup"] for k, v in ratios.items() if k.startswith("Cycles")]
        mitsuba = [v["speedup"] for k, v in ratios.items() if k.startswith("Mitsuba")]
        headline["speedup_vs_cycles_best"] = min(cycles) if cycles else math.nan
        headline["speedup_vs_mitsuba"] = min(mitsuba) if mitsuba else math.nan
    model = [r for (m, _), members in groups.items() if m == "Caustic Cone (analytic model)" for r in members]
    if model:
        # the analytic model against brute force at the model's own error
        error, seconds = model[0]["rel_l2"], model[0][column]
        headline.update(model_error=error, model_seconds=seconds)
        for prefix, key in (("Mitsuba", "model_speedup_vs_mitsuba"), ("Cycles path tracing", "model_speedup_vs_cycles_best")):
            times = [time_to_error(sweeps[(f["method"], f["variant"])], f["a"], f["b"], error)[0]
                     for f in fits if f["method"].startswith(prefix)]
            headline[key] = min(times) / seconds if times else math.nan
    return fits, headline
