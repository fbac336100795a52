"""Accuracy and render cost of the Caustic Cone light against a plain spot light.

    .venv/bin/python -m caustic_cones.blender.bench.light [--res 256] [--samples 64] [--repeat 5]
    .venv/bin/python -m caustic_cones.blender.bench.light --lamps 1,10,100,1000


For each engine (Cycles, EEVEE) and test profile (flat, ring, peak at 20 deg)
it renders the floor map (apex 0.381 m over a 1.2 m square) and prints the
relative L2 error against E = I(theta) cos^3(theta) / h^2, and the render cost
of the Caustic Cone next to that of a plain 180-degree spot light of the same
height at the same samples (same floor, camera and settings, in a second scene
of the same file). The two are rendered alternately ``repeat`` times and the
best of each is kept, as CPU seconds of this process (all render threads:
robust to other programs sharing the machine) and wall seconds. ``--unlinked`` adds
the cone with its profile unlinked from the Emission (ratio to the spot): a constant
emission, which Cycles evaluates without running the light's shader, so the
difference to the cone is what evaluating the node tree costs. ``--near`` (Cycles) adds, in the same
process and the same alternation, the cone with Near Surfaces on (its I(theta, d) table made before the
timing) and a plain point light of the same Light ▸ Power (the cone's 4 pi x peak W, radius 0, no node
tree): the columns ``near/pt``, ``cone/pt`` and ``near/cone`` are their CPU ratios (the cost goal,
``COST_GOAL``: the Caustic Cone <= 1.1 x the plain point light).

``--report PATH`` (what ``make bench`` runs) writes the cost table as Markdown: per engine and
test profile the median over the rounds of the per-round CPU ratio (each round renders every scene once, so
a ratio compares renders seconds apart) with its smallest and largest value; Cycles: the cone, the cone
with Near Surfaces and the plain point light of the same Light Power; EEVEE: the cone (its spot bundle)
against the plain spot. The goal: the Cycles cone <= 1.1 x the point light, EEVEE within what it was.

``--lamps`` instead times creating N Caustic Cones with ``lights.add_caustic_cone``
in a fresh file (built-in profile, a grid of lamps), as a table of N, total and
per-lamp seconds (CPU and wall), then one depsgraph update with the repair handler
and adding one more lamp to the full scene: all three must stay flat per lamp as N
grows (creation linear in N).
"""
import argparse
import math
import os
import time

import numpy as np

from ...core.atomic import write_text
from ...core.planes import profile_floor_map
from ...lamp_profiles import analytic

HEIGHT, EXTENT = 0.381, 1.2
COST_GOAL = 1.1           # the goal: Cycles cone / plain point light at equal samples


def _timed_render(scene):
    from ..measure.floor_render import render_to_array
    cpu = time.process_time()
    pixels, wall = render_to_array(scene)
    return pixels, time.process_time() - cpu, wall


def _floor_scene(name, engine, res, samples):
    import bpy
    from ..measure.floor_render import setup_floor_scene
    scene = bpy.data.scenes.new(name)
    setup_floor_scene(scene, extent=EXTENT, res=res, tilt_rad=0.0, engine=engine, samples=samples)
    return scene


