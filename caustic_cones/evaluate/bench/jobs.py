"""Render jobs of the bench, run in a child process per engine family.

``python -m caustic_cones.blender.bench.jobs JOBS.json RESULTS.json`` runs every job of
JOBS.json (a list of dicts, see :func:`run_job`) and writes, per job, the wall time of
each repeat and the path of each repeat's floor map (``.npy``, W/m^2 per W, floor-map
layout) or the one-line reason it could not run. Mitsuba and Blender (bpy) live in
different child processes so that their native libraries never meet, and a crash of
one engine cannot take the bench down.

Wall time of a repeat = building the scene from nothing (factory-fresh file for
Blender) + rendering + reading the map back, measured with ``time.perf_counter``
(``seconds``); ``render_seconds`` is the render call alone (Blender: ``render.render``
with its scene sync and BVH build; Mitsuba: ``mi.render``);
process start-up and the one warm-up render per process (Cycles kernel loading,
EEVEE shader compilation) are excluded and reported separately as ``warmup_seconds``.
"""
import json
import math
import os
import sys
import time
import traceback

import numpy as np


def _configuration(params):
    from ...core.apparatus import load_apparatus
    fixture, fill, height = params["config"]
    return load_apparatus(params.get("apparatus")).configuration(fixture, fill, height)


def _quiet_mitsuba():
    import mitsuba as mi
    if mi.variant() != "scalar_rgb":
        mi.set_variant("scalar_rgb")
    logger = mi.Thread.thread().logger()
    logger.set_log_level(mi.LogLevel.Warn)
    # the progress bar is drawn by the appenders at Info level; Warn silences it
    return mi


def _mitsuba(params, seed):
    from ...rig import tracer
    _quiet_mitsuba()
    scene = tracer.build_scene(_configuration(params), params["extent"], params["res"], params["spp"], seed)
    start = time.perf_counter()
    image = tracer.render_irradiance(scene, seed)
    return image, time.perf_counter() - start


def _cycles_physical(params, seed):
    from ..headless import fresh_file
    from . import physical_lamp as pl
    variant = params["variant"]
    scene = fresh_file()
    mnee = variant == "mnee"
    flame = "light" if variant in ("mnee", "pt_light") else "mesh"
    pl.build_physical_lamp(scene, _configuration(params), flame=flame, caustics=mnee)
    pl.add_floor_receiver(scene, params["extent"], params["res"], caustics_receiver=mnee)
    pl.configure_cycles(scene, params["samples"], seed=seed, filter_glossy=1.0 if variant == "filter_glossy" else 0.0,
                        caustics=variant != "no_caustics")
    return pl.render_floor(scene)


def _grid(count, spacing):
    side = int(math.ceil(math.sqrt(count)))
    offsets = (np.arange(side) - (side - 1) / 2) * spacing
    points = [(x, y) for y in offsets for x in offsets][:count]
    return points, side * spacing


def _lamp_positions(params):
    """``lamps`` positions on a square grid, or one lamp at ``offset``."""
    count = int(params.get("lamps", 1))
    x0, y0 = params.get("offset", (0.0, 0.0))
    if count == 1:
        return [(x0, y0)]
    points, _ = _grid(count, params["spacing"])
    return [(x0 + x, y0 + y) for x, y in points]


def _cycles_spot(params, seed):
    from ..headless import fresh_file
    from . import baseline_lights as bl, physical_lamp as pl
    scene = fresh_file()
    for k, (x, y) in enumerate(_lamp_positions(params)):
        bl.add_plain_spot(scene, (x, y, params["apex_height"]), params["power"], params["half_angle"], name=f"spot{k}")
    _receiver(scene, params)
    pl.configure_cycles(scene, params["samples"], seed=seed)
    return pl.render_floor(scene)


def _receiver(scene, params):
    from . import physical_lamp as pl
    floor, camera = pl.add_floor_receiver(scene, params["extent"], params["res"], params.get("tilt", 0.0))
    x0, y0 = params.get("view_offset", (0.0, 0.0))
    floor.location.x += x0
    floor.location.y += y0
    camera.location.x += x0
    camera.location.y += y0


def _cycles_projector(params, seed):
    from ..headless import fresh_file
    from . import baseline_lights as bl, physical_lamp as pl
    scene = fresh_file()
    image = np.load(params["image"])
    bl.add_projector(scene, (0.0, 0.0, params["apex_height"]), image, params["image_extent"], params["image_depth"],
                     params["power"], params["strength"])
    _receiver(scene, params)
    pl.configure_cycles(scene, params["samples"], seed=seed)
    return pl.render_floor(scene)


def _profile(params):
    from ...core.profile import CausticConeProfile
    return CausticConeProfile.load_json(params["profile"])


