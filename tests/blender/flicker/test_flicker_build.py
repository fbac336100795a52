"""Build Flicker / Clear Flicker through bpy: keys, per-lamp seeds, the EEVEE bundle, drawn
flames, the exact Clear round trip, building twice, and bad input that changes nothing."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.conftest import datablock_counts, reopened_after_bake


def _fcurves(action):
    return [fc for layer in action.layers for strip in layer.strips for bag in strip.channelbags for fc in bag.fcurves]


def _keys(fcurve):
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return co.reshape(-1, 2)


def _snapshot(bpy):
    """Everything Build may touch, in comparable form."""
    state = {"counts": datablock_counts(bpy), "actions": sorted(a.name for a in bpy.data.actions)}
    for obj in bpy.data.objects:
        state[f"children {obj.name}"] = sorted(child.name for child in obj.children)
    for light in bpy.data.lights:
        animation = light.animation_data
        entry = {"power": light.caustic_cone.power, "keys": sorted(light.keys()), "animation": animation is not None}
        if animation is not None:
            entry["action"] = animation.action.name if animation.action else None
            entry["slot"] = animation.action_slot.identifier if animation.action_slot else None
            entry["curves"] = ([(fc.data_path, _keys(fc).tolist()) for fc in _fcurves(animation.action)]
                               if animation.action else [])
        state[f"light {light.name}"] = entry
    return state


def _scene(bpy, frames=60, fps=24):
    from caustic_cones.blender.light import lights

    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    scene.frame_start, scene.frame_end = 1, frames
    a = lights.add_caustic_cone(scene, "test_ring", power=1.5, location=(0, 0, 2), name="Lamp A")
    b = lights.add_caustic_cone(scene, "test_ring", power=2.0, location=(1, 0, 2), name="Lamp B")
    c = lights.add_caustic_cone(scene, "test_peak20", power=1.0, location=(2, 0, 2), name="Lamp C")
    # B already has the user's own animation of the power, which Clear must bring back
    settings = b.data.caustic_cone
    settings.power = 2.0
    settings.keyframe_insert("power", frame=1)
    settings.power = 3.0
    settings.keyframe_insert("power", frame=30)
    settings.power = 2.0
    bpy.context.view_layer.update()
    for obj in scene.objects:
        obj.select_set(obj.name in ("Lamp A", "Lamp B"))
    return scene, a, b, c


def _power_per_watt(bpy, child, power):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return child.evaluated_get(depsgraph).data.energy / power


@pytest.mark.slow
def test_build_clear_round_trip(addon):
    bpy = addon
    from caustic_cones.blender.light import eevee
    from caustic_cones.blender.flicker import build as flicker_ops
    from caustic_cones.flicker.default_model import load_default_model

    scene, a, b, c = _scene(bpy)
    scene.frame_set(1)
    per_watt = [_power_per_watt(bpy, child, a.data.caustic_cone.power) for child in eevee.bundle_children(a)]
    before = _snapshot(bpy)

    assert bpy.ops.object.caustic_cone_flicker_build(seed=7) == {"FINISHED"}
    model = load_default_model()
    frames = np.arange(1, 61)
    powers = {}
    for obj, base in ((a, 1.5), (b, 2.0)):
        light = obj.data
        curves = _fcurves(light.animation_data.action)
        assert [fc.data_path for fc in curves] == ["caustic_cone.power"]
        keys = _keys(curves[0])
        assert_allclose(keys[:, 0], frames)
        expected = base * model.synthesize(60, [flicker_ops.lamp_seed(7, light.name)], fps=24)["brightness"][0]
        assert_allclose(keys[:, 1], expected, rtol=1e-6)
        assert curves[0].keyframe_points[10].interpolation == "LINEAR"
        powers[obj.name] = keys[:, 1]
    assert abs(np.corrcoef(powers["Lamp A"], powers["Lamp B"])[0, 1]) < 0.6      # lamps do not pulse together
    assert c.data.animation_data.action is None and not flicker_ops.has_flicker(c.data)  # not selected

    # the EEVEE bundle and the Cycles IES strength follow the keyed power
    scene.frame_set(17)
    power = a.data.caustic_cone.power
    assert_allclose(power, powers["Lamp A"][16], rtol=1e-6)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    energies = [child.evaluated_get(depsgraph).data.energy for child in eevee.bundle_children(a)]
    assert_allclose(energies, np.array(per_watt) * power, rtol=1e-5)

    # the drawn flame: a child seen by the camera only, its height keyed from the height series
    flames = [child for child in a.children if child.get(flicker_ops.FLAME_KEY)]
    assert len(flames) == 1
    flame = flames[0]
    assert flame.visible_camera and flame.visible_transmission
    assert not (flame.visible_diffuse or flame.visible_glossy or flame.visible_shadow or flame.visible_volume_scatter)
    assert flame.active_material.cycles.emission_sampling == "NONE"
    series = model.synthesize(60, [flicker_ops.lamp_seed(7, "Lamp A")], fps=24)
    height = {fc.array_index: _keys(fc)[:, 1] for fc in _fcurves(flame.animation_data.action)
              if fc.data_path == "scale"}
    assert_allclose(height[2], 0.02 * series["height_px"][0] / model.height_mean_px, rtol=1e-5)
    # emission strength = power / drawn area; the area of the 2 cm x 6 mm teardrop of revolution,
    # r(z) ~ sqrt(s + 0.02) (1 - s)^1.1, by quadrature (the 12-sided mesh is within a few %)
    z = np.linspace(0.0, 1.0, 20001)
    shape = np.sqrt(z + 0.02) * (1 - z) ** 1.1
    radius, height_m = 0.003 * shape / shape.max(), 0.02 * z
    area = np.trapz(2 * np.pi * radius * np.hypot(1.0, np.gradient(radius, height_m)), height_m)
    strength = flame.evaluated_get(depsgraph)[flicker_ops.STRENGTH_KEY]
    assert_allclose(strength, power / area, rtol=0.05)

    # building twice replaces, never duplicates
    after_first = _snapshot(bpy)
    assert bpy.ops.object.caustic_cone_flicker_build(seed=7) == {"FINISHED"}
    assert _snapshot(bpy) == after_first

    assert bpy.ops.object.caustic_cone_flicker_clear() == {"FINISHED"}
    # B's own animation is back in charge of its power (Clear ran at frame 17), A keeps its value
    user_curve = _fcurves(b.data.animation_data.action)[0]
    assert_allclose(b.data.caustic_cone.power, user_curve.evaluate(17), rtol=1e-6)
    # only the Light > Power lock (a driver) is left, as before Build
    assert a.data.animation_data.action is None and len(a.data.animation_data.drivers) == 1
    assert a.data.caustic_cone.power == 1.5
    scene.frame_set(1)
    assert _snapshot(bpy) == before


@pytest.mark.slow
def test_all_scope_and_video_source(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.flicker import build as flicker_ops
    from caustic_cones.rig.flame_video import write_flame_video

    video = tmp_path / "flame.mp4"
    write_flame_video(video, fps=120, seconds=3, size=[96, 96], seed=4)
    scene, a, b, c = _scene(bpy, frames=30, fps=30)
    before = _snapshot(bpy)
    assert bpy.ops.object.caustic_cone_flicker_build(filepath=str(video), scope="ALL", draw_flame=False) == {"FINISHED"}
    assert all(flicker_ops.has_flicker(obj.data) for obj in (a, b, c))
    assert not [o for o in bpy.data.objects if o.get(flicker_ops.FLAME_KEY)]
    assert bpy.ops.object.caustic_cone_flicker_clear(scope="ALL") == {"FINISHED"}
    assert _snapshot(bpy) == before


@pytest.mark.parametrize("case, message", [
    ("nothing_selected", "no Caustic Cone lights"),
    ("junk_video", "cannot open"),
    ("no_flame_video", "no flame"),
    ("zero_length_range", "no duration"),
    ("fps_mismatch", "faster than the flicker model"),
    ("bad_json", "kind"),
])
def test_bad_input_changes_nothing(addon, tmp_path, case, message):
    bpy = addon
    scene, a, b, c = _scene(bpy)
    filepath = ""
    if case == "nothing_selected":
        for obj in scene.objects:
            obj.select_set(False)
    elif case == "junk_video":
        filepath = str(tmp_path / "junk.mp4")
        (tmp_path / "junk.mp4").write_bytes(b"no video here")
    elif case == "no_flame_video":
        import cv2

        filepath = str(tmp_path / "dark.avi")
        writer = cv2.VideoWriter(filepath, cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (64, 64))
        for _ in range(80):
            writer.write(np.full((64, 64, 3), 12, np.uint8))
        writer.release()
    elif case == "zero_length_range":
        scene.frame_end = scene.frame_start
    elif case == "fps_mismatch":
        scene.render.fps = 240
    elif case == "bad_json":
        filepath = str(tmp_path / "model.json")
        (tmp_path / "model.json").write_text('{"kind": "not a flicker model"}')
    before = _snapshot(bpy)
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.object.caustic_cone_flicker_build(filepath=filepath)
    assert _snapshot(bpy) == before


def test_clear_without_flicker_is_refused(addon):
    bpy = addon
    _scene(bpy)
    before = _snapshot(bpy)
    with pytest.raises(RuntimeError, match="has no flicker|none of these"):
        bpy.ops.object.caustic_cone_flicker_clear()
    assert _snapshot(bpy) == before


def test_buttons_are_in_the_caustic_cone_panels(addon):
    bpy = addon
    from caustic_cones.blender.flicker import build as flicker_ops
    from caustic_cones.blender.light import panels

    for panel in (panels.DATA_PT_caustic_cone, panels.VIEW3D_PT_caustic_cones):
        assert flicker_ops.draw_flicker_buttons in panel._dyn_ui_initialize()


def _render(bpy, path):
    import cv2

    bpy.context.scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(np.float64) / 65535.0


def test_flame_is_seen_but_casts_no_light(addon, tmp_path):
    """Tiny Cycles render: the drawn flame is bright in the camera, and the lit floor is the same
    with and without it (the cone carries the light; the flame neither lights nor shadows)."""
    bpy = addon
    from caustic_cones.blender.light import lights

    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.cycles.seed = 1
    scene.render.resolution_x = scene.render.resolution_y = 64
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_depth = "16"
    scene.render.image_settings.color_management = "OVERRIDE"
    scene.view_settings.view_transform = "Standard"
    scene.frame_start, scene.frame_end = 1, 4
    floor = bpy.data.meshes.new("floor")
    floor.from_pydata([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [], [(0, 1, 2, 3)])
    scene.collection.objects.link(bpy.data.objects.new("floor", floor))
    lamp = lights.add_caustic_cone(scene, "test_ring", power=5.0, location=(0, 0, 0.3), name="Lamp")
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.lens = 12.0
    camera.location = (0.0, -0.12, 0.31)
    camera.rotation_euler = (math.radians(60.0), 0.0, 0.0)        # 30 degrees below the horizon
    scene.collection.objects.link(camera)
    scene.camera = camera
    lamp.select_set(True)

    assert bpy.ops.object.caustic_cone_flicker_build(draw_flame=False, flame_height=0.05,
                                                     flame_width=0.02) == {"FINISHED"}
    scene.frame_set(2)
    without = _render(bpy, tmp_path / "without.png")
    assert bpy.ops.object.caustic_cone_flicker_build(draw_flame=True, flame_height=0.05,
                                                     flame_width=0.02) == {"FINISHED"}
    scene.frame_set(2)
    with_flame = _render(bpy, tmp_path / "with.png")
    changed = np.abs(with_flame - without).max(axis=2) > 0.02
    assert 4 <= changed.sum() < 0.2 * changed.size                  # the flame covers a few pixels
    assert with_flame[changed].mean() > 2 * without[changed].mean()  # and is bright there
    floor_lit = ~changed & (without.mean(axis=2) > 0.02)
    assert floor_lit.sum() > 100                                     # the cone lights the floor in view
    assert_allclose(with_flame[floor_lit].mean(), without[floor_lit].mean(), rtol=0.01)


def test_bake_keeps_the_drawn_flame_burning(addon, tmp_path):
    """Issue 15: a baked file opened without the add-on drew the flicker flame black (its strength
    came from a driver bake left in place). Bake turns it into keyframes of the flame's strength."""
    bpy = addon
    from caustic_cones.blender.flicker import build as flicker_ops

    scene, a, b, c = _scene(bpy, frames=8)
    assert bpy.ops.object.caustic_cone_flicker_build(seed=3, draw_flame=True) == {"FINISHED"}
    flame = next(o for o in a.children if o.get(flicker_ops.FLAME_KEY))
    expected = []
    for frame in range(1, 9):
        scene.frame_set(frame)
        expected.append(flame[flicker_ops.STRENGTH_KEY])
    assert min(expected) > 0
    name = flame.name
    with reopened_after_bake(bpy, scene, tmp_path / "baked.blend"):
        flame = bpy.data.objects[name]
        assert flame.animation_data is None or len(flame.animation_data.drivers) == 0
        got = []
        for frame in range(1, 9):
            bpy.context.scene.frame_set(frame)
            got.append(flame[flicker_ops.STRENGTH_KEY])
        assert_allclose(got, expected, rtol=1e-5)


