"""Reading-light tables of a lux map (bpy-free): smoothing, per-bay min/mean/max, isolux false colour, files.

The lux map itself (horizontal illuminance in lx on a plane, rendered by Cycles) is made
by ``blender.hall.lux_map``; everything here works on its numpy arrays: the Gaussian
smoothing of Monte Carlo noise (numpy only: it also runs inside Blender), the per-bay
table against the reading thresholds, the banded false-colour PNG with isolux lines,
and the EXR/PNG/CSV outputs (the `lux-map` verb adds a matplotlib figure).
Hall-local metres; row 0 at +y.

Output paths (:func:`output_prefix`): an output is a prefix ``FOLDER/NAME`` and the files are
``NAME.exr``, ``NAME.png``, ``NAME_bays.csv`` in ``FOLDER``; a path that ends in a separator or
names an existing folder is that folder, with the caller's default name; an empty path is refused.
"""
import math
import os

import numpy as np

from ..core import checks
from ..core.atomic import replacing_file, write_text
from ..core.errors import InputError
from ..core.exr import _oiio, write_exr

ISOLUX = (1.0, 5.0, 10.0, 20.0, 50.0, 100.0)
# colours of the bands below 1, 1-5, 5-10, 10-20, 20-50, 50-100, above 100 lx (sRGB 0-255)
BAND_COLOURS = np.array([(20, 20, 40), (60, 40, 110), (120, 50, 140), (200, 70, 90), (235, 140, 40),
                         (250, 210, 60), (255, 255, 220)], dtype=np.uint8)
# Pixels of a lux map: a render keeps each light group's RGBA passes (float32) in two half-sample renders and
# the map keeps them as float64 (G, 2, H, W) with its blurred copies: ~100 bytes a pixel per group. With a
# few groups, 16 Mi pixels (4096^2) are a few GB of the machine's 24 GB; the full hall at 0.005 m (4.7e8
# pixels) asked for 4.9 GB in one array and failed.
MAX_LUX_PIXELS = 1 << 24
MIN_PIXEL_M, MAX_PIXEL_M = 0.005, 5.0
THRESHOLDS = {"reading_min_lx": (10.0, 20.0), "comfortable_lx": (50.0, 100.0), "modern_office_lx": (300.0, 500.0)}


def gaussian_blur(image, sigma_px):
    """Separable Gaussian with edge renormalisation (numpy only: this also runs inside Blender)."""
    if sigma_px <= 0:
        return image.copy()
    radius = max(1, int(3 * sigma_px))
    x = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (x / sigma_px) ** 2)
    kernel /= kernel.sum()

    def along(axis, data):
        return np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="same"), axis, data)
    weights = along(1, along(0, np.ones_like(image)))
    return along(1, along(0, image)) / weights


def lux_grid(plan, pixel_size, name="pixel size"):
    """(nx, ny) pixels of the lux map of ``plan``'s section at ``pixel_size`` m (whole pixels, at least 2 a side),
    or InputError past MAX_LUX_PIXELS, before anything is rendered."""
    x0, x1, y0, y1 = plan.section_extent()
    pixel_size = checks.in_range(name, pixel_size, MIN_PIXEL_M, MAX_PIXEL_M, unit=" m")
    nx, ny = max(2, int(math.ceil((x1 - x0) / pixel_size))), max(2, int(math.ceil((y1 - y0) / pixel_size)))
    if nx * ny > MAX_LUX_PIXELS:
        smallest = math.sqrt((x1 - x0) * (y1 - y0) / MAX_LUX_PIXELS)
        raise InputError(f"{name} {pixel_size:g} m makes a {nx} x {ny} lux map of this {x1 - x0:.0f} x "
                         f"{y1 - y0:.0f} m section, more than {MAX_LUX_PIXELS} pixels (use {smallest:.3f} m or more)")
    return nx, ny


def pixel_centres(shape, extent):
    """Hall-local x of every column and y of every row (row 0 at +y)."""
    rows, cols = shape
    x0, x1, y0, y1 = extent
    xs = x0 + (np.arange(cols) + 0.5) * (x1 - x0) / cols
    ys = y1 - (np.arange(rows) + 0.5) * (y1 - y0) / rows
    return xs, ys


