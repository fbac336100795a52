"""Add > Light > Caustic Cone from Profile: a lamp nobody photographed, from the vessel's drawn half-profile.

The selected curve (or mesh line) is the vessel's outer half-profile in its object's XZ plane (x =
the distance from the axis, z up, metres; one open line starting on the axis, x = 0), and the inner
wall follows it at the glass ``wall`` thickness; or the line is the vessel's whole half-section
(outer wall up, rim, inner wall down to the axis), which gives both walls. A mesh of revolution is
read at its meridian (its vertices at y = 0, x >= 0, and the edges between them)
(``core.vessel.drawn_fixture_table``). The vessel is
checked like a vessel of an apparatus file, filled, given the apparatus' flame, and its cone comes
from the ray optics of that description (``lamp_profiles.description``, traced in Blender's own
process). Nothing is created when the profile is bad (ERROR + CANCELLED).
"""
import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty, IntProperty

from ...core import vessel
from ...core.apparatus import load_apparatus
from ...core.errors import InputError
from ...data import APPARATUS
from ...lamp_profiles import description
from ..light import lights
from ..light.operators import flame_watts
from ..registration import classes_and_menu
from .vessel_model import add_vessel_model

FIXTURE_NAME = "drawn"


def profile_points(obj, depsgraph):
    """The outer half-profile (n, 2) of a curve or mesh object in its own frame: (x, z) along its one line."""
    if obj.type not in {"CURVE", "MESH"}:
        raise InputError(f"{obj.name}: draw the vessel's half-profile as a curve or a mesh line, not a {obj.type.lower()}")
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        if mesh is None or len(mesh.vertices) < 2:
            raise InputError(f"{obj.name}: the drawn profile needs at least two points")
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        edges = np.empty(len(mesh.edges) * 2, dtype=np.int64)
        mesh.edges.foreach_get("vertices", edges)
    finally:
        evaluated.to_mesh_clear()
    edges = edges.reshape(-1, 2)
    meridian = (np.abs(co[:, 1]) <= 1e-6) & (co[:, 0] >= -1e-6)
    if not meridian.all():
        # a mesh of revolution: its meridian at azimuth 0
        edges = edges[meridian[edges].all(axis=1)]
        if len(edges) == 0:
            raise InputError(f"{obj.name}: draw the half-profile in the object's XZ plane at x >= 0 (y = 0), or "
                             "select a mesh of revolution about its z axis with vertices at y = 0")
    return vessel.ordered_chain(co[:, [0, 2]], edges, tolerance=1e-4)


def caustic_cone_from_points(scene, points, *, wall, bottom, glass_ior, fill, height, power, floor=(0.0, 0.0, 0.0),
                             collection=None, rays=None, model=True, name="Caustic Cone from Profile"):
    """(light object, model objects) of the vessel drawn as ``points``, its lowest point ``height`` above the
    floor point ``floor``. InputError (nothing created) for a bad vessel or setting."""
    apparatus = load_apparatus(APPARATUS)
    table = vessel.drawn_fixture_table(points, wall, bottom, glass_ior)
    apparatus = apparatus.with_fixture(FIXTURE_NAME, table)
    profile, configuration = description.described_profile(apparatus, FIXTURE_NAME, fill, height, rays, workers=1)
    collection = collection or scene.collection
    x, y, z = floor
    obj = lights.add_caustic_cone(scene, profile, power=power, location=(x, y, z + configuration.flame_center[2]),
                                  name=name, height=float(configuration.height) or None, fill=float(fill),
                                  fixture=FIXTURE_NAME, collection=collection)
    models = []
    if model:
        try:
            models = add_vessel_model(configuration, collection, name=f"{name} vessel", location=floor)
        except BaseException:
            lights.remove_caustic_cone(obj)
            raise
    return obj, models


class OBJECT_OT_caustic_cone_from_profile(bpy.types.Operator):
    """Add a Caustic Cone from the ray optics of a drawn vessel: the active curve is its outer half-profile or whole half-section (XZ plane, x = radius from the axis), or a mesh of revolution; not validated by photographs"""
    bl_idname = "object.caustic_cone_from_profile"
    bl_label = "Caustic Cone from Profile"
    bl_options = {"REGISTER", "UNDO"}

    wall: FloatProperty(name="Glass Wall", default=0.003, min=0.0001, max=0.05, unit="LENGTH",
                        description="Thickness of the glass wall (m)")
    bottom: FloatProperty(name="Glass Bottom", default=0.004, min=0.0001, max=0.05, unit="LENGTH",
                          description="Thickness of the glass at the bottom, on the axis (m)")
    glass_ior: FloatProperty(name="Glass Index", default=1.52, min=1.0, max=2.5,
                             description="Refractive index of the vessel's glass")
    fill: FloatProperty(name="Fill", default=0.5, min=0.0, max=1.0,
                        description="Water fill, 0 (oil only) to 1 (the apparatus' [liquid] formulas)")
    height: FloatProperty(name="Height", default=2.0, min=0.0, max=10.0, unit="LENGTH",
                          description="Height of the vessel's lowest point above the floor (the 3D cursor) (m)")
    lumens: FloatProperty(name="Flame (lm)", default=lights.DEFAULT_LUMENS, min=1e-3, soft_max=1000.0,
                          description="Light of the flame in lumens: a small oil flame gives about 5 to 13 lm")
    power: FloatProperty(name="Flame Power (W)", default=0.0, unit="POWER", options={"HIDDEN", "SKIP_SAVE"},
                         description="For scripts: the flame's radiant flux in W; when given it replaces the "
                                     "lumens (683 lm per W)")
    rays: IntProperty(name="Rays", default=description.RAYS, min=1000, max=5_000_000,
                      description="Flame rays traced through the vessel (more: less noise, slower)")
    add_model: BoolProperty(name="Vessel Model", default=True,
                            description="Also add the vessel's glass, water and oil as visible meshes")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode")
            return False
        if obj is None or obj.type not in {"CURVE", "MESH"}:
            cls.poll_message_set("Select the curve (or mesh line) of the vessel's outer half-profile")
            return False
        return True

    def execute(self, context):
        try:
            points = profile_points(context.active_object, context.evaluated_depsgraph_get())
            obj, _ = caustic_cone_from_points(
                context.scene, points, wall=self.wall, bottom=self.bottom, glass_ior=self.glass_ior,
                fill=self.fill, height=self.height, power=flame_watts(self), floor=tuple(context.scene.cursor.location),
                collection=context.collection, rays=self.rays, model=self.add_model)
        except (InputError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        lights.select_only(context.view_layer, obj)
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(OBJECT_OT_caustic_cone_from_profile.bl_idname, text="Caustic Cone from Profile",
                         icon="LIGHT_SPOT")


classes = (OBJECT_OT_caustic_cone_from_profile,)

register, unregister = classes_and_menu(classes, "VIEW3D_MT_light_add", menu_func)
