"""Measurements of the Córdoba scene: build time, render time against lamp count, level of detail.

    python -m caustic_cones.blender.mosque_bench build
    python -m caustic_cones.blender.mosque_bench lamps [--counts 1,10,100,300,1000] [--engines cycles,eevee]
    python -m caustic_cones.blender.mosque_bench lod [--engine cycles|eevee]

Every table states its resolution and samples. Render seconds are wall-clock
``bpy.ops.render.render`` times on this machine (CPU Cycles, EEVEE through EGL);
EEVEE's first render in a process compiles shaders, so a 1-lamp warm-up render
runs first and its time is printed apart. The LOD error is the relative L2
difference of the linear image from the full-detail render of the same engine,
``||I_lod - I_ref|| / ||I_ref||``; the Cycles noise floor is the same measure
between two full-detail renders with different seeds.
"""
import argparse
import json
import os
import time

import numpy as np

RES = (160, 90)


def _fresh_hall(section="full", total_bays=None):
    import bpy

    import caustic_cones
    from .mosque import build_mosque
    from .mosque_plan import plan_for_section

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not hasattr(bpy.types.Light, "caustic_cone"):
        caustic_cones.register()
    scene = bpy.context.scene
    stats = build_mosque(scene, plan_for_section(section, total_bays=total_bays))
    return scene, stats


def _settings(scene, engine, samples, res=RES, seed=0):
    scene.render.engine = {"cycles": "CYCLES", "eevee": "BLENDER_EEVEE"}[engine]
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.seed = seed
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.eevee.taa_render_samples = samples


def _render(scene):
    """(image, wall seconds); the process CPU seconds of the last render go to _LAST_CPU."""
    from .floor_render import render_to_array
    cpu = time.process_time()
    image, seconds = render_to_array(scene)
    _LAST_CPU[0] = time.process_time() - cpu
    return image, seconds


_LAST_CPU = [0.0]


def bench_build(args):
    rows = []
    for label, section, bays in (("test section (2 naves x 2 bays)", "test", None),
                                 ("maqsura section (3 x 4)", "maqsura", None),
                                 ("full hall of al-Hakam II (11 x 12)", "full", None),
                                 ("11 naves x 36 bays", "full", 36)):
        started = time.perf_counter()
        scene, stats = _fresh_hall(section, bays)
        rows.append((label, stats["arcade_units"], stats["faces"], stats["seconds"], time.perf_counter() - started))
    print("| section | arcade units | faces | build_mosque s | incl. fresh file s |")
    print("|---|---:|---:|---:|---:|")
    for row in rows:
        print(f"| {row[0]} | {row[1]} | {row[2]} | {row[3]:.3f} | {row[4]:.3f} |")


def _count_lights(scene):
    return sum(1 for obj in scene.objects if obj.type == "LIGHT" and not obj.hide_render)


