"""`python -m caustic_cones markers --out sheet.pdf`: the capture's ArUco markers, printable at true scale.

A 1.2 m sheet does not fit a printer, so the PDF holds one A4 page per marker (the marker of side
``[photo_rig].markers.side`` at 1:1, a 100 mm bar to check the print's scale, its id, and where its
centre goes on the sheet) after a first page with the layout (not to scale). A4 is 210 x 297 mm; the
page is drawn in millimetres on a figure of exactly that size, so a print at 100 % ("actual size",
no fit-to-page) reproduces every length.

Orientation: the markers are read from below (the camera's side), so each is printed as it is, stuck
on the underside of the sheet with its printed face down, its top edge toward world +y (the side of
markers 0 and 1 as seen from above). The fit also accepts markers seen mirrored.
"""
import os

import numpy as np

from ..core.apparatus import load_apparatus
from ..core.atomic import replacing_file
from ..core.errors import InputError

A4_MM = (210.0, 297.0)
MM_PER_INCH = 25.4
SCALE_BAR_MM = 100.0


def add_arguments(parser):
    parser.add_argument("--out", required=True, help="the PDF to write (e.g. sheet.pdf)")
    parser.add_argument("--apparatus", default=None, help="apparatus TOML (default captures/apparatus.toml)")


def _page(draw):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(A4_MM[0] / MM_PER_INCH, A4_MM[1] / MM_PER_INCH))
    axes = figure.add_axes([0, 0, 1, 1])
    axes.set_xlim(0, A4_MM[0])
    axes.set_ylim(0, A4_MM[1])
    axes.set_aspect("equal")
    axes.axis("off")
    draw(axes)
    return figure


def marker_image(dictionary, marker_id):
    """(cells, cells) bool, True = black, with the one-cell black border (OpenCV's drawing, row 0 at the top)."""
    import cv2

    aruco = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = aruco.markerSize + 2
    return cv2.aruco.generateImageMarker(aruco, int(marker_id), cells) == 0


