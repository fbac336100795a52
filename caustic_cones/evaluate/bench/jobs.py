"""Render jobs of the bench, run in a child process per engine family: Mitsuba's here, Blender's in
:mod:`caustic_cones.blender.bench.render_jobs`.

``python -m caustic_cones.evaluate.bench.jobs JOBS.json RESULTS.json`` runs every job of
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


def _kinds(kinds):
    """{kind: function} of the job kinds asked for: Mitsuba's here, Blender's from ``blender.bench.render_jobs``
    (imported only when asked for, so that a Mitsuba child never loads Blender's libraries)."""
    found = {"mitsuba": _mitsuba} if "mitsuba" in kinds else {}
    if kinds - {"mitsuba"}:
        from ...blender.bench import render_jobs
        found.update(render_jobs.KINDS)
    return found


def _warm_up(kinds):
    """One tiny render per engine so kernel loading / shader compilation is not billed to the first job."""
    seconds = {}
    start = time.perf_counter()
    if "mitsuba" in kinds:
        _mitsuba({"config": ("round", "none", "fifteen_inch"), "extent": 1.2, "res": 8, "spp": 1}, 0)
        seconds["mitsuba"] = time.perf_counter() - start
    if kinds - {"mitsuba"}:
        from ...blender.bench import render_jobs
        seconds.update(render_jobs.warm_up(kinds))
    return seconds


def run_job(job, folder):
    """Run one job ``{"id", "kind", "params", "repeats", "seed"[, "single_run_above_s"]}``; maps go to ``folder``.

    A job whose first run takes longer than ``single_run_above_s`` is not repeated."""
    function = _kinds({job["kind"]})[job["kind"]]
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
