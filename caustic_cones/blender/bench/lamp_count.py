"""Render cost of N Caustic Cones against N plain spot lights of the same peak intensity, per engine.

    python -m caustic_cones.blender.bench.lamp_count [--counts 1,30,100,300] [--repeats 4] [--res 64]
        [--cycles-samples 16] [--eevee-samples 1] [--profile round-none] [--engines cycles,eevee]
        [--report PATH]

Both scenes of one file hold the same white floor under an orthographic top camera and N lamps on a square grid
(``SPACING`` m apart, ``HEIGHT`` m above the floor), shadows on: the Caustic Cones as
``lights.add_caustic_cone`` makes them, and plain 180-degree spot lights (radius 0, each its own light datablock
as Shift+D makes them) of the cone's Light ▸ Power
P = 4 pi I_peak, so both have the same peak intensity I_peak = P / (4 pi). Per engine and N the two scenes are
rendered in ``repeats`` rounds, A B on even rounds and B A on odd ones (a load that drifts over a round falls on
both alike), after one untimed render of each (EEVEE compiles its shaders there). Each cell is the median over
the rounds of the per-round ratio of this process's CPU seconds (every render thread: robust to other programs
on the machine), smallest and largest in brackets; wall seconds of the cone scene beside it. "light objects"
counts the light objects each engine's render sees (``hide_render`` as that engine's render evaluates it).
"""
import argparse
import math
import os
import time

import numpy as np

from ...core.atomic import write_text

HEIGHT = 3.0        # m, lamp above the floor
SPACING = 1.0       # m, between neighbouring lamps
ENGINES = ("cycles", "eevee")


def _timed(scene):
    from ..measure.floor_render import render_to_array
    cpu = time.process_time()
    _, wall = render_to_array(scene)
    return time.process_time() - cpu, wall


