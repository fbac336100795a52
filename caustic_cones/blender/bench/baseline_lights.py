"""The naive lights a user would try instead of a Caustic Cone (bench baselines).

Both are Blender spot lights pointing straight down from the flame centre.
A Blender spot of power P watts radiates I = P / (4 pi) * S(theta) W/sr
(:mod:`caustic_cones.core.spot_bundle` gives S; measured: a 1 W point light over
the calibrated floor of :mod:`caustic_cones.blender.bench.physical_lamp` matches
1/(4 pi) cos^3(theta)/h^2 to 0.2 %).

* Plain spot: ``spot_size = 2 alpha``, hard edge, power P: I = P/(4 pi) for theta < alpha.
* Projector: a spot whose Cycles light node tree multiplies the emission by an image.
  The light's Texture Coordinate ``Normal`` output is its outgoing unit direction
  w (measured: (x/d, y/d, -h/d) for a light at height h), so
  (w_x / -w_z, w_y / -w_z) = (x, y) / h is the point the ray meets on a level floor
  at depth h, scaled by 1/h: a pinhole projector. The image (floor-map layout, side
  ``extent`` at depth ``depth``) is sampled at uv = 0.5 + (w_xy / -w_z) * depth / extent,
  so a floor at ``depth`` receives E = P/(4 pi) * strength * T(x, y) cos^3(theta) / depth^2:
  the photograph, but with the cos^3 falloff a real projector adds. Nothing is
  projected upwards (the image clips to 0 outside).
"""
import math

import bpy
import numpy as np


def add_plain_spot(scene, location, power, half_angle, *, blend=0.0, name="plain_spot", collection=None):
    """A downward Blender spot light of ``power`` W and half-angle ``half_angle`` rad."""
    light = bpy.data.lights.new(name, "SPOT")
    light.energy = float(power)
    light.spot_size = float(min(2.0 * half_angle, math.pi))
    light.spot_blend = float(blend)
    light.shadow_soft_size = 0.0
    obj = bpy.data.objects.new(name, light)
    obj.location = tuple(float(v) for v in location)
    (collection or scene.collection).objects.link(obj)
    return obj


def image_from_map(name, floor_map):
    """A float, non-colour Blender image of a floor map (row 0 at +y becomes the image's top row)."""
    data = np.asarray(floor_map, dtype=np.float32)
    rows, cols = data.shape
    image = bpy.data.images.new(name, width=cols, height=rows, alpha=False, float_buffer=True, is_data=True)
    rgba = np.ones((rows, cols, 4), dtype=np.float32)
    rgba[..., :3] = data[::-1, :, None]          # Blender stores the bottom row first
    image.pixels.foreach_set(rgba.ravel())
    image.update()
    return image


def add_projector(scene, location, floor_map, extent, depth, power, strength, *, name="projector",
                  collection=None):
    """A downward spot projecting ``floor_map`` (side ``extent`` m at ``depth`` m) as a texture."""
    light = bpy.data.lights.new(name, "SPOT")
    light.energy = float(power)
    light.spot_size = math.pi
    light.spot_blend = 0.0
    light.shadow_soft_size = 0.0
    light.use_nodes = True
    tree = light.node_tree
    nodes, links = tree.nodes, tree.links
    emission = next(n for n in nodes if n.bl_idname == "ShaderNodeEmission")
    coords = nodes.new("ShaderNodeTexCoord")
    split = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Normal"], split.inputs[0])
    down = nodes.new("ShaderNodeMath")
    down.operation = "MULTIPLY"
    links.new(split.outputs["Z"], down.inputs[0])
    down.inputs[1].default_value = -extent / depth          # -w_z * extent / depth
    uv = []
    for axis in ("X", "Y"):
        ratio = nodes.new("ShaderNodeMath")
        ratio.operation = "DIVIDE"
        links.new(split.outputs[axis], ratio.inputs[0])
        links.new(down.outputs[0], ratio.inputs[1])
        shift = nodes.new("ShaderNodeMath")
        shift.operation = "ADD"
        links.new(ratio.outputs[0], shift.inputs[0])
        shift.inputs[1].default_value = 0.5
        uv.append(shift)
    combine = nodes.new("ShaderNodeCombineXYZ")
    links.new(uv[0].outputs[0], combine.inputs["X"])
    links.new(uv[1].outputs[0], combine.inputs["Y"])
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image_from_map(f"{name}_image", floor_map)
    texture.interpolation = "Linear"
    texture.extension = "CLIP"
    links.new(combine.outputs[0], texture.inputs["Vector"])
    # only rays going down hit the floor: w_z < 0, else multiply by 0
    below = nodes.new("ShaderNodeMath")
    below.operation = "LESS_THAN"
    links.new(split.outputs["Z"], below.inputs[0])
    below.inputs[1].default_value = 0.0
    gate = nodes.new("ShaderNodeMath")
    gate.operation = "MULTIPLY"
    links.new(texture.outputs["Color"], gate.inputs[0])
    links.new(below.outputs[0], gate.inputs[1])
    scale = nodes.new("ShaderNodeMath")
    scale.operation = "MULTIPLY"
    links.new(gate.outputs[0], scale.inputs[0])
    scale.inputs[1].default_value = float(strength)
    links.new(scale.outputs[0], emission.inputs["Strength"])
    obj = bpy.data.objects.new(name, light)
    obj.location = tuple(float(v) for v in location)
    (collection or scene.collection).objects.link(obj)
    return obj
