"""Measurements of the Córdoba scene: build time, render time against lamp count, level of detail.

    python -m caustic_cones.blender.bench.hall build
    python -m caustic_cones.blender.bench.hall lamps [--counts 1,10,100,300,1000] [--engines cycles,eevee]
    python -m caustic_cones.blender.bench.hall lod [--engine cycles|eevee]
    python -m caustic_cones.blender.bench.hall cutoff [--lamps 100] [--thresholds none,0.003,0.01,0.03]
    python -m caustic_cones.blender.bench.hall shadows [--lamps 100]
    python -m caustic_cones.blender.bench.hall period [--res 160x90] [--repeats 4]
    python -m caustic_cones.blender.bench.hall models [--res 320x180] [--engines cycles,eevee] [--repeats 8] [--far M]
                                                      [--eevee-lod] [--tolerance-px 0.5]

Every table states its resolution and samples. Render seconds are wall-clock
``bpy.ops.render.render`` times on this machine (CPU Cycles, EEVEE through EGL);
EEVEE's first render in a process compiles shaders, so a 1-lamp warm-up render
runs first and its time is printed apart. ``cutoff`` renders N lamps in EEVEE
with the influence distance of each EEVEE threshold (lx; ``none`` = the light's
default 100 m, the reference) and prints time and error; ``shadows`` does the
same for EEVEE's shadow settings. ``models`` renders the full hall with its 544
cones (``mosque --jar-lamps --polycandela``) without the visible lamp models and with
them (and with them beyond ``--far`` m at their far detail), interleaved, ``--repeats``
times per engine, and prints each variant's median and range and the paired ratio's
median and 95 % interval; with ``--eevee-lod`` EEVEE renders every variant with the scene's
shadows off when no light EEVEE shades with casts one, and adds the models at their far detail
beyond the distance where it is within ``--tolerance-px`` of the near one (``lamps.lod``), each
"with" variant paired with the same "without". ``cutoff`` and ``shadows`` also compare with Cycles' direct light
(max_bounces 0). The LOD and cutoff error is the relative L2
difference of the linear image from the full-detail render of the same engine,
``||I_lod - I_ref|| / ||I_ref||``; the Cycles noise floor is the same measure
between two full-detail renders with different seeds.
"""
import argparse
import os
import time

import numpy as np

RES = (160, 90)


def _fresh_hall(section="full", total_bays=None):
    from ...scene.plan import plan_for_section
    from ..hall.build import build_mosque
    from ..headless import fresh_file

    scene = fresh_file(register=True)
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
    from ..measure.floor_render import render_to_array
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


def _threshold(text):
    """'none' -> None (the light's default distance), 'default' -> the placement default, else lx."""
    from ..lamps.place import DEFAULT_EEVEE_THRESHOLD_LUX
    text = text.strip().lower()
    return None if text == "none" else DEFAULT_EEVEE_THRESHOLD_LUX if text == "default" else float(text)


def _cone_distance(scene):
    """The EEVEE influence distance of the placed lamps (m; one shared light per profile)."""
    from ..light.lights import caustic_cone_lights
    distances = {round(obj.data.caustic_cone.eevee_cutoff_distance, 2) for obj in caustic_cone_lights(scene)}
    return ", ".join(f"{d:g}" for d in sorted(distances))