def _grid(count):
    side = max(1, math.ceil(math.sqrt(count)))
    offset = (side - 1) * SPACING / 2.0
    return side, [(index % side * SPACING - offset, index // side * SPACING - offset, HEIGHT)
                  for index in range(count)]


def build(count, profile, res):
    """(cone scene, spot scene) of one fresh file, ``count`` lamps each."""
    import bpy
    from ..headless import fresh_file
    from ..light import lights
    from ..measure.floor_render import setup_floor_scene
    fresh_file()
    side, points = _grid(count)
    extent = side * SPACING + 2.0 * HEIGHT
    scenes = []
    for name in ("caustic cones", "plain spots"):
        scene = bpy.data.scenes.new(name)
        setup_floor_scene(scene, extent=extent, res=res, tilt_rad=0.0, engine="cycles", samples=1)
        scenes.append(scene)
    cone_scene, spot_scene = scenes
    power = None
    for index, point in enumerate(points):
        cone = lights.add_caustic_cone(cone_scene, profile, location=point, name=f"cone {index}")
        power = cone.data.energy
    for index, point in enumerate(points):     # each its own light, as Shift+D duplicates one
        data = bpy.data.lights.new(f"plain spot {index}", "SPOT")
        data.energy, data.spot_size, data.spot_blend, data.shadow_soft_size = power, math.pi, 0.0, 0.0
        data.use_shadow = True
        spot = bpy.data.objects.new(f"plain spot {index}", data)
        spot.location = point
        spot_scene.collection.objects.link(spot)
    return cone_scene, spot_scene


def rendered_lights(scene):
    """Light objects a final render of ``scene`` includes: those whose ``hide_render`` is off as ``scene``'s
    depsgraph evaluates it (its drivers read ``scene``'s engine)."""
    depsgraph = scene.view_layers[0].depsgraph
    depsgraph.update()
    return sum(1 for instance in depsgraph.object_instances
               if instance.object.type == "LIGHT" and not instance.object.hide_render)


def measure(count, profile, res, samples, repeats, engines=ENGINES):
    """{engine: (cone/spot CPU ratios per round, cone wall s per round, light objects (cone, spot))}."""
    from ..measure.floor_render import configure_render
    cone_scene, spot_scene = build(count, profile, res)
    results = {}
    for engine in engines:
        for scene in (cone_scene, spot_scene):
            configure_render(scene, res=res, engine=engine, samples=samples[engine])
            _timed(scene)       # untimed: EEVEE compiles shaders in its first frame of a scene
        counted = (rendered_lights(cone_scene), rendered_lights(spot_scene))
        ratios, walls = [], []
        for round_index in range(repeats):
            order = ((cone_scene, spot_scene) if round_index % 2 == 0 else (spot_scene, cone_scene))
            times = {scene.name: _timed(scene) for scene in order}
            ratios.append(times[cone_scene.name][0] / times[spot_scene.name][0])
            walls.append(times[cone_scene.name][1])
        results[engine] = (ratios, walls, counted)
    return results


def _cell(ratios):
    ratios = np.asarray(ratios)
    return f"{np.median(ratios):.2f}× ({ratios.min():.2f}–{ratios.max():.2f})"


def table(counts, profile, res, samples, repeats, engines=ENGINES, log=print):
    load = os.getloadavg()[0]
    started = time.perf_counter()
    rows = []
    for count in counts:
        result = measure(count, profile, res, samples, repeats, engines)
        cells = []
        for engine in ENGINES:
            if engine not in result:
                cells.append("– | – | –")
                continue
            ratios, walls, (cones, spots) = result[engine]
            cells.append(f"{_cell(ratios)} | {np.median(walls):.1f} | {cones} / {spots}")
        rows.append(f"| {count} | " + " | ".join(cells) + " |")
        log(rows[-1])
    command = (f"python -m caustic_cones.blender.bench.lamp_count --counts {','.join(map(str, counts))}"
               f" --repeats {repeats} --res {res} --cycles-samples {samples['cycles']}"
               f" --eevee-samples {samples['eevee']} --profile {profile} --engines {','.join(engines)}")
    return "\n".join([
        "# Render cost of N Caustic Cones against N plain spot lights",
        "",
        f"`{command}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.perf_counter() - started:.0f} s,"
        f" load average {load:.1f} at the start on {os.cpu_count()} cores. Built-in `{profile}`, lamps {HEIGHT:g} m"
        f" over a white floor, {SPACING:g} m apart, shadows on; {res}² px, Cycles CPU {samples['cycles']} spp"
        f" (no denoising), EEVEE {samples['eevee']} spp. Cone / spot: median over {repeats} interleaved rounds"
        " (ABBA) of the per-round CPU-second ratio, range in brackets; light objects: those each engine's render"
        " includes, cone scene / spot scene.",
        "",
        "| lamps | Cycles cone / spot | Cycles cone wall s | Cycles light objects | EEVEE cone / spot |"
        " EEVEE cone wall s | EEVEE light objects |",
        "|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
    ])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="1,30,100,300")
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--res", type=int, default=64)
    parser.add_argument("--cycles-samples", type=int, default=16)
    parser.add_argument("--eevee-samples", type=int, default=1)
    parser.add_argument("--profile", default="round-none", help="a built-in profile name")
    parser.add_argument("--engines", default=",".join(ENGINES))
    parser.add_argument("--report", metavar="PATH", help="also write the Markdown table to PATH")
    args = parser.parse_args(argv)
    try:
        counts = [int(value) for value in args.counts.split(",")]
    except ValueError:
        parser.error(f"--counts: comma-separated whole numbers, got {args.counts!r}")
    if min(counts + [args.repeats, args.res, args.cycles_samples, args.eevee_samples]) < 1:
        parser.error("--counts, --repeats, --res, --cycles-samples and --eevee-samples must be >= 1")
    engines = tuple(args.engines.split(","))
    if not set(engines) <= set(ENGINES):
        parser.error(f"--engines: a comma-separated subset of {','.join(ENGINES)}, got {args.engines!r}")
    from ...lamp_profiles.builtins import builtin_names
    if args.profile not in builtin_names():
        parser.error(f"--profile: {args.profile!r} is not a built-in ({', '.join(builtin_names())})")
    from .. import unregister
    from ..headless import ensure_registered
    ensure_registered()
    samples = {"cycles": args.cycles_samples, "eevee": args.eevee_samples}
    text = table(counts, args.profile, args.res, samples, args.repeats, engines,
                 log=lambda row: print(row, flush=True))
    if args.report:
        write_text(args.report, text)
    print(text)
    unregister()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
