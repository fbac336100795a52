"""Build Flicker / Clear Flicker: animate Caustic Cone lights with a flame's measured flicker.

Build, for each Caustic Cone light (selected, or all in the scene):

- synthesizes the flame's series with :class:`caustic_cones.flicker.model.FlickerModel`
  over the scene's frame range at the scene's frame rate (shutter-averaged from the
  model's rate; a scene faster than the flame video is refused), one seed per light,
  ``lamp_seed(seed, light.name)``, so neighbouring lamps do not pulse together and a
  lamp's flicker does not depend on which other lamps are built with it;
- keyframes ``caustic_cone.power`` = P0 * (1 + strength * (b(t) - 1)) (P0 the power
  before Build, b the relative brightness) in a new action on the Light.  The power is
  the cone's intensity scale (I(theta) = power * profile): the Cycles power node and
  every EEVEE spot of the bundle follow it through the light's drivers.  The rig's
  lamp photographs are made with one fixed flame, so nothing measured says how the
  cone's shape depends on flame height or lean; only the power is animated;
- draws the flame (unless ``draw_flame`` is off) as an emissive teardrop of revolution,
  a child of each lamp object at the flame centre (``apex_offset`` above the apex), its
  height and width keyframed from the height and width series and tilted by the lean
  (angle atan(lean / height) about a seeded horizontal axis, one keyed axis-angle).  It is seen by camera
  rays (also through the lamp's glass: transmission rays) and by nothing else: ray
  visibility off for diffuse, glossy, volume and shadow rays, and a Light Path mix
  makes it transparent and dark on any path that has bounced diffusely or glossily,
  so the cone alone carries the lamp's light.  Its emission strength is driven by the
  light's power: power / drawn area (W/m^2), a Blackbody 1900 K colour.
  A lamp whose visible model (``lamps.models``: Place Jar Lamps, Place Polycandela) already
  draws its flame gets no second one: that flame's emission is driven by the same
  ``caustic_cone.power`` (``light.drivers``), so the power keys make it flicker, and ``bake``
  turns its driver into one key per frame like every other;
- keys the height, width and lean of every lamp model's flame of these lights (with or
  without ``draw_flame``: it is the lamp's own flame) from the same light's series: scale
  (w, w, h) relative to the model's teardrop about its base (the object's origin), and the
  same tilt as a drawn flame.  Relative h and w are the video's flame height and widest row
  over their means, scaled by ``strength`` like the power; the tilt is the angle of the line
  from the flame's base to its tip, atan(lean / mean height), the lean being the video's tip
  column minus base column in the same pixels as the height (``flicker.analyze``).  These are
  plain keys on the flame object: a baked file opened without the add-on keeps them.  The
  emission keeps following the power alone (its radiance per watt is the model's, at scale 1).

Keys are written in bulk (``keyframe_points.add`` + ``foreach_set``), linear.

The state before Build (power, whether the light had animation data, its action and
slot) is kept on the light (``STATE_KEY``); Clear restores exactly that and deletes
what Build made (actions, flame objects, and the flame mesh and material when no
flame uses them).  Building again first clears, so keys are never duplicated.
Bad input raises InputError before anything changes.
"""
import math
import os
import zlib

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ...core.errors import InputError
from ..lamps import models as lamp_models
from ..light import lights

STATE_KEY = "caustic_cone_flicker"            # on a Light: its state before Build; on a model flame, its pose
MADE_KEY = "caustic_cone_flicker_made"        # on every datablock Build made (actions, flames, mesh, material)
FLAME_KEY = "caustic_cone_flame"              # on a flame object (value: 1)
STRENGTH_KEY = "caustic_cone_flame_strength"  # flame object property read by the material's Attribute node
FLAME_MESH = "Caustic Cone Flame"
FLAME_TEMPERATURE_K = 1900.0
_LINEAR = 1                                   # Keyframe.interpolation enum value of 'LINEAR'


def lamp_seed(seed, name):
    """Seed of one light: the base seed and a stable hash of the light's name."""
    return (int(seed) * 1_000_003 + zlib.crc32(name.encode("utf-8"))) % (2 ** 63)


