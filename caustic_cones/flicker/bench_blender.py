"""Time and memory of Build Flicker at scale (1000 lamps x 1000 frames by default).

    python -m caustic_cones.flicker.bench_blender [--lamps N] [--frames F] [--fps R]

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
import sys


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.flicker.bench_blender", description=__doc__.split("\n")[0])
    parser.add_argument("--lamps", type=int, default=1000)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--fps", type=int, default=24)
    args = parser.parse_args(argv)
    if args.lamps < 1 or args.frames < 2 or args.fps < 1:
        print("error: need --lamps >= 1, --frames >= 2, --fps >= 1", file=sys.stderr)
        return 2
    import tempfile

    import caustic_cones
    from caustic_cones.blender import flicker_ops

    caustic_cones.register()
    with tempfile.TemporaryDirectory() as folder:
        result = flicker_ops.benchmark(args.lamps, args.frames, args.fps, folder=folder)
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
