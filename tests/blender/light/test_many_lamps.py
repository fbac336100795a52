"""Many Caustic Cones in one file: each gets its own, correct representation, with no cross-talk.

Creating a lamp must not depend on the other lamps (it reuses the previous lamp's node
trees as copies and skips the whole-file scans, which made creating N lamps O(N^2));
these checks catch a copy that carries another lamp's table, driver, settings or children.
"""
import math

import pytest
from numpy.testing import assert_allclose

from caustic_cones.lamp_profiles import analytic


def _evaluated_energy(bpy, obj):
    return obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data.energy


def test_two_hundred_lamps_get_their_own_bundles_tables_and_drivers(addon):
    bpy = addon
    from caustic_cones.blender.light import cycles, eevee, handlers, lights
    from caustic_cones.core.spot_bundle import fit_spot_bundle, shadowless_lights
    scene = bpy.context.scene
    halls = [bpy.data.collections.new(name) for name in ("hall A", "hall B")]
    for hall in halls:
        scene.collection.children.link(hall)
    names = list(analytic.TEST_PROFILES)
    # A user's edits to one lamp (and to one of its bundle lights) must not reach the next lamps.
    edited = lights.add_caustic_cone(scene, names[0], power=0.7, location=(0, 0, 3), collection=halls[0])
    edited.data.use_shadow = False
    edited_children = eevee.bundle_children(edited)
    for child in edited_children:
        child.data.use_shadow = False
    cones = [lights.add_caustic_cone(scene, names[index % len(names)], power=0.5 + 0.01 * index,
                                     location=(index % 20, index // 20, 3.0), name=f"lamp {index}",
                                     collection=halls[index % 2]) for index in range(200)]
    objects_before = len(bpy.data.objects)
    bpy.context.view_layer.update()                 # the repair handler finds nothing to repair
    assert len(bpy.data.objects) == objects_before
    assert handlers.repair() == (0, 0)               # nor does a full rescan

    children_of = {}
    for obj in bpy.data.objects:
        if eevee.BUNDLE_KEY in obj.keys():
            children_of.setdefault(obj.parent.name, []).append(obj)
    per_watt = {}          # profile -> sorted (kind, spot size, blend, energy per watt) of its bundle
    shadowless = {name: set(shadowless_lights(fit_spot_bundle(analytic.test_profile(name), 0.02, 12),
                                              eevee.SHADOW_LEAK_FRACTION)) for name in names}
    bundle_data = set()
    for index, cone in enumerate(cones):
        light, settings = cone.data, cone.data.caustic_cone
        assert settings.is_caustic_cone and settings.builtin == names[index % len(names)]
        assert settings.power == pytest.approx(0.5 + 0.01 * index)
        assert light.use_shadow and light.users == 1
        # Cycles: its own node tree (embedded in its light) and driver, reading its own power
        fcurve = light.node_tree.animation_data.drivers[0]
        assert fcurve.driver.variables[0].targets[0].id == light
        assert light.node_tree.nodes["Caustic Cone Power"].inputs[1].default_value == pytest.approx(settings.power,
                                                                                                  rel=1e-6)
        # EEVEE: its own children, in its own collection, driven by its own power
        children = children_of[cone.name]
        assert len(children) == settings.bundle_size >= 1
        assert sorted(child[eevee.BUNDLE_KEY] for child in children) == list(range(settings.bundle_size))
        assert set(cone.users_collection) == {halls[index % 2]}
        signature = []
        for child in children:
            assert set(child.users_collection) == {halls[index % 2]}
            assert child.data.users == 1 and child.data.name not in bundle_data
            # the edited template's use_shadow does not leak: each light casts shadows unless it is one of the
            # weakest that eevee.build_bundle leaves shadowless
            assert child.data.use_shadow == (child[eevee.BUNDLE_KEY] not in shadowless[settings.builtin])
            bundle_data.add(child.data.name)
            assert child.data.node_tree.nodes["Emission"].inputs["Strength"].default_value == 0.0
            assert child.data.animation_data.drivers[0].driver.variables[0].targets[0].id == light
            spot = (child.data.spot_size, child.data.spot_blend) if child.data.type == "SPOT" else (0.0, 0.0)
            signature.append((child[eevee.BUNDLE_KEY], child.data.type, *spot,
                              _evaluated_energy(bpy, child) / settings.power))
        signature.sort()
        reference = per_watt.setdefault(settings.builtin, signature)
        assert [row[:2] for row in signature] == [row[:2] for row in reference]
        assert_allclose([row[2:] for row in signature], [row[2:] for row in reference], rtol=1e-5, atol=1e-7)
    assert len({cone.data.node_tree.as_pointer() for cone in cones}) == len(cones)
    for name in names:         # the same profile gives the same curve, whichever lamp it was copied from
        curves = {tuple(tuple(point.location) for point in
                        cone.data.node_tree.nodes["Caustic Cone Profile"].mapping.curves[0].points)
                  for cone in cones if cone.data.caustic_cone.builtin == name}
        assert len(curves) == 1
    assert not edited.data.use_shadow and not any(child.data.use_shadow for child in edited_children)

    # Changing one lamp's power changes its lights only.
    target, neighbour = cones[17], cones[18]
    before = {child.name: _evaluated_energy(bpy, child) for child in children_of[neighbour.name]}
    target.data.caustic_cone.power *= 2.0
    for child in children_of[target.name]:
        assert _evaluated_energy(bpy, child) / target.data.caustic_cone.power == pytest.approx(
            [row[-1] for row in per_watt[target.data.caustic_cone.builtin] if row[0] == child[eevee.BUNDLE_KEY]][0],
            rel=1e-5, abs=1e-7)
    assert {child.name: _evaluated_energy(bpy, child) for child in children_of[neighbour.name]} == before
    assert math.isclose(target.data.node_tree.nodes["Caustic Cone Power"].inputs[1].default_value,
                        target.data.caustic_cone.power, rel_tol=1e-6)
