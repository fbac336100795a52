"""The physical lamp in Blender (glass, water, oil, wick holder, flame) and a floor that measures irradiance.

The brute-force reference of the bench: the apparatus geometry of
:mod:`caustic_cones.core.apparatus` (the same revolved meshes the Mitsuba rig traces)
built as Blender objects, rendered by Cycles path tracing onto a diffuse floor.

Optics. Every interface is a smooth Glass BSDF. Cycles does not track the medium a
ray is in; a Glass BSDF's IOR is the ratio across the surface, inverted when the ray
hits the back face. The apparatus orients each interface's normal towards its
``outside`` medium, so the shader IOR is ``ior_inside / ior_outside`` and the face
winding (with custom normals set to the apparatus normals) agrees with that.
The wick holder is a black diffuse disk (absorbs on both faces).

Flame: a sphere of radius r and total flux Phi = 1 W, either
 * ``flame="mesh"``: an emissive UV sphere. Cycles' Emission closure of strength S has
   radiance S (measured: exitance pi S W/m^2), so S = Phi / (pi A) with A the mesh's
   area (about 4 pi r^2); or
 * ``flame="light"``: a point light of radius r (Blender >= 4 renders it as a sphere
   light) with ``energy = Phi`` W, needed for MNEE shadow caustics, which only
   follow light objects.
Both calibrations are checked against the bare-flame analytic irradiance
E = Phi / (4 pi) * cos^3(theta) / h^2 in ``tests/evaluate/test_bench.py``.

Floor receiver: a white (albedo 1) Lambertian plane of side ``extent`` on the
floor-map frame of APPARATUS.md (tilted by ``tilt`` about world y), seen by an
orthographic camera along its normal, up = +y, so image row 0 is +v and column 0 is
-u: the floor-map layout directly. A Lambertian floor of albedo 1 under irradiance
E has radiance L = E / pi, so E = pi * pixel. The lamp's objects are invisible to
camera rays (the camera looks through them at the floor). ``diffuse_bounces = 1``
lets a floor path continue once through the glass to the flame but forbids
floor-to-floor inter-reflection, which the ground truth excludes. The pixel filter
is a 1-pixel box, so a pixel is the mean over its square, like the rig's film.
"""
import math

import bpy
import numpy as np

from ..materials import shader_material
from ..measure.floor_render import linear_film, render_to_array

CAMERA_DISTANCE = 50.0   # m from the floor along its normal; orthographic, so only clipping cares


def _mesh_object(name, vertices, faces, normals, material, collection):
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", np.asarray(vertices, dtype=np.float32).ravel())
    faces = np.asarray(faces, dtype=np.int32)
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate(clean_customdata=False)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    if normals is not None and len(mesh.vertices) == len(normals):
        mesh.normals_split_custom_set_from_vertices([tuple(n) for n in np.asarray(normals, dtype=np.float64)])
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    return obj


def _glass_material(ratio):
    name = f"glass_ratio_{ratio:.6f}"
    if name in bpy.data.materials:
        return bpy.data.materials[name]
    return shader_material(name, "ShaderNodeBsdfGlass",
                           {"IOR": ratio, "Roughness": 0.0, "Color": (1.0, 1.0, 1.0, 1.0)})[0]


def _diffuse_material(name, value):
    return shader_material(name, "ShaderNodeBsdfDiffuse", {"Color": (value, value, value, 1.0)})[0]


def _emission_material(name, strength):
    return shader_material(name, "ShaderNodeEmission", {"Strength": strength, "Color": (1.0, 1.0, 1.0, 1.0)})[0]


def _hide_from_camera(obj):
    obj.visible_camera = False


def add_flame(scene, center, radius, flux, *, flame="mesh", caustics_light=False, collection=None):
    """The flame sphere of total flux ``flux`` W (see module docstring for both forms)."""
    collection = collection or scene.collection
    if flame == "light":
        light = bpy.data.lights.new("flame", "POINT")
        light.energy = flux
        light.shadow_soft_size = radius
        light.color = (1.0, 1.0, 1.0)
        light.cycles.is_caustics_light = bool(caustics_light)
        obj = bpy.data.objects.new("flame", light)
        obj.location = center
        collection.objects.link(obj)
    elif flame == "mesh":
        mesh = bpy.data.meshes.new("flame")
        import bmesh
        bm = bmesh.new()
        bmesh.ops.create_uvsphere(bm, u_segments=48, v_segments=24, radius=radius)
        bm.to_mesh(mesh)
        bm.free()
        mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
        # Scale the strength by the mesh's true area so the polygonal sphere emits exactly ``flux``.
        area = sum(p.area for p in mesh.polygons)
        mesh.materials.append(_emission_material("flame", flux / (math.pi * area)))
        obj = bpy.data.objects.new("flame", mesh)
        obj.location = center
        collection.objects.link(obj)
    else:
        raise ValueError(f"flame must be 'mesh' or 'light', got {flame!r}")
    _hide_from_camera(obj)
    return obj


