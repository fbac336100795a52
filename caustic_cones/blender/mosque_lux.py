"""Reading light: horizontal illuminance (lux) on a plane through the Córdoba hall.

Measurement. A white Lambertian plane (albedo 1) at the reading height (0.45 m
seated, 0.8 m standing) over the built section is rendered by Cycles with an
orthographic camera looking straight down, the calibration of
:mod:`.floor_render` (linear 'Standard' view, no filter, its ``configure_render``
and ``render_to_array``): radiance L = E / pi, so

    E = pi * pixel  [W/m^2],   illuminance = 683 lm/W * E  [lx]  (core.units)

The plane only measures: it casts no shadow and no other ray sees it, so the
room's light is unchanged; every other object is hidden from camera rays (the
camera looks through the roof and the lamps at the plane) but still casts
shadows and reflects. Unlike the floor maps of the fitting issue, light reflected
by walls, floor and arches counts (``bounces``, default 4) — it is part of what a
reader gets; ``bounces=0`` gives the direct light only.

Noise. Monte Carlo noise makes per-pixel minima too low and maxima too high;
isolux lines and the table's min/max use the map blurred by a Gaussian of
``smooth_m`` (default 0.25 m, a page's size); the mean is that of the raw map.

The render happens in a temporary scene that links the scene's collections, so
the user's render settings are untouched; the objects' camera visibility is
restored afterwards.
"""
import math
import os

import numpy as np

from ..core.errors import InputError
from ..core.exr import _oiio, write_exr
from ..core.units import LUMENS_PER_WATT
from .mosque import ROLE_KEY, hall_root, stored_plan

ISOLUX = (1.0, 5.0, 10.0, 20.0, 50.0, 100.0)
# colours of the bands below 1, 1-5, 5-10, 10-20, 20-50, 50-100, above 100 lx (sRGB 0-255)
BAND_COLOURS = np.array([(20, 20, 40), (60, 40, 110), (120, 50, 140), (200, 70, 90), (235, 140, 40),
                         (250, 210, 60), (255, 255, 220)], dtype=np.uint8)
THRESHOLDS = {"reading_min_lx": (10.0, 20.0), "comfortable_lx": (50.0, 100.0), "modern_office_lx": (300.0, 500.0)}
LUX_ROLE = "lux_map"


def _gaussian_blur(image, sigma_px):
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


def _temporary_scene(scene):
    import bpy
    temp = bpy.data.scenes.new(f"{scene.name} lux map")
    for child in scene.collection.children:
        temp.collection.children.link(child)
    for obj in scene.collection.objects:
        temp.collection.objects.link(obj)
    temp.frame_current = scene.frame_current
    return temp