def test_a_lamp_model_keeps_its_one_flame_and_it_flickers_after_bake(addon, tmp_path):
    """Issue 15: Build Flicker drew a second flame over the visible model's flame. A lamp with a
    model gets no drawn flame; the model's flame follows the keyed power, and after bake a file
    opened without the add-on still flickers (keys, no driver). A lamp without a model still gets one."""
    bpy = addon
    from caustic_cones.blender.flicker import build as flicker_ops
    from caustic_cones.blender.lamps import models
    from caustic_cones.blender.light import lights

    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 1, 8
    modelled = lights.add_caustic_cone(scene, "round-high", power=0.015, location=(0, 0, 2), name="Modelled")
    models.add_model(scene.collection, None, "jar_lamp", "Modelled glass",
                     {"kind": "vessel", "fixture": "round", "fill": 0.5, "light": modelled.data.name}, (0, 0, 1.95))
    bare = lights.add_caustic_cone(scene, "round-high", power=0.015, location=(1, 0, 2), name="Bare")
    assert modelled.data != bare.data
    assert bpy.ops.object.caustic_cone_flicker_build(scope="ALL", seed=5, draw_flame=True) == {"FINISHED"}

    def drawn(obj):
        return [o for o in bpy.data.objects if o.get(flicker_ops.FLAME_KEY) and o.parent == obj]

    assert drawn(modelled) == [] and len(drawn(bare)) == 1
    flame_material = bpy.data.materials[f"Cordoba flame {modelled.data.name}"]
    strength = flame_material.node_tree.nodes["Flame"].inputs["Strength"]
    powers, expected = [], []
    for frame in range(1, 9):
        scene.frame_set(frame)
        powers.append(modelled.data.caustic_cone.power)
        expected.append(strength.default_value)
    assert np.ptp(powers) > 0.02 * np.mean(powers)                       # the power flickers ...
    assert_allclose(np.array(expected) / np.array(powers), expected[0] / powers[0], rtol=1e-5)  # ... and the flame with it

    material_name = flame_material.name
    with reopened_after_bake(bpy, scene, tmp_path / "baked.blend"):
        tree = bpy.data.materials[material_name].node_tree
        assert tree.animation_data.drivers.values() == []
        assert not [o for o in bpy.data.objects if o.get(flicker_ops.FLAME_KEY) and o.parent.name == "Modelled"]
        got = []
        for frame in range(1, 9):
            bpy.context.scene.frame_set(frame)
            got.append(tree.nodes["Flame"].inputs["Strength"].default_value)
        assert_allclose(got, expected, rtol=1e-5)