def load_flicker_model(filepath=""):
    """FlickerModel from a model or analysis JSON, or a flame video (read by Blender's own movie support); the empty
    path gives the built-in candle model.  Raises InputError."""
    from ...flicker.default_model import load_default_model

    if not filepath:
        return load_default_model()
    path = bpy.path.abspath(filepath)
    if path.lower().endswith(".json"):
        from ...flicker.cli import load_model

        return load_model(path)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such flicker file (a .json model/analysis or a flame video)")
    from ...flicker.analyze import analyze_frames
    from ...flicker.model import FlickerModel
    from .movie import movie_frames

    fps, frames, _ = movie_frames(path)       # Blender's own movie reader: the add-on needs no OpenCV
    return FlickerModel.from_analysis(analyze_frames(path, fps, frames))


# -- the flame's mesh and material -----------------------------------------------------
def _teardrop(rings=10, segments=12):
    """(vertices, faces) of the unit flame: z from 0 (base) to 1 (tip), widest radius 0.5."""
    s = np.linspace(0.0, 1.0, rings + 2)[1:-1]
    radius = np.sqrt(s + 0.02) * (1.0 - s) ** 1.1
    radius *= 0.5 / radius.max()
    angle = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring_vertices = np.stack([np.outer(radius, np.cos(angle)), np.outer(radius, np.sin(angle)),
                              np.repeat(s[:, None], segments, 1)], -1).reshape(-1, 3)
    vertices = np.vstack([[0.0, 0.0, 0.0], ring_vertices, [0.0, 0.0, 1.0]])
    bottom, top = 0, len(vertices) - 1
    faces = [(bottom, 1 + (j + 1) % segments, 1 + j) for j in range(segments)]
    for i in range(rings - 1):
        for j in range(segments):
            a, b = 1 + i * segments + j, 1 + i * segments + (j + 1) % segments
            faces.append((a, b, b + segments, a + segments))
    last = 1 + (rings - 1) * segments
    faces += [(last + j, last + (j + 1) % segments, top) for j in range(segments)]
    return vertices, faces


def _area(vertices, faces, scale):
    v = np.asarray(vertices) * np.asarray(scale)
    total = 0.0
    for face in faces:
        p = v[list(face)]
        for k in range(1, len(face) - 1):
            total += 0.5 * np.linalg.norm(np.cross(p[k] - p[0], p[k + 1] - p[0]))
    return float(total)


def _flame_mesh():
    for mesh in bpy.data.meshes:
        if mesh.get(MADE_KEY) and mesh.name.startswith(FLAME_MESH):
            return mesh
    vertices, faces = _teardrop()
    mesh = bpy.data.meshes.new(FLAME_MESH)
    mesh.from_pydata(vertices.tolist(), [], faces)
    mesh.update()
    mesh.shade_smooth()
    mesh[MADE_KEY] = 1
    mesh.materials.append(_flame_material())
    return mesh


def _flame_material():
    for material in bpy.data.materials:
        if material.get(MADE_KEY) and material.name.startswith(FLAME_MESH):
            return material
    material = bpy.data.materials.new(FLAME_MESH)
    material[MADE_KEY] = 1
    material.use_backface_culling = False
    material.cycles.emission_sampling = "NONE"          # not a light source for next-event estimation
    tree = material.node_tree
    tree.nodes.clear()
    path = tree.nodes.new("ShaderNodeLightPath")
    bounces = tree.nodes.new("ShaderNodeMath")
    bounces.operation = "ADD"
    tree.links.new(path.outputs["Diffuse Depth"], bounces.inputs[0])
    tree.links.new(path.outputs["Glossy Depth"], bounces.inputs[1])
    direct = tree.nodes.new("ShaderNodeMath")
    direct.operation = "LESS_THAN"                       # 1 on camera(-through-glass) paths, else 0
    direct.inputs[1].default_value = 0.5
    tree.links.new(bounces.outputs["Value"], direct.inputs[0])
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_type = "OBJECT"
    attribute.attribute_name = STRENGTH_KEY
    colour = tree.nodes.new("ShaderNodeBlackbody")
    colour.inputs["Temperature"].default_value = FLAME_TEMPERATURE_K
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(colour.outputs["Color"], emission.inputs["Color"])
    tree.links.new(attribute.outputs["Fac"], emission.inputs["Strength"])
    transparent = tree.nodes.new("ShaderNodeBsdfTransparent")
    mix = tree.nodes.new("ShaderNodeMixShader")
    tree.links.new(direct.outputs["Value"], mix.inputs["Fac"])
    tree.links.new(transparent.outputs["BSDF"], mix.inputs[1])
    tree.links.new(emission.outputs["Emission"], mix.inputs[2])
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(mix.outputs["Shader"], output.inputs["Surface"])
    for index, node in enumerate((path, bounces, direct, attribute, colour, emission, transparent, mix, output)):
        node.location = (-900 + 200 * index, 0)
    return material


