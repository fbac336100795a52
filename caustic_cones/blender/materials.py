"""Node-tree materials of one shader: the shader node, its inputs set, into the Material Output's Surface."""
import bpy


def shader_material(name, shader, inputs):
    """A new material ``name`` whose node tree is the one node ``shader`` (a bl_idname such as
    "ShaderNodeBsdfGlass") with ``inputs`` (socket name -> default value) set, feeding the output.

    Returns (material, shader node)."""
    material = bpy.data.materials.new(name)
    if material.node_tree is None:
        material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    node = tree.nodes.new(shader)
    for socket, value in inputs.items():
        node.inputs[socket].default_value = value
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(node.outputs[0], output.inputs["Surface"])
    return material, node