def bench_lamps(args):
    from . import lamps_place

    counts = [int(c) for c in args.counts.split(",")]
    engines = args.engines.split(",")
    samples = {"cycles": args.cycles_samples, "eevee": args.eevee_samples}
    print(f"# full hall (11 naves x 12 bays), jar lamps (round, fill 0.5, 3 m, 10 lm) spread over the lateral bays;"
          f" {RES[0]}x{RES[1]} px, Cycles {samples['cycles']} spp (CPU, no denoising), EEVEE {samples['eevee']} spp;"
          f" load average at start {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    warm = {}
    for engine in engines:
        scene, _ = _fresh_hall()
        lamps_place.place_jar_lamps(scene, spacing=1.0, count=1)
        _settings(scene, engine, samples[engine])
        warm[engine] = _render(scene)[1]
    print("warm-up (1 lamp, first render in the process): " + ", ".join(f"{e} {s:.1f} s" for e, s in warm.items()))
    print("| lamps | light objects | place s | " + " | ".join(f"{e} render s (CPU s)" for e in engines) + " |")
    print("|---:|---:|---:|" + "---:|" * len(engines))
    for count in counts:
        scene, _ = _fresh_hall()
        started = time.perf_counter()
        lamps_place.place_jar_lamps(scene, spacing=1.0, count=count)
        place = time.perf_counter() - started
        times = []
        for engine in engines:
            _settings(scene, engine, samples[engine])
            times.append((_render(scene)[1], _LAST_CPU[0]))
        print(f"| {count} | {_count_lights(scene)} | {place:.2f} | "
              + " | ".join(f"{t:.1f} ({c:.1f})" for t, c in times) + " |", flush=True)


def _lod_scene(jar_spacing, polycandela, section="full"):
    from . import lamps_place
    scene, _ = _fresh_hall(section)
    jar = lamps_place.place_jar_lamps(scene, spacing=jar_spacing)
    poly = lamps_place.place_polycandela(scene) if polycandela else {"cones": 0}
    return scene, jar["lamps"] + poly["cones"]


def _blocks(image, block):
    """Means over block x block pixels: the LOD changes light on the scale of bays, noise is per pixel."""
    rows, cols = (image.shape[0] // block) * block, (image.shape[1] // block) * block
    return image[:rows, :cols].reshape(rows // block, block, cols // block, block).mean(axis=(1, 3))


def bench_lod(args):
    from .lamps_lod import apply_lod, clear_lod

    engine = args.engine
    samples = args.cycles_samples if engine == "cycles" else args.eevee_samples
    scene, cones = _lod_scene(args.jar_spacing, not args.no_polycandela, args.section)
    near, far = args.near, args.far
    print(f"# {args.section} section, {cones} cones (jar lamps every {args.jar_spacing} m in the lateral bays"
          f"{'' if args.no_polycandela else ' + polycandela in the axial nave'}), default camera; {engine} {samples} spp,"
          f" {RES[0]}x{RES[1]} px; error = relative L2 of {args.block}x{args.block}-pixel block means;"
          f" load average {os.getloadavg()[0]:.1f}")
    _settings(scene, engine, samples, res=(16, 9))
    _render(scene)     # warm-up at a tiny size (shader compilation)
    _settings(scene, engine, samples)
    reference, ref_seconds = _render(scene)
    ref_cpu = _LAST_CPU[0]
    variants = [("full detail (reference)", {})]
    if engine == "cycles":
        variants.append(("full detail, another seed (noise floor)", {"seed": 1}))
    variants += [
        (f"merge bays beyond {far:g} m", {"merge_beyond": far}),
        (f"merge bays beyond {near:g} m", {"merge_beyond": near}),
        ("glass only in view", {"cull_glass": True}),
        (f"glass only in view and within {far:g} m", {"cull_glass": True, "glass_beyond": far}),
    ]
    if args.quick:
        variants = [v for v in variants if v[0].startswith(("full detail (", f"merge bays beyond {far:g}"))]
    if engine == "eevee":
        variants += [(f"coarse bundles (15 %, <= 3 spots) beyond {near:g} m", {"coarse_beyond": near}),
                     (f"all: merge > {far:g} m, coarse > {near:g} m, glass in view",
                      {"merge_beyond": far, "coarse_beyond": near, "cull_glass": True})]
    else:
        variants.append((f"all: merge > {far:g} m, glass in view", {"merge_beyond": far, "cull_glass": True}))
    print("| variant | light objects rendered | render s (CPU s) | speed-up (wall) | rel. L2 error |")
    print("|---|---:|---:|---:|---:|")
    for label, options in variants:
        options = dict(options)
        seed = options.pop("seed", 0)
        clear_lod(scene)
        if options:
            apply_lod(scene, **options)
        scene.cycles.seed = seed
        if label.startswith("full detail (reference)"):
            image, seconds, cpu = reference, ref_seconds, ref_cpu
        else:
            image, seconds = _render(scene)
            cpu = _LAST_CPU[0]
        ref_blocks = _blocks(reference, args.block)
        error = float(np.linalg.norm(_blocks(image, args.block) - ref_blocks) / np.linalg.norm(ref_blocks))
        print(f"| {label} | {_count_lights(scene)} | {seconds:.1f} ({cpu:.1f}) | {ref_seconds / seconds:.2f}x |"
              f" {error:.4f} |", flush=True)
    clear_lod(scene)
    scene.cycles.seed = 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.blender.mosque_bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("build")
    lamps = sub.add_parser("lamps")
    lamps.add_argument("--counts", default="1,10,100,300,1000")
    lamps.add_argument("--engines", default="cycles,eevee")
    lod = sub.add_parser("lod")
    lod.add_argument("--engine", default="cycles", choices=("cycles", "eevee"))
    lod.add_argument("--jar-spacing", type=float, default=3.1)
    lod.add_argument("--no-polycandela", action="store_true")
    lod.add_argument("--block", type=int, default=8)
    lod.add_argument("--quick", action="store_true", help="reference, merge > FAR and the engine's combined variants")
    lod.add_argument("--section", default="full", choices=("full", "maqsura", "test"))
    lod.add_argument("--near", type=float, default=8.0, help="m: coarse bundles / the nearer merge distance")
    lod.add_argument("--far", type=float, default=15.0, help="m: merge distance")
    for p in (lamps, lod):
        p.add_argument("--cycles-samples", type=int, default=8)
        p.add_argument("--eevee-samples", type=int, default=4)
    args = parser.parse_args(argv)
    {"build": bench_build, "lamps": bench_lamps, "lod": bench_lod}[args.what](args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
