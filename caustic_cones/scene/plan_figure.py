"""The hall's plan under a map: columns, bays, the qibla wall, the mihrab and the maqsura (bpy-free).

Hall-local metres, as every map of the hall: x across the naves (the axial nave centred), y from the
qibla wall's inner face (y = 0) towards the courtyard. :func:`plan_marks` gives the plan as plain
numbers (the columns where the hall builder places them: on every interior nave boundary at every bay
line of the section, ``blender/hall/build.py``); :func:`draw_plan` draws them on a matplotlib axes
(matplotlib is imported only there: it is not in Blender), with a scale bar.
"""
import numpy as np


def plan_marks(plan):
    """{'columns': (n, 2), 'bay_lines': [((x0, y), (x1, y))], 'nave_lines': [((x, y0), (x, y1))],
    'qibla_wall': (x0, x1, y0, y1) or None, 'mihrab': (x0, x1, y0, y1) or None, 'maqsura': (x0, x1, y0, y1) or None}
    for the built section of ``plan`` (``scene.plan.HallPlan``); boxes as (x0, x1, y0, y1)."""
    bounds = plan.nave_bounds()
    x0, x1, y0, y1 = plan.section_extent()
    depth = plan.bay_depth
    bays = range(plan.first_bay, plan.first_bay + plan.bays + 1)
    interior = [bounds[r] for r in range(plan.first_nave, plan.last_nave + 2) if 0 < r < plan.naves]
    north_end = plan.first_bay + plan.bays == plan.total_bays
    columns = [(x, k * depth) for x in interior for k in bays if not (north_end and k == plan.total_bays)]
    marks = {"columns": np.array(columns, dtype=float).reshape(-1, 2),
             "bay_lines": [((x0, k * depth), (x1, k * depth)) for k in bays],
             "nave_lines": [((x, y0), (x, y1)) for x in interior],
             "qibla_wall": None, "mihrab": None, "maqsura": None}
    if plan.first_bay == 0:
        marks["qibla_wall"] = (x0, x1, -plan.wall_thickness, 0.0)
        if x0 < 0.0 < x1:
            half = plan.mihrab_width / 2.0
            marks["mihrab"] = (-half, half, -plan.mihrab_depth, 0.0)
        first, last, deep = plan.maqsura_range()
        left, right = max(bounds[first], x0), min(bounds[last + 1], x1)
        if left < right:
            marks["maqsura"] = (left, right, 0.0, min(deep * depth, y1))
    return marks


def _box(ax, box, **style):
    from matplotlib.patches import Rectangle

    bx0, bx1, by0, by1 = box
    ax.add_patch(Rectangle((bx0, by0), bx1 - bx0, by1 - by0, **style))


def draw_plan(ax, plan, colour="white", labels=True, wall_colour="0.35"):
    """Draw the section's plan on ``ax`` (hall-local metres): bay and nave lines, columns, the maqsura and a scale bar
    in ``colour`` (over the map), the qibla wall and the mihrab behind it in ``wall_colour`` (outside the map);
    returns the marks drawn."""
    marks = plan_marks(plan)
    for (ax0, ay0), (ax1, ay1) in marks["bay_lines"] + marks["nave_lines"]:
        ax.plot([ax0, ax1], [ay0, ay1], color=colour, linewidth=0.4, alpha=0.6)
    if len(marks["columns"]):
        ax.plot(*marks["columns"].T, "s", color=colour, markersize=2.2, markeredgewidth=0)
    if marks["qibla_wall"] is not None:
        _box(ax, marks["qibla_wall"], facecolor=wall_colour, edgecolor="none")
        if labels:
            wx0, wx1, wy0, _ = marks["qibla_wall"]
            ax.text(wx0 + 0.02 * (wx1 - wx0), wy0, "qibla wall", color=wall_colour, fontsize=6, va="top")
    if marks["mihrab"] is not None:
        _box(ax, marks["mihrab"], facecolor="none", edgecolor=wall_colour, linewidth=0.9)
        if labels:
            ax.text(0.0, marks["mihrab"][2], "mihrab", color=wall_colour, fontsize=6, ha="center", va="top")
    if marks["maqsura"] is not None:
        _box(ax, marks["maqsura"], facecolor="none", edgecolor=colour, linewidth=0.8, linestyle="--")
        if labels:
            mx0, _, my0, _ = marks["maqsura"]
            ax.text(mx0 + 0.3, my0 + 0.3, "maqsura", color=colour, fontsize=6, va="bottom")
    x0, x1, y0, y1 = plan.section_extent()
    low = -plan.mihrab_depth if marks["mihrab"] is not None else (-plan.wall_thickness if marks["qibla_wall"] else y0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(low - 0.5, y1)
    scale_bar(ax, x0, y1, x1 - x0, colour)
    return marks


def scale_bar(ax, x0, y_top, width, colour="white"):
    """A bar of a round length (1, 2, 5, 10 ... m, about a fifth of ``width``) near the top-left corner."""
    length = 10.0 ** np.floor(np.log10(width / 5.0))
    for step in (5.0, 2.0, 1.0):
        if step * length <= width / 5.0:
            length *= step
            break
    x, y = x0 + 0.03 * width, y_top - 0.05 * width
    ax.plot([x, x + length], [y, y], color=colour, linewidth=2.0)
    ax.text(x + length / 2.0, y + 0.01 * width, f"{length:g} m", color=colour, fontsize=6, ha="center", va="bottom")
    return length
