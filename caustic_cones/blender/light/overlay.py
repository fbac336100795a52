"""Viewport overlay: each Caustic Cone's cone and its ring on the floor (off by default).

A Caustic Cone draws as a point light; this overlay (3D View sidebar ▸ Caustic Cones
▸ Show Cones) adds, for every visible lamp, the circle where its light is brightest
on the floor and the cone from the apex to it. A GPU draw handler of the 3D View
(``POST_VIEW``): it draws only in viewports that show overlays, and never in renders
(Blender does not run draw handlers for F12 renders).

The ring is the floor circle of greatest irradiance: the angle theta_r from the
lamp's axis that maximises I(theta) cos^3(theta), the irradiance on a level floor
(cos^3 theta / h^2); where that is the axis itself (a downlight), the circle where it
has fallen to half. The floor is the world plane z = 0 when the lamp hangs above it
and looks down at it; otherwise a plane square to the lamp's axis, ``Height`` (the
height the profile was made for) from the apex. Every ring direction at theta_r is
intersected with that plane, so a tilted lamp draws an ellipse.
"""
import math

import bpy
import numpy as np

from ...core.planes import perpendicular_frame
from . import lights

RING_SEGMENTS = 64
CONE_LINES = 8
COLOR = (1.0, 0.75, 0.25, 0.8)
_MAX_RAY = 1e4          # metres: a direction nearly parallel to the floor is cut here

_state = {"handle": None}
_ring_cache = {}


def ring_angle(profile):
    """theta_r (radians) of the floor circle of greatest irradiance (see the module docstring)."""
    theta = np.radians(np.linspace(0.0, 89.0, 1781))
    floor = profile.evaluate(theta) * np.cos(theta) ** 3
    best = int(np.argmax(floor))
    if best > 0 or floor[0] <= 0:
        return float(theta[best])
    half = np.flatnonzero(floor <= 0.5 * floor[0])
    return float(theta[half[0]]) if half.size else float(theta[-1])


def _axis_frame(matrix):
    """(apex, axis = the lamp's -Z, two unit vectors square to it), world space, numpy."""
    m = np.array(matrix, dtype=np.float64)
    apex = m[:3, 3]
    axis = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    return (apex, axis) + perpendicular_frame(axis)


def cone_geometry(matrix, theta_ring, height, segments=RING_SEGMENTS, lines=CONE_LINES):
    """(ring points (segments, 3), cone line pairs (2 * lines, 3)) in world space (see the module docstring)."""
    apex, axis, u, v = _axis_frame(matrix)
    phi = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    directions = (math.cos(theta_ring) * axis[None, :]
                  + math.sin(theta_ring) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v))
    down = directions[:, 2]
    if apex[2] > 0 and axis[2] < 0 and (down < 0).all():      # the world floor z = 0, seen by every direction
        distance = np.minimum(apex[2] / -down, _MAX_RAY)
    else:                                                     # a plane square to the axis, Height away
        distance = np.full(segments, height / max(math.cos(theta_ring), 1e-6))
    ring = apex + distance[:, None] * directions
    picks = ring[:: max(segments // lines, 1)][:lines]
    cone = np.empty((2 * len(picks), 3))
    cone[0::2], cone[1::2] = apex, picks
    return ring, cone


def _lamp_geometry(obj):
    from . import lights
    settings = obj.data.caustic_cone
    key = settings.profile_json
    if key not in _ring_cache:
        if len(_ring_cache) > 256:
            _ring_cache.clear()
        _ring_cache[key] = ring_angle(lights.get_profile(obj.data))
    return cone_geometry(obj.matrix_world, _ring_cache[key], max(settings.height, 1e-3))


def lines_for(context):
    """Line segment end points (N, 3) of every visible Caustic Cone in ``context``'s view layer."""
    from . import lights
    segments = []
    for obj in context.view_layer.objects:
        if lights.is_caustic_cone(obj) and obj.visible_get() and obj.data.caustic_cone.profile_json:
            ring, cone = _lamp_geometry(obj)
            segments.append(np.stack([ring, np.roll(ring, -1, axis=0)], axis=1).reshape(-1, 3))
            segments.append(cone)
    return np.concatenate(segments) if segments else np.zeros((0, 3))


def _draw():
    context = bpy.context
    space = context.space_data
    if space is None or space.type != "VIEW_3D" or not space.overlay.show_overlays:
        return
    points = lines_for(context)
    if not len(points):
        return
    import gpu
    from gpu_extras.batch import batch_for_shader
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    batch = batch_for_shader(shader, "LINES", {"pos": points.astype(np.float32).tolist()})
    gpu.state.blend_set("ALPHA")
    gpu.state.line_width_set(1.5)
    shader.uniform_float("color", COLOR)
    batch.draw(shader)
    gpu.state.line_width_set(1.0)
    gpu.state.blend_set("NONE")


def set_shown(shown):
    """Add or remove the draw handler; redraw the 3D Views."""
    if shown and _state["handle"] is None:
        _state["handle"] = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")
    elif not shown and _state["handle"] is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_state["handle"], "WINDOW")
        _state["handle"] = None
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def is_shown():
    return _state["handle"] is not None


def _toggled(self, context):
    set_shown(self.show_cones)


def _lamp_picked(settings, context):
    """Make the lamp picked in the sidebar list the active, only selected object (as clicking it in the Outliner)."""
    scene = context.scene
    if scene is None or not 0 <= settings.lamp_index < len(scene.objects):
        return
    obj = scene.objects[settings.lamp_index]
    view_layer = context.view_layer
    if obj.name not in view_layer.objects:      # hidden from this view layer (excluded collection)
        return
    lights.select_only(view_layer, obj)


class CausticConesViewSettings(bpy.types.PropertyGroup):
    """Display settings of this session (the window manager's: not saved in the .blend, off on every load)."""
    show_cones: bpy.props.BoolProperty(
        name="Show Cones", default=False, update=_toggled,
        description="Draw each Caustic Cone's cone and its ring on the floor in the 3D View (not in renders)")
    lamp_index: bpy.props.IntProperty(
        name="Lamp", default=-1, update=_lamp_picked,
        description="The lamp picked in the sidebar's list (it becomes the active, selected object)")


classes = (CausticConesViewSettings,)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.WindowManager.caustic_cones = bpy.props.PointerProperty(
        type=CausticConesViewSettings, description="Caustic Cones: the viewport's cone overlay")


def unregister():
    set_shown(False)
    del bpy.types.WindowManager.caustic_cones
    _unregister_classes()
