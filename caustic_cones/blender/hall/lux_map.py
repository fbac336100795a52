"""Reading light: horizontal illuminance (lux) on a plane through the Córdoba hall.

Measurement. A white Lambertian plane (albedo 1) at the reading height (0.45 m
seated, 0.8 m standing) over the built section is rendered by Cycles with an
orthographic camera looking straight down, the calibration of
:mod:`caustic_cones.blender.measure.floor_render` (linear 'Standard' view, no filter, its ``configure_render``
and ``render_to_array``): radiance L = E / pi, so

    E = pi * Y  [W/m^2]  (Y = the pixel's Rec. 709 luminance, core.colour),   illuminance = 683 lm/W * E  [lx]  (core.units)

The plane only measures: it casts no shadow and no other ray sees it, so the
room's light is unchanged; every other object is hidden from camera rays (the
camera looks through the roof and the lamps at the plane) but still casts
shadows and reflects. Unlike `floor-map` (a lamp alone above a floor), light reflected
by walls, floor and arches counts (``bounces``, default 4) — it is part of what a
reader gets; ``bounces=0`` gives the direct light only.

Noise. Monte Carlo noise makes per-pixel minima too low and maxima too high;
isolux lines and the table's min/max use the map blurred by a Gaussian of
``smooth_m`` (default 0.25 m, a page's size); the mean is that of the raw map.

Uncertainty (``scene.uncertainty``). The lamps are rendered in light groups, one per
fitted profile (jar lamps of one fixture and fill; polycandelon cups of one fixture and
fill; any other light in one more group), so that each group's share of the map is known
(lux is linear in each lamp's intensity); and the samples are split over two renders with
different seeds, whose difference estimates the Monte Carlo noise. ``result['halves']``
holds the (groups, 2, H, W) maps and ``result['groups']`` each group's profile band
(relative sigma from ``intensity_low/high``); ``lux`` is their sum, the map of all samples.

The render happens in a temporary scene that links the scene's collections, so
the user's render settings are untouched; the objects' camera visibility and light
groups are restored afterwards.
"""
import math

import numpy as np

from ...core import checks
from ...core.checks import MAX_BOUNCES, MAX_RENDER_SAMPLES
from ...core.colour import luminance
from ...core.errors import InputError
from ...core.units import LUMENS_PER_WATT
from ...core.exr import _oiio
from ...scene.lux import bay_table, gaussian_blur, lux_grid
from ...scene.uncertainty import profile_sigma
from ..tags import LUX_ROLE, ROLE_KEY, hall_root, stored_plan

SEEDS = (1, 2)      # the two half-sample renders


def _temporary_scene(scene):
    import bpy
    temp = bpy.data.scenes.new(f"{scene.name} lux map")
    for child in scene.collection.children:
        temp.collection.children.link(child)
    for obj in scene.collection.objects:
        temp.collection.objects.link(obj)
    temp.frame_current = scene.frame_current
    return temp


def light_groups(scene):
    """[(group dict, [light objects])]: the lamps by fitted profile, everything else that emits in 'other'."""
    from ..light import eevee, lights

    groups = {}
    for obj in scene.objects:
        if obj.type != "LIGHT" or eevee.BUNDLE_KEY in obj.keys():
            continue                      # bundle children: EEVEE's representation, dark in Cycles
        if lights.is_caustic_cone(obj):
            settings = obj.data.caustic_cone
            role = obj.get(ROLE_KEY) or "caustic_cone"
            fixture = settings.fixture or "?"
            key = (role, fixture, round(float(settings.fill), 4))
            band_key = f"{fixture} fill {settings.fill:.3f}"
            if key not in groups:
                profile = lights.get_profile(obj.data)
                groups[key] = ({"key": list(key), "band_key": band_key, "sigma": profile_sigma(profile),
                                "label": f"{role.replace('_', ' ')}: {fixture}, fill {settings.fill:g}",
                                "lights": 0, "lumens": 683.0 * settings.power}, [])
        else:
            key = ("other",)
            if key not in groups:
                groups[key] = ({"key": ["other"], "band_key": "other", "sigma": None, "label": "other lights",
                                "lights": 0, "lumens": None}, [])
        groups[key][0]["lights"] += 1
        groups[key][1].append(obj)
        for child in eevee.bundle_children(obj) if obj.type == "LIGHT" else ():
            groups[key][1].append(child)
    return [groups[key] for key in sorted(groups, key=str)]


def _set_image_format(settings, multilayer):
    if hasattr(settings, "media_type"):           # Blender 5: the multilayer EXR is a media type
        settings.media_type = "MULTI_LAYER_IMAGE" if multilayer else "IMAGE"
    else:
        settings.file_format = "OPEN_EXR_MULTILAYER" if multilayer else "OPEN_EXR"
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"


