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

import numpy as np

from ...core.errors import InputError
from ...core.units import LUMENS_PER_WATT
from ...scene.lux import bay_table, gaussian_blur
from ..tags import LUX_ROLE, ROLE_KEY, hall_root, stored_plan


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

    from ..measure.floor_render import _diffuse_white, configure_render, render_to_array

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
    smoothed = gaussian_blur(lux, smooth_m / pixel_size)
    return {"lux": lux.astype(np.float32), "smoothed": smoothed.astype(np.float32),
            "extent": (x0, x0 + width, y0, y0 + depth), "pixel_size": pixel_size, "plane_height": plane_height,
            "samples": int(samples), "bounces": int(bounces), "seconds": seconds,
            "bays": bay_table(lux, smoothed, (x0, x0 + width, y0, y0 + depth), plan)}