# -- keys ------------------------------------------------------------------------------
def _set_keys(fcurve, frames, values):
    points = fcurve.keyframe_points
    count = len(frames)
    points.add(count)
    co = np.empty(2 * count, dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    points.foreach_set("co", co)
    points.foreach_set("interpolation", np.full(count, _LINEAR, dtype=np.int32))
    fcurve.update()


def _fcurve(action, owner, data_path, index=0):
    """A new F-curve for ``owner.data_path[index]`` in ``action`` (assigned to ``owner``)."""
    if hasattr(action, "fcurve_ensure_for_datablock"):   # Blender 4.4+: layered actions with slots
        return action.fcurve_ensure_for_datablock(owner, data_path, index=index)
    return action.fcurves.new(data_path, index=index)    # 4.2/4.3 legacy actions (untested here)


def _new_action(name):
    action = bpy.data.actions.new(name)
    action[MADE_KEY] = 1
    return action


def _drive_strength(flame, light, per_watt):
    fcurve = flame.driver_add(f'["{STRENGTH_KEY}"]')
    driver = fcurve.driver
    driver.type = "SCRIPTED"
    variable = driver.variables.new()
    variable.name = "power"
    variable.type = "SINGLE_PROP"
    variable.targets[0].id_type = "LIGHT"
    variable.targets[0].id = light
    variable.targets[0].data_path = "caustic_cone.power"
    driver.expression = f"power * {per_watt!r}"


# -- build and clear -------------------------------------------------------------------
def _cone_objects(objects):
    objects = [obj for obj in objects if lights.is_caustic_cone(obj)]
    if not objects:
        raise InputError("no Caustic Cone lights to animate (select some, or use all lights of the scene)")
    return sorted(set(objects), key=lambda obj: obj.name)


def _lights_of(objects):
    return sorted({obj.data for obj in objects}, key=lambda light: light.name)


def _users_of(light_set):
    return [obj for obj in bpy.data.objects if obj.type == "LIGHT" and obj.data in light_set]


def _collections_of_objects():
    """{object name: [collections linking it]} in one pass (``Object.users_collection`` and
    ``Object.children`` scan every object per call, which is quadratic over a thousand lamps)."""
    found = {}
    for collection in list(bpy.data.collections) + [scene.collection for scene in bpy.data.scenes]:
        for obj in collection.objects:
            found.setdefault(obj.name, []).append(collection)
    return found


def _children_of_objects():
    found = {}
    for obj in bpy.data.objects:
        if obj.parent is not None:
            found.setdefault(obj.parent.name, []).append(obj)
    return found


def has_flicker(light):
    return STATE_KEY in light.keys()


def build_flicker(scene, objects, model, *, seed=0, strength=1.0, draw_flame=True, flame_height=0.02,
                  flame_width=0.006):
    """Animate the Caustic Cone ``objects`` with ``model`` over ``scene``'s frame range.

    With ``draw_flame``, lamps whose visible model already has a flame (module docstring) get
    none drawn.  Returns the number of lights animated.  Raises InputError (nothing changed) for no
    lights, a range of fewer than two frames, a scene faster than the model, or bad sizes."""
    objects = _cone_objects(objects)
    first, last = int(scene.frame_start), int(scene.frame_end)
    frames = last - first + 1
    if frames < 2:
        raise InputError(f"scene frame range {first}..{last} has no duration; flicker needs at least 2 frames")
    fps = scene.render.fps / scene.render.fps_base
    if fps > model.fps * (1 + 1e-9):
        raise InputError(f"scene runs at {fps:g} fps, faster than the flicker model's {model.fps:g} fps "
                         f"(its flame video); lower the scene's frame rate or use a faster video")
    if not (math.isfinite(strength) and strength >= 0):
        raise InputError(f"flicker strength must be >= 0, got {strength!r}")
    if draw_flame and not (flame_height > 0 and flame_width > 0):
        raise InputError(f"flame height and width must be > 0, got {flame_height!r}, {flame_width!r}")
    light_list = _lights_of(objects)
    apex_offsets = {light.name: lights.get_profile(light).apex_offset for light in light_list}
    series = model.synthesize(frames, [lamp_seed(seed, light.name) for light in light_list], fps=fps)

    light_set = set(light_list)
    clear_flicker(_users_of(light_set))
    frame_numbers = np.arange(first, last + 1, dtype=np.float64)
    relative_height = 1 + strength * (series["height_px"] / model.height_mean_px - 1)
    relative_width = 1 + strength * (series["width_px"] / model.width_mean_px - 1)
    lean_angle = strength * np.arctan(series["lean_px"] / model.height_mean_px)
    try:
        for index, light in enumerate(light_list):
            _build_light(light, index, series, strength, frame_numbers, seed)
        model_flames = lamp_models.model_flames(scene)
        for index, light in enumerate(light_list):
            for flame in model_flames.get(light.name, []):
                _key_flame(flame, frame_numbers, relative_width[index], relative_height[index], lean_angle[index],
                           lamp_seed(seed, flame.name), keep_state=True)
        if draw_flame:
            index_of = {light: i for i, light in enumerate(light_list)}
            mesh = _flame_mesh()
            vertices, faces = _teardrop()
            per_watt = 1.0 / _area(vertices, faces, (flame_width, flame_width, flame_height))
            collections = _collections_of_objects()
            modelled = lamp_models.lights_with_model_flame(scene)
            for obj in _users_of(light_set):
                if obj.data.name in modelled:
                    continue
                i = index_of[obj.data]
                _build_flame(obj, collections.get(obj.name) or [scene.collection], mesh, per_watt,
                             apex_offsets[obj.data.name], frame_numbers, flame_height * relative_height[i],
                             flame_width * relative_width[i], lean_angle[i], lamp_seed(seed, obj.name))
    except BaseException:
        clear_flicker(_users_of(light_set))
        raise
    return len(light_list)


def _build_light(light, index, series, strength, frame_numbers, seed):
    settings = light.caustic_cone
    animation = light.animation_data
    state = {"power": settings.power, "had_animation_data": animation is not None,
             "seed": lamp_seed(seed, light.name) % (2 ** 31), "strength": strength}
    if animation is not None and animation.action is not None:
        state["action"] = animation.action
        slot = getattr(animation, "action_slot", None)
        state["slot_handle"] = slot.handle if slot is not None else -1
    action = _new_action(f"{light.name} Flicker")
    animation = light.animation_data_create()
    animation.action = action
    state["flicker_action"] = action
    light[STATE_KEY] = state
    power = np.maximum(state["power"] * (1.0 + strength * (series["brightness"][index] - 1.0)), 0.0)
    _set_keys(_fcurve(action, light, "caustic_cone.power"), frame_numbers, power)


def _build_flame(obj, collections, mesh, per_watt, apex_offset, frame_numbers, height, width, lean, seed):
    flame = bpy.data.objects.new(f"{obj.name} Flame", mesh)
    flame[MADE_KEY] = 1
    flame[FLAME_KEY] = 1
    flame[STRENGTH_KEY] = obj.data.caustic_cone.power * per_watt
    for collection in collections:
        collection.objects.link(flame)
    flame.parent = obj
    flame.matrix_parent_inverse.identity()
    # the mesh's base is at its origin; its brightest part (about a third up) at the flame centre
    flame.location = (0.0, 0.0, apex_offset - 0.3 * float(np.mean(height)))
    flame.visible_camera = True
    flame.visible_transmission = True
    flame.visible_diffuse = flame.visible_glossy = flame.visible_volume_scatter = flame.visible_shadow = False
    flame.hide_select = True
    _drive_strength(flame, obj.data, per_watt)
    _key_flame(flame, frame_numbers, width, height, lean, seed)
    return flame


POSE = ("rotation_mode", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")


def _key_flame(flame, frame_numbers, width, height, lean, seed, keep_state=False):
    """Key ``flame``'s scale (width, width, height) and its lean (radians) in a new action.
    ``keep_state``: remember its pose and action first (a lamp model's flame, which Clear gives back)."""
    if keep_state:
        animation = flame.animation_data
        state = {name: getattr(flame, name) if name == "rotation_mode" else list(getattr(flame, name))
                 for name in POSE}
        state["had_animation_data"] = animation is not None
        if animation is not None and animation.action is not None:
            state["action"] = animation.action
        flame[STATE_KEY] = state
    action = _new_action(f"{flame.name} Flicker")
    state = flame.get(STATE_KEY)
    if state is not None:
        state["flicker_action"] = action
    flame.animation_data_create().action = action
    # the lean tilts the tip towards a seeded azimuth phi: rotation about the fixed horizontal
    # axis (-sin phi, cos phi, 0), so one keyed angle carries it
    azimuth = np.random.default_rng([seed, 0x1EA4]).uniform(0.0, 2.0 * math.pi)
    flame.rotation_mode = "AXIS_ANGLE"
    flame.rotation_axis_angle = (0.0, -math.sin(azimuth), math.cos(azimuth), 0.0)
    curves = {("scale", 0): width, ("scale", 1): width, ("scale", 2): height, ("rotation_axis_angle", 0): lean}
    for (path, axis), values in curves.items():
        _set_keys(_fcurve(action, flame, path, axis), frame_numbers, values)


def _restore_model_flame(flame):
    """Give a lamp model's flame back its pose and action from before Build; returns the flicker action."""
    state = flame[STATE_KEY]
    made = state.get("flicker_action")
    animation = flame.animation_data
    if animation is not None:
        animation.action = state.get("action")
        if not state["had_animation_data"] and not animation.drivers and not animation.nla_tracks \
                and animation.action is None:
            flame.animation_data_clear()
    for name in POSE:
        value = state[name]
        setattr(flame, name, value if isinstance(value, str) else list(value))
    del flame[STATE_KEY]
    return made if made is not None and made.get(MADE_KEY) else None


def _flames_and_actions(children):
    """The flame objects among ``children`` and the flicker actions they use."""
    flames, actions = [], []
    for child in children:
        if child.get(FLAME_KEY):
            flames.append(child)
            action = child.animation_data.action if child.animation_data is not None else None
            if action is not None and action.get(MADE_KEY):
                actions.append(action)
    return flames, actions


def _restore_light(light):
    """Put back the light's state from before Build; returns the flicker action to delete (or None)."""
    state = light[STATE_KEY]
    power = float(state["power"])
    had_animation = bool(state["had_animation_data"])
    previous = state.get("action")
    slot_handle = int(state.get("slot_handle", -1))
    made = state.get("flicker_action")
    animation = light.animation_data
    if animation is not None:
        animation.action = previous
        if previous is not None and slot_handle >= 0 and hasattr(previous, "slots"):
            for slot in previous.slots:
                if slot.handle == slot_handle:
                    animation.action_slot = slot
        if not had_animation and not animation.drivers and not animation.nla_tracks and animation.action is None:
            light.animation_data_clear()
    del light[STATE_KEY]
    light.caustic_cone.power = power
    return made if made is not None and made.get(MADE_KEY) else None


def clear_flicker(objects):
    """Undo Build on the lights of ``objects`` (and their flames on every object using them).
    Returns the number of lights restored; lights without flicker are left alone.
    Deletion is one ``bpy.data.batch_remove`` (removing IDs one by one is quadratic)."""
    light_set = {obj.data for obj in objects if obj is not None and obj.type == "LIGHT"}
    doomed = []
    children = _children_of_objects()
    for obj in _users_of(light_set):
        flames, actions = _flames_and_actions(children.get(obj.name, []))
        doomed += flames + actions
    names = {light.name for light in light_set}
    for scene in bpy.data.scenes:
        for name, flames in lamp_models.model_flames(scene).items():
            for flame in flames if name in names else []:
                if STATE_KEY in flame.keys():
                    action = _restore_model_flame(flame)
                    if action is not None:
                        doomed.append(action)
    restored = 0
    for light in sorted(light_set, key=lambda light: light.name):
        if has_flicker(light):
            action = _restore_light(light)
            if action is not None:
                doomed.append(action)
            restored += 1
    if doomed:
        bpy.data.batch_remove(doomed)
    for collection in (bpy.data.meshes, bpy.data.materials):      # the mesh holds the material: in order
        unused = [block for block in collection if block.get(MADE_KEY) and block.users == 0]
        if unused:
            bpy.data.batch_remove(unused)
    return restored


# -- operators -------------------------------------------------------------------------
SCOPE_ITEMS = [("SELECTED", "Selected", "The selected Caustic Cone lights"),
               ("ALL", "All", "Every Caustic Cone light in the scene")]


def _in_object_mode(cls, context):
    """Both flicker operators' poll: a scene in Object Mode."""
    if context.scene is None or context.mode != "OBJECT":
        cls.poll_message_set("Needs a scene in Object Mode")
        return False
    return True


def _targets(context, scope):
    if scope == "ALL":
        return lights.caustic_cone_lights(context.scene)
    return [obj for obj in context.selected_objects if lights.is_caustic_cone(obj)]


class OBJECT_OT_caustic_cone_flicker_build(bpy.types.Operator):
    """Animate Caustic Cone lights with flame flicker (power keyframes, drawn flames) over the frame range"""
    bl_idname = "object.caustic_cone_flicker_build"
    bl_label = "Build Flicker"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Flicker Source", subtype="FILE_PATH", options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                             description="Flicker model or analysis JSON, or a flame video (read by Blender); "
                                         "empty: the built-in candle")
    scope: EnumProperty(name="Lights", items=SCOPE_ITEMS, default="SELECTED",
                        description="Which Caustic Cone lights: the selected ones or every one in the scene")
    seed: IntProperty(name="Seed", default=0, description="Base seed; each light adds a hash of its name")
    strength: FloatProperty(name="Strength", default=1.0, min=0.0, soft_max=2.0,
                            description="Scale of the fluctuations (1: as measured)")
    draw_flame: BoolProperty(name="Draw Flames", default=True,
                             description="Emissive flame meshes seen by the camera, casting no light "
                                         "(not for lamps whose model already shows a flame: that one flickers)")
    flame_height: FloatProperty(name="Flame Height", default=0.02, min=0.001, unit="LENGTH",
                                description="Height of the drawn flame at rest (lamps without a model)")
    flame_width: FloatProperty(name="Flame Width", default=0.006, min=0.0005, unit="LENGTH",
                               description="Width of the drawn flame at rest (lamps without a model)")

    @classmethod
    def poll(cls, context):
        return _in_object_mode(cls, context)

    def execute(self, context):
        try:
            model = load_flicker_model(self.filepath)
            count = build_flicker(context.scene, _targets(context, self.scope), model, seed=self.seed,
                                  strength=self.strength, draw_flame=self.draw_flame,
                                  flame_height=self.flame_height, flame_width=self.flame_width)
        except (InputError, ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"flicker on {count} light(s), frames {context.scene.frame_start}.."
                              f"{context.scene.frame_end}")
        return {"FINISHED"}


class OBJECT_OT_caustic_cone_flicker_clear(bpy.types.Operator):
    """Remove the flicker from Caustic Cone lights and restore them as they were before Build Flicker"""
    bl_idname = "object.caustic_cone_flicker_clear"
    bl_label = "Clear Flicker"
    bl_options = {"REGISTER", "UNDO"}

    scope: EnumProperty(name="Lights", items=SCOPE_ITEMS, default="SELECTED",
                        description="Which Caustic Cone lights: the selected ones or every one in the scene")

    @classmethod
    def poll(cls, context):
        return _in_object_mode(cls, context)

    def execute(self, context):
        targets = _targets(context, self.scope)
        if not targets:
            self.report({"ERROR"}, "no Caustic Cone lights to clear (select some, or use all lights of the scene)")
            return {"CANCELLED"}
        if not any(has_flicker(obj.data) for obj in targets):
            self.report({"ERROR"}, "none of these Caustic Cone lights has flicker")
            return {"CANCELLED"}
        count = clear_flicker(targets)
        self.report({"INFO"}, f"flicker cleared on {count} light(s)")
        return {"FINISHED"}


def draw_flicker_buttons(self, context):
    row = self.layout.row(align=True)
    row.operator(OBJECT_OT_caustic_cone_flicker_build.bl_idname, icon="LIGHT_POINT")
    row.operator(OBJECT_OT_caustic_cone_flicker_clear.bl_idname, icon="X")


classes = (OBJECT_OT_caustic_cone_flicker_build, OBJECT_OT_caustic_cone_flicker_clear)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    from ..light import panels

    _register_classes()
    panels.DATA_PT_caustic_cone.append(draw_flicker_buttons)
    panels.VIEW3D_PT_caustic_cones.append(draw_flicker_buttons)


def unregister():
    from ..light import panels

    panels.VIEW3D_PT_caustic_cones.remove(draw_flicker_buttons)
    panels.DATA_PT_caustic_cone.remove(draw_flicker_buttons)
    _unregister_classes()