def test_a_lamp_models_flame_grows_and_leans_with_its_light_and_keeps_it_after_bake(addon, tmp_path):
    """Issue 15: the model's flame flickered only in brightness. Build keys its scale (width, width,
    height) about its base and its tilt from the light's own series (height / mean, width / mean,
    atan(lean / mean height)); nothing else of the lamp moves; Clear gives the flame back its rest pose;
    after bake a file opened without the add-on has the same keys and no driver."""
    bpy = addon
    from caustic_cones.blender.flicker import build as flicker_ops
    from caustic_cones.blender.lamps import models
    from caustic_cones.blender.light import lights
    from caustic_cones.core import lamp_model
    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.data import APPARATUS
    from caustic_cones.flicker.default_model import load_default_model

    frames = 12
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 1, frames
    cone = lights.add_caustic_cone(scene, "round-high", power=0.015, location=(0, 0, 2), name="Modelled")
    vessel = models.add_model(scene.collection, None, "jar_lamp", "Modelled glass",
                              {"kind": "vessel", "fixture": "round", "fill": 0.5, "light": cone.data.name}, (0.3, 0.2, 1.95))
    chains = models.add_model(scene.collection, None, "jar_lamp", "Modelled chains",
                              {"kind": "jar_suspension", "fixture": "round", "fill": 0.5, "drop": 1.0}, (0.3, 0.2, 1.95))
    (flame,) = vessel.children
    assert models.recipe_of(flame)["kind"] == "flame" and flame.active_material.name == f"Cordoba flame {cone.data.name}"
    assert "flame" not in {slot.material.name.split()[1] for slot in vessel.material_slots}   # one flame, the child's
    assert flame.visible_camera and flame.visible_transmission and not (flame.visible_diffuse or flame.visible_shadow)
    base = lamp_model.flame_base_z(load_apparatus(APPARATUS).configuration("round", 0.5, 0.0))
    bpy.context.view_layer.update()
    assert_allclose(flame.matrix_world.translation, (0.3, 0.2, 1.95 + base), atol=1e-6)
    rest = {o.name: [list(map(list, o.matrix_world)), o.data.name if o.data else None] for o in (vessel, chains, cone)}
    rest_flame = [list(map(list, flame.matrix_world))]

    assert bpy.ops.object.caustic_cone_flicker_build(scope="ALL", seed=5, draw_flame=True) == {"FINISHED"}
    assert not [o for o in bpy.data.objects if o.get(flicker_ops.FLAME_KEY)]        # no second, drawn flame
    model = load_default_model()
    series = model.synthesize(frames, [flicker_ops.lamp_seed(5, cone.data.name)], fps=24)
    height = series["height_px"][0] / model.height_mean_px
    width = series["width_px"][0] / model.width_mean_px
    lean = np.arctan(series["lean_px"][0] / model.height_mean_px)

    def pose():
        got = []
        for frame in range(1, frames + 1):
            bpy.context.scene.frame_set(frame)
            got.append((*flame.scale, *flame.rotation_axis_angle))
        return np.array(got)

    keyed = pose()
    assert np.ptp(keyed[:, 2]) > 0.02 and np.ptp(np.abs(keyed[:, 3])) > 0.005     # it does grow and lean
    assert_allclose(keyed[:, 0], width, rtol=1e-5)
    assert_allclose(keyed[:, 1], width, rtol=1e-5)
    assert_allclose(keyed[:, 2], height, rtol=1e-5)
    assert_allclose(keyed[:, 3], lean, rtol=1e-5, atol=1e-7)
    assert_allclose(np.hypot(keyed[:, 4], keyed[:, 5]), 1.0, rtol=1e-6)              # about a horizontal axis
    assert_allclose(keyed[:, 6], 0.0, atol=1e-7)
    for frame in (1, 7):                                                             # the rest of the lamp stays
        scene.frame_set(frame)
        assert_allclose(flame.matrix_world.translation, (0.3, 0.2, 1.95 + base), atol=1e-6)   # grows from its base
        for obj in (vessel, chains, cone):
            assert [list(map(list, obj.matrix_world)), obj.data.name] == rest[obj.name]
    assert vessel.animation_data is None and chains.animation_data is None and cone.animation_data is None

    assert bpy.ops.object.caustic_cone_flicker_clear(scope="ALL") == {"FINISHED"}
    assert flame.animation_data is None and flicker_ops.STATE_KEY not in flame.keys()
    assert flame.rotation_mode == "XYZ" and [list(map(list, flame.matrix_world))] == rest_flame
    assert not [a for a in bpy.data.actions if a.get(flicker_ops.MADE_KEY)]

    assert bpy.ops.object.caustic_cone_flicker_build(scope="ALL", seed=5) == {"FINISHED"}
    assert_allclose(pose(), keyed, rtol=1e-6, atol=1e-9)
    name = flame.name
    with reopened_after_bake(bpy, scene, tmp_path / "baked.blend"):
        flame = bpy.data.objects[name]
        assert len(flame.animation_data.drivers) == 0
        assert_allclose(pose(), keyed, rtol=1e-6, atol=1e-9)