def _render_groups(scene, names):
    """Render ``scene`` to a multilayer EXR; ({light group: its luminance Y (H, W) float64}, seconds).

    Y = 0.2126 R + 0.7152 G + 0.0722 B of the group's pass (``core.colour.luminance``), so a lamp's
    colour (luminance 1) leaves its direct light's lux as a white lamp's."""
    from ..headless import rendered_still

    oiio = _oiio()
    layer = scene.view_layers[0].name
    wanted = {f"{layer}.Combined_{name}.{channel}": (name, index)
              for name in names for index, channel in enumerate("RGB")}
    found = {}
    with rendered_still(scene, "caustic-cones-lux-", "lux.exr") as (path, seconds):
        image = oiio.ImageInput.open(path)
        if image is None:
            raise OSError(f"lux map: cannot read the render ({oiio.geterror().strip()})")
        subimage = 0
        while image.seek_subimage(subimage, 0):
            spec = image.spec()
            pixels = None
            for index, channel in enumerate(spec.channelnames):
                if channel in wanted:
                    if pixels is None:
                        data = image.read_image(format=oiio.FLOAT)
                        if data is None or np.size(data) != spec.height * spec.width * spec.nchannels:
                            # a render cut short on a full disk: OIIO reads no pixels (it used to reach the
                            # reshape as "cannot reshape array of size 1")
                            raise OSError(f"lux map: the render {path} is truncated or damaged (is the disk "
                                          f"full?): {' '.join(oiio.geterror().split())[:200]}")
                        pixels = np.asarray(data).reshape(spec.height, spec.width, spec.nchannels)
                    found[wanted[channel]] = pixels[:, :, index].astype(np.float64)
            subimage += 1
        image.close()
    missing = sorted({name for name, _ in set(wanted.values()) - set(found)})
    if missing:
        raise OSError(f"lux map: the render has no light group pass (R, G and B) for {missing}")
    return {name: luminance(np.stack([found[name, index] for index in range(3)], axis=-1)) for name in names}, \
        seconds


def lux_map(scene, plane_height=0.8, samples=64, pixel_size=0.1, bounces=4, smooth_m=0.25, threads=0):
    """Render the lux map of the built section. Returns a dict with 'lux' (H, W), 'smoothed', 'extent', 'bays',
    'halves' (groups, 2, H, W), 'groups', ... (``samples`` >= 2: half of them in each of two renders;
    ``threads``: Cycles' render threads, 0 = one per core)."""
    import bpy

    from ..measure.floor_render import _diffuse_white, configure_render

    plan = stored_plan(scene)
    root = hall_root(scene)
    if root is None:
        raise InputError("the Córdoba hall's root object 'Cordoba' is missing; rebuild the hall")
    if not (math.isfinite(plane_height) and 0.0 < plane_height < plan.column_height):
        raise InputError(f"plane height must be in (0, {plan.column_height}) m, got {plane_height}")
    nx, ny = lux_grid(plan, pixel_size)
    if int(samples) < 2:
        raise InputError(f"samples must be >= 2 (two half-sample renders estimate the noise), got {samples}")
    checks.count("samples", int(samples), 2, MAX_RENDER_SAMPLES)
    checks.count("bounces", int(bounces), 0, MAX_BOUNCES)
    x0, x1, y0, y1 = plan.section_extent()
    width, depth = nx * pixel_size, ny * pixel_size        # whole pixels; the frame overhangs x1/y1 a little
    cx, cy = x0 + width / 2, y0 + depth / 2

    temp = _temporary_scene(scene)
    hidden = {obj.name: obj.visible_camera for obj in temp.objects}
    groups = light_groups(temp)
    lightgroups = {obj.name: obj.lightgroup for obj in temp.objects}
    names = [f"cc_lux_{index}" for index in range(len(groups))]
    made = []
    try:
        layer = temp.view_layers[0]
        for name, (_, members) in zip(names, groups):
            layer.lightgroups.add(name=name)
            for obj in members:
                obj.lightgroup = name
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
        if threads:         # several renders share the machine (a sweep's workers): each keeps to its share
            temp.render.threads_mode, temp.render.threads = "FIXED", int(threads)
        cycles = temp.cycles
        cycles.max_bounces = int(bounces)
        cycles.diffuse_bounces = int(bounces)
        cycles.glossy_bounces = int(bounces)
        cycles.transmission_bounces = int(bounces)
        cycles.transparent_max_bounces = 8
        _set_image_format(temp.render.image_settings, multilayer=True)
        half_samples = (int(samples) + 1) // 2
        cycles.samples = half_samples
        halves, seconds = np.zeros((len(groups), 2, ny, nx)), 0.0
        for half, seed in enumerate(SEEDS):
            cycles.seed = seed
            passes, spent = _render_groups(temp, names) if groups else ({}, 0.0)
            seconds += spent
            for index, name in enumerate(names):
                halves[index, half] = passes[name]
    finally:
        for obj in list(temp.objects):
            if obj.name in hidden:
                obj.visible_camera = hidden[obj.name]
            if obj.name in lightgroups:
                obj.lightgroup = lightgroups[obj.name]
        for obj, data, material in made:
            bpy.data.objects.remove(obj, do_unlink=True)
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            else:
                bpy.data.cameras.remove(data)
            if material is not None and material.users == 0:
                bpy.data.materials.remove(material)
        bpy.data.scenes.remove(temp)
    halves = LUMENS_PER_WATT * math.pi * halves       # floor_render's calibration: E = pi * pixel, in lx
    lux = halves.mean(axis=1).sum(axis=0) if groups else np.zeros((ny, nx))
    smoothed = gaussian_blur(lux, smooth_m / pixel_size)
    extent = (x0, x0 + width, y0, y0 + depth)
    return {"lux": lux.astype(np.float32), "smoothed": smoothed.astype(np.float32),
            "extent": extent, "pixel_size": pixel_size, "plane_height": plane_height,
            "samples": 2 * half_samples, "bounces": int(bounces), "seconds": seconds, "smooth_m": smooth_m,
            "halves": halves.astype(np.float32), "groups": [group for group, _ in groups], "plan": plan,
            "bays": bay_table(lux, smoothed, extent, plan)}
