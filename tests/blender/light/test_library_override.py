"""A library override of a linked lamp can change its flame power and colour temperature, and keeps them on
reopen: the settings are LIBRARY_OVERRIDABLE. The lamp's collection is linked and overridden (its objects), then
its light and its bundle's lights (Outliner > Library Override > Make > Selected & Content); the new power reaches
the Cycles tree and the EEVEE bundle's energies, the temperature the light's and the bundle's colour."""
import numpy as np
import pytest
from numpy.testing import assert_allclose


def _lamp(bpy):
    from caustic_cones.blender.light import eevee
    return next(obj for obj in bpy.data.objects if obj.type == "LIGHT" and obj.data.caustic_cone.is_caustic_cone
                and eevee.BUNDLE_KEY not in obj.keys() and obj.override_library is not None)


def _state(bpy, cone):
    from caustic_cones.blender.light import eevee
    depsgraph = bpy.context.evaluated_depsgraph_get()
    children = eevee.bundle_children(cone)
    tree = cone.data.evaluated_get(depsgraph).node_tree
    return {"power": cone.data.caustic_cone.power, "temperature": cone.data.caustic_cone.flame_temperature,
            "cycles": tree.nodes["Caustic Cone Power"].inputs[1].default_value,
            "eevee": [child.evaluated_get(depsgraph).data.energy for child in children],
            "colours": [tuple(cone.data.color)] + [tuple(child.evaluated_get(depsgraph).data.color)
                                                    for child in children]}


def test_an_override_changes_power_and_temperature_and_keeps_them_on_reopen(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import eevee, lights
    scene = bpy.context.scene
    lamps = bpy.data.collections.new("Lamps")
    scene.collection.children.link(lamps)
    lights.add_caustic_cone(scene, "test_ring", power=1.0, location=(0.0, 0.0, 1.0), collection=lamps)
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "library.blend"))

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    with bpy.data.libraries.load(str(tmp_path / "library.blend"), link=True) as (_, linked):
        linked.collections = ["Lamps"]
    instance = bpy.data.objects.new("Lamps", None)
    instance.instance_type, instance.instance_collection = "COLLECTION", linked.collections[0]
    scene.collection.objects.link(instance)
    linked.collections[0].override_hierarchy_create(scene, bpy.context.view_layer, reference=instance,
                                                    do_fully_editable=True)
    cone = _lamp(bpy)
    for child in eevee.bundle_children(cone):
        child.data.override_create(remap_local_usages=True)
    cone.data.override_create(remap_local_usages=True)
    before = _state(bpy, cone)
    cone.data.caustic_cone.power = 2.0
    cone.data.caustic_cone.flame_temperature = 2500.0
    bpy.context.view_layer.update()
    edited = _state(bpy, cone)
    assert edited["power"] == pytest.approx(2.0) and edited["temperature"] == pytest.approx(2500.0)
    assert edited["cycles"] == pytest.approx(2.0)
    assert_allclose(edited["eevee"], 2.0 * np.array(before["eevee"]), rtol=1e-5)
    assert edited["colours"][0] != before["colours"][0]
    assert_allclose(edited["colours"][1:], [edited["colours"][0]] * (len(edited["colours"]) - 1), rtol=1e-6)

    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "shot.blend"))
    reopened = _state(bpy, _lamp(bpy))
    for key in ("power", "temperature", "cycles"):
        assert reopened[key] == pytest.approx(edited[key]), key
    assert_allclose(reopened["eevee"], edited["eevee"], rtol=1e-6)
    assert_allclose(reopened["colours"], edited["colours"], rtol=1e-6)
