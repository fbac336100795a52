"""Time and memory of Build Flicker at scale (1000 lamps x 1000 frames by default).

    python -m caustic_cones.blender.bench.flicker [--lamps N] [--frames F] [--fps R]

Creates N Caustic Cone lights (``lights.add_caustic_cone``, built-in 'test_ring',
each with its Cycles node tree and EEVEE spot bundle) in a fresh bpy file, runs
``build_flicker`` with the built-in candle model over frames 1..F at R fps (power keys
on every light plus a drawn flame per lamp: scale x/y/z and lean angle keys),
and prints one table: light-creation time (not part of Build), Build time (wall clock
and this process's CPU time: the machine may be shared), one frame change (drivers of
every bundle evaluated), Clear time, resident-memory growth during
Build, and the .blend size Build adds (file saved before and after).  Needs bpy.
"""
import argparse
import math
import os
import sys
import time

import bpy

from ..headless import ensure_registered, fresh_file
from ..flicker.build import MADE_KEY, build_flicker, clear_flicker, load_flicker_model
from ..light import lights


def _rss_mb():
    with open("/proc/self/statm") as handle:          # Linux; only the benchmark needs it
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def benchmark(lamps=1000, frames=1000, fps=24, profile="test_ring", folder=None):
    """Build Flicker on ``lamps`` fresh Caustic Cones x ``frames`` frames: a dict of timings (s),
    resident memory growth (MB) and the .blend size it adds (MB).  Resets the file first."""
    import resource                                    # Unix only: not imported by the add-on itself

    scene = fresh_file()
    scene.render.fps, scene.render.fps_base = int(fps), 1.0
    scene.frame_start, scene.frame_end = 1, int(frames)
    started = time.perf_counter()
    side = int(math.ceil(math.sqrt(lamps)))
    objects = [lights.add_caustic_cone(scene, profile, location=(0.5 * (i % side), 0.5 * (i // side), 2.0),
                                       name=f"Lamp {i:04d}") for i in range(lamps)]
    setup = time.perf_counter() - started
    folder = folder or bpy.app.tempdir
    before_path, after_path = os.path.join(folder, "flicker_before.blend"), os.path.join(folder, "flicker_after.blend")
    bpy.ops.wm.save_as_mainfile(filepath=before_path, copy=True)
    model = load_flicker_model("")
    rss_before = _rss_mb()
    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    started, cpu_started = time.perf_counter(), time.process_time()
    build_flicker(scene, objects, model, seed=1)
    build_seconds, build_cpu = time.perf_counter() - started, time.process_time() - cpu_started
    rss_after = _rss_mb()
    peak_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    started = time.perf_counter()
    scene.frame_set(frames // 2)
    frame_seconds = time.perf_counter() - started
    bpy.ops.wm.save_as_mainfile(filepath=after_path, copy=True)
    added = (os.path.getsize(after_path) - os.path.getsize(before_path)) / 2 ** 20
    keys = sum(len(fc.keyframe_points) for action in bpy.data.actions if action.get(MADE_KEY)
               for layer in action.layers for strip in layer.strips for bag in strip.channelbags
               for fc in bag.fcurves)
    started, cpu_started = time.perf_counter(), time.process_time()
    clear_flicker(objects)
    clear_seconds, clear_cpu = time.perf_counter() - started, time.process_time() - cpu_started
    for path in (before_path, after_path):
        os.remove(path)
    return {"lamps": lamps, "frames": frames, "keys": keys, "setup_s": setup, "build_s": build_seconds, "build_cpu_s": build_cpu, "clear_cpu_s": clear_cpu,
            "frame_change_s": frame_seconds, "clear_s": clear_seconds, "rss_growth_mb": rss_after - rss_before,
            "peak_rss_growth_mb": max(peak_after - peak_before, 0.0), "blend_added_mb": added}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.blender.bench.flicker", description=__doc__.split("\n")[0])
    parser.add_argument("--lamps", type=int, default=1000)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--fps", type=int, default=24)
    args = parser.parse_args(argv)
    if args.lamps < 1 or args.frames < 2 or args.fps < 1:
        print("error: need --lamps >= 1, --frames >= 2, --fps >= 1", file=sys.stderr)
        return 2
    import tempfile

    ensure_registered()
    with tempfile.TemporaryDirectory() as folder:
        result = benchmark(args.lamps, args.frames, args.fps, folder=folder)
    rows = [("lamps x frames", f"{result['lamps']} x {result['frames']}"),
            ("keyframes written", f"{result['keys']:,}"),
            ("create lights (setup, not Build)", f"{result['setup_s']:.2f} s"),
            ("Build Flicker (wall / CPU)", f"{result['build_s']:.2f} s / {result['build_cpu_s']:.2f} s"),
            ("one frame change (wall)", f"{result['frame_change_s']:.2f} s"),
            ("Clear Flicker (wall / CPU)", f"{result['clear_s']:.2f} s / {result['clear_cpu_s']:.2f} s"),
            ("resident memory growth (Build)", f"{result['rss_growth_mb']:.0f} MB"),
            ("peak memory growth (Build)", f"{result['peak_rss_growth_mb']:.0f} MB"),
            (".blend size added", f"{result['blend_added_mb']:.1f} MB")]
    width = max(len(name) for name, _ in rows)
    print(f"| {'quantity':<{width}} | value |")
    print(f"|{'-' * (width + 2)}|-------|")
    for name, value in rows:
        print(f"| {name:<{width}} | {value} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
