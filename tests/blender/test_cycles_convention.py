"""Evidence for the Cycles light convention that caustic_cones.blender.cycles relies on.

Each case is one tiny Cycles render (32 x 32, 1 sample: a radius-0 light makes
every sample exact) of a light over the calibrated white floor, compared with
the analytic E = I(theta) cos(incidence) / d^2.
"""
import math

import numpy as np
import pytest

from caustic_cones.blender.cycles import CYCLES_IES_FACTOR

RES, EXTENT, HEIGHT = 32, 1.6, 0.4


def _ies_text(candela_at_degrees):
    angles = np.linspace(0.0, 180.0, 181)
    values = candela_at_degrees(angles)
    return "\n".join(["IESNA:LM-63-2002", "[TEST] convention", "TILT=NONE",
                      f"1 -1 1 {angles.size} 1 1 2 0 0 0", "1 1 0",
                      " ".join(f"{a:g}" for a in angles), "0", " ".join(f"{v:.6g}" for v in values)]) + "\n"


def _render(bpy, kind, energy, *, ies=None, radius=0.0, rotation=(0.0, 0.0, 0.0), world_grey=None):
    from caustic_cones.blender.floor_render import render_to_array, setup_floor_scene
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
    if ies is not None:
        data.use_nodes = True
        tree = data.node_tree
        node = tree.nodes.new("ShaderNodeTexIES")
        node.mode = "INTERNAL"
        node.ies = bpy.data.texts.new("convention.ies")
        node.ies.from_string(_ies_text(ies))
        tree.links.new(node.outputs["Fac"], tree.nodes["Emission"].inputs["Strength"])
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


def test_ies_node_factor_and_angle(blender):
    # flat 100 cd: exactly 100 * K_ies times P / (4 pi); no other normalisation
    rendered, _ = _render(blender, "SPOT", 4 * math.pi, ies=lambda a: np.full_like(a, 100.0))
    assert _rel(rendered, _analytic(lambda a: np.full_like(a, 100.0 * CYCLES_IES_FACTOR))) < 1e-4
    # a ramp: the default vector looks up theta from the light's -Z axis, on a point light too
    ramp = lambda a: 100.0 + 80.0 * np.cos(np.radians(a) * 3.0)
    for kind in ("SPOT", "POINT"):
        rendered, _ = _render(blender, kind, 4 * math.pi, ies=ramp)
        assert _rel(rendered, _analytic(lambda a: ramp(a) * CYCLES_IES_FACTOR)) < 2e-3


def test_ies_follows_the_light_object_rotation(blender):
    ramp = lambda a: 100.0 + 80.0 * np.cos(np.radians(a) * 3.0)
    tilt = math.radians(20.0)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, ies=ramp, rotation=(0.0, tilt, 0.0))
    axis = (-math.sin(tilt), 0.0, -math.cos(tilt))      # the object's -Z after rotating about +y
    assert _rel(rendered, _analytic(lambda a: ramp(a) * CYCLES_IES_FACTOR, axis)) < 2e-3
    assert _rel(rendered, _analytic(lambda a: ramp(a) * CYCLES_IES_FACTOR)) > 0.05


def test_what_breaks_it_radius_and_world_light(blender):
    """The two ways an IES light stops matching I cos^3 / h^2: a light radius, and world light."""
    ramp = lambda a: 100.0 + 80.0 * np.cos(np.radians(a) * 3.0)
    expected = _analytic(lambda a: ramp(a) * CYCLES_IES_FACTOR)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, ies=ramp, radius=0.1)
    assert _rel(rendered, expected) > 0.05
    # the factory world (grey 0.05) adds pi * 0.05 W/m^2 everywhere: at 1 W/sr it is a
    # few % under the lamp and tens of % at 60 degrees, growing as cos^-3
    flat = lambda a: np.full_like(a, 1.0)
    rendered, _ = _render(blender, "POINT", 4 * math.pi, world_grey=0.05)
    assert rendered - _analytic(flat) == pytest.approx(np.full((RES, RES), math.pi * 0.05), rel=0.02)