def sheet_pages(photo_rig, extent):
    """The pages (matplotlib Figures of A4 size, drawn in mm): the layout, then one marker per page."""
    side_mm = 1000.0 * photo_rig["marker_side"]
    ids, centres = photo_rig["marker_ids"], photo_rig["marker_centers"]
    if side_mm + 40 > A4_MM[0]:
        raise InputError(f"markers of {side_mm:g} mm do not fit an A4 page with their margins")

    def layout(axes):
        scale = 150.0 / (1000.0 * extent)                   # the sheet drawn 150 mm wide
        x0, y0 = A4_MM[0] / 2, 150.0
        half = 75.0
        axes.add_patch(_rectangle(x0 - half, y0 - half, 2 * half, 2 * half, fill=False))
        for marker_id, (cx, cy) in zip(ids, centres):
            s = side_mm * scale
            axes.add_patch(_rectangle(x0 + 1000 * cx * scale - s / 2, y0 + 1000 * cy * scale - s / 2, s, s,
                                      fill=True))
            axes.text(x0 + 1000 * cx * scale, y0 + 1000 * cy * scale - s - 3, f"id {marker_id}", ha="center",
                      va="top", fontsize=8)
        axes.plot([x0 - 4, x0 + 4], [y0, y0], "k-", lw=0.5)
        axes.plot([x0, x0], [y0 - 4, y0 + 4], "k-", lw=0.5)
        axes.annotate("", xy=(x0 + half + 12, y0), xytext=(x0 + half + 2, y0), arrowprops={"arrowstyle": "->"})
        axes.text(x0 + half + 13, y0, "+x", va="center", fontsize=8)
        axes.annotate("", xy=(x0, y0 + half + 12), xytext=(x0, y0 + half + 2), arrowprops={"arrowstyle": "->"})
        axes.text(x0, y0 + half + 13, "+y", ha="center", fontsize=8)
        lines = [f"Caustic Cones capture sheet: {1000 * extent:g} mm square, seen from above (NOT TO SCALE)",
                 f"{len(ids)} ArUco markers ({photo_rig['marker_dictionary']}), side {side_mm:g} mm, "
                 "one per following page at true scale.",
                 "Print at 100 % (actual size, no fit-to-page); each page's bar must measure 100 mm.",
                 "Stick each marker on the underside of the sheet, printed face down (toward the camera),",
                 "its top edge toward +y, its centre at the position printed on its page.",
                 "Protocol: docs/capture.md."]
        for k, line in enumerate(lines):
            axes.text(15, 60 - 7 * k, line, fontsize=8, va="top")

    def marker_page(marker_id, centre):
        def draw(axes):
            x0 = (A4_MM[0] - side_mm) / 2
            y0 = (A4_MM[1] - side_mm) / 2 + 20
            axes.imshow(~marker_image(photo_rig["marker_dictionary"], marker_id), cmap="gray", vmin=0, vmax=1,
                        interpolation="nearest", extent=(x0, x0 + side_mm, y0, y0 + side_mm))
            cx, cy = x0 + side_mm / 2, y0 + side_mm / 2
            for sign in (-1, 1):        # centre ticks outside the marker, to align it on the sheet
                axes.plot([cx, cx], [cy + sign * (side_mm / 2 + 3), cy + sign * (side_mm / 2 + 12)], "k-", lw=0.4)
                axes.plot([cx + sign * (side_mm / 2 + 3), cx + sign * (side_mm / 2 + 12)], [cy, cy], "k-", lw=0.4)
            axes.text(A4_MM[0] / 2, y0 + side_mm + 16, f"marker id {marker_id}   (top edge toward +y)",
                      ha="center", fontsize=11)
            axes.text(A4_MM[0] / 2, y0 - 16,
                      f"centre at x = {1000 * centre[0]:+g} mm, y = {1000 * centre[1]:+g} mm from the sheet centre "
                      "(seen from above)", ha="center", fontsize=9)
            bar_y = 40.0
            bar_x = (A4_MM[0] - SCALE_BAR_MM) / 2
            axes.plot([bar_x, bar_x + SCALE_BAR_MM], [bar_y, bar_y], "k-", lw=0.8)
            for x in (bar_x, bar_x + SCALE_BAR_MM):
                axes.plot([x, x], [bar_y - 3, bar_y + 3], "k-", lw=0.8)
            axes.text(A4_MM[0] / 2, bar_y - 5, f"{SCALE_BAR_MM:g} mm (print at 100 %)", ha="center", va="top",
                      fontsize=8)
        return draw

    return [_page(layout)] + [_page(marker_page(marker_id, centre)) for marker_id, centre in zip(ids, centres)]


def write_sheet(path, photo_rig, extent):
    """Write the PDF of :func:`sheet_pages` all at once at ``path``."""
    from matplotlib.backends.backend_pdf import PdfPages

    pages = sheet_pages(photo_rig, extent)
    with replacing_file(path) as temporary:
        with PdfPages(temporary) as pdf:
            for page in pages:
                pdf.savefig(page)


def _rectangle(x, y, width, height, fill):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), width, height, fill=fill, facecolor="black", edgecolor="black", lw=0.5)


def run(args):
    out = os.fspath(args.out)
    if os.path.isdir(out):
        raise InputError(f"--out {out}: is a folder; give the PDF's file name (e.g. {os.path.join(out, 'sheet.pdf')})")
    if not out.lower().endswith(".pdf"):
        raise InputError(f"--out {out}: the marker sheet is a PDF; give a name ending in .pdf")
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise InputError(f"--out {out}: folder {parent} does not exist")
    app = load_apparatus(args.apparatus)
    write_sheet(out, app.photo_rig, float(app.floor_map["extent"]))
    print(f"wrote {out}: layout + {len(app.photo_rig['marker_ids'])} markers of "
          f"{1000 * app.photo_rig['marker_side']:g} mm on A4, print at 100 %")
    return 0