def _cone(params, seed, engine):
    """``lamps`` Caustic Cone lights (:func:`caustic_cones.blender.light.lights.add_caustic_cone`) over the floor."""
    from ..headless import ensure_registered, fresh_file
    from . import physical_lamp as pl
    scene = fresh_file()
    ensure_registered()
    from ..lamps.cones import ConeFactory
    profile = _profile(params)
    # Lamps of one profile share one Light datablock (one node tree, one EEVEE bundle fit), as the
    # mosque's lamp placement does; the first is made by lights.add_caustic_cone.
    factory = ConeFactory(scene, scene.collection, None, "bench", eevee_tolerance=params.get("tolerance", 0.02),
                           eevee_max_spots=params.get("max_spots", 12))
    for k, (x, y) in enumerate(_lamp_positions(params)):
        factory.make("profile", profile, params.get("power", 1.0), (x, y, params["apex_height"]), f"cone{k}")
    _receiver(scene, params)
    if engine == "cycles":
        pl.configure_cycles(scene, params["samples"], seed=seed)
    else:
        pl.configure_eevee(scene, params["samples"])
    return pl.render_floor(scene)


KINDS = {
    "mitsuba": _mitsuba,
    "cycles_physical": _cycles_physical,
    "cycles_spot": _cycles_spot,
    "cycles_projector": _cycles_projector,
    "cycles_cone": lambda p, s: _cone(p, s, "cycles"),
    "eevee_cone": lambda p, s: _cone(p, s, "eevee"),
}


def _warm_up(kinds):
    """One tiny render per engine so kernel loading / shader compilation is not billed to the first job."""
    seconds = {}
    start = time.perf_counter()
    if "mitsuba" in kinds:
        _mitsuba({"config": ("round", "none", "fifteen_inch"), "extent": 1.2, "res": 8, "spp": 1}, 0)
        seconds["mitsuba"] = time.perf_counter() - start
    if kinds & {"cycles_physical", "cycles_spot", "cycles_projector", "cycles_cone"}:
        start = time.perf_counter()
        _cycles_spot({"apex_height": 0.5, "power": 1.0, "half_angle": 0.5, "extent": 1.2, "res": 8, "samples": 1}, 0)
        seconds["cycles"] = time.perf_counter() - start
    if "eevee_cone" in kinds:
        from ..headless import fresh_file
        from . import physical_lamp as pl
        start = time.perf_counter()
        scene = fresh_file()
        _receiver(scene, {"extent": 1.2, "res": 8})
        pl.configure_eevee(scene, 1)
        pl.render_floor(scene)
        seconds["eevee"] = time.perf_counter() - start
    return seconds


def run_job(job, folder):
    """Run one job ``{"id", "kind", "params", "repeats", "seed"[, "single_run_above_s"]}``; maps go to ``folder``.

    A job whose first run takes longer than ``single_run_above_s`` is not repeated."""
    function = KINDS[job["kind"]]
    seconds, render_seconds, maps = [], [], []
    for repeat in range(int(job.get("repeats", 1))):
        seed = int(job.get("seed", 0)) + repeat
        start = time.perf_counter()
        image, render = function(job["params"], seed)
        image = np.asarray(image, dtype=np.float64)
        seconds.append(time.perf_counter() - start)
        render_seconds.append(render)
        path = os.path.join(folder, f"{job['id']}-r{repeat}.npy")
        np.save(path, image)
        maps.append(path)
        if seconds[-1] > float(job.get("single_run_above_s", math.inf)):
            break   # a point this slow is timed once (its row's ``repeats`` says so)
    return {"id": job["id"], "seconds": seconds, "render_seconds": render_seconds, "maps": maps,
            "load1": os.getloadavg()[0]}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    jobs_path, results_path = argv
    with open(jobs_path, encoding="utf-8") as stream:
        jobs = json.load(stream)
    folder = os.path.dirname(os.path.abspath(results_path))
    results = []
    try:
        warmup = _warm_up({job["kind"] for job in jobs})
    except Exception as error:  # noqa: BLE001 - report any engine failure as data
        warmup = {"error": f"{type(error).__name__}: {error}"}
    for job in jobs:
        try:
            result = run_job(job, folder)
        except Exception as error:  # noqa: BLE001 - a method that fails is a measured result, not a bench crash
            last = traceback.extract_tb(error.__traceback__)[-1]
            result = {"id": job["id"], "error": f"{type(error).__name__}: {error} "
                                                f"({os.path.basename(last.filename)}:{last.lineno})"}
        print(json.dumps({k: v for k, v in result.items() if k != "maps"}), file=sys.stderr, flush=True)
        results.append(result)
        with open(results_path, "w", encoding="utf-8") as stream:
            json.dump({"warmup_seconds": warmup, "results": results}, stream)
    return 0


if __name__ == "__main__":
    sys.exit(main())
