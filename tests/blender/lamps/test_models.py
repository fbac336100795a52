"""Lamp models: what they hold, how they hang, that they do not light, that the flame follows and survives bake."""
import json
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.conftest import reopened_after_bake


def _models(bpy, role):
    from caustic_cones.blender.lamps.models import recipe_of
    return [o for o in bpy.context.scene.objects if o.get("cc_role") == role and recipe_of(o) is not None]


def _material_names(obj):
    return {slot.material.name for slot in obj.material_slots}


def test_jar_lamps_hold_water_oil_wick_flame_and_hang_on_chains(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.lamps.models import recipe_of
    models = _models(bpy, "jar_lamp")
    vessels = [o for o in models if recipe_of(o)["kind"] == "vessel"]
    chains = [o for o in models if o.name.startswith("Jar lamp chains")]
    cones = [o for o in bpy.context.scene.objects if o.get("cc_role") == "jar_lamp" and o.type == "LIGHT"
             and o.data.caustic_cone.is_caustic_cone]
    assert len(vessels) == len(chains) == len(cones) > 0
    names = _material_names(vessels[0])
    for key in ("glass|air", "water|glass", "oil|glass", "water|oil", "oil|air"):
        assert f"Cordoba lamp {key}" in names
    assert {"Cordoba wick holder", "Cordoba wick"} <= names
    (flame,) = vessels[0].children                 # the flame is its own object, so it can grow and lean
    assert _material_names(flame) == {f"Cordoba flame {json.loads(vessels[0]['cc_model'])['light']}"}
    assert flame.get("cc_role") == "jar_lamp" and not flame.visible_shadow and not flame.visible_diffuse
    assert _material_names(chains[0]) == {"Cordoba bronze"}
    # the chains reach from the jar up to the roof
    from caustic_cones.blender.tags import stored_plan
    roof = stored_plan(bpy.context.scene).roof_height
    bpy.context.view_layer.update()
    top = max((chains[0].matrix_world @ v.co).z for v in chains[0].data.vertices)
    assert top == pytest.approx(roof, abs=0.01)
    for obj in vessels + chains:
        assert obj.visible_camera and obj.visible_glossy and obj.visible_transmission
        assert not obj.visible_shadow and not obj.visible_diffuse


def test_glass_shaders_use_the_relative_index(lit_hall):
    bpy = lit_hall
    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.data import APPARATUS

    materials = load_apparatus(APPARATUS).materials
    water_in_glass = bpy.data.materials["Cordoba lamp water|glass"].node_tree.nodes["Glass BSDF"]
    assert_allclose(water_in_glass.inputs["IOR"].default_value, materials.ior("water") / materials.ior("glass"),
                    rtol=1e-6)


def test_flame_follows_the_lamp_power_and_survives_bake(lit_hall, tmp_path):
    bpy = lit_hall
    scene = bpy.context.scene
    cone = next(o for o in scene.objects if o.get("cc_role") == "jar_lamp" and o.type == "LIGHT")
    flame_name = f"Cordoba flame {cone.data.name}"
    flame = bpy.data.materials[flame_name]
    strength = flame.node_tree.nodes["Flame"].inputs["Strength"]
    before = strength.default_value
    assert before > 0
    cone.data.caustic_cone.power *= 2
    scene.frame_set(scene.frame_current)
    assert_allclose(strength.default_value, 2 * before, rtol=1e-5)
    with reopened_after_bake(bpy, scene, tmp_path / "baked.blend"):
        tree = bpy.data.materials[flame_name].node_tree
        assert tree.animation_data is None or len(tree.animation_data.drivers) == 0
        scene = bpy.context.scene
        scene.frame_set(scene.frame_current)
        assert_allclose(tree.nodes["Flame"].inputs["Strength"].default_value, 2 * before, rtol=1e-5)
        names = {m.name for m in bpy.data.materials}
        assert {"Cordoba lamp water|glass", "Cordoba lamp oil|air", "Cordoba bronze"} <= names
        assert any(o.name.startswith("Jar lamp chains") for o in bpy.data.objects)


def test_flame_has_its_lights_colour_at_the_old_brightness(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.light.flame import FLAME_LUMINANCE
    from caustic_cones.core.colour import FLAME_TEMPERATURE_K, blackbody_rgb, luminance

    cone = next(o for o in bpy.context.scene.objects if o.get("cc_role") == "jar_lamp" and o.type == "LIGHT")
    colour = bpy.data.materials[f"Cordoba flame {cone.data.name}"].node_tree.nodes["Flame"].inputs["Color"]
    assert_allclose(tuple(colour.default_value)[:3], FLAME_LUMINANCE * np.array(blackbody_rgb(FLAME_TEMPERATURE_K)),
                    rtol=1e-6)
    assert_allclose(luminance(tuple(colour.default_value)), luminance((1.0, 0.62, 0.26)), rtol=1e-4)  # as before
    cone.data.caustic_cone.flame_temperature = 2400.0
    assert_allclose(tuple(colour.default_value)[:3], FLAME_LUMINANCE * np.array(blackbody_rgb(2400.0)), rtol=1e-6)
    assert_allclose(tuple(cone.data.color), blackbody_rgb(2400.0), rtol=1e-6)


def test_far_models_are_cheaper_and_lod_restores_them(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.lamps.lod import apply_lod, clear_lod

    scene = bpy.context.scene
    models = _models(bpy, "jar_lamp") + _models(bpy, "polycandelon")
    near = {o.name: (o.data.name, len(o.data.polygons)) for o in models}
    flames = {m.name: m.node_tree.nodes["Flame"].inputs["Strength"].default_value
              for m in bpy.data.materials if m.name.startswith("Cordoba flame")}
    stats = apply_lod(scene, far_models_beyond=0.0)
    scene.frame_set(scene.frame_current)
    # the far flame shares its light's flame material, whose radiance stays the near flame's
    assert {m: bpy.data.materials[m].node_tree.nodes["Flame"].inputs["Strength"].default_value for m in flames} \
        == pytest.approx(flames, rel=1e-6)
    assert stats["far_models"] == len(models)
    for obj in models:
        assert len(obj.data.polygons) < near[obj.name][1] / 2
    # far glass: the same Glass BSDF for Cycles, only the tinted transparency for EEVEE (no mirror to light)
    far_glass = bpy.data.materials["Cordoba lamp water|glass far"].node_tree
    near_glass = bpy.data.materials["Cordoba lamp water|glass"].node_tree
    outputs = {n.target: n.inputs["Surface"].links[0].from_node for n in far_glass.nodes
               if n.bl_idname == "ShaderNodeOutputMaterial"}
    assert outputs["EEVEE"].bl_idname == "ShaderNodeBsdfTransparent"
    assert outputs["CYCLES"].bl_idname == "ShaderNodeBsdfGlass"
    assert outputs["CYCLES"].inputs["IOR"].default_value == near_glass.nodes["Glass BSDF"].inputs["IOR"].default_value
    clear_lod(scene)
    assert {o.name: (o.data.name, len(o.data.polygons)) for o in models} == near


@pytest.mark.slow    # (renders)
def test_visible_lamp_blocks_no_light_and_casts_no_caustic(addon):
    """Floor irradiance under a lamp, with its visible model and without: equal (outside the model's footprint)."""
    bpy = addon
    from caustic_cones.blender.lamps import models
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import render_to_array, setup_floor_scene
    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.data import APPARATUS
    from caustic_cones.lamp_profiles.lamp import predicted_profile

    extent, res, height = 1.6, 32, 0.381
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=extent, res=res, tilt_rad=0.0, engine="cycles", samples=4)
    scene.cycles.max_bounces = 4                   # room for a caustic, if the glass made one
    scene.cycles.caustics_reflective = scene.cycles.caustics_refractive = True
    profile = predicted_profile("round", 0.5, height)
    config = load_apparatus(APPARATUS).configuration("round", 0.5, 0.0)
    apex = height + config.flame_center[2] - profile.apex_offset
    cone = lights.add_caustic_cone(scene, profile, power=0.02, location=(0.0, 0.0, apex))
    without, _ = render_to_array(scene)
    vessel = models.add_model(scene.collection, None, "jar_lamp", "vessel",
                              {"kind": "vessel", "fixture": "round", "fill": 0.5, "light": cone.data.name},
                              (0.0, 0.0, height))
    models.add_model(scene.collection, None, "jar_lamp", "chains",
                     {"kind": "jar_suspension", "fixture": "round", "fill": 0.5, "drop": 1.0}, (0.0, 0.0, height))
    assert vessel.visible_camera
    with_models, _ = render_to_array(scene)
    centres = (np.arange(res) + 0.5) / res * extent - extent / 2
    outside = np.hypot(centres[None, :], centres[:, None]) > config.fixture.max_radius + 2 * extent / res
    assert without[outside].max() > 0
    assert_allclose(with_models[outside], without[outside], rtol=1e-3, atol=1e-6 * without.max())
    assert not np.allclose(with_models[~outside], without[~outside])       # the camera does see the lamp


@pytest.mark.slow    # (renders)
def test_eevee_shows_glass_oil_and_flame_and_the_cone_stays_the_light(addon, tmp_path):
    """EEVEE, one small render of two equal lamps mirrored about x = 0, the right one with its vessel
    model: away from the vessel the picture is mirror-symmetric (the model neither shadows nor lights
    the floor), and through the vessel the lit floor shows (no opaque glass: EEVEE refracted the black
    night probe, a black disc), tinted yellow by the oil, with the flame brighter than the floor."""
    bpy = addon
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    from caustic_cones.blender.lamps import models
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import setup_floor_scene
    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.core.exr import read_exr
    from caustic_cones.data import APPARATUS
    from caustic_cones.lamp_profiles.lamp import predicted_profile

    width, height_px, base, offset = 96, 64, 0.381, 0.22
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=2.0, res=width, tilt_rad=0.0, engine="eevee", samples=4)
    scene.render.resolution_y = height_px
    scene.render.image_settings.color_mode = "RGB"
    camera = scene.camera
    camera.data.type, camera.data.lens, camera.data.sensor_fit = "PERSP", 30.0, "AUTO"
    eye, target = Vector((0.0, 0.42, base + 0.62)), Vector((0.0, 0.0, base + 0.02))
    camera.location = eye
    camera.rotation_euler = (target - eye).to_track_quat("-Z", "Y").to_euler()
    profile = predicted_profile("round", 0.5, base)
    config = load_apparatus(APPARATUS).configuration("round", 0.5, 0.0)
    apex = base + config.flame_center[2] - profile.apex_offset
    cones = [lights.add_caustic_cone(scene, profile, power=0.02, location=(x, 0.0, apex)) for x in (-offset, offset)]
    for cone in cones:      # near-white light: a flame's (no blue below 1900 K) would hide the oil's yellowing
        cone.data.caustic_cone.flame_temperature = 6500.0
    models.add_model(scene.collection, None, "jar_lamp", "vessel",
                     {"kind": "vessel", "fixture": "round", "fill": 0.5, "light": cones[1].data.name},
                     (offset, 0.0, base))
    scene.render.filepath = str(tmp_path / "eevee.exr")
    bpy.ops.render.render(write_still=True)
    image = read_exr(str(tmp_path / "eevee.exr"))[..., :3].astype(np.float64)[::-1]   # row 0 at the bottom
    mirrored = image[:, ::-1]

    # the vessel's box on screen (and its mirror image), a pixel wider
    radius, top = config.fixture.max_radius, config.fixture.rim_z
    corners = [world_to_camera_view(scene, camera, Vector((offset + dx, dy, base + dz)))
               for dx in (-radius, radius) for dy in (-radius, radius) for dz in (0.0, top)]
    columns = [c.x * width for c in corners]
    rows = [c.y * height_px for c in corners]
    box = np.zeros((height_px, width), bool)
    box[max(int(min(rows)) - 1, 0):int(max(rows)) + 2, max(int(min(columns)) - 1, 0):int(max(columns)) + 2] = True
    away = ~(box | box[:, ::-1])
    luminance, mirrored_luminance = image @ [0.2126, 0.7152, 0.0722], mirrored @ [0.2126, 0.7152, 0.0722]
    lit = away & (luminance > 0.1 * luminance[away].max())
    assert lit.sum() > 0.2 * lit.size
    assert_allclose(luminance[lit].sum(), mirrored_luminance[lit].sum(), rtol=0.01)
    assert_allclose(luminance[lit], mirrored_luminance[lit], rtol=0.01, atol=0.005 * luminance[lit].max())

    seen, bare = image[box], mirrored[box]            # the vessel, and the same pixels of the bare lamp
    floor_max = luminance[away].max()
    assert (seen @ [0.2126, 0.7152, 0.0722]).max() > 3 * floor_max               # the flame shines
    ordinary = (seen @ [0.2126, 0.7152, 0.0722]) < floor_max
    ratio = seen[ordinary].sum(axis=0) / bare[ordinary].sum(axis=0)
    assert 0.7 < ratio[1] < 1.05, ratio                # the floor shows through the glass, a little dimmed
    assert ratio[2] < 0.9 * ratio[0], ratio            # and yellowed by the oil
