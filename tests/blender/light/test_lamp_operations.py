"""What a user does to the lamp object acts on its EEVEE bundle as on its Cycles light, as on a plain light.

Floor renders (16 x 16, a cone 0.4 m above a white floor) in both engines: ``hide_render`` of the lamp darkens the
floor; M (move to another collection) takes the bundle along, so excluding that collection from the view layer
darkens the floor too; Light > Exposure doubles the light and Light > Colour tints it; ``hide_viewport`` and
hiding the lamp (H) take the bundle out of the viewport's depsgraph.
"""
import math

import pytest

pytestmark = pytest.mark.slow    # (renders: `make check` leaves it out)

RES, EXTENT, HEIGHT = 16, 2.0, 0.4
ENGINES = ("cycles", "eevee")


@pytest.fixture
def lamp(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.measure.floor_render import setup_floor_scene
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=1)
    return bpy, scene, lights.add_caustic_cone(scene, "test_ring", location=(0.0, 0.0, HEIGHT))


def _rgb_sums(scene):
    """{engine: the floor's summed linear R, G, B}."""
    from caustic_cones.blender.measure.floor_render import configure_render, render_rgb
    sums = {}
    for engine in ENGINES:
        configure_render(scene, res=RES, engine=engine, samples=1 if engine == "cycles" else 4)
        sums[engine] = math.pi * render_rgb(scene)[0].sum(axis=(0, 1))
    return sums


def test_hide_render_hides_the_lamp_in_both_engines(lamp):
    bpy, scene, cone = lamp
    lit = _rgb_sums(scene)
    assert all(lit[engine].sum() > 0 for engine in ENGINES)
    cone.hide_render = True
    assert all(_rgb_sums(scene)[engine].sum() == 0 for engine in ENGINES)
    cone.hide_render = False
    again = _rgb_sums(scene)
    for engine in ENGINES:
        assert again[engine].sum() == pytest.approx(lit[engine].sum(), rel=1e-3)


def test_moved_lamp_takes_its_bundle_and_its_collection_can_be_excluded(lamp):
    bpy, scene, cone = lamp
    from caustic_cones.blender.light import eevee
    lit = _rgb_sums(scene)
    other = bpy.data.collections.new("Other")
    scene.collection.children.link(other)
    other.objects.link(cone)                 # what M does: link to the new collection, unlink from the old
    scene.collection.objects.unlink(cone)
    bpy.context.view_layer.update()
    children = eevee.bundle_children(cone)
    assert children and all(list(child.users_collection) == [other] for child in children)
    moved = _rgb_sums(scene)
    for engine in ENGINES:
        assert moved[engine].sum() == pytest.approx(lit[engine].sum(), rel=1e-3)
    bpy.context.view_layer.layer_collection.children["Other"].exclude = True
    bpy.context.view_layer.update()
    assert all(_rgb_sums(scene)[engine].sum() == 0 for engine in ENGINES)


def test_light_exposure_and_colour_reach_the_bundle(lamp):
    bpy, scene, cone = lamp
    lit = _rgb_sums(scene)
    cone.data.exposure = 1.0
    cone.data.color = (1.0, 0.0, 0.0)
    tinted = _rgb_sums(scene)
    for engine in ENGINES:
        red, green, blue = tinted[engine]
        assert green == pytest.approx(0.0, abs=1e-6) and blue == pytest.approx(0.0, abs=1e-6), engine
        # x 2 for one stop; a red of 1 against the flame's red (its colour has luminance 1)
        assert red == pytest.approx(2.0 * lit[engine][0] / _flame_red(cone), rel=0.02), engine


def _flame_red(cone):
    from caustic_cones.blender.light import cycles
    return cycles.flame_rgb(cone.data)[0]


def test_hide_viewport_and_hiding_take_the_bundle_out_of_the_viewport(lamp):
    bpy, scene, cone = lamp
    from caustic_cones.blender.light import eevee

    def evaluated_names():
        return {obj.name for obj in bpy.context.evaluated_depsgraph_get().objects}

    names = {child.name for child in eevee.bundle_children(cone)}
    assert names <= evaluated_names()
    cone.hide_viewport = True
    bpy.context.view_layer.update()
    assert not names & evaluated_names() and cone.name not in evaluated_names()
    cone.hide_viewport = False
    bpy.context.view_layer.update()
    assert names <= evaluated_names()
    assert not any(bpy.data.objects[name].hide_viewport for name in names)
    cone.hide_set(True)                      # H: hidden in this view layer
    bpy.context.view_layer.update()
    assert not names & evaluated_names() and cone.name not in evaluated_names()
    cone.hide_set(False)
    bpy.context.view_layer.update()
    assert names <= evaluated_names()
