"""The EEVEE bundle is in EEVEE's renders only: Cycles and Workbench leave it out of their scene.

Each bundle light's ``hide_render`` is a driver reading the lamp's ``hide_render`` and the rendering scene's engine
(``drivers.hide_outside_eevee``). To see whether Cycles has the bundle in its scene, the bundle's lights are
un-silenced (their node tree off): were they in it, Cycles would render their light on top of the cone's. Floor
renders 16 x 16, a cone 0.4 m above a white floor; the same file after baking, reopened without the add-on.
"""
import math

import pytest

pytestmark = pytest.mark.slow    # (renders: `make check` leaves it out)

RES, EXTENT, HEIGHT = 16, 2.0, 0.4


def _lamp(bpy):
    from caustic_cones.blender.light import eevee, lights
    from caustic_cones.blender.measure.floor_render import setup_floor_scene
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=1)
    cone = lights.add_caustic_cone(scene, "round-none", location=(0.0, 0.0, HEIGHT))
    return scene, cone, eevee.bundle_children(cone)


def _floor_sum(scene, engine):
    from caustic_cones.blender.measure.floor_render import configure_render, render_rgb
    configure_render(scene, res=RES, engine=engine, samples=1 if engine == "cycles" else 4)
    return math.pi * float(render_rgb(scene)[0].sum())


def _unsilence(children):
    for child in children:
        child.data.use_nodes = False


def _shown_lights(bpy, scene, engine):
    """Names of the light objects whose ``hide_render`` is off as ``scene``'s depsgraph evaluates it in ``engine``."""
    scene.render.engine = engine
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    return sorted(instance.object.name for instance in depsgraph.object_instances
                  if instance.object.type == "LIGHT" and not instance.object.hide_render)


def test_cycles_renders_without_the_bundle_and_eevee_with_it(addon):
    bpy = addon
    scene, cone, children = _lamp(bpy)
    assert len(children) > 1
    cycles, eevee_sum = _floor_sum(scene, "cycles"), _floor_sum(scene, "eevee")
    assert cycles > 0 and eevee_sum > 0
    _unsilence(children)
    assert _floor_sum(scene, "cycles") == pytest.approx(cycles, rel=1e-6)
    assert _floor_sum(scene, "eevee") == pytest.approx(eevee_sum, rel=1e-6)
    for child in children:      # the control: without the engine's driver, Cycles renders them
        child.driver_remove("hide_render")
        child.hide_render = False
    assert _floor_sum(scene, "cycles") > 1.5 * cycles


def test_each_engine_sees_its_own_representation(addon):
    bpy = addon
    scene, cone, children = _lamp(bpy)
    bundle = sorted(child.name for child in children)
    assert _shown_lights(bpy, scene, "BLENDER_EEVEE") == sorted([cone.name] + bundle)
    assert _shown_lights(bpy, scene, "CYCLES") == [cone.name]
    assert _shown_lights(bpy, scene, "BLENDER_WORKBENCH") == [cone.name]
    cone.hide_render = True
    assert _shown_lights(bpy, scene, "BLENDER_EEVEE") == []
    cone.hide_render = False
    assert _shown_lights(bpy, scene, "BLENDER_EEVEE") == sorted([cone.name] + bundle)


def test_a_baked_file_without_the_add_on_keeps_each_engine_to_its_lights(addon, tmp_path):
    from tests.conftest import reopened_after_bake
    bpy = addon
    scene, cone, children = _lamp(bpy)
    _unsilence(children)
    cycles, eevee_sum = _floor_sum(scene, "cycles"), _floor_sum(scene, "eevee")
    lamp_name = cone.name
    names = sorted([lamp_name] + [child.name for child in children])
    with reopened_after_bake(bpy, scene, tmp_path / "baked.blend"):
        scene = bpy.context.scene
        assert _shown_lights(bpy, scene, "BLENDER_EEVEE") == names
        assert _shown_lights(bpy, scene, "CYCLES") == [lamp_name]
        assert _floor_sum(scene, "cycles") == pytest.approx(cycles, rel=1e-4)
        assert _floor_sum(scene, "eevee") == pytest.approx(eevee_sum, rel=1e-4)
