"""Accuracy and render cost of the Caustic Cone light against a plain spot light.

    .venv/bin/python -m caustic_cones.blender.light_bench [--res 256] [--samples 64] [--repeat 3]

For each engine (Cycles, EEVEE) and test profile (flat, ring, peak at 20 deg)
it renders the floor map (apex 0.381 m over a 1.2 m square) and prints the
relative L2 error against E = I(theta) cos^3(theta) / h^2, and the best-of-
``repeat`` render time of the Caustic Cone next to that of a plain 180-degree
spot light of the same height at the same samples (same floor, camera,
settings). Prints one table row per case.
"""
import argparse
import math

import numpy as np

from ..core.planes import floor_map
from ..profiles import analytic

HEIGHT, EXTENT = 0.381, 1.2


def _render_best(scene, repeat):
    from .floor_render import render_to_array
    best, pixels = math.inf, None
    for _ in range(repeat):
        pixels, seconds = render_to_array(scene)
        best = min(best, seconds)
    return pixels, best


def _scene(engine, res, samples):
    import bpy
    from .floor_render import setup_floor_scene
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=res, tilt_rad=0.0, engine=engine, samples=samples)
    return scene


def plain_spot_seconds(engine, res, samples, repeat):
    import bpy
    scene = _scene(engine, res, samples)
    data = bpy.data.lights.new("plain spot", "SPOT")
    data.energy, data.spot_size, data.spot_blend, data.shadow_soft_size = 10.0, math.pi, 0.0, 0.0
    obj = bpy.data.objects.new("plain spot", data)
    obj.location = (0.0, 0.0, HEIGHT)
    scene.collection.objects.link(obj)
    return _render_best(scene, repeat)[1]


def caustic_cone_case(engine, name, res, samples, repeat):
    from . import lights
    scene = _scene(engine, res, samples)
    obj = lights.add_caustic_cone(scene, name, power=1.0, location=(0.0, 0.0, HEIGHT))
    pixels, seconds = _render_best(scene, repeat)
    expected = floor_map(analytic.test_profile(name), HEIGHT, extent=EXTENT, res=res)
    error = float(np.linalg.norm(math.pi * pixels - expected) / np.linalg.norm(expected))
    return error, seconds, obj.data.caustic_cone.bundle_size


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--res", type=int, default=256)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--engines", default="cycles,eevee")
    args = parser.parse_args(argv)
    import caustic_cones
    caustic_cones.register()
    print(f"res {args.res}, samples {args.samples}, best of {args.repeat}; apex {HEIGHT} m, extent {EXTENT} m")
    print(f"{'engine':7} {'profile':12} {'rel L2':>8} {'EEVEE lights':>12} {'cone s':>8} {'spot s':>8} {'ratio':>6}")
    for engine in args.engines.split(","):
        if engine == "eevee":
            plain_spot_seconds(engine, 16, 1, 1)    # the first EEVEE render compiles shaders
        spot = plain_spot_seconds(engine, args.res, args.samples, args.repeat)
        for name in analytic.TEST_PROFILES:
            error, seconds, count = caustic_cone_case(engine, name, args.res, args.samples, args.repeat)
            print(f"{engine:7} {name:12} {100 * error:7.3f}% {count:12d} {seconds:8.3f} {spot:8.3f} "
                  f"{seconds / spot:6.2f}", flush=True)
    caustic_cones.unregister()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