def compare(engine, profile_name, res, samples, repeat, unlinked=None, near=None, rounds=None):
    """(relative L2, bundle size, best cone cpu s, best spot cpu s, best cone wall s, best spot wall s).

    The scenes are rendered in rounds, in one order and then the reverse (A B B A: a slow-down that drifts
    over a round falls on both sides alike); ``rounds``: a dict that receives {scene key: [cpu s per round]}.

    ``unlinked``: a dict that receives the best CPU seconds of a third scene, the same cone
    with its Emission strength unlinked (constant): the cost of evaluating the node tree.
    ``near``: a dict that receives the best CPU seconds of the cone with Near Surfaces on ("near") and of a
    plain point light of the cone's Light Power ("point"), and the near light's relative L2 ("near_error").
    """
    import bpy
    from ..headless import fresh_file
    from ..light import lights
    fresh_file()
    spot_scene = _floor_scene("plain spot", engine, res, samples)
    data = bpy.data.lights.new("plain spot", "SPOT")
    data.energy, data.spot_size, data.spot_blend, data.shadow_soft_size = 10.0, math.pi, 0.0, 0.0
    spot = bpy.data.objects.new("plain spot", data)
    spot.location = (0.0, 0.0, HEIGHT)
    spot_scene.collection.objects.link(spot)
    cone_scene = _floor_scene("caustic cone", engine, res, samples)
    cone = lights.add_caustic_cone(cone_scene, profile_name, power=1.0, location=(0.0, 0.0, HEIGHT))
    if engine == "eevee":
        _timed_render(spot_scene)      # the first EEVEE render compiles shaders
        _timed_render(cone_scene)
    scenes = [("spot", spot_scene), ("cone", cone_scene)]
    if unlinked is not None and engine == "cycles":
        constant_scene = _floor_scene("cone, constant emission", engine, res, samples)
        constant = lights.add_caustic_cone(constant_scene, profile_name, power=1.0, location=(0.0, 0.0, HEIGHT))
        tree = constant.data.node_tree
        tree.links.remove(tree.nodes["Caustic Cone Emission"].inputs["Strength"].links[0])
        scenes.append(("constant", constant_scene))
    if near is not None and engine == "cycles":
        near_scene = _floor_scene("caustic cone, near surfaces", engine, res, samples)
        near_cone = lights.add_caustic_cone(near_scene, profile_name, power=1.0, location=(0.0, 0.0, HEIGHT))
        near_cone.data.caustic_cone.near_surfaces = True
        point_scene = _floor_scene("plain point", engine, res, samples)
        point_data = bpy.data.lights.new("plain point", "POINT")
        point_data.energy, point_data.shadow_soft_size = cone.data.energy, 0.0
        point = bpy.data.objects.new("plain point", point_data)
        point.location = (0.0, 0.0, HEIGHT)
        point_scene.collection.objects.link(point)
        scenes += [("near", near_scene), ("point", point_scene)]
    best = {key: [math.inf, math.inf] for key, _ in scenes}
    per_round = {key: [] for key, _ in scenes}
    near_pixels = None
    pixels = None
    for index in range(repeat):
        for key, scene in scenes if index % 2 == 0 else scenes[::-1]:
            image, cpu, wall = _timed_render(scene)
            best[key] = [min(best[key][0], cpu), min(best[key][1], wall)]
            per_round[key].append(cpu)
            if key == "cone":
                pixels = image
            elif key == "near":
                near_pixels = image
    expected = profile_floor_map(analytic.test_profile(profile_name), HEIGHT, extent=EXTENT, res=res)
    error = float(np.linalg.norm(math.pi * pixels - expected) / np.linalg.norm(expected))
    if rounds is not None:
        rounds.update(per_round)
    if "constant" in best:
        unlinked["cpu"] = best["constant"][0]
    if "near" in best:
        near.update(near=best["near"][0], point=best["point"][0],
                    near_error=float(np.linalg.norm(math.pi * near_pixels - expected) / np.linalg.norm(expected)))
    return error, cone.data.caustic_cone.bundle_size, best["cone"][0], best["spot"][0], best["cone"][1], \
        best["spot"][1]


