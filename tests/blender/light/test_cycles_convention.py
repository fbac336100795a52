"""Evidence for the Cycles light convention that caustic_cones.blender.light.cycles relies on.

Each case is one tiny Cycles render (32 x 32, 1 sample: a radius-0 light makes
every sample exact) of a light over the calibrated white floor, compared with
the analytic E = I(theta) cos(incidence) / d^2.
"""
import math

import numpy as np
import pytest

RES, EXTENT, HEIGHT = 32, 1.6, 0.4


def _curve_tree(tree, relative_at_degrees):
    """Texture Coordinate Normal -> Z -> arccos -> Float Curve (257 straight segments) -> Emission Strength.

    Built here by hand, not by the add-on, so the renders test Cycles' convention itself:
    arccos(z) = 180 deg - theta, theta from the light's -Z axis.
    """
    coordinates = tree.nodes.new("ShaderNodeTexCoord")
    separate = tree.nodes.new("ShaderNodeSeparateXYZ")
    angle = tree.nodes.new("ShaderNodeMath")
    angle.operation = "ARCCOSINE"
    curve = tree.nodes.new("ShaderNodeFloatCurve")
    curve.mapping.use_clip = False
    points = curve.mapping.curves[0].points
    for _ in range(255):
        points.new(0.5, 0.0)
    x = np.linspace(0.0, math.pi, 257)
    points.foreach_set("location", np.c_[x, relative_at_degrees(180.0 - np.degrees(x))].astype(np.float32).ravel())
    for point in points:
        point.handle_type = "VECTOR"
    curve.mapping.update()
    tree.links.new(coordinates.outputs["Normal"], separate.inputs["Vector"])
    tree.links.new(separate.outputs["Z"], angle.inputs[0])
    tree.links.new(angle.outputs["Value"], curve.inputs["Value"])
    tree.links.new(curve.outputs["Value"], tree.nodes["Emission"].inputs["Strength"])


def _render(bpy, kind, energy, *, relative=None, radius=0.0, rotation=(0.0, 0.0, 0.0), world_grey=None):
    from caustic_cones.blender.measure.floor_render import render_to_array, setup_floor_scene
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_floor_scene(scene, extent=EXTENT, res=RES, tilt_rad=0.0, engine="cycles", samples=1)
    if world_grey is not None:
        scene.world = bpy.data.worlds.new("grey")
        scene.world.color = (world_grey,) * 3
    data = bpy.data.lights.new("light", kind)
    data.energy, data.shadow_soft_size = energy, radius
    if kind == "SPOT":
        data.spot_size, data.spot_blend = math.pi, 0.0
    if relative is not None:
        data.use_nodes = True
        _curve_tree(data.node_tree, relative)
    obj = bpy.data.objects.new("light", data)
    obj.location, obj.rotation_euler = (0.0, 0.0, HEIGHT), rotation
    scene.collection.objects.link(obj)
    return math.pi * render_to_array(scene)[0], obj


def _analytic(intensity, axis=(0.0, 0.0, -1.0)):
    """E on the floor from a light at height HEIGHT with I(angle from ``axis``), angle in degrees."""
    centres = (np.arange(RES) + 0.5) / RES * EXTENT - EXTENT / 2
    x, y = np.meshgrid(centres, -centres)
    d = np.stack([x, y, np.full_like(x, -HEIGHT)], axis=-1)
    distance = np.linalg.norm(d, axis=-1)
    w = d / distance[..., None]
    angle = np.degrees(np.arccos(np.clip(w @ np.asarray(axis), -1, 1)))
    return intensity(angle) * (HEIGHT / distance) / distance ** 2


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_point_and_spot_power_is_intensity_times_four_pi(blender):
    for kind in ("POINT", "SPOT"):
        rendered, _ = _render(blender, kind, 4 * math.pi * 2.5)
        assert _rel(rendered, _analytic(lambda a: np.full_like(a, 2.5))) < 1e-4


def test_curve_of_arccos_z_is_the_profile_in_theta_from_minus_z(blender):
    # a ramp: the Emission strength is the curve's value, times P / (4 pi), on a point and a spot light
    ramp = lambda a: 1.0 + 0.8 * np.cos(np.radians(a) * 3.0)
    for kind in ("POINT", "SPOT"):
        rendered, _ = _render(blender, kind, 4 * math.pi * 2.0, relative=ramp)
        assert _rel(rendered, _analytic(lambda a: 2.0 * ramp(a))) < 2e-3
    # and a wrong reading of the angle (theta itself fed to the curve) would be far off
    assert _rel(rendered, _analytic(lambda a: 2.0 * ramp(180.0 - a))) > 0.05


def test_curve_follows_the_light_object_rotation(blender):
    ramp = lambda a: 1.0 + 0.8 * np.cos(np.radians(a) * 3.0)
    tilt = math.radians(20.0)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, relative=ramp, rotation=(0.0, tilt, 0.0))
    axis = (-math.sin(tilt), 0.0, -math.cos(tilt))      # the object's -Z after rotating about +y
    assert _rel(rendered, _analytic(ramp, axis)) < 2e-3
    assert _rel(rendered, _analytic(ramp)) > 0.05


def test_what_breaks_it_radius_and_world_light(blender):
    """The two ways a profiled light stops matching I cos^3 / h^2: a light radius, and world light."""
    ramp = lambda a: 1.0 + 0.8 * np.cos(np.radians(a) * 3.0)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, relative=ramp, radius=0.1)
    assert _rel(rendered, _analytic(ramp)) > 0.05
    # the factory world (grey 0.05) adds pi * 0.05 W/m^2 everywhere: at 1 W/sr it is a
    # few % under the lamp and tens of % at 60 degrees, growing as cos^-3
    flat = lambda a: np.full_like(a, 1.0)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, world_grey=0.05)
    assert rendered - _analytic(flat) == pytest.approx(np.full((RES, RES), math.pi * 0.05), rel=0.02)
