"""Light and shadow linking set on a Caustic Cone reach its EEVEE bundle (EEVEE renders), and
Rebuild on a lamp linked from a library is an ERROR report, not a traceback."""
import numpy as np
import pytest

pytestmark = pytest.mark.slow    # (renders: `make check` leaves it out)

RES, EXTENT, HEIGHT = 32, 2.0, 1.0


def _scene(bpy):
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import setup_floor_scene
    scene = bpy.context.scene
    floor = setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="eevee", samples=1)
    cone = lights.add_caustic_cone(scene, "test_ring", power=1.0, location=(0.0, 0.0, HEIGHT))
    return scene, floor, cone


def _render(bpy, scene):
    from caustic_cones.blender.measure.floor_render import render_to_array
    bpy.context.view_layer.update()          # the depsgraph handler passes linking on to the bundle
    return render_to_array(scene)[0]


def _slots(bpy, obj):
    from caustic_cones.blender.light import eevee
    return {(child.light_linking.receiver_collection, child.light_linking.blocker_collection)
            for child in eevee.bundle_children(obj)}


def test_light_linking_reaches_the_bundle_and_comes_back_out(addon):
    bpy = addon
    scene, floor, cone = _scene(bpy)
    lit = _render(bpy, scene)
    assert lit.max() > 0
    receivers = bpy.data.collections.new("Receivers")
    receivers.objects.link(bpy.data.objects.new("not the floor", None))
    cone.light_linking.receiver_collection = receivers
    unlit = _render(bpy, scene)
    assert _slots(bpy, cone) == {(receivers, None)}
    assert unlit.max() <= 1e-3 * lit.max()            # the floor is not a receiver: EEVEE leaves it dark
    receivers.objects.link(floor)
    np.testing.assert_allclose(_render(bpy, scene), lit, rtol=1e-3, atol=1e-6 * lit.max())
    cone.light_linking.receiver_collection = None
    np.testing.assert_allclose(_render(bpy, scene), lit, rtol=1e-3, atol=1e-6 * lit.max())
    assert _slots(bpy, cone) == {(None, None)}


def test_shadow_linking_reaches_the_bundle(addon):
    bpy = addon
    scene, floor, cone = _scene(bpy)
    mesh = bpy.data.meshes.new("occluder")
    half = 0.3
    mesh.from_pydata([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)], [], [(0, 1, 2, 3)])
    occluder = bpy.data.objects.new("occluder", mesh)
    occluder.location = (0.0, 0.0, 0.5)
    occluder.visible_camera = False           # the camera above sees the floor, the occluder only shadows it
    scene.collection.objects.link(occluder)
    centre = slice(RES // 2 - 2, RES // 2 + 2)
    shadowed = _render(bpy, scene)
    blockers = bpy.data.collections.new("Blockers")
    blockers.objects.link(bpy.data.objects.new("not the occluder", None))
    cone.light_linking.blocker_collection = blockers
    unshadowed = _render(bpy, scene)
    assert _slots(bpy, cone) == {(None, blockers)}
    assert shadowed[centre, centre].max() <= 0.05 * unshadowed[centre, centre].min()
    cone.light_linking.blocker_collection = None
    np.testing.assert_allclose(_render(bpy, scene), shadowed, rtol=1e-3, atol=1e-6 * unshadowed.max())


def test_a_new_bundle_takes_the_lamps_linking(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    scene, floor, cone = _scene(bpy)
    receivers = bpy.data.collections.new("Receivers")
    cone.light_linking.receiver_collection = receivers
    cone.data.caustic_cone.eevee_tolerance = 0.05           # rebuilds the bundle
    assert _slots(bpy, cone) == {(receivers, None)}
    lights.sync(cone)
    assert _slots(bpy, cone) == {(receivers, None)}


def test_rebuild_of_a_lamp_linked_from_a_library_is_an_error_report(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import lights
    from tests.conftest import datablock_counts
    lamps = bpy.data.collections.new("Lamps")
    bpy.context.scene.collection.children.link(lamps)
    lights.add_caustic_cone(bpy.context.scene, "test_ring", power=1.0, collection=lamps)
    library = str(tmp_path / "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(library, link=True) as (source, target):
        target.collections = ["Lamps"]
    instance = bpy.data.objects.new("Lamps instance", None)
    instance.instance_type, instance.instance_collection = "COLLECTION", target.collections[0]
    bpy.context.scene.collection.objects.link(instance)
    light = next(obj.data for obj in target.collections[0].objects if lights.is_caustic_cone(obj))
    before = datablock_counts(bpy)
    with bpy.context.temp_override(light=light):
        with pytest.raises(RuntimeError) as report:       # bpy.ops turns an ERROR report into this
            bpy.ops.light.caustic_cone_sync()
    message = str(report.value)
    assert message.startswith("Error: ") and "is linked from" in message and "library.blend" in message
    assert "Traceback" not in message and "\n" not in message.strip()
    assert datablock_counts(bpy) == before
