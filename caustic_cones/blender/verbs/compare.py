"""`python -m caustic_cones compare --a SETUP --b SETUP --out DIR`: two lamp set-ups of one hall, with uncertainty.

The hall is built from ``--section`` (as `mosque` does) or read from ``--blend`` (a file built
by `mosque`; its lamps are replaced). Each set-up (``scene.setup.LampSetup`` text form, e.g.
``jar_fill=0,poly_fill=0``) is placed with the placement functions (no glass models, a
one-spot EEVEE bundle: only Cycles renders the lux map) and its lux map rendered in light
groups and two half-sample renders (``blender.hall.lux_map``); ``scene.compare`` turns the two
into the per-bay table with uncertainties, the difference map and the summary, written into
DIR at once. The water question:

    python -m caustic_cones compare --a jar_fill=0.5,poly_fill=0.5 --b jar_fill=0,poly_fill=0 \\
        --label-a "water (fill 0.5)" --label-b "no water" --out reports/compare/water
"""
import json
import os
import shlex
import sys
import time

from ...core import checks
from ...core.atomic import check_outputs, check_replaceable
from ...core.errors import InputError
from ...scene.lux import lux_grid
from ...scene.uncertainty import MAX_DRAWS
from .lux_map import add_render_arguments, check_render_arguments


def add_arguments(parser):
    parser.add_argument("--out", required=True, help="folder to write, replaced at once when the comparison is done; "
                        "an existing folder only if it is empty or an earlier comparison")
    parser.add_argument("--a", default="", help="set-up A as key=value,... over the placement defaults "
                                                "(keys: see caustic_cones.scene.setup; e.g. jar_fill=0.5)")
    parser.add_argument("--b", default="", help="set-up B, the same form (e.g. jar_fill=0,poly_fill=0)")
    parser.add_argument("--label-a", default="A", help="a name for set-up A in the summary")
    parser.add_argument("--label-b", default="B", help="a name for set-up B in the summary")
    parser.add_argument("--blend", default=None, help="a hall built by `mosque` (default: build --section)")
    parser.add_argument("--section", default="full", help="full | maqsura | test (default full)")
    parser.add_argument("--naves", default=None, help="A-B, 0-based inclusive (axial nave = 5)")
    parser.add_argument("--bays", type=int, default=None, help="number of bays to build")
    parser.add_argument("--first-bay", type=int, default=None, help="first bay, 0 = at the qibla wall")
    add_render_arguments(parser, samples=16, pixel_size=0.25, min_samples=2)     # split over two renders
    parser.add_argument("--draws", type=int, default=400,
                        help=f"Monte Carlo draws of the uncertainties, 20..{MAX_DRAWS} (default 400)")
    parser.add_argument("--flame-range", default="5,13",
                        help="LOW,HIGH lm a 10 lm olive-oil wick flame may really give (default 5,13; sources in "
                             "caustic_cones.scene.uncertainty); scaled to each set-up's own lumens")


def _flame_range(text):
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--flame-range: expected LOW,HIGH in lm, got {text!r}") from None
    if not (0 < low <= high < 1e4):
        raise InputError(f"--flame-range: expected 0 < LOW <= HIGH, got {text!r}")
    from ...scene.uncertainty import FLAME_NOMINAL_LUMENS

    return low / FLAME_NOMINAL_LUMENS, high / FLAME_NOMINAL_LUMENS


def run(args):
    started, cpu_started = time.perf_counter(), time.process_time()
    from ...scene.setup import LampSetup

    try:
        setups = (LampSetup.parse(args.a), LampSetup.parse(args.b))
    except ValueError as error:
        raise InputError(str(error)) from None
    flame_range = _flame_range(args.flame_range)
    checks.count("--draws", args.draws, 20, MAX_DRAWS)
    check_render_arguments(args, min_samples=2)
    if args.blend is not None and not (args.blend.endswith(".blend") and os.path.isfile(args.blend)):
        raise InputError(f"--blend: no such .blend file {args.blend!r}")
    if os.path.isfile(args.out):
        raise InputError(f"--out: {args.out!r} is a file; give a folder")
    check_outputs({"--out": args.out}, {"--blend": args.blend})
    check_replaceable(args.out)     # refused now, not after the renders
    import bpy

    from ..headless import ensure_registered, fresh_file

    if args.blend is not None:
        ensure_registered()
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
        scene = bpy.context.scene
        from ..tags import stored_plan

        lux_grid(stored_plan(scene), args.pixel_size, "--pixel-size")
    else:
        from ...scene.plan import plan_for_section
        from ..hall.build import build_mosque

        plan = plan_for_section(args.section, naves=args.naves, bays=args.bays, first_bay=args.first_bay)
        lux_grid(plan, args.pixel_size, "--pixel-size")
        scene = fresh_file(register=True)
        build_mosque(scene, plan)
    from ..hall.compare import compare_scene

    result_a, result_b, comparison, placed = compare_scene(
        scene, setups, plane_height=args.plane_height, samples=args.samples, pixel_size=args.pixel_size,
        bounces=args.bounces, draws=args.draws, flame_range=flame_range)
    from ...scene.compare import rows, write_comparison
    from ..tags import stored_plan

    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    settings = {"plane_height": args.plane_height, "pixel_size": args.pixel_size, "samples": result_a["samples"],
                "bounces": args.bounces, "smooth_m": result_a["smooth_m"], "draws": args.draws,
                "flame_range_lm": [10 * v for v in flame_range], "placed": placed,
                "render_seconds": [result_a["seconds"], result_b["seconds"]], "cpu_seconds": cpu,
                "stage_seconds": comparison["stage_seconds"]}
    command = "python -m caustic_cones compare " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if sys.argv[1:2] == ["compare"] else None
    labels = (args.label_a, args.label_b)
    try:
        import matplotlib        # the pipeline's, not Blender's: the annotated figures are the command line's
    except ImportError:
        matplotlib = None
    plan = stored_plan(scene)

    def figures(folder):
        if matplotlib is not None:
            from ...scene.lux_figure import comparison_figures

            comparison_figures(folder, result_a, result_b, comparison, labels,
                               rows(comparison["figures"], comparison["regions"]), plan)

    paths, table = write_comparison(args.out, result_a, result_b, comparison, setups, labels, settings,
                                    command=command, seconds=seconds, extra=figures)
    if matplotlib is not None:
        from ...scene.lux_figure import COMPARISON_FIGURES

        paths.update({kind: os.path.join(args.out, name) for kind, name in COMPARISON_FIGURES.items()})
    floor = table[-1]
    print(f"whole floor: A {floor['a_mean_value']:.3f} lx, B {floor['b_mean_value']:.3f} lx, "
          f"B - A {floor['difference_mean_value']:+.3f} lx ({floor['difference_mean_low']:+.3f} to "
          f"{floor['difference_mean_high']:+.3f}); >= 10 lx: A {100 * floor['a_share10_value']:.2f} %, "
          f"B {100 * floor['b_share10_value']:.2f} %")
    print(json.dumps({"out": args.out, "paths": paths, "seconds": round(seconds, 2), "cpu_seconds": round(cpu, 2),
                      "render_seconds": [round(result_a["seconds"], 2), round(result_b["seconds"], 2)],
                      "placed": placed}))
    return 0
