"""The visible model of a described vessel: one Blender mesh per medium, the bpy-free body meshes."""
import numpy as np
from numpy.testing import assert_allclose

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.vessel_mesh import body_meshes


def test_vessel_model_objects_carry_the_body_meshes(blender):
    bpy = blender
    from caustic_cones.blender.lamps.vessel_model import add_vessel_model

    configuration = load_apparatus().configuration("cone", 0.9, 0.0)
    objects = add_vessel_model(configuration, bpy.context.scene.collection, name="Cone", location=(1.0, 0.0, 3.0),
                               azimuth_segments=32)
    bodies = body_meshes(configuration, 32)
    assert [o.name for o in objects] == ["Cone glass", "Cone water", "Cone oil"]
    for obj in objects:
        body = bodies[obj.name.split()[-1]]
        assert len(obj.data.vertices) == len(body.vertices) and len(obj.data.polygons) == len(body.faces)
        co = np.empty(len(obj.data.vertices) * 3)
        obj.data.vertices.foreach_get("co", co)
        assert_allclose(co.reshape(-1, 3), body.vertices, atol=1e-6)
        node = obj.data.materials[0].node_tree.nodes["Glass BSDF"]
        assert abs(node.inputs["IOR"].default_value - body.ior) < 1e-6
        assert tuple(obj.location) == (1.0, 0.0, 3.0)