def lux_map(scene, plane_height=0.8, samples=64, pixel_size=0.1, bounces=4, smooth_m=0.25):
    """Render the lux map of the built section. Returns a dict with 'lux' (H, W), 'smoothed', 'extent', 'bays', ..."""
    import bpy

    from .floor_render import _diffuse_white, configure_render, render_to_array

    plan = stored_plan(scene)
    root = hall_root(scene)
    if root is None:
        raise InputError("the Córdoba hall's root object 'Cordoba' is missing; rebuild the hall")
    if not (math.isfinite(plane_height) and 0.0 < plane_height < plan.column_height):
        raise InputError(f"plane height must be in (0, {plan.column_height}) m, got {plane_height}")
    if not (math.isfinite(pixel_size) and 0.005 <= pixel_size <= 5.0):
        raise InputError(f"pixel size must be in [0.005, 5] m, got {pixel_size}")
    if int(samples) < 1:
        raise InputError(f"samples must be >= 1, got {samples}")
    if int(bounces) < 0:
        raise InputError(f"bounces must be >= 0, got {bounces}")
    x0, x1, y0, y1 = plan.section_extent()
    nx, ny = max(2, int(math.ceil((x1 - x0) / pixel_size))), max(2, int(math.ceil((y1 - y0) / pixel_size)))
    width, depth = nx * pixel_size, ny * pixel_size        # whole pixels; the frame overhangs x1/y1 a little
    cx, cy = x0 + width / 2, y0 + depth / 2

    temp = _temporary_scene(scene)
    hidden = {obj.name: obj.visible_camera for obj in temp.objects}
    made = []
    try:
        for obj in temp.objects:
            obj.visible_camera = False
        mesh = bpy.data.meshes.new("Cordoba lux plane")
        mesh.from_pydata([(x0, y0, plane_height), (x0 + width, y0, plane_height),
                          (x0 + width, y0 + depth, plane_height), (x0, y0 + depth, plane_height)], [], [(0, 1, 2, 3)])
        material = _diffuse_white(bpy)
        mesh.materials.append(material)
        plane = bpy.data.objects.new("Cordoba lux plane", mesh)
        plane[ROLE_KEY] = LUX_ROLE
        for flag in ("visible_shadow", "visible_diffuse", "visible_glossy", "visible_transmission", "visible_volume_scatter"):
            setattr(plane, flag, False)
        plane.parent = root
        temp.collection.objects.link(plane)
        camera_data = bpy.data.cameras.new("Cordoba lux camera")
        camera_data.type = "ORTHO"
        camera_data.ortho_scale = max(width, depth)
        camera_data.sensor_fit = "AUTO"
        camera_data.clip_start = 0.01
        camera_data.clip_end = 1000.0
        camera = bpy.data.objects.new("Cordoba lux camera", camera_data)
        camera.parent = root
        camera.location = (cx, cy, plan.roof_height + 50.0)
        temp.collection.objects.link(camera)
        made = [(plane, mesh, material), (camera, camera_data, None)]
        temp.camera = camera
        configure_render(temp, res=nx, engine="cycles", samples=int(samples))
        temp.render.resolution_x, temp.render.resolution_y = nx, ny
        cycles = temp.cycles
        cycles.max_bounces = int(bounces)
        cycles.diffuse_bounces = int(bounces)
        cycles.glossy_bounces = int(bounces)
        cycles.transmission_bounces = int(bounces)
        cycles.transparent_max_bounces = 8
        pixels, seconds = render_to_array(temp)
    finally:
        for obj in list(temp.objects):
            if obj.name in hidden:
                obj.visible_camera = hidden[obj.name]
        for obj, data, material in made:
            bpy.data.objects.remove(obj, do_unlink=True)
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            else:
                bpy.data.cameras.remove(data)
            if material is not None and material.users == 0:
                bpy.data.materials.remove(material)
        bpy.data.scenes.remove(temp)
    irradiance = math.pi * pixels                     # floor_render's calibration: E = pi * pixel
    lux = LUMENS_PER_WATT * irradiance
    smoothed = _gaussian_blur(lux, smooth_m / pixel_size)
    return {"lux": lux.astype(np.float32), "smoothed": smoothed.astype(np.float32),
            "extent": (x0, x0 + width, y0, y0 + depth), "pixel_size": pixel_size, "plane_height": plane_height,
            "samples": int(samples), "bounces": int(bounces), "seconds": seconds,
            "bays": bay_table(lux, smoothed, (x0, x0 + width, y0, y0 + depth), plan)}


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
    bands = np.digitize(lux_smoothed, ISOLUX)
    image = BAND_COLOURS[bands]
    edge = np.zeros(bands.shape, dtype=bool)
    edge[:-1, :] |= bands[:-1, :] != bands[1:, :]
    edge[:, :-1] |= bands[:, :-1] != bands[:, 1:]
    image[edge] = (0, 0, 0)
    if scale > 1:
        image = np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
    height = image.shape[0]
    legend = np.full((height, max(12, height // 12), 3), 255, dtype=np.uint8)
    for band in range(len(BAND_COLOURS)):
        r0, r1 = height - (band + 1) * height // len(BAND_COLOURS), height - band * height // len(BAND_COLOURS)
        legend[r0:r1, 2:-2] = BAND_COLOURS[band]
        legend[r0, :] = 0
    return np.concatenate([image, np.full((height, 4, 3), 255, np.uint8), legend], axis=1)


def write_png(path, rgb):
    oiio = _oiio()
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, ".tmp-" + os.path.basename(path))
    out = oiio.ImageOutput.create(tmp)
    spec = oiio.ImageSpec(rgb.shape[1], rgb.shape[0], 3, oiio.UINT8)
    if out is None or not out.open(tmp, spec) or not out.write_image(np.ascontiguousarray(rgb)):
        raise OSError(f"cannot write {path}: {oiio.geterror()}")
    out.close()
    os.replace(tmp, path)


def write_outputs(result, prefix):
    """PREFIX.exr (lux, float), PREFIX.png (bands + isolux lines), PREFIX_bays.csv; PREFIX_annotated.png if matplotlib exists."""
    paths = {"exr": prefix + ".exr", "png": prefix + ".png", "csv": prefix + "_bays.csv"}
    write_exr(paths["exr"], result["lux"])
    write_png(paths["png"], false_colour(result["smoothed"], scale=2))
    lines = ["nave,bay,min_lx,mean_lx,max_lx,readable_area"]
    lines += [f"{row['nave']},{row['bay']},{row['min_lx']:.3f},{row['mean_lx']:.3f},{row['max_lx']:.3f},"
              f"{row['readable_area']:.3f}" for row in result["bays"]]
    tmp = paths["csv"] + ".tmp"
    with open(tmp, "w") as handle:
        handle.write("\n".join(lines) + "\n")
    os.replace(tmp, paths["csv"])
    try:
        import matplotlib
    except ImportError:
        return paths
    matplotlib.use("Agg")
    paths["annotated"] = prefix + "_annotated.png"
    annotated_figure(result, paths["annotated"])
    return paths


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
