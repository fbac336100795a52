"""Level of detail for scenes with many lamps: model only what the camera needs.

Five reductions, each reversible (``clear_lod``) and measured by
``python -m caustic_cones.blender.bench.hall lod`` (1-4) and ``... hall models --eevee-lod`` (4, 5):

1. merge: the cone lights of one bay farther than ``merge_beyond`` metres from the
   camera become one Caustic Cone at their centroid with their summed power (same
   profile). Far away the lamps of a bay subtend a small angle, so the light they
   send to what the camera sees there changes little; near walls it does change.
2. coarse EEVEE bundles: cones farther than ``coarse_beyond`` get a spot bundle
   fitted with a looser tolerance (``coarse_tolerance``, at most
   ``coarse_max_spots`` spots) — fewer lights for EEVEE; Cycles' node tree is exact
   regardless, so this only changes EEVEE.
3. glass culling: lamp models (glass, water, flame) outside the camera's view
   (with a margin) or beyond ``glass_beyond`` are not rendered; they are only
   seen, never lighting, so only the pixels where they would be change.
4. far models: lamp models (vessels, flames and chains) farther than ``far_models_beyond``
   get their "far" mesh (``lamps.models``: 8 segments instead of 24, a rod for each
   chain, glass without its EEVEE reflection), a few pixels wide at that distance.
   ``far_models_distance`` gives the distance beyond which the far mesh is within a given
   number of pixels of the near one in the camera's picture. Applied for an EEVEE render
   only, it leaves Cycles' pictures as they are (in Cycles too it would draw the far meshes).
5. EEVEE shadows (``eevee_shadows_when_needed``): when no light EEVEE shades with casts a
   shadow (the lamps' EEVEE bundles placed without shadows), the scene's EEVEE shadows are
   turned off. The Caustic Cone lights themselves are dark in EEVEE (influence factors 0) but
   keep their shadow for Cycles, and EEVEE still builds and updates shadow maps for them (6
   tile maps per point light), which every visible surface, the lamp models above all, adds
   work to (measured in reports/mosque, ``bench.hall models``). The shadows dropped are those
   of lights that give EEVEE no light. EEVEE only: Cycles has no such setting.

Hidden originals carry ``obj["cc_lod_hidden"]``, simplified models
``obj["cc_lod_mesh"]`` (their near mesh's name); objects made by the LOD carry
``obj["cc_role"] == "lod"``; a scene whose EEVEE shadows it turned off ``scene["cc_lod_shadows"]``.
"""
import time

import bpy
from bpy_extras.object_utils import world_to_camera_view

from ...core.errors import InputError
from ..light import drivers, eevee, lights
from . import models
from .cones import ConeFactory
from ..tags import JAR_ROLE, POLY_ROLE, ROLE_KEY, hall_root

LOD_ROLE = "lod"
HIDDEN_KEY = "cc_lod_hidden"
NEAR_MESH_KEY = "cc_lod_mesh"
LAMP_ROLES = (JAR_ROLE, POLY_ROLE)
SHADOWS_KEY = "cc_lod_shadows"
EEVEE_FACTORS = ("diffuse_factor", "specular_factor", "volume_factor", "transmission_factor")


def _visibility_driver(obj):
    animation = obj.animation_data
    return animation.drivers.find("hide_render") if animation is not None else None


def _hide(obj):
    """Leave ``obj`` out of renders until :func:`clear_lod`. A bundle light's ``hide_render`` is a driver (the
    lamp's own, or the engine not EEVEE: ``drivers.hide_outside_eevee``), which would show it again at the next
    evaluation: its driver is muted while the LOD hides it."""
    driver = _visibility_driver(obj)
    if not obj.hide_render or (driver is not None and not driver.mute):
        if driver is not None:
            driver.mute = True
        obj.hide_render = True
        obj[HIDDEN_KEY] = True


