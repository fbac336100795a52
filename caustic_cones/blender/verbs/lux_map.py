"""`python -m caustic_cones lux-map SCENE.blend --plane-height 0.8`: reading light of the Córdoba hall.

Writes OUT.exr (lux, float32, row 0 at +y of the hall), OUT.png (one colour per
isolux band 1/5/10/20/50/100 lx, black isolux lines, legend strip),
OUT_annotated.png (labelled isolux lines, bay grid, reading thresholds; when matplotlib exists) and
OUT_bays.csv (min/mean/max per bay, and each bay mean's uncertainty: flame, fitted profile,
render noise, their combination and a 95 % interval; the readable share's interval), and
prints the per-bay table and one JSON line. Method and calibration:
:mod:`caustic_cones.blender.hall.lux_map`; uncertainty: :mod:`caustic_cones.scene.uncertainty`.
"""
import json
import os
import sys

from ...core import checks
from ...core.atomic import check_file_target, check_outputs, staged_files
from ...core.checks import HEIGHT_RANGE_M, MAX_BOUNCES, MAX_RENDER_SAMPLES
from ...core.errors import InputError
from ...core.stdio import captured
from ...scene.lux import MAX_LUX_PIXELS, MAX_PIXEL_M, MIN_PIXEL_M, lux_grid


def add_render_arguments(parser, samples, pixel_size, min_samples=1):
    """--plane-height, --samples, --pixel-size, --bounces of a lux map render (lux-map, compare), with their
    bounds (checked by :func:`check_render_arguments`)."""
    parser.add_argument("--plane-height", type=float, default=0.8, help="m; 0.45 seated, 0.8 standing (default)")
    parser.add_argument("--samples", type=int, default=samples,
                        help=f"Cycles samples per pixel, {min_samples}..{MAX_RENDER_SAMPLES} (default {samples})")
    parser.add_argument("--pixel-size", type=float, default=pixel_size,
                        help=f"m per pixel, {MIN_PIXEL_M:g}..{MAX_PIXEL_M:g}, at most {MAX_LUX_PIXELS} pixels in all "
                        f"(default {pixel_size:g})")
    parser.add_argument("--bounces", type=int, default=4,
                        help=f"light bounces counted, 0..{MAX_BOUNCES} (0 = direct light only)")


def check_render_arguments(args, min_samples=1):
    checks.in_range("--pixel-size", args.pixel_size, MIN_PIXEL_M, MAX_PIXEL_M, unit=" m")
    checks.count("--samples", args.samples, min_samples, MAX_RENDER_SAMPLES)
    checks.count("--bounces", args.bounces, 0, MAX_BOUNCES)


def add_arguments(parser):
    parser.add_argument("blend", help="a scene built by `mosque` (with lamps)")
    add_render_arguments(parser, samples=64, pixel_size=0.1)
    parser.add_argument("--out", default=None, help="output prefix FOLDER/NAME: writes NAME.exr, NAME.png, NAME_bays.csv, "
                        "NAME_annotated.png in FOLDER; a folder (ending in / or existing) gets "
                        "<BLEND name>_lux_<height>m.* (default: BLEND without .blend + _lux_<height>m)")


def format_table(rows, uncertain=None):
    by_bay = {(row["nave"], row["bay"]): row for row in uncertain or ()}
    lines = [f"{'nave':>4} {'bay':>4} {'min lx':>8} {'mean lx':>8} {'max lx':>8}  readable"
             + ("   mean ± u lx (95 %)" if by_bay else "")]
    for row in rows:
        line = (f"{row['nave']:>4} {row['bay']:>4} {row['min_lx']:8.2f} {row['mean_lx']:8.2f} {row['max_lx']:8.2f}"
                f"  {100 * row['readable_area']:5.1f} %")
        figure = by_bay.get((row["nave"], row["bay"]))
        if figure is not None:
            line += (f"   {figure['a_mean_value']:.2f} ± {figure['a_mean_u']:.2f} "
                     f"({figure['a_mean_low']:.2f}-{figure['a_mean_high']:.2f})")
        lines.append(line)
    lines.append("readable = share of the bay with >= 10 lx (reading needs ~10-20 lx; 50-100 lx is comfortable); "
                 "u: flame 5-13 lm, fitted profile band, render noise")
    return "\n".join(lines)