def build_physical_lamp(scene, configuration, *, azimuth_segments=256, flame="mesh", caustics=False,
                        offset=(0.0, 0.0, 0.0), with_holder=True, collection=None):
    """Glass, liquids, wick holder and flame of a :class:`Configuration`, as Blender objects.

    ``caustics`` marks the glass as MNEE caustic casters and the flame light as a
    caustics light (needs ``flame="light"``). ``offset`` moves the whole lamp.
    Returns the list of created objects.
    """
    from ...core.apparatus import disk_mesh
    collection = collection or scene.collection
    shift = np.asarray(offset, dtype=np.float64)
    objects = []
    for k, interface in enumerate(configuration.interfaces):
        v, f, n = interface.mesh(azimuth_segments)
        obj = _mesh_object(f"if{k:02d}_{interface.name}", v + shift, f, n,
                           _glass_material(interface.ior_inside / interface.ior_outside), collection)
        obj.cycles.is_caustics_caster = bool(caustics)
        _hide_from_camera(obj)
        objects.append(obj)
    if with_holder:
        v, f, n = disk_mesh(configuration.holder_center, configuration.holder_radius, 64)
        black = bpy.data.materials.get("black") or _diffuse_material("black", 0.0)
        obj = _mesh_object("wick_holder", v + shift, f, n, black, collection)
        _hide_from_camera(obj)
        objects.append(obj)
    center = tuple(np.asarray(configuration.flame_center, dtype=np.float64) + shift)
    objects.append(add_flame(scene, center, configuration.flame_radius, configuration.flame_flux,
                             flame=flame, caustics_light=caustics, collection=collection))
    return objects


def add_floor_receiver(scene, extent, res, tilt=0.0, *, caustics_receiver=False):
    """White Lambertian floor of side ``extent`` m and an orthographic camera (floor-map layout)."""
    from ...core.planes import floor_frame
    normal, _, _ = floor_frame(tilt)
    half = 0.5 * extent
    vertices = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    mesh = bpy.data.meshes.new("floor")
    mesh.from_pydata([tuple(v) for v in vertices], [], [(0, 1, 2, 3)])
    mesh.materials.append(_diffuse_material("floor_white", 1.0))
    floor = bpy.data.objects.new("floor", mesh)
    floor.rotation_euler = (0.0, tilt, 0.0)
    floor.cycles.is_caustics_receiver = bool(caustics_receiver)
    scene.collection.objects.link(floor)
    camera_data = bpy.data.cameras.new("floor_camera")
    camera_data.type = "ORTHO"
    camera_data.ortho_scale = extent
    camera_data.clip_start = 0.1
    camera_data.clip_end = 2.0 * CAMERA_DISTANCE
    camera = bpy.data.objects.new("floor_camera", camera_data)
    camera.location = tuple(CAMERA_DISTANCE * normal)
    camera.rotation_euler = (0.0, tilt, 0.0)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.resolution_x = scene.render.resolution_y = int(res)
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    return floor, camera


def configure_cycles(scene, samples, *, seed=0, caustics=True, filter_glossy=0.0, guiding=False,
                     max_bounces=24):
    """Unbiased-by-default Cycles settings for a brute-force floor render (no denoising, no adaptivity)."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = int(samples)
    c.seed = int(seed)
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = max_bounces
    c.diffuse_bounces = 1
    c.glossy_bounces = max_bounces
    c.transmission_bounces = max_bounces
    c.transparent_max_bounces = 8
    c.volume_bounces = 0
    c.caustics_reflective = bool(caustics)
    c.caustics_refractive = bool(caustics)
    c.blur_glossy = float(filter_glossy)
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    if hasattr(c, "use_guiding"):
        c.use_guiding = bool(guiding)
    elif guiding:
        raise ValueError("this Cycles build has no path guiding")
    scene.display_settings.display_device = "sRGB"
    linear_film(scene)


def configure_eevee(scene, samples):
    """EEVEE settings for a floor render: no shadows (nothing occludes), no bloom, the same colour management."""
    scene.render.engine = "BLENDER_EEVEE"
    scene.eevee.taa_render_samples = int(samples)
    scene.eevee.use_shadows = False
    scene.eevee.use_raytracing = False
    # EEVEE culls a light where its intensity falls below light_threshold (default 0.01):
    # at the bench's 1 W flame that cut 25 % of the floor flux (measured); the
    # extension's floor_render.py uses the same 1e-6.
    scene.eevee.light_threshold = 1e-6
    scene.render.filter_size = 0.5
    scene.display_settings.display_device = "sRGB"
    linear_film(scene)


def render_floor(scene):
    """Render the scene's camera and return (irradiance map (res, res) float64 W/m^2, seconds of render)."""
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGB"
    radiance, seconds = render_to_array(scene)
    return math.pi * radiance, seconds