def eevee_shadow_casters(scene):
    """The rendered light objects of ``scene`` that EEVEE shades with (a non-zero influence factor) and
    shadows from."""
    return [obj for obj in scene.objects if obj.type == "LIGHT" and not obj.hide_render and obj.data.use_shadow
            and any(getattr(obj.data, name) > 0 for name in EEVEE_FACTORS)]


def far_models_distance(scene, camera=None, tolerance_px=0.5):
    """Distance (m) beyond which every lamp model's far mesh lies within ``tolerance_px`` pixels of its near
    one in ``camera``'s picture (default the scene's camera) at the scene's resolution: d = delta f / t, with
    delta the most a far mesh departs from its near one (``core.lamp_model.far_detail_deviation`` for the
    widest vessel in the scene) and f the focal length in pixels, lens / sensor width x the picture's
    larger side (Blender's automatic sensor fit)."""
    from ...core.lamp_model import far_detail_deviation

    camera = camera or scene.camera
    if camera is None or camera.data.type != "PERSP":
        raise InputError("the far-model distance needs a perspective camera")
    if not tolerance_px > 0:
        raise InputError(f"tolerance_px must be > 0, got {tolerance_px}")
    vessels = {}
    for obj in scene.objects:
        recipe = models.recipe_of(obj)
        if recipe is not None and recipe["kind"] == "vessel":
            vessels[(recipe["fixture"], recipe["fill"], recipe.get("apparatus"))] = recipe
    radius = max((models.vessel_radius(recipe) for recipe in vessels.values()), default=0.0)
    render = scene.render
    pixels = max(render.resolution_x, render.resolution_y) * render.resolution_percentage / 100
    focal_px = camera.data.lens / camera.data.sensor_width * pixels
    return far_detail_deviation(radius) * focal_px / tolerance_px


def clear_lod(scene):
    """Undo ``apply_lod``: remove the LOD's objects, show the originals again."""
    if scene.get(SHADOWS_KEY):
        scene.eevee.use_shadows = True
        del scene[SHADOWS_KEY]
    # by name: removing a cone also removes its bundle children, which may be in the list
    for name in [o.name for o in bpy.data.objects if o.get(ROLE_KEY) == LOD_ROLE]:
        obj = bpy.data.objects.get(name)
        if obj is None:
            continue
        if lights.is_caustic_cone(obj):
            lights.remove_caustic_cone(obj)
        else:
            data = obj.data
            bpy.data.objects.remove(obj, do_unlink=True)
            if isinstance(data, bpy.types.Light) and data.users == 0:
                bpy.data.lights.remove(data)
    for obj in bpy.data.objects:
        if obj.get(HIDDEN_KEY):
            obj.hide_render = False
            driver = _visibility_driver(obj)
            if driver is not None:
                driver.mute = False
            del obj[HIDDEN_KEY]
        near = obj.get(NEAR_MESH_KEY)
        if near is not None:
            if near in bpy.data.meshes:
                obj.data = bpy.data.meshes[near]
            del obj[NEAR_MESH_KEY]


def _in_view(scene, camera, point, margin):
    co = world_to_camera_view(scene, camera, point)
    return co.z > 0 and -margin <= co.x <= 1 + margin and -margin <= co.y <= 1 + margin