# A .blend starts with "BLENDER" (uncompressed), or is a zstd (Blender 3.0+) or gzip (older) stream.
BLEND_MAGIC = (b"BLENDER", b"\x28\xb5\x2f\xfd", b"\x1f\x8b")


def check_blend(path):
    """Refuse, naming the file, what Blender would fail to open (with a traceback) or open wrongly."""
    if not path.endswith(".blend"):
        raise InputError(f"{path}: not a .blend file name")
    try:
        with open(path, "rb") as stream:
            head = stream.read(8)
    except FileNotFoundError:
        raise InputError(f"{path}: no such .blend file") from None
    except OSError as error:
        raise InputError(f"{path}: cannot read the .blend file ({error.strerror or error})") from None
    if not head:
        raise InputError(f"{path}: the .blend file is empty")
    if not head.startswith(BLEND_MAGIC):
        raise InputError(f"{path}: not a Blender file (it does not start with BLENDER or a compressed stream)")


def run(args):
    check_blend(args.blend)
    checks.positive("--plane-height", args.plane_height, high=HEIGHT_RANGE_M[1], unit=" m")
    check_render_arguments(args)
    from ...scene.lux import output_paths, output_prefix, write_outputs

    default = args.blend[:-len(".blend")] + f"_lux_{args.plane_height:.2f}m"
    folder, name = output_prefix(default if args.out is None else args.out, os.path.basename(default))
    planned = output_paths(folder, name, [("annotated", "_annotated.png")])
    for path in planned.values():
        check_file_target(path)
    check_outputs({f"--out ({kind})": path for kind, path in planned.items()}, {"blend": args.blend})
    import bpy

    from ..hall.lux_map import lux_map
    from ..headless import ensure_registered
    from ..tags import stored_plan

    ensure_registered()          # an unbaked file needs the add-on's drivers; a baked one does not care
    # Blender prints its own "Read blend" and "Error: Loading ... failed" lines: fold them into ours
    with captured() as printed:
        try:
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
            opened = None
        except RuntimeError as error:
            opened = " ".join(str(error).split())
    if opened is not None:
        raise InputError(f"{args.blend}: Blender cannot open it ({opened})")
    if printed[0]:
        print(printed[0], file=sys.stderr)
    lux_grid(stored_plan(bpy.context.scene), args.pixel_size, "--pixel-size")
    print(f"lux-map: rendering the plane at {args.plane_height:g} m", file=sys.stderr, flush=True)
    result = lux_map(bpy.context.scene, plane_height=args.plane_height, samples=args.samples,
                     pixel_size=args.pixel_size, bounces=args.bounces)
    from ...scene.compare import rows, single

    figures = single(result)
    table = rows(figures["figures"], figures["regions"], labels=("a",))
    floor = table[-1]
    try:
        import matplotlib
    except ImportError:
        matplotlib = None
    # the EXR, the PNGs and the table replace the previous ones together (an interrupt keeps those)
    with staged_files(folder) as (stage,):
        paths = write_outputs(result, os.path.join(stage, name), table[:-1])
        if matplotlib is not None:
            from ...scene.lux_figure import floor_words, lux_figure

            matplotlib.use("Agg")
            paths["annotated"] = os.path.join(stage, name + "_annotated.png")
            lux_figure(paths["annotated"], result["smoothed"], result["extent"], stored_plan(bpy.context.scene),
                       f"Horizontal illuminance at {result['plane_height']:.2f} m ({result['samples']} spp, "
                       f"{result['bounces']} bounces), whole floor {floor_words(floor, 'a')}")
    paths = {kind: planned[kind] for kind in paths}
    print(format_table(result["bays"], table[:-1]))
    lux = result["lux"]
    print(json.dumps({"paths": paths, "plane_height": args.plane_height, "mean_lx": float(lux.mean()),
                      "floor_mean_lx": [floor["a_mean_value"], floor["a_mean_low"], floor["a_mean_high"]],
                      "floor_readable": [floor["a_share10_value"], floor["a_share10_low"], floor["a_share10_high"]],
                      "max_lx": float(result["smoothed"].max()), "seconds": round(result["seconds"], 2),
                      "shape": list(lux.shape)}))
    return 0
