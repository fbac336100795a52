"""Render a floor irradiance map of a Caustic Cone with Cycles or EEVEE.

Scene: the light's apex at (0, 0, apex_height), nothing else but a diffuse white
floor (albedo 1, Lambertian) through the origin, tilted by ``tilt_rad`` about world
y (APPARATUS.md), seen straight on by an orthographic camera whose frame is the
floor square of side ``extent`` (image right = u, image up = v = world y), so the
image is already in the floor-map layout (row 0 at +v, column 0 at -u). No world
light, no bounces beyond the floor, no denoising, view transform 'Standard'
(linear EXR output, exposure 0, gamma 1), and a 0.01-pixel filter so every sample
sits at the pixel centre.

Calibration: a Lambertian floor of albedo 1 under irradiance E has radiance
L = E / pi, and the linear pixel's luminance Y (``render_to_array``) is L, so

    E = pi * pixel       [W/m^2 per W of flame flux, for power = 1]

checked against the analytic point light P / (4 pi) cos^3(theta) / h^2 (Cycles:
exact to float precision; tests/blender/light/test_render_correctness.py).
"""
import math

import numpy as np

from ...core.colour import luminance
from ...core.exr import read_exr

ENGINES = {"cycles": "CYCLES", "eevee": "BLENDER_EEVEE"}


def _diffuse_white(bpy):
    from ..materials import shader_material

    return shader_material("Caustic Cones floor (white Lambertian)", "ShaderNodeBsdfDiffuse",
                           {"Color": (1.0, 1.0, 1.0, 1.0), "Roughness": 0.0})[0]


def linear_film(scene):
    """The film holds the scene's radiance as rendered: no compositor, sequencer, transparency,
    view transform, look or exposure, and no world light (which would add to the floor)."""
    scene.render.use_compositing = False
    scene.render.use_sequencer = False
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.world = None


def configure_render(scene, *, res, engine, samples):
    """Render settings for a calibrated floor render with ``engine`` ('cycles' or 'eevee')."""
    if engine not in ENGINES:
        raise ValueError(f"floor render: engine {engine!r} is not one of {sorted(ENGINES)}")
    render = scene.render
    render.engine = ENGINES[engine]
    render.resolution_x = render.resolution_y = int(res)
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.filter_size = 0.01
    render.image_settings.file_format = "OPEN_EXR"
    render.image_settings.color_depth = "32"
    render.image_settings.color_mode = "RGB"
    render.image_settings.exr_codec = "ZIP"
    linear_film(scene)
    if engine == "cycles":
        cycles = scene.cycles
        cycles.device = "CPU"
        cycles.samples = int(samples)
        cycles.use_adaptive_sampling = False
        cycles.use_denoising = False
        cycles.filter_width = 0.01
        cycles.max_bounces = 0
        cycles.caustics_reflective = cycles.caustics_refractive = False
        cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
        cycles.seed = 0
    else:
        eevee = scene.eevee
        eevee.taa_render_samples = int(samples)
        eevee.light_threshold = 1e-6
        eevee.use_shadows = True
        eevee.use_raytracing = False


def setup_floor_scene(scene, *, extent, res, tilt_rad, engine, samples):
    """Floor, camera and render settings in ``scene`` (expected empty). Returns the floor object."""
    import bpy
    from mathutils import Euler, Vector
    configure_render(scene, res=res, engine=engine, samples=samples)

    half = 0.75 * extent   # floor larger than the frame so no edge is seen
    mesh = bpy.data.meshes.new("Caustic Cones floor")
    mesh.from_pydata([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)], [], [(0, 1, 2, 3)])
    mesh.materials.append(_diffuse_white(bpy))
    floor = bpy.data.objects.new("Caustic Cones floor", mesh)
    floor.rotation_euler = (0.0, tilt_rad, 0.0)
    scene.collection.objects.link(floor)

    camera_data = bpy.data.cameras.new("Caustic Cones floor camera")
    camera_data.type = "ORTHO"
    camera_data.ortho_scale = extent
    distance = 50.0 + 10.0 * extent
    camera_data.clip_start = 0.001
    # the floor is ``distance`` in front of the camera: a fixed 1000 m clipped it away past an extent of 95 m
    # (a map of zeros)
    camera_data.clip_end = 2.0 * distance
    camera_data.sensor_fit = "HORIZONTAL"
    camera = bpy.data.objects.new("Caustic Cones floor camera", camera_data)
    rotation = Euler((0.0, tilt_rad, 0.0))
    camera.location = rotation.to_matrix() @ Vector((0.0, 0.0, distance))
    camera.rotation_euler = rotation
    scene.collection.objects.link(camera)
    scene.camera = camera
    return floor


