"""`python -m caustic_cones lux-map SCENE.blend --plane-height 0.8`: reading light of the Córdoba hall.

Writes OUT.exr (lux, float32, row 0 at +y of the hall), OUT.png (one colour per
isolux band 1/5/10/20/50/100 lx, black isolux lines, legend strip),
OUT_annotated.png (labelled isolux lines, bay grid, reading thresholds; when matplotlib exists) and
OUT_bays.csv (min/mean/max per bay), and prints the per-bay table and one JSON
line. Method and calibration: :mod:`caustic_cones.blender.hall.lux_map`.
"""
import json
import os

from ...core.errors import InputError
from ...scene.lux import BAND_COLOURS, ISOLUX, THRESHOLDS, pixel_centres


def add_arguments(parser):
    parser.add_argument("blend", help="a scene built by `mosque` (with lamps)")
    parser.add_argument("--plane-height", type=float, default=0.8, help="m; 0.45 seated, 0.8 standing (default)")
    parser.add_argument("--samples", type=int, default=64, help="Cycles samples per pixel (default 64)")
    parser.add_argument("--pixel-size", type=float, default=0.1, help="m per pixel (default 0.1)")
    parser.add_argument("--bounces", type=int, default=4, help="light bounces counted (0 = direct light only)")
    parser.add_argument("--out", default=None, help="output prefix (default: BLEND without .blend + _lux)")


def format_table(rows):
    lines = [f"{'nave':>4} {'bay':>4} {'min lx':>8} {'mean lx':>8} {'max lx':>8}  readable"]
    for row in rows:
        lines.append(f"{row['nave']:>4} {row['bay']:>4} {row['min_lx']:8.2f} {row['mean_lx']:8.2f} {row['max_lx']:8.2f}"
                     f"  {100 * row['readable_area']:5.1f} %")
    lines.append("readable = share of the bay with >= 10 lx (reading needs ~10-20 lx; 50-100 lx is comfortable)")
    return "\n".join(lines)


def run(args):
    if not (args.blend.endswith(".blend") and os.path.isfile(args.blend)):
        raise InputError(f"blend: no such .blend file {args.blend!r}")
    prefix = args.out or (args.blend[:-len(".blend")] + f"_lux_{args.plane_height:.2f}m")
    import bpy

    from ...scene.lux import write_outputs
    from ..hall.lux_map import lux_map
    from ..headless import ensure_registered

    ensure_registered()          # an unbaked file needs the add-on's drivers; a baked one does not care
    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    result = lux_map(bpy.context.scene, plane_height=args.plane_height, samples=args.samples,
                     pixel_size=args.pixel_size, bounces=args.bounces)
    paths = write_outputs(result, prefix)
    try:
        import matplotlib
    except ImportError:
        matplotlib = None
    if matplotlib is not None:
        matplotlib.use("Agg")
        paths["annotated"] = prefix + "_annotated.png"
        annotated_figure(result, paths["annotated"])
    print(format_table(result["bays"]))
    lux = result["lux"]
    print(json.dumps({"paths": paths, "plane_height": args.plane_height, "mean_lx": float(lux.mean()),
                      "max_lx": float(result["smoothed"].max()), "seconds": round(result["seconds"], 2),
                      "shape": list(lux.shape)}))
    return 0


def annotated_figure(result, path):
    """The map with labelled isolux lines, bay grid and the reading thresholds (matplotlib, CLI only)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    x0, x1, y0, y1 = result["extent"]
    smooth = result["smoothed"]
    levels = (0.0,) + ISOLUX + (max(float(smooth.max()), 101.0) * 1.01,)
    cmap = ListedColormap(BAND_COLOURS / 255.0)
    norm = BoundaryNorm(levels, cmap.N)
    aspect = (y1 - y0) / (x1 - x0)
    fig, ax = plt.subplots(figsize=(7.5, max(3.0, 6.0 * aspect) + 0.8), dpi=110)
    im = ax.imshow(smooth, extent=(x0, x1, y0, y1), cmap=cmap, norm=norm, origin="upper", interpolation="nearest")
    xs, ys = pixel_centres(smooth.shape, result["extent"])
    contours = ax.contour(xs, ys, smooth, levels=ISOLUX, colors="k", linewidths=0.6)
    ax.clabel(contours, fmt="%g lx", fontsize=6)
    ax.set_xlabel("x across the naves (m)")
    ax.set_ylabel("y from the qibla wall (m)")
    ax.set_title(f"Horizontal illuminance at {result['plane_height']:.2f} m "
                 f"({result['samples']} spp, {result['bounces']} bounces)", fontsize=9)
    bar = fig.colorbar(im, ax=ax, ticks=ISOLUX, fraction=0.04)
    bar.ax.set_title("lx", fontsize=8)
    bar.ax.axhspan(*THRESHOLDS["reading_min_lx"], facecolor="none", hatch="///", edgecolor="k")
    bar.ax.text(1.8, 15.0, "reading\nmin 10-20", transform=bar.ax.get_yaxis_transform(), fontsize=6, va="center")
    bar.ax.text(1.8, 75.0, "comfortable\n50-100", transform=bar.ax.get_yaxis_transform(), fontsize=6, va="center")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
