"""The Caustic Cone light through its Python API and its operator (same checks both ways)."""
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.ies import write_ies
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.lamp_profiles import analytic
from tests.conftest import datablock_counts


def _curve_values(light):
    return [tuple(point.location) for point in light.node_tree.nodes["Caustic Cone Profile"].mapping.curves[0].points]


def _depsgraph_energy(bpy, obj):
    """Energies after driver evaluation (the evaluated copy of each light)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    return obj.evaluated_get(depsgraph).data.energy


def test_add_builds_both_representations(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, eevee, cycles
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=2.0, location=(0.5, 0.0, 1.2))
    light = obj.data
    settings = light.caustic_cone
    assert settings.is_caustic_cone and settings.source == "BUILTIN" and settings.builtin == "test_ring"
    assert light.type == "POINT" and light.shadow_soft_size == 0.0 and light.use_nodes
    assert tuple(obj.location) == pytest.approx((0.5, 0.0, 1.2))
    # Cycles: direction -> arccos -> Float Curve -> x power -> Emission; invisible to EEVEE (influence factors 0)
    tree = light.node_tree
    assert light.diffuse_factor == light.specular_factor == light.volume_factor == 0.0
    curve = tree.nodes["Caustic Cone Profile"].mapping.curves[0]
    assert len(curve.points) == cycles.TABLE_NODES == 257
    assert all(point.handle_type == "VECTOR" for point in curve.points)
    assert tree.nodes["Caustic Cone Angle"].operation == "ARCCOSINE"
    profile = lights.get_profile(light)
    # The curve holds solid-angle-weighted cell means on the 256-step grid over [0, pi], at
    # x = pi - theta; its peak (the light's per-watt energy / 4 pi) from a fine quadrature of every cell:
    nodes = np.linspace(0, math.pi, 257)
    half = math.pi / 256 / 2
    low, high = np.maximum(nodes - half, 0), np.minimum(nodes + half, math.pi)
    fine = low[:, None] + (high - low)[:, None] * np.linspace(0, 1, 401)[None, :]
    means = (np.trapz(profile.evaluate(fine) * np.sin(fine), fine, axis=1)
             / np.trapz(np.sin(fine), fine, axis=1))
    peak = means.max()
    assert peak == pytest.approx(analytic.ring(nodes).max(), rel=3e-3)     # and near the analytic ring's
    assert light.energy == pytest.approx(4 * math.pi * peak, rel=1e-5)
    x = np.array([point.location[0] for point in curve.points])
    y = np.array([point.location[1] for point in curve.points])
    assert_allclose(x, math.pi - nodes[::-1], atol=1e-6)
    assert_allclose(y, means[::-1] / peak, atol=1e-5)
    assert tree.nodes["Caustic Cone Power"].inputs[1].default_value == pytest.approx(2.0, rel=1e-6)
    # EEVEE: the bundle reproduces the profile analytically within the tolerance
    children = eevee.bundle_children(obj)
    assert len(children) == settings.bundle_size >= 2
    assert settings.bundle_error <= settings.eevee_tolerance
    theta = np.radians(np.linspace(0, 80, 200))
    total = np.zeros_like(theta)
    for child in children:
        data = child.data
        half = data.spot_size / 2 if data.type == "SPOT" else math.pi
        blend = data.spot_blend if data.type == "SPOT" else 0.0
        local = theta if child.rotation_euler[0] == 0 else math.pi - theta
        x = (np.cos(local) - math.cos(half)) / max((1 - math.cos(half)) * blend, 1e-12)
        attenuation = np.ones_like(theta) if data.type == "POINT" else np.clip(x, 0, 1) ** 2 * (3 - 2 * np.clip(x, 0, 1))
        # Blender light power P -> intensity P / (4 pi); the API divides out the flame power 2 W
        total += data.energy / (4 * math.pi) * attenuation / 2.0
        assert child.parent == obj and child.data.use_nodes
        assert child.data.node_tree.nodes["Emission"].inputs["Strength"].default_value == 0.0
    weight = np.cos(theta) ** 3 * np.sin(theta)
    target = profile.evaluate(theta)
    error = math.sqrt(np.sum(weight * (total - target) ** 2) / np.sum(weight * target ** 2))
    assert error < 1.5 * settings.eevee_tolerance


def test_power_drives_every_energy_and_can_be_keyframed(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, eevee, cycles
    obj = lights.add_caustic_cone(bpy.context.scene, "test_peak20", power=1.0)
    children = eevee.bundle_children(obj)
    per_watt = [_depsgraph_energy(bpy, child) for child in children]
    settings = obj.data.caustic_cone
    settings.power = 1.0
    settings.keyframe_insert("power", frame=1)
    settings.power = 3.0
    settings.keyframe_insert("power", frame=11)
    bpy.context.scene.frame_set(11)
    assert_allclose([_depsgraph_energy(bpy, child) for child in children], np.array(per_watt) * 3.0, rtol=1e-5)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    power = obj.evaluated_get(depsgraph).data.node_tree.nodes["Caustic Cone Power"]
    assert power.inputs[1].default_value == pytest.approx(3.0, rel=1e-5)
    bpy.context.scene.frame_set(6)
    assert_allclose([_depsgraph_energy(bpy, child) for child in children], np.array(per_watt) * 2.0, rtol=1e-3)


@pytest.mark.slow
def test_profile_changes_rebuild_and_leave_no_orphans(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, eevee
    empty = datablock_counts(bpy)
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring")
    ring_count = len(eevee.bundle_children(obj))
    obj.data.caustic_cone.builtin = "test_flat"       # update callback re-reads and rebuilds
    assert json.loads(obj.data.caustic_cone.profile_json)["provenance"]["analytic"] == "test_flat"
    assert len(eevee.bundle_children(obj)) == 1 < ring_count
    assert len(bpy.data.lights) == 2 and len(bpy.data.objects) == 2 and len(bpy.data.texts) == 0
    obj.data.caustic_cone.eevee_tolerance = 0.01
    obj.data.caustic_cone.builtin = "test_peak20"
    tight = len(eevee.bundle_children(obj))
    obj.data.caustic_cone.eevee_tolerance = 0.05
    loose = len(eevee.bundle_children(obj))
    assert loose < tight
    assert len(bpy.data.lights) == 1 + loose == len(bpy.data.objects)
    lights.remove_caustic_cone(obj)
    assert datablock_counts(bpy) == empty


def test_files_and_embedded_profiles(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import lights
    profile = analytic.test_profile("test_ring")
    json_path, ies_path = tmp_path / "ring.json", tmp_path / "ring.ies"
    profile.save_json(json_path)
    write_ies(profile, ies_path)
    for source in (str(json_path), str(ies_path), profile):
        obj = lights.add_caustic_cone(bpy.context.scene, source)
        stored = lights.get_profile(obj.data)
        assert_allclose(stored.evaluate(np.radians([0, 35, 60, 120])),
                        profile.evaluate(np.radians([0, 35, 60, 120])), rtol=1e-5)
    assert [o.data.caustic_cone.source for o in lights.caustic_cone_lights(bpy.context.scene)] == \
        ["JSON", "IES", "EMBEDDED"]


def _bad_inputs(tmp_path):
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text("{ this is not json")
    nan = tmp_path / "nan.json"
    negative = tmp_path / "negative.json"
    good = analytic.test_profile("test_flat").to_dict()
    nan.write_text(json.dumps({**good, "intensity": [float("nan")] + good["intensity"][1:]}))
    negative.write_text(json.dumps({**good, "intensity": [-1.0] + good["intensity"][1:]}))
    bad_ies = tmp_path / "bad.ies"
    bad_ies.write_text("IESNA:LM-63-2002\r\n[TEST] x\r\n1 -1 1 3 1 1 2 0 0 0\r\n")
    return [
        (dict(source="JSON", filepath=str(tmp_path / "missing.json")), "does not exist"),
        (dict(source="JSON", filepath=str(corrupt)), "not valid JSON"),
        (dict(source="JSON", filepath=str(nan)), "must be finite"),
        (dict(source="JSON", filepath=str(negative)), "negative"),
        (dict(source="IES", filepath=str(bad_ies)), "TILT"),
        (dict(source="BUILTIN", builtin="test_flat", power=0.0), "flame power"),
        (dict(source="BUILTIN", builtin="test_flat", power=-1.0), "flame power"),
        (dict(source="BUILTIN", builtin="test_flat", height=0.0), "height"),
        (dict(source="BUILTIN", builtin="test_flat", height=-0.2), "height"),
    ]


def test_operator_refuses_bad_input_leaving_nothing(addon, tmp_path):
    bpy = addon
    before = datablock_counts(bpy)
    for arguments, words in _bad_inputs(tmp_path):
        with pytest.raises(RuntimeError) as failure:    # bpy.ops raises on a reported ERROR
            bpy.ops.object.caustic_cone_add(**arguments)
        message = str(failure.value)
        assert words in message and "\n" not in message.strip(), (arguments, message)
        assert "Traceback" not in message
        assert datablock_counts(bpy) == before, arguments


def test_api_refuses_bad_input_leaving_nothing(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import lights
    from caustic_cones.core.errors import InputError
    before = datablock_counts(bpy)
    for arguments, words in _bad_inputs(tmp_path):
        profile = arguments.get("filepath") or arguments.get("builtin")
        extra = {key: arguments[key] for key in ("power", "height") if key in arguments}
        with pytest.raises(InputError, match=words.split()[0]):
            lights.add_caustic_cone(bpy.context.scene, profile, source=arguments["source"], **extra)
        assert datablock_counts(bpy) == before, arguments


def test_operator_adds_light_at_cursor_with_undo(addon):
    bpy = addon
    op = bpy.types.OBJECT_OT_caustic_cone_add
    assert op.bl_options == {"REGISTER", "UNDO"}
    bpy.context.scene.cursor.location = (1.0, 2.0, 3.0)
    assert bpy.ops.object.caustic_cone_add.poll()
    assert bpy.ops.object.caustic_cone_add("EXEC_DEFAULT", builtin="test_ring", power=0.5, height=0.1524,
                                           location=(1.0, 2.0, 3.0)) == {"FINISHED"}
    obj = bpy.context.view_layer.objects.active
    assert obj.data.caustic_cone.is_caustic_cone and obj.data.caustic_cone.power == pytest.approx(0.5)
    assert obj.data.caustic_cone.height == pytest.approx(0.1524)
    assert tuple(obj.location) == pytest.approx((1.0, 2.0, 3.0))
    assert bpy.ops.light.caustic_cone_sync.poll()
    assert bpy.ops.light.caustic_cone_sync() == {"FINISHED"}


def test_deleting_or_duplicating_a_cone_keeps_bundles_consistent(addon):
    bpy = addon
    from caustic_cones.blender.light import eevee, lights
    scene = bpy.context.scene
    empty = datablock_counts(bpy)
    obj = lights.add_caustic_cone(scene, "test_ring")
    copy = obj.copy()
    copy.data = obj.data.copy()          # what Shift+D does to a light (its children are not copied)
    scene.collection.objects.link(copy)
    bpy.context.view_layer.update()      # depsgraph handler: the duplicate gets its own bundle
    assert len(eevee.bundle_children(copy)) == copy.data.caustic_cone.bundle_size > 1
    original_table = _curve_values(obj.data)
    lights.set_profile(copy.data, "test_flat")
    assert obj.data.node_tree != copy.data.node_tree
    assert _curve_values(obj.data) == original_table
    assert _curve_values(copy.data) != original_table
    assert len(eevee.bundle_children(obj)) > 1 and len(eevee.bundle_children(copy)) == 1
    for cone in (obj, copy):
        light = cone.data
        bpy.data.objects.remove(cone, do_unlink=True)   # what Delete does: children are unparented
        bpy.data.lights.remove(light)
        bpy.context.view_layer.update()
    assert not [o for o in bpy.data.objects if eevee.BUNDLE_KEY in o.keys()]
    assert datablock_counts(bpy)["objects"] == empty["objects"] and not bpy.data.lights


def test_saved_file_reopens_with_both_representations(addon, tmp_path):
    bpy = addon
    from caustic_cones.blender.light import eevee, lights
    obj = lights.add_caustic_cone(bpy.context.scene, "test_peak20", power=1.5)
    count = len(eevee.bundle_children(obj))
    saved_energies = [_depsgraph_energy(bpy, child) for child in eevee.bundle_children(obj)]
    path = str(tmp_path / "cone.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Caustic Cone"]
    assert obj.data.caustic_cone.power == pytest.approx(1.5)
    assert len(eevee.bundle_children(obj)) == count
    assert len(obj.data.node_tree.nodes["Caustic Cone Profile"].mapping.curves[0].points) == 257
    obj.data.caustic_cone.power = 3.0      # the drivers survived the round trip
    assert_allclose([_depsgraph_energy(bpy, child) for child in eevee.bundle_children(obj)],
                    2.0 * np.array(saved_energies), rtol=1e-5)
    settings = obj.data.caustic_cone
    settings.keyframe_insert("power", frame=1)
    settings.power = 0.75
    settings.keyframe_insert("power", frame=5)
    bpy.context.scene.frame_set(5)
    assert_allclose([_depsgraph_energy(bpy, child) for child in eevee.bundle_children(obj)],
                    0.5 * np.array(saved_energies), rtol=1e-5)


def test_an_ies_file_comes_in_at_its_own_candela(addon):
    """A luminaire's IES file gives the candela it states (not scaled by the hall's 10 lm flame); the flame's lumens
    scale it only when asked."""
    bpy = addon
    from pathlib import Path
    from caustic_cones.core.ies import read_ies
    from caustic_cones.core.units import LUMENS_PER_WATT

    path = Path(__file__).resolve().parents[2] / "core" / "ies_corpus" / "bega_50988_1995.ies"
    # LM-63 after TILT=NONE: lamps, lumens, multiplier, n vertical, n horizontal, 5 more; 3 ballast numbers;
    # the angles; then the candela
    numbers = [float(v) for v in path.read_text(encoding="ascii").split("TILT=NONE")[1].split()]
    multiplier, vertical, horizontal = numbers[2], int(numbers[3]), int(numbers[4])
    file_candela = multiplier * max(numbers[13 + vertical + horizontal:])
    assert bpy.ops.object.caustic_cone_add(source="IES", filepath=str(path)) == {"FINISHED"}
    settings = bpy.context.view_layer.objects.active.data.caustic_cone
    profile = read_ies(str(path))
    peak_candela = profile.intensity.max() * settings.power * LUMENS_PER_WATT
    assert peak_candela == pytest.approx(file_candela, rel=1e-6)
    assert bpy.ops.object.caustic_cone_add(source="IES", filepath=str(path), ies_own_candela=False,
                                           lumens=10.0) == {"FINISHED"}
    assert bpy.context.view_layer.objects.active.data.caustic_cone.power == pytest.approx(10.0 / LUMENS_PER_WATT)