def render_to_array(scene):
    """Render ``scene`` to a temporary EXR; (its luminance Y as float64 (H, W), seconds).

    Y = 0.2126 R + 0.7152 G + 0.0722 B (``core.colour.luminance``): a lamp's colour (luminance 1)
    does not change it, so a coloured light measures what a white one does.
    """
    rgb, seconds = render_rgb(scene)
    return luminance(rgb), seconds


def render_rgb(scene):
    """Render ``scene`` to a temporary EXR; (its linear R, G, B as float64 (H, W, 3), seconds)."""
    from ..headless import rendered_still

    with rendered_still(scene, "caustic-cones-floor-", "floor.exr") as (path, seconds):
        image = read_exr(path)
    if image.ndim != 3 or image.shape[-1] < 3:
        raise OSError(f"floor render: expected an RGB render, got an image of shape {image.shape}")
    return image[..., :3].astype(np.float64), seconds


def render_floor_map(profile, *, power=1.0, apex_height, tilt_rad=0.0, extent=1.2, res=256, engine="cycles",
                     samples=None, light_settings=None, near_surfaces=False, offset=(0.0, 0.0)):
    """Irradiance map (res, res) in W/m^2 (APPARATUS.md layout) of ``profile`` rendered by Blender.

    Replaces the current file with a factory-fresh empty one (the caller's scene is
    lost: call it from a fresh process or save first). ``samples`` defaults to 4
    (Cycles: every sample is exact for a radius-0 light; the extra ones average
    the pixel-centre jitter) and 16 (EEVEE). ``light_settings`` are extra keyword
    arguments for :func:`lights.add_caustic_cone` (e.g. ``eevee_tolerance``); ``near_surfaces`` switches the
    light's Near Surfaces on (its table is made from ``profile``, the light at its apex). ``offset`` (x, y) m
    moves the light off the axis through the map centre: a wall or a step's piece is a tilted floor whose map
    centre is not below the lamp (the light at (x, y, apex_height) from that centre).
    Returns (irradiance, render seconds).
    """
    import bpy

    from ..headless import ensure_registered, fresh_file
    from ..light import lights
    normal = (math.sin(tilt_rad), 0.0, math.cos(tilt_rad))
    if not (math.isfinite(apex_height) and offset[0] * normal[0] + apex_height * normal[2] > 0):
        raise ValueError(f"floor render: the light at {(*offset, apex_height)} must be on the floor's lit side "
                         f"(apex height {apex_height} > 0 for a level floor)")
    if not (math.isfinite(extent) and extent > 0) or int(res) < 1:
        raise ValueError(f"floor render: extent {extent} and res {res} must be positive")
    if samples is None:
        samples = 4 if engine == "cycles" else 16
    fresh_file()
    registered_here = ensure_registered()
    try:
        scene = bpy.context.scene
        setup_floor_scene(scene, extent=extent, res=res, tilt_rad=tilt_rad, engine=engine, samples=samples)
        obj = lights.add_caustic_cone(scene, profile, power=power, location=(*offset, apex_height),
                                      **(light_settings or {}))
        if near_surfaces:
            obj.data.caustic_cone.near_surfaces = True
        pixels, seconds = render_to_array(scene)
    finally:
        if registered_here:
            fresh_file()
            from .. import unregister
            unregister()
    return math.pi * pixels, seconds
