"""Level of detail: merging far lamps keeps the power, coarse bundles shrink, glass culling, full undo."""
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)


def _rendered_cones(bpy):
    from caustic_cones.blender.light import lights
    return [o for o in bpy.context.scene.objects if lights.is_caustic_cone(o) and not o.hide_render]


def _visible_lights(bpy):
    return sorted(o.name for o in bpy.context.scene.objects if o.type == "LIGHT" and not o.hide_render)


def test_merging_far_bays_keeps_the_total_power(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.lamps.lod import apply_lod, clear_lod

    scene = bpy.context.scene
    before = _visible_lights(bpy)
    power = sum(o.data.caustic_cone.power for o in _rendered_cones(bpy))
    stats = apply_lod(scene, merge_beyond=0.0)
    kept = _visible_lights(bpy)
    lamps = [o for o in scene.objects if o.type == "LIGHT"]
    assert sorted(o.name for o in _shown_in_eevee(bpy, lamps)) == kept     # the merged lamps' bundles stay out
    cones = _rendered_cones(bpy)
    # jar lamps: 2 per bay in 2 bays; cups: 2 rings per tray in 2 bays -> one cone per (bay, profile)
    assert stats["merged_into"] == 2 + 2 * 2 == len(cones)
    assert_allclose(sum(o.data.caustic_cone.power for o in cones), power, rtol=1e-6)
    clear_lod(scene)
    assert _visible_lights(bpy) == before
    assert not [o for o in bpy.data.objects if o.get("cc_role") == "lod"]


def _shown_in_eevee(bpy, objects):
    """The objects an EEVEE render includes: the evaluated ``hide_render`` (a bundle light's is a driver)."""
    bpy.context.scene.render.engine = "BLENDER_EEVEE"
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    return [o for o in objects if not o.evaluated_get(depsgraph).hide_render]


def test_coarse_bundles_have_fewer_spots_and_only_far_away(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.light import eevee
    from caustic_cones.blender.lamps.lod import apply_lod, clear_lod

    scene = bpy.context.scene
    cone = next(o for o in _rendered_cones(bpy) if o.get("cc_role") == "jar_lamp")
    full = len(eevee.bundle_children(cone))
    stats = apply_lod(scene, coarse_beyond=0.0, coarse_tolerance=0.3, coarse_max_spots=2)
    assert stats["coarse"] == stats["cones"]
    shown = [c for c in cone.children if not c.hide_render]
    assert full > 2 and 1 <= len(shown) <= 2
    # what EEVEE renders too: the full bundle's visibility drivers must not show it again beside the coarse one
    assert len(_shown_in_eevee(bpy, cone.children)) == len(shown)
    clear_lod(scene)
    assert len([c for c in cone.children if not c.hide_render]) == full
    assert len(_shown_in_eevee(bpy, cone.children)) == full
    apply_lod(scene, coarse_beyond=1e6)
    assert len([c for c in cone.children if not c.hide_render]) == full


def test_glass_outside_the_view_is_not_rendered(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.lamps.lod import apply_lod, clear_lod

    scene = bpy.context.scene
    camera = scene.camera
    camera.rotation_euler.z += 3.14159          # look away from the hall, at the section's open end
    bpy.context.view_layer.update()
    models = [o for o in scene.objects if o.get("cc_role") in ("jar_lamp", "polycandelon") and o.type == "MESH"]
    stats = apply_lod(scene, cull_glass=True)
    assert stats["glass_hidden"] == sum(1 for o in models if o.hide_render) > 0
    clear_lod(scene)
    assert not any(o.hide_render for o in models)


def test_lod_refuses_negative_distances(lit_hall):
    from caustic_cones.blender.lamps.lod import apply_lod
    from caustic_cones.core.errors import InputError

    with pytest.raises(InputError, match="merge_beyond"):
        apply_lod(lit_hall.context.scene, merge_beyond=-1.0)


def test_eevee_shadows_go_off_only_when_no_eevee_shaded_light_casts_one(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.light import eevee
    from caustic_cones.blender.lamps.lod import apply_lod, clear_lod, eevee_shadow_casters

    scene = bpy.context.scene
    assert scene.eevee.use_shadows and eevee_shadow_casters(scene)          # the bundles cast shadows, as placed
    assert not apply_lod(scene, eevee_shadows_when_needed=True)["eevee_shadows_off"] and scene.eevee.use_shadows
    cones = [o for o in _rendered_cones(bpy)]
    assert all(o.data.use_shadow for o in cones)       # the Caustic Cones keep their (Cycles) shadow, dark in EEVEE
    for light in {child.data for cone in cones for child in eevee.bundle_children(cone)}:
        light.use_shadow = False
    assert eevee_shadow_casters(scene) == []
    assert apply_lod(scene, eevee_shadows_when_needed=True)["eevee_shadows_off"] and not scene.eevee.use_shadows
    assert all(o.data.use_shadow for o in cones)
    clear_lod(scene)
    assert scene.eevee.use_shadows


def test_far_models_distance_is_where_the_far_mesh_is_within_the_pixel_tolerance(lit_hall):
    bpy = lit_hall
    from caustic_cones.blender.lamps.lod import far_models_distance

    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 640, 360, 50
    scene.camera.data.lens, scene.camera.data.sensor_width = 50.0, 36.0
    # the widest vessel (round jar, r = 0.08 m) moves in by 0.08 (cos 7.5 - cos 22.5 deg) = 5.4 mm, less than the
    # chain's 10 mm links against its 3 mm rod: 7 mm; the focal length is 50 / 36 x 320 px
    assert_allclose(far_models_distance(scene, tolerance_px=0.5), 0.007 * (50 / 36 * 320) / 0.5, rtol=1e-6)
    assert_allclose(far_models_distance(scene, tolerance_px=2.0), 0.007 * (50 / 36 * 320) / 2.0, rtol=1e-6)
