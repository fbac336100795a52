"""Add > Light > Caustic Cone from Profile: a drawn half-profile -> a Caustic Cone and the vessel's model."""
import json
import types

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.conftest import datablock_counts

BEAKER = [(0.0, 0.0), (0.042, 0.0), (0.045, 0.11), (0.047, 0.12)]


def _curve(bpy, points, name="profile"):
    curve = bpy.data.curves.new(name, "CURVE")
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    for point, (r, z) in zip(spline.points, points):
        point.co = (r, 0.0, z, 1.0)
    obj = bpy.data.objects.new(name, curve)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def test_a_drawn_beaker_becomes_a_caustic_cone_with_its_vessel(addon):
    bpy = addon
    _curve(bpy, BEAKER[::-1])          # drawn from the rim down: the operator starts at the axis end
    bpy.context.scene.cursor.location = (1.0, 2.0, 0.0)
    result = bpy.ops.object.caustic_cone_from_profile(wall=0.003, bottom=0.005, fill=0.5, height=2.0, power=0.5,
                                                      rays=8000)
    assert result == {"FINISHED"}
    light = bpy.context.view_layer.objects.active
    settings = light.data.caustic_cone
    assert settings.is_caustic_cone and settings.fixture == "drawn" and settings.power == pytest.approx(0.5)
    profile = json.loads(settings.profile_json)
    assert profile["provenance"]["source"] == "description"
    assert profile["provenance"]["validated_by_photographs"] is False
    # the flame: fill 0.5 of the (0.12 - 0.005 - 0.030) m column above the 5 mm bottom, oil 5 mm, flame 12 mm up
    flame_local = 0.005 + 0.5 * (0.12 - 0.005 - 0.030) + 0.005 + 0.012
    assert_allclose(tuple(light.location), (1.0, 2.0, 2.0 + flame_local), atol=1e-6)
    models = [o for o in bpy.data.objects if o.name.startswith("Caustic Cone from Profile vessel")]
    assert sorted(o.name.split()[-1] for o in models) == ["glass", "oil", "water"]
    glass = next(o for o in models if o.name.endswith("glass"))
    assert glass.data.materials[0].node_tree.nodes["Glass BSDF"].inputs["IOR"].default_value == pytest.approx(1.52)
    z = np.array([v.co.z for v in glass.data.vertices])
    assert z.min() == pytest.approx(2.0) and z.max() == pytest.approx(2.12)
    from caustic_cones.blender.light import panels
    assert panels.description_note(light.data).startswith("From the description alone")


def test_a_drawn_vessel_starts_at_the_halls_flame(addon):
    bpy = addon
    from caustic_cones.blender.light.lights import DEFAULT_LUMENS
    _curve(bpy, BEAKER)
    assert bpy.ops.object.caustic_cone_from_profile(rays=4000, add_model=False) == {"FINISHED"}
    settings = bpy.context.view_layer.objects.active.data.caustic_cone
    assert settings.lumens == pytest.approx(DEFAULT_LUMENS) and DEFAULT_LUMENS == pytest.approx(10.0)


@pytest.mark.parametrize("points, message", [
    ([(0.0, 0.0), (0.04, 0.0), (0.02, 0.05), (0.05, 0.03), (0.06, 0.1)], "goes down"),
    ([(0.01, 0.0), (0.04, 0.0), (0.04, 0.1)], "must start on the axis"),
    ([(0.0, 0.0), (0.04, 0.0), (0.04, 0.02)], "cannot hold the liquid"),
])
def test_a_bad_profile_reports_an_error_and_creates_nothing(addon, points, message):
    bpy = addon
    _curve(bpy, points)
    before = datablock_counts(bpy)
    reports = []
    from caustic_cones.blender.lamps.from_profile import OBJECT_OT_caustic_cone_from_profile as Operator
    fake = types.SimpleNamespace(wall=0.003, bottom=0.004, glass_ior=1.52, fill=0.5, height=2.0, lumens=10.0,
                                 power=0.0, properties=types.SimpleNamespace(is_property_set=lambda name: False),
                                 rays=4000, add_model=True,
                                 report=lambda kind, text: reports.append((kind, text)))
    assert Operator.execute(fake, bpy.context) == {"CANCELLED"}
    assert len(reports) == 1 and reports[0][0] == {"ERROR"} and message in reports[0][1]
    assert "\n" not in reports[0][1]
    assert datablock_counts(bpy) == before


def test_poll_asks_for_a_curve(addon):
    bpy = addon
    from caustic_cones.blender.lamps.from_profile import OBJECT_OT_caustic_cone_from_profile as Operator
    bpy.context.view_layer.objects.active = None
    assert not Operator.poll(bpy.context)
    _curve(bpy, BEAKER)
    assert Operator.poll(bpy.context)


def test_a_mesh_of_revolution_gives_its_own_walls(addon):
    """The glass body of the flat jar, revolved: its meridian holds both walls, so wall/bottom are not used."""
    bpy = addon
    from caustic_cones.core.apparatus import load_apparatus
    from caustic_cones.core.vessel_mesh import body_meshes

    glass = body_meshes(load_apparatus().configuration("flat", 0.0, 0.0), 64)["glass"]
    mesh = bpy.data.meshes.new("jar")
    mesh.from_pydata(glass.vertices.tolist(), [], glass.faces.tolist())
    obj = bpy.data.objects.new("jar", mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    from caustic_cones.blender.lamps.from_profile import profile_points
    from caustic_cones.core import vessel

    outer, inner = vessel.split_section(profile_points(obj, bpy.context.evaluated_depsgraph_get()))
    assert_allclose(outer[[0, -1]], [[0.0, 0.0], [0.055, 0.150]], atol=1e-7)
    assert_allclose(inner[[0, -1]], [[0.0, 0.005], [0.052, 0.150]], atol=1e-7)
    assert bpy.ops.object.caustic_cone_from_profile(wall=0.01, fill=0.9, height=1.0, rays=4000,
                                                    add_model=False) == {"FINISHED"}
