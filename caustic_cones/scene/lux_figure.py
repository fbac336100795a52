"""Figures of the hall's lux maps that read alone: the plan under the map, axes in metres, a scale bar, a colour
bar with its numbers in lux, and each figure's uncertainty in its title (matplotlib; the command line only, as
Blender does not ship matplotlib).

* :func:`lux_figure`: a lux map in isolux bands (``scene.lux.ISOLUX``) with labelled isolux lines and the reading
  thresholds on the colour bar (`lux-map`'s ``*_annotated.png``, and set-ups A and B of `compare`);
* :func:`difference_figure`: B − A smoothed, on a diverging scale symmetric about 0, with the bays whose 95 %
  interval of the mean difference holds 0 hatched (no difference the uncertainty can tell from none).
"""
import numpy as np

from .lux import BAND_COLOURS, ISOLUX, THRESHOLDS, pixel_centres
from .plan_figure import draw_plan

FIGURE_DPI = 110
COMPARISON_FIGURES = {"a_annotated": "a_annotated.png", "b_annotated": "b_annotated.png",
                      "difference_annotated": "difference_annotated.png"}


def _figure(extent):
    import matplotlib.pyplot as plt

    x0, x1, y0, y1 = extent
    aspect = (y1 - y0) / (x1 - x0)
    return plt.subplots(figsize=(7.5, max(3.0, 6.0 * aspect) + 1.0), dpi=FIGURE_DPI)


def _save(fig, path):
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def lux_figure(path, smoothed, extent, plan, title):
    """Write ``smoothed`` (lx, row 0 at +y, over ``extent``) in isolux bands with the plan of ``plan`` to ``path``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    levels = (0.0,) + ISOLUX + (max(float(smoothed.max()), 101.0) * 1.01,)
    cmap = ListedColormap(BAND_COLOURS / 255.0)
    norm = BoundaryNorm(levels, cmap.N)
    fig, ax = _figure(extent)
    image = ax.imshow(smoothed, extent=extent, cmap=cmap, norm=norm, origin="upper", interpolation="nearest")
    xs, ys = pixel_centres(smoothed.shape, extent)
    contours = ax.contour(xs, ys, smoothed, levels=ISOLUX, colors="k", linewidths=0.6)
    ax.clabel(contours, fmt="%g lx", fontsize=6)
    draw_plan(ax, plan, colour="0.8")
    ax.set_xlabel("x across the naves (m)")
    ax.set_ylabel("y from the qibla wall (m)")
    ax.set_title(title, fontsize=9)
    bar = fig.colorbar(image, ax=ax, ticks=ISOLUX, fraction=0.04)
    bar.ax.set_title("lx", fontsize=8)
    bar.ax.axhspan(*THRESHOLDS["reading_min_lx"], facecolor="none", hatch="///", edgecolor="k")
    bar.ax.text(1.8, 15.0, "reading\nmin 10-20", transform=bar.ax.get_yaxis_transform(), fontsize=6, va="center")
    bar.ax.text(1.8, 75.0, "comfortable\n50-100", transform=bar.ax.get_yaxis_transform(), fontsize=6, va="center")
    _save(fig, path)


def difference_figure(path, difference, extent, plan, bays, title):
    """Write B − A (lx, ``difference``) on a diverging scale with the plan; ``bays``: rows with nave, bay and
    difference_mean_low/high (the table of ``scene.compare.rows``), whose interval holding 0 is hatched. Returns how
    many are."""
    from matplotlib.patches import Rectangle

    top = max(float(np.abs(difference).max()), 1e-6)
    fig, ax = _figure(extent)
    image = ax.imshow(difference, extent=extent, cmap="RdBu_r", vmin=-top, vmax=top, origin="upper",
                      interpolation="nearest")
    cells = {(nave, bay): box for nave, bay, box in plan.bay_cells()}
    unclear = 0
    for row in bays:
        key = (row.get("nave"), row.get("bay"))
        if key in cells and row["difference_mean_low"] <= 0.0 <= row["difference_mean_high"]:
            bx0, bx1, by0, by1 = cells[key]
            ax.add_patch(Rectangle((bx0, by0), bx1 - bx0, by1 - by0, facecolor="none", edgecolor="0.35",
                                   hatch="....", linewidth=0.0))
            unclear += 1
    draw_plan(ax, plan, colour="0.25")
    ax.set_xlabel("x across the naves (m)")
    ax.set_ylabel("y from the qibla wall (m)")
    ax.set_title(f"{title}\ndotted: the {unclear} bays whose 95 % interval of B − A holds 0", fontsize=9)
    bar = fig.colorbar(image, ax=ax, fraction=0.04)
    bar.set_label("B − A (lx)", fontsize=8)
    _save(fig, path)
    return unclear


def floor_words(row, prefix):
    """'mean lx (95 %: low-high)' of the table row's ``prefix`` (a, b) figures."""
    return (f"{row[prefix + '_mean_value']:.2f} lx (95 %: {row[prefix + '_mean_low']:.2f}–"
            f"{row[prefix + '_mean_high']:.2f})")


def comparison_figures(folder, result_a, result_b, comparison, labels, table, plan):
    """The three annotated figures of a comparison into ``folder``: a_annotated.png, b_annotated.png,
    difference_annotated.png; returns their names."""
    import os

    import matplotlib
    matplotlib.use("Agg")
    floor = table[-1]
    bays = [row for row in table[:-1] if row.get("nave") is not None]
    height = result_a["plane_height"]
    names = COMPARISON_FIGURES
    for key, result, prefix, label in (("a_annotated", result_a, "a", labels[0]),
                                       ("b_annotated", result_b, "b", labels[1])):
        lux_figure(os.path.join(folder, names[key]), result["smoothed"], result["extent"], plan,
                   f"{prefix.upper()}: {label} — illuminance at {height:.2f} m, whole floor {floor_words(floor, prefix)}")
    difference_figure(os.path.join(folder, names["difference_annotated"]), comparison["difference_smoothed"],
                      result_a["extent"], plan, bays,
                      f"B − A{'' if tuple(labels) == ('A', 'B') else f' ({labels[1]} − {labels[0]})'} at {height:.2f} m, "
                      "whole floor "
                      f"{floor['difference_mean_value']:+.2f} lx (95 %: {floor['difference_mean_low']:+.2f} to "
                      f"{floor['difference_mean_high']:+.2f})")
    return names