def creation_times(count, profile_name="test_ring"):
    """(cpu s, wall s) to add ``count`` cones, (cpu, wall) of the next depsgraph update, (cpu, wall) of one more."""
    import bpy
    from ..headless import fresh_file
    from ..light import lights
    fresh_file()
    scene = bpy.context.scene
    side = max(1, math.ceil(math.sqrt(count)))

    def add(index):
        lights.add_caustic_cone(scene, profile_name, power=1.0,
                                location=(index % side * 1.5, index // side * 1.5, 3.0))

    cpu, wall = time.process_time(), time.perf_counter()
    for index in range(count):
        add(index)
    created = time.process_time() - cpu, time.perf_counter() - wall
    cpu, wall = time.process_time(), time.perf_counter()
    bpy.context.view_layer.update()        # runs the depsgraph_update_post repair handler
    updated = time.process_time() - cpu, time.perf_counter() - wall
    cpu, wall = time.process_time(), time.perf_counter()
    add(count)
    bpy.context.view_layer.update()
    one_more = time.process_time() - cpu, time.perf_counter() - wall
    return created, updated, one_more


def _ratio(numerator, denominator):
    """(median, smallest, largest) over the rounds of numerator_i / denominator_i (CPU s of one round)."""
    ratios = np.asarray(numerator) / np.asarray(denominator)
    return float(np.median(ratios)), float(ratios.min()), float(ratios.max())


def _cell(ratio):
    median, low, high = ratio
    return f"{median:.3f} ({low:.3f}–{high:.3f})"


def cost_report(res, samples, repeat, eevee_res, eevee_samples):
    """The Markdown cost table (see the module docstring); renders every test profile in both engines."""
    load = os.getloadavg()[0]
    started = time.perf_counter()
    cycles_rows, eevee_rows = [], []
    for name in analytic.TEST_PROFILES:
        near, rounds = {}, {}
        error, _, _, _, _, _ = compare("cycles", name, res, samples, repeat, near=near, rounds=rounds)
        cone_point = _ratio(rounds["cone"], rounds["point"])
        cycles_rows.append(f"| {name} | {100 * error:.3f} % | {100 * near['near_error']:.3f} % | "
                           f"{_cell(cone_point)} | {_cell(_ratio(rounds['near'], rounds['point']))} | "
                           f"{_cell(_ratio(rounds['near'], rounds['cone']))} | "
                           f"{'yes' if cone_point[0] <= COST_GOAL else 'no'} |")
    for name in analytic.TEST_PROFILES:
        rounds = {}
        error, count, _, _, _, _ = compare("eevee", name, eevee_res, eevee_samples, repeat, rounds=rounds)
        eevee_rows.append(f"| {name} | {100 * error:.3f} % | {count} | {_cell(_ratio(rounds['cone'], rounds['spot']))} |")
    command = (f"python -m caustic_cones.blender.bench.light --report reports/bench/light_cost.md --res {res} "
               f"--samples {samples} --repeat {repeat} --eevee-res {eevee_res} --eevee-samples {eevee_samples}")
    return "\n".join([
        "# Render cost of the Caustic Cone light at equal samples (issue 17, item 4)",
        "",
        f"Written by `make bench` (`{command}`), {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{time.perf_counter() - started:.0f} s, load average {load:.1f} at the start (2 cores). One lamp "
        f"{HEIGHT} m over a {EXTENT} m floor, the test profiles of `lamp_profiles.analytic`; each cell: the "
        f"median over {repeat} rounds of the per-round ratio of CPU seconds of this process (all render "
        "threads), smallest and largest in brackets; a round renders every scene once, in one order and then "
        "the reverse. rel. L2: the rendered floor against I(theta) cos^3(theta) / h^2.",
        "",
        f"Cycles, {res}² at {samples} spp. **cone**: the Caustic Cone as the add-on makes it (Float Curve "
        "profile); **near**: the same with Near Surfaces on (the I(theta, d) table, `lamp_profiles.light_table`); "
        "**point**: a plain point light of the cone's Light Power, radius 0, no node tree. Goal: cone / point "
        f"<= {COST_GOAL}.",
        "",
        "| profile | rel. L2 cone | rel. L2 near | cone / point | near / point | near / cone | goal met |",
        "|---|---|---|---|---|---|---|",
        *cycles_rows,
        "",
        f"EEVEE, {eevee_res}² at {eevee_samples} samples (its first render, which compiles the shaders, not "
        "timed). The cone is its spot bundle (lights at the 2 % tolerance); **spot**: a plain 180° spot light. "
        "Goal: within what it was (0.95–1.11× in the README's earlier run).",
        "",
        "| profile | rel. L2 cone | bundle lights | cone / spot |",
        "|---|---|---|---|",
        *eevee_rows,
        "",
    ])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--res", type=int, default=256)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--engines", default="cycles,eevee")
    parser.add_argument("--unlinked", action="store_true",
                        help="Cycles: also time the cone with its profile unlinked (what evaluating the tree costs)")
    parser.add_argument("--near", action="store_true",
                        help="Cycles: also time the cone with Near Surfaces on and a plain point light of its power")
    parser.add_argument("--report", metavar="PATH",
                        help="write the Markdown cost table (Cycles cone, near, point; EEVEE cone, spot) to PATH")
    parser.add_argument("--eevee-res", type=int, default=64, help="--report: EEVEE map resolution (default 64)")
    parser.add_argument("--eevee-samples", type=int, default=16, help="--report: EEVEE samples (default 16)")
    parser.add_argument("--lamps", default=None,
                        help="comma-separated lamp counts: time creating that many cones instead of rendering")
    args = parser.parse_args(argv)
    if min(args.repeat, args.res, args.samples, args.eevee_res, args.eevee_samples) < 1:
        parser.error("--repeat, --res, --samples, --eevee-res and --eevee-samples must be >= 1")
    from .. import unregister
    from ..headless import ensure_registered
    ensure_registered()
    if args.lamps:
        print(f"{'lamps':>6} {'create cpu':>10} {'wall':>8} {'ms/lamp cpu':>11} {'ms/lamp wall':>12} "
              f"{'update ms':>9} {'+1 lamp ms':>10}")
        for count in (int(value) for value in args.lamps.split(",")):
            (cpu, wall), (update_cpu, _), (one_cpu, _) = creation_times(count)
            print(f"{count:6d} {cpu:10.2f} {wall:8.2f} {1e3 * cpu / count:11.2f} {1e3 * wall / count:12.2f} "
                  f"{1e3 * update_cpu:9.1f} {1e3 * one_cpu:10.1f}", flush=True)
        unregister()
        return 0
    if args.report:
        text = cost_report(args.res, args.samples, args.repeat, args.eevee_res, args.eevee_samples)
        write_text(args.report, text)
        print(text)
        unregister()
        return 0
    print(f"res {args.res}, samples {args.samples}, best of {args.repeat}; apex {HEIGHT} m, extent {EXTENT} m")
    print(f"{'engine':7} {'profile':12} {'rel L2':>8} {'lights':>6} {'cone cpu':>9} {'spot cpu':>9} {'ratio':>6}"
          f" {'cone wall':>9} {'spot wall':>9} {'ratio':>6}" + (f" {'const cpu rat':>13}" if args.unlinked else "")
          + (f" {'near rel L2':>11} {'near cpu':>9} {'point cpu':>9} {'near/pt':>7} {'cone/pt':>7} {'near/cone':>9}"
             if args.near else ""))
    for engine in args.engines.split(","):
        for name in analytic.TEST_PROFILES:
            unlinked = {} if args.unlinked else None
            near = {} if args.near else None
            error, count, cone_cpu, spot_cpu, cone_wall, spot_wall = compare(engine, name, args.res, args.samples,
                                                                             args.repeat, unlinked, near)
            constant = f" {unlinked['cpu'] / spot_cpu:13.3f}" if unlinked else ""
            if near:
                constant += (f" {100 * near['near_error']:10.3f}% {near['near']:9.3f} {near['point']:9.3f} "
                             f"{near['near'] / near['point']:7.3f} {cone_cpu / near['point']:7.3f} "
                             f"{near['near'] / cone_cpu:9.3f}")
            print(f"{engine:7} {name:12} {100 * error:7.3f}% {count:6d} {cone_cpu:9.3f} {spot_cpu:9.3f} "
                  f"{cone_cpu / spot_cpu:6.3f} {cone_wall:9.3f} {spot_wall:9.3f} {cone_wall / spot_wall:6.3f}{constant}",
                  flush=True)
    unregister()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