def apply_lod(scene, camera=None, merge_beyond=None, coarse_beyond=None, coarse_tolerance=0.15, coarse_max_spots=3,
              cull_glass=False, glass_beyond=None, view_margin=0.1, far_models_beyond=None,
              eevee_shadows_when_needed=False):
    """Apply the chosen reductions for ``camera`` (default the scene's). Returns counts and seconds."""
    started = time.perf_counter()
    camera = camera or scene.camera
    if camera is None:
        raise InputError("level of detail needs a camera (the scene has none)")
    for name, value in (("merge_beyond", merge_beyond), ("coarse_beyond", coarse_beyond), ("glass_beyond", glass_beyond),
                        ("far_models_beyond", far_models_beyond)):
        if value is not None and not value >= 0:
            raise InputError(f"{name} must be >= 0 m, got {value}")
    clear_lod(scene)
    root = hall_root(scene)
    eye = camera.matrix_world.translation
    cones = [o for o in scene.objects if o.get(ROLE_KEY) in LAMP_ROLES and lights.is_caustic_cone(o)]
    stats = {"cones": len(cones), "merged_from": 0, "merged_into": 0, "coarse": 0, "glass_hidden": 0, "far_models": 0,
             "eevee_shadows_off": False}
    if eevee_shadows_when_needed and scene.eevee.use_shadows and not eevee_shadow_casters(scene):
        scene.eevee.use_shadows = False
        scene[SHADOWS_KEY] = True
        stats["eevee_shadows_off"] = True
    coll = bpy.data.collections.get("Cordoba LOD") or bpy.data.collections.new("Cordoba LOD")
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    kept = cones
    if merge_beyond is not None:
        groups, kept = {}, []
        for obj in cones:
            if (obj.matrix_world.translation - eye).length > merge_beyond and "cc_bay" in obj.keys():
                groups.setdefault((tuple(obj["cc_bay"]), obj.data.name), []).append(obj)
            else:
                kept.append(obj)
        factory = ConeFactory(scene, coll, root, LOD_ROLE)
        for (bay, data_name), members in groups.items():
            if len(members) == 1:
                kept.append(members[0])
                continue
            light = bpy.data.lights[data_name]
            profile = lights.get_profile(light)
            power = light.caustic_cone.power * len(members)
            centre = sum((m.location for m in members), members[0].location * 0) / len(members)
            merged = factory.make((data_name, len(members)), profile, power, tuple(centre),
                                  f"LOD bay {bay[0]}.{bay[1]} x{len(members)}")
            merged["cc_bay"] = bay
            for member in members:
                _hide(member)
                for child in eevee.bundle_children(member):
                    _hide(child)
            stats["merged_from"] += len(members)
            stats["merged_into"] += 1
    if coarse_beyond is not None:
        templates = {}
        for obj in kept:
            if (obj.matrix_world.translation - eye).length <= coarse_beyond:
                continue
            template = templates.get(obj.data.name)
            if template is None:
                settings = obj.data.caustic_cone
                template = lights.add_caustic_cone(scene, lights.get_profile(obj.data), power=settings.power,
                                                   name=f"LOD coarse {obj.data.name}", collection=coll,
                                                   eevee_tolerance=coarse_tolerance, eevee_max_spots=coarse_max_spots)
                template[ROLE_KEY] = LOD_ROLE
                template.hide_render = True
                for child in eevee.bundle_children(template):
                    child[ROLE_KEY] = LOD_ROLE
                    child.hide_render = True
                templates[obj.data.name] = template
            for child in eevee.bundle_children(obj):
                _hide(child)
            for child in eevee.bundle_children(template):
                twin = bpy.data.objects.new(child.name + " twin", child.data)
                twin[ROLE_KEY] = LOD_ROLE
                coll.objects.link(twin)
                twin.parent = obj
                twin.matrix_parent_inverse.identity()
                twin.rotation_euler = child.rotation_euler
                drivers.hide_outside_eevee(twin, obj)     # as every bundle light: EEVEE's only
            stats["coarse"] += 1
    if cull_glass or glass_beyond is not None:
        for obj in scene.objects:
            if obj.get(ROLE_KEY) not in LAMP_ROLES or obj.type != "MESH":
                continue
            point = obj.matrix_world.translation
            far = glass_beyond is not None and (point - eye).length > glass_beyond
            if far or (cull_glass and not _in_view(scene, camera, point, view_margin)):
                _hide(obj)
                stats["glass_hidden"] += 1
    if far_models_beyond is not None:
        for obj in scene.objects:
            recipe = models.recipe_of(obj) if obj.get(ROLE_KEY) in LAMP_ROLES else None
            if recipe is None or (obj.matrix_world.translation - eye).length <= far_models_beyond:
                continue
            obj[NEAR_MESH_KEY] = obj.data.name
            obj.data = models.model_mesh(recipe, "far")
            stats["far_models"] += 1
    stats["seconds"] = time.perf_counter() - started
    return stats
