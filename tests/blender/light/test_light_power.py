"""Light ▸ Power on a Caustic Cone: the node tree's scale, locked by a constant driver; the panel shows the flux."""
import math

import pytest

from tests.blender.light.test_panels import RecordingLayout


def _evaluated_energy(bpy, obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    return obj.evaluated_get(depsgraph).data.energy


def _lock(light):
    fcurve = light.animation_data.drivers.find("energy")
    assert fcurve is not None and not fcurve.driver.variables and fcurve.driver.is_simple_expression
    return float(fcurve.driver.expression)


def test_power_is_locked_at_the_trees_scale_and_edits_do_not_stick(addon):
    bpy = addon
    from caustic_cones.blender.light import cycles, lights
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=2.0)
    peak = cycles.table(lights.get_profile(obj.data))[2]
    assert _lock(obj.data) == pytest.approx(4 * math.pi * peak, rel=1e-9)
    obj.data.energy = 99.0                      # what typing into Light > Power does
    assert _evaluated_energy(bpy, obj) == pytest.approx(4 * math.pi * peak, rel=1e-6)
    # lamps made from the template keep one lock each, with their own profile's value
    other = lights.add_caustic_cone(bpy.context.scene, "test_peak20", power=1.0)
    other_peak = cycles.table(lights.get_profile(other.data))[2]
    assert len(other.data.animation_data.drivers) == 1
    assert _lock(other.data) == pytest.approx(4 * math.pi * other_peak, rel=1e-9)
    assert _evaluated_energy(bpy, obj) == pytest.approx(4 * math.pi * peak, rel=1e-6)


def test_bake_keeps_the_lock(addon):
    bpy = addon
    from caustic_cones.blender.light import bake as lamps_bake, lights
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=2.0)
    value = _lock(obj.data)
    lamps_bake.bake_scene(bpy.context.scene)
    assert not lamps_bake.driven_properties() and _lock(obj.data) == value


def test_panel_shows_the_flux_the_lamp_emits(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=0.5)
    flux = 0.5 * lights.get_profile(obj.data).total_flux()
    layout = RecordingLayout()
    panels.draw_settings(layout, obj.data)
    emits = next(text for text in layout.labels() if text.startswith("Emits"))
    assert emits == f"Emits {flux:.4g} W ({683 * flux:.4g} lm)"
    assert "object.caustic_cone_to_ies_light" in layout.operators()


def test_lengths_in_labels_follow_the_scene_units(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels
    scene = bpy.context.scene
    lights.add_caustic_cone(scene, "test_ring", power=1.0, height=0.381)
    scene.unit_settings.system, scene.unit_settings.length_unit = "METRIC", "METERS"
    assert panels.scene_length(scene, 0.381) == "0.381 m"
    scene.unit_settings.scale_length = 0.01            # 1 Blender unit = 1 cm
    assert panels.scene_length(scene, 0.381) == "0.004 m"            # 3 decimals, as Blender shows it
    scene.unit_settings.length_unit = "CENTIMETERS"
    assert panels.scene_length(scene, 0.381) == "0.381 cm"
    scene.unit_settings.system, scene.unit_settings.length_unit = "IMPERIAL", "INCHES"
    assert panels.scene_length(scene, 38.1 * 0.0254 / 0.01) == '38.100"'
    scene.unit_settings.length_unit = "ADAPTIVE"
    assert panels.scene_length(scene, 1.0) == bpy.utils.units.to_string("IMPERIAL", "LENGTH", 0.01, precision=3)
    layout = RecordingLayout()
    panels.draw_scene_list(layout, scene)
    assert any(panels.scene_length(scene, 0.381) in text for text in layout.labels())