def bay_table(lux, smoothed, extent, plan):
    """min/mean/max lux per (nave, bay) cell: mean of the raw map, min/max of the smoothed one."""
    xs, ys = pixel_centres(lux.shape, extent)
    table = []
    for nave, bay, (cx0, cx1, cy0, cy1) in plan.bay_cells():
        cols = (xs >= cx0) & (xs < cx1)
        rows = (ys >= cy0) & (ys < cy1)
        if not cols.any() or not rows.any():
            continue
        raw = lux[np.ix_(rows, cols)]
        smooth = smoothed[np.ix_(rows, cols)]
        table.append({"nave": nave, "bay": bay, "min_lx": float(smooth.min()), "mean_lx": float(raw.mean()),
                      "max_lx": float(smooth.max()),
                      "readable_area": float(np.mean(smooth >= THRESHOLDS["reading_min_lx"][0]))})
    return table


def false_colour(lux_smoothed, scale=1):
    """RGB uint8 image: one colour per isolux band, black isolux lines, a legend strip on the right."""
    return band_picture(np.digitize(lux_smoothed, ISOLUX), BAND_COLOURS, scale)


def band_picture(bands, palette, scale=1):
    """RGB uint8 image of band indices in ``palette`` (uint8 rows), black lines where the band changes,
    each pixel repeated ``scale`` times, and a legend strip of the palette (lowest band at the bottom)."""
    image = palette[bands]
    edge = np.zeros(bands.shape, dtype=bool)
    edge[:-1, :] |= bands[:-1, :] != bands[1:, :]
    edge[:, :-1] |= bands[:, :-1] != bands[:, 1:]
    image[edge] = (0, 0, 0)
    if scale > 1:
        image = np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
    height = image.shape[0]
    legend = np.full((height, max(12, height // 12), 3), 255, dtype=np.uint8)
    n = len(palette)
    for band in range(n):
        r0, r1 = height - (band + 1) * height // n, height - band * height // n
        legend[r0:r1, 2:-2] = palette[band]
        legend[r0, :] = 0
    return np.concatenate([image, np.full((height, 4, 3), 255, np.uint8), legend], axis=1)


def write_png(path, rgb):
    oiio = _oiio()
    with replacing_file(path) as tmp:
        out = oiio.ImageOutput.create(tmp)
        spec = oiio.ImageSpec(rgb.shape[1], rgb.shape[0], 3, oiio.UINT8)
        if out is None or not out.open(tmp, spec) or not out.write_image(np.ascontiguousarray(rgb)):
            raise OSError(f"cannot write {path}: {oiio.geterror()}")
        out.close()


UNCERTAIN_COLUMNS = ("a_mean_u", "a_mean_low", "a_mean_high", "a_mean_u_flame", "a_mean_u_profile", "a_mean_u_noise",
                     "a_share10_low", "a_share10_high")


SUFFIXES = {"exr": ".exr", "png": ".png", "csv": "_bays.csv"}


def output_prefix(out, default_name):
    """(folder as given, name) of the output prefix ``out``; see the module docstring for the rule."""
    from ..core.errors import InputError

    if not out or not out.strip():
        raise InputError(f"the output path is empty: give a prefix such as lux/{default_name}")
    if out.endswith(("/", os.sep)) or os.path.isdir(out):
        return os.path.normpath(out), default_name
    folder, name = os.path.split(out)
    return folder or os.curdir, name


def output_paths(folder, name, extra=()):
    """{kind: path} of the files written for prefix ``folder/name`` (``extra``: more (kind, suffix) pairs)."""
    return {kind: os.path.join(folder, name + suffix) for kind, suffix in (*SUFFIXES.items(), *extra)}


def write_outputs(result, prefix, uncertain=None):
    """PREFIX.exr (lux, float), PREFIX.png (bands + isolux lines), PREFIX_bays.csv; returns their paths.

    ``uncertain``: rows of ``scene.compare.rows`` for this map (one per bay): the CSV then also
    holds each bay mean's standard uncertainty, 95 % interval and terms (lx) and the readable
    share's interval (columns named as there, without the ``a_`` prefix)."""
    paths = {kind: prefix + suffix for kind, suffix in SUFFIXES.items()}
    write_exr(paths["exr"], result["lux"])
    write_png(paths["png"], false_colour(result["smoothed"], scale=2))
    by_bay = {(row["nave"], row["bay"]): row for row in uncertain or ()}
    extra = UNCERTAIN_COLUMNS if by_bay else ()
    lines = [",".join(("nave", "bay", "min_lx", "mean_lx", "max_lx", "readable_area") + tuple(c[2:] for c in extra))]
    for row in result["bays"]:
        values = [f"{row['nave']},{row['bay']},{row['min_lx']:.3f},{row['mean_lx']:.3f},{row['max_lx']:.3f},"
                  f"{row['readable_area']:.3f}"]
        values += [f"{by_bay[(row['nave'], row['bay'])][c]:.4f}" for c in extra]
        lines.append(",".join(values))
    write_text(paths["csv"], "\n".join(lines) + "\n")
    return paths