def bench_lamps(args):
    from ..lamps import place as lamps_place

    threshold = _threshold(args.eevee_threshold)
    counts = [int(c) for c in args.counts.split(",")]
    engines = args.engines.split(",")
    samples = {"cycles": args.cycles_samples, "eevee": args.eevee_samples}
    print(f"# full hall (11 naves x 12 bays), jar lamps (round, fill 0.5, 3 m, 10 lm) spread over the lateral bays;"
          f" {RES[0]}x{RES[1]} px, Cycles {samples['cycles']} spp (CPU, no denoising), EEVEE {samples['eevee']} spp;"
          f" EEVEE threshold {threshold} lx{'; bundle lights without shadows' if args.no_bundle_shadows else ''};"
          f" load average at start {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    warm = {}
    for engine in engines:
        scene, _ = _fresh_hall()
        lamps_place.place_jar_lamps(scene, spacing=1.0, count=1, eevee_threshold_lux=threshold)
        _settings(scene, engine, samples[engine])
        warm[engine] = _render(scene)[1]
    print("warm-up (1 lamp, first render in the process): " + ", ".join(f"{e} {s:.1f} s" for e, s in warm.items())
          + f"; EEVEE influence distance {_cone_distance(scene)} m")
    print("| lamps | light objects | place s | " + " | ".join(f"{e} render s (CPU s)" for e in engines) + " |")
    print("|---:|---:|---:|" + "---:|" * len(engines))
    for count in counts:
        scene, _ = _fresh_hall()
        started = time.perf_counter()
        lamps_place.place_jar_lamps(scene, spacing=1.0, count=count, eevee_threshold_lux=threshold,
                                    eevee_shadows=not args.no_bundle_shadows)
        place = time.perf_counter() - started
        times = []
        for engine in engines:
            _settings(scene, engine, samples[engine])
            times.append((_render(scene)[1], _LAST_CPU[0]))
        print(f"| {count} | {_count_lights(scene)} | {place:.2f} | "
              + " | ".join(f"{t:.1f} ({c:.1f})" for t, c in times) + " |", flush=True)


def bench_cutoff(args):
    """EEVEE time and error against the influence distance's threshold, N jar lamps in the full hall."""
    from ..lamps import place as lamps_place

    thresholds = [_threshold(t) for t in args.thresholds.split(",")]
    if thresholds[0] is not None:
        thresholds.insert(0, None)      # the reference: the light's default distance
    scene, _ = _fresh_hall()
    print(f"# full hall, {args.lamps} jar lamps (round, fill 0.5, 3 m, 10 lm) spread over the lateral bays; EEVEE"
          f" {args.eevee_samples} spp, {RES[0]}x{RES[1]} px; error = relative L2 of the image or of"
          f" {args.block}x{args.block}-pixel block means; load average {os.getloadavg()[0]:.1f}")
    lamps_place.place_jar_lamps(scene, spacing=1.0, count=1)
    _settings(scene, "eevee", args.eevee_samples, res=(16, 9))
    _render(scene)     # warm-up at a tiny size (shader compilation)
    rows = []
    for threshold in thresholds:
        lamps_place.place_jar_lamps(scene, spacing=1.0, count=args.lamps, eevee_threshold_lux=threshold)
        _settings(scene, "eevee", args.eevee_samples)
        image, seconds = _render(scene)
        rows.append(("none (100 m)" if threshold is None else f"{threshold:g}", _cone_distance(scene), seconds,
                     _LAST_CPU[0], image))
    truth = _cycles_truth(scene, args)
    _print_rows("EEVEE threshold lx | influence distance m", rows, truth, args.block)


def _cycles_truth(scene, args):
    """Cycles, direct light only (EEVEE here has no indirect light either): the lamps' light as the node tree
    gives it, exact up to noise, whose floor (a second seed) is printed."""
    _settings(scene, "cycles", args.cycles_samples)
    scene.cycles.max_bounces = 0
    truth, seconds = _render(scene)
    scene.cycles.seed = 1
    second = _render(scene)[0]
    print(f"Cycles direct light, {args.cycles_samples} spp: {seconds:.1f} s; its block noise floor (second seed)"
          f" {_rel_l2(_blocks(second, args.block), _blocks(truth, args.block)):.4f}")
    return truth


def _print_rows(head, rows, truth, block):
    """rows: (label, extra column, wall s, CPU s, image); the first row is the EEVEE reference."""
    reference = rows[0][4]
    print(f"| {head} | render s (CPU s) | rel. L2 to first row | block error to first row |"
          " block error to Cycles direct |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, extra, seconds, cpu, image in rows:
        print(f"| {label} | {extra} | {seconds:.1f} ({cpu:.1f}) | {_rel_l2(image, reference):.4f} |"
              f" {_rel_l2(_blocks(image, block), _blocks(reference, block)):.4f} |"
              f" {_rel_l2(_blocks(image, block), _blocks(truth, block)):.4f} |", flush=True)


def bench_shadows(args):
    """EEVEE time and error of shadow settings, N jar lamps as placed (influence distance, shadowless weakest)."""
    import bpy

    from ..light import eevee
    from ..lamps import place as lamps_place

    scene, _ = _fresh_hall()
    print(f"# full hall, {args.lamps} jar lamps as placed (EEVEE threshold default); EEVEE {args.eevee_samples} spp,"
          f" {RES[0]}x{RES[1]} px; load average {os.getloadavg()[0]:.1f}")
    lamps_place.place_jar_lamps(scene, spacing=1.0, count=1)
    _settings(scene, "eevee", args.eevee_samples, res=(16, 9))
    _render(scene)     # warm-up at a tiny size (shader compilation)
    lamps_place.place_jar_lamps(scene, spacing=1.0, count=args.lamps)
    bundle = [bpy.data.lights[name] for name in
              sorted({obj.data.name for obj in scene.objects if eevee.BUNDLE_KEY in obj.keys()})]
    placed = {light.name: light.use_shadow for light in bundle}
    variants = [("as placed", {}), ("bundle lights without shadows", {"shadows": False}),
                ("scene shadow resolution 0.5", {"scale": 0.5}), ("shadow pool 1024 MB", {"pool": "1024"})]
    rows = []
    for label, change in variants:
        for light in bundle:
            light.use_shadow = placed[light.name] and change.get("shadows", True)
        _settings(scene, "eevee", args.eevee_samples)
        scene.eevee.shadow_resolution_scale = change.get("scale", 1.0)
        scene.eevee.shadow_pool_size = change.get("pool", "512")
        image, seconds = _render(scene)
        rows.append((label, sum(1 for light in bundle if light.use_shadow), seconds, _LAST_CPU[0], image))
    scene.eevee.shadow_resolution_scale, scene.eevee.shadow_pool_size = 1.0, "512"
    truth = _cycles_truth(scene, args)
    _print_rows("variant | shadowed bundle light data", rows, truth, args.block)


def _rel_l2(image, reference):
    return float(np.linalg.norm(image - reference) / np.linalg.norm(reference))


def _lod_scene(jar_spacing, polycandela, section="full"):
    from ..lamps import place as lamps_place
    scene, _ = _fresh_hall(section)
    jar = lamps_place.place_jar_lamps(scene, spacing=jar_spacing)
    poly = lamps_place.place_polycandela(scene) if polycandela else {"cones": 0}
    return scene, jar["lamps"] + poly["cones"]


def _blocks(image, block):
    """Means over block x block pixels: the LOD changes light on the scale of bays, noise is per pixel."""
    rows, cols = (image.shape[0] // block) * block, (image.shape[1] // block) * block
    return image[:rows, :cols].reshape(rows // block, block, cols // block, block).mean(axis=(1, 3))


def bench_lod(args):
    from ..lamps.lod import apply_lod, clear_lod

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


def _paired_ratio(ratios, confidence=0.95):
    """Median of paired ratios and the t-interval of their geometric mean: exp(mean(ln r) +- t s / sqrt(n))."""
    from scipy import stats

    logs = np.log(np.asarray(ratios, float))
    n = len(logs)
    if n < 2:
        return float(np.median(ratios)), float("nan"), float("nan")
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * logs.std(ddof=1) / np.sqrt(n)
    return float(np.median(ratios)), float(np.exp(logs.mean() - half)), float(np.exp(logs.mean() + half))


def bench_models(args):
    """Render cost of the visible lamp models in the full hall: paired, interleaved renders per engine.

    Each repeat renders every variant once, in ABBA order (forward on even repeats, backward on odd
    ones) so a load that drifts during the run biases neither; each "with" render is paired with the
    "without" render of its own repeat, and the cost is the ratio of the pair's CPU seconds. The
    interval is the 95 % t-interval of the geometric mean ratio over the repeats."""
    from ..lamps import place as lamps_place
    from ..lamps.lod import apply_lod, clear_lod, far_models_distance
    from ..lamps.models import recipe_of
    from ..tags import JAR_ROLE, POLY_ROLE, ROLE_KEY

    engines = args.engines.split(",")
    scene, _ = _fresh_hall("full")
    shadows = not args.no_bundle_shadows
    jars = lamps_place.place_jar_lamps(scene, eevee_shadows=shadows)["lamps"]
    cups = lamps_place.place_polycandela(scene, eevee_shadows=shadows)["cones"]
    res = tuple(int(v) for v in args.res.split("x"))
    seen = [o for o in scene.objects if o.get(ROLE_KEY) in (JAR_ROLE, POLY_ROLE) and o.type == "MESH"]
    meshes = {o.data.name: len(o.data.polygons) for o in seen if recipe_of(o) is not None}
    instanced = sum(len(o.data.polygons) for o in seen if recipe_of(o) is not None)
    variants = [("without lamp models", False, None), ("with lamp models", True, None)]
    if args.far is not None:
        variants.append((f"with lamp models, far detail beyond {args.far:g} m", True, args.far))
    per_engine = {engine: list(variants) for engine in engines}
    if args.eevee_lod and "eevee" in per_engine:
        _settings(scene, "eevee", args.eevee_samples, res=res)
        far = far_models_distance(scene, tolerance_px=args.tolerance_px)
        per_engine["eevee"].append((f"with lamp models, far detail beyond {far:.2f} m"
                                    f" (within {args.tolerance_px:g} px)", True, far))
    samples = {"cycles": args.cycles_samples, "eevee": args.eevee_samples}
    print(f"# full hall, {jars} jar lamps + {cups} polycandelon cups = {jars + cups} cones; {len(seen)} model objects"
          f" instancing {len(meshes)} meshes of {sum(meshes.values())} faces ({instanced} faces instanced);"
          f" {res[0]}x{res[1]} px, Cycles CPU {samples['cycles']} spp (the hall's bounces, no denoising),"
          f" EEVEE {samples['eevee']} spp (bundle lights {'with' if shadows else 'without'} shadows"
          f"{'; scene shadows off when no EEVEE-shaded light casts one' if args.eevee_lod else ''});"
          f" {args.repeats} interleaved repeats (ABBA); load average at start {os.getloadavg()[0]:.1f}"
          f" on {os.cpu_count()} cores", flush=True)

    def show(flag):
        for obj in seen:
            obj.hide_render = not flag

    results, images, shadow_change = {}, {}, None
    for engine in engines:
        variants = per_engine[engine]
        shadow_rule = args.eevee_lod and engine == "eevee"
        show(True)
        if shadow_rule:
            apply_lod(scene, eevee_shadows_when_needed=True)
            print(f"EEVEE scene shadows: {'off' if not scene.eevee.use_shadows else 'on'}", flush=True)
        _settings(scene, engine, samples[engine], res=(32, 18))
        _render(scene)          # warm-up: EEVEE compiles every material's shaders in its first frame
        if any(far is not None for _, _, far in variants):
            apply_lod(scene, far_models_beyond=0.0, eevee_shadows_when_needed=shadow_rule)
            _render(scene)      # and the far detail's materials
            clear_lod(scene)
            apply_lod(scene, eevee_shadows_when_needed=shadow_rule)
        _settings(scene, engine, samples[engine], res=res)
        for repeat in range(args.repeats):
            order = variants if repeat % 2 == 0 else variants[::-1]
            for label, models, far in order:
                show(models)
                if far is not None or shadow_rule:
                    apply_lod(scene, far_models_beyond=far, eevee_shadows_when_needed=shadow_rule)
                image, seconds = _render(scene)
                images[(engine, label)] = image
                if far is not None:
                    clear_lod(scene)
                results.setdefault((engine, label), []).append((seconds, _LAST_CPU[0]))
                print(f"{engine} repeat {repeat + 1}: {label}: {seconds:.2f} s wall, {_LAST_CPU[0]:.2f} s CPU"
                      f" (load {os.getloadavg()[0]:.1f})", flush=True)
        if shadow_rule and not scene.eevee.use_shadows:
            # what the shadow rule changes in the picture: the models at full detail with the scene's shadows on
            show(True)
            clear_lod(scene)
            shadow_change = _rel_l2(images[(engine, "with lamp models")], _render(scene)[0])
    show(True)
    clear_lod(scene)
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    print("| engine | render | CPU s median (min-max) | wall s median (min-max) | CPU ratio to without, median"
          " of pairs | 95 % interval (geometric mean) | wall ratio, median of pairs |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for engine in engines:
        variants = per_engine[engine]
        base = results[(engine, variants[0][0])]
        for label, _, _ in variants:
            runs = results[(engine, label)]
            walls, cpus = np.array([w for w, _ in runs]), np.array([c for _, c in runs])
            row = (f"| {engine} | {label} | {np.median(cpus):.2f} ({cpus.min():.2f}-{cpus.max():.2f}) |"
                   f" {np.median(walls):.2f} ({walls.min():.2f}-{walls.max():.2f}) |")
            if runs is base:
                print(row + " 1 | | 1 |")
                continue
            median, low, high = _paired_ratio([c / b for (_, c), (_, b) in zip(runs, base)])
            wall = float(np.median([w / b for (w, _), (b, _) in zip(runs, base)]))
            print(row + f" {median:.3f} | {low:.3f}-{high:.3f} | {wall:.3f} |")
    for engine in engines:
        for label, models, _ in per_engine[engine][2:]:
            print(f"{engine}: {label}: rel. L2 of the image from 'with lamp models': "
                  f"{_rel_l2(images[(engine, label)], images[(engine, 'with lamp models')]):.5f}")
    if shadow_change is not None:
        print(f"eevee: with lamp models, the scene's shadows off against on: rel. L2 of the image {shadow_change:.5f}")


def bench_period(args):
    """Render cost of the period's lamps (``data/period_lamps.toml``: jar lamp and polycandelon cup, cones from
    their drawings, models from the same drawing) against today's hall (the study's round jars and cone cups), the
    full hall with every jar lamp and polycandelon, Cycles CPU: the two set-ups placed in turn in one scene, ABBA
    over the repeats, each period render paired with the study render of its repeat (ratio of CPU seconds); after
    each placement one warm-up render is left out."""
    from ...data import PERIOD_LAMPS
    from ..lamps import place as lamps_place

    scene, _ = _fresh_hall("full")
    res = tuple(int(v) for v in args.res.split("x"))
    setups = {"study's vessels (round jars, cone cups)": {},
              "period lamps (jar_lamp, polycandelon_cup, drawn)": {
                  "jar": {"fixture": "jar_lamp", "apparatus": PERIOD_LAMPS},
                  "poly": {"fixture": "polycandelon_cup", "apparatus": PERIOD_LAMPS}}}
    placed = [None]

    def place(label):
        if placed[0] == label:
            return
        started = time.perf_counter()
        kwargs = setups[label]
        jars = lamps_place.place_jar_lamps(scene, **kwargs.get("jar", {}))["lamps"]
        cups = lamps_place.place_polycandela(scene, **kwargs.get("poly", {}))["cones"]
        placed[0] = label
        print(f"placed {label}: {jars} jar lamps + {cups} cups in {time.perf_counter() - started:.1f} s", flush=True)
        # the first render after a placement also compiles the new lights' and materials' shaders (about twice
        # a render's CPU on this machine): a warm-up render, left out of the table
        _, seconds = _render(scene)
        print(f"warm-up after placing: {seconds:.2f} s wall, {_LAST_CPU[0]:.2f} s CPU", flush=True)

    labels = list(setups)
    print(f"# full hall, {res[0]}x{res[1]} px, Cycles CPU {args.cycles_samples} spp (the hall's bounces, no denoising),"
          f" {args.repeats} interleaved repeats (ABBA); load average at start {os.getloadavg()[0]:.1f}"
          f" on {os.cpu_count()} cores", flush=True)
    _settings(scene, "cycles", args.cycles_samples, res=res)
    results = {}
    for repeat in range(args.repeats):
        for label in (labels if repeat % 2 == 0 else labels[::-1]):
            place(label)
            _, seconds = _render(scene)
            results.setdefault(label, []).append((seconds, _LAST_CPU[0]))
            print(f"repeat {repeat + 1}: {label}: {seconds:.2f} s wall, {_LAST_CPU[0]:.2f} s CPU"
                  f" (load {os.getloadavg()[0]:.1f})", flush=True)
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    print("| lamps | CPU s median (min-max) | CPU ratio to the study's, median of pairs | 95 % interval |")
    print("|---|---:|---:|---:|")
    base = results[labels[0]]
    for label in labels:
        cpus = np.array([c for _, c in results[label]])
        row = f"| {label} | {np.median(cpus):.2f} ({cpus.min():.2f}-{cpus.max():.2f}) |"
        if label == labels[0]:
            print(row + " 1 | |")
            continue
        median, low, high = _paired_ratio([c / b for (_, c), (_, b) in zip(results[label], base)])
        print(row + f" {median:.3f} | {low:.3f}-{high:.3f} |")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.blender.bench.hall", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("build")
    lamps = sub.add_parser("lamps")
    lamps.add_argument("--counts", default="1,10,100,300,1000")
    lamps.add_argument("--engines", default="cycles,eevee")
    lamps.add_argument("--eevee-threshold", default="default",
                       help="lx: EEVEE influence distance threshold of the placed lamps, 'default' (the placement"
                            " default) or 'none' (the light's 100 m)")
    lamps.add_argument("--no-bundle-shadows", action="store_true",
                       help="EEVEE bundle lights cast no shadows (their shadow maps are most of EEVEE's time)")
    cutoff = sub.add_parser("cutoff")
    cutoff.add_argument("--lamps", type=int, default=100)
    cutoff.add_argument("--thresholds", default="none,0.003,0.01,0.03")
    cutoff.add_argument("--block", type=int, default=8)
    shadows = sub.add_parser("shadows")
    shadows.add_argument("--lamps", type=int, default=100)
    shadows.add_argument("--block", type=int, default=8)
    lod = sub.add_parser("lod")
    lod.add_argument("--engine", default="cycles", choices=("cycles", "eevee"))
    lod.add_argument("--jar-spacing", type=float, default=3.1)
    lod.add_argument("--no-polycandela", action="store_true")
    lod.add_argument("--block", type=int, default=8)
    lod.add_argument("--quick", action="store_true", help="reference, merge > FAR and the engine's combined variants")
    lod.add_argument("--section", default="full", choices=("full", "maqsura", "test"))
    lod.add_argument("--near", type=float, default=8.0, help="m: coarse bundles / the nearer merge distance")
    lod.add_argument("--far", type=float, default=15.0, help="m: merge distance")
    models = sub.add_parser("models")
    models.add_argument("--res", default="320x180")
    models.add_argument("--far", type=float, default=None,
                        help="m: also render the models beyond this at their far detail")
    models.add_argument("--engines", default="cycles,eevee")
    models.add_argument("--repeats", type=int, default=8, help="interleaved repeats of every variant per engine")
    models.add_argument("--no-bundle-shadows", action="store_true",
                        help="EEVEE bundle lights cast no shadows (with them 544 cones take many minutes a frame)")
    models.add_argument("--eevee-lod", action="store_true",
                        help="EEVEE: scene shadows off when no EEVEE-shaded light casts one, and a far-detail variant")
    models.add_argument("--tolerance-px", type=float, default=0.5,
                        help="px: the far detail's largest departure from the near one on screen (--eevee-lod)")
    period = sub.add_parser("period")
    period.add_argument("--res", default="160x90")
    period.add_argument("--repeats", type=int, default=4, help="interleaved repeats of both set-ups")
    for p in (lamps, lod, cutoff, shadows, models, period):
        p.add_argument("--cycles-samples", type=int, default=8)
        p.add_argument("--eevee-samples", type=int, default=4)
    args = parser.parse_args(argv)
    {"build": bench_build, "lamps": bench_lamps, "lod": bench_lod, "cutoff": bench_cutoff,
     "shadows": bench_shadows, "models": bench_models, "period": bench_period}[args.what](args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
