"""Build the prayer hall of the Great Mosque of Córdoba in Blender, procedurally.

The dimensions and their sources are in :mod:`caustic_cones.scene.plan` (hall-local metres).
The hall repeats one "arcade unit" — column with base, capital and impost, upper
pier, lower horseshoe arch, upper round arch and the wall above it up to the
roof — along every arcade, so the build makes a handful of meshes once
(``from_pydata``) and places them as linked duplicates (objects sharing one mesh;
Cycles and EEVEE instance them). The maqsura's polylobed, interlacing arches, the
qibla wall with the mihrab, the outer walls, floor and roof are single meshes.

Every object the builder makes carries ``obj["cc_role"] == "mosque"`` and lives in
the "Cordoba Architecture" collection; a rebuild removes exactly those (and the
meshes only they used), never lamps or the user's objects. The plan is stored on
the scene as JSON (``scene["cc_mosque_plan"]``) for the lamp operators and the lux map.
"""
import json
import math
import time

import bmesh
import bpy

from ...core.errors import InputError
from ...scene.geometry import SLOTS, MeshParts, S, arcade_unit_parts, maqsura_front_parts, qibla_wall_parts
from ...scene.plan import SECTIONS, plan_for_section
from ...scene.surfaces import MATERIALS
from ..tags import HALL_ROLE, PLAN_KEY, ROLE_KEY, ROOT_NAME, role_collection

COLLECTION = "Cordoba Architecture"

MATERIAL_PREFIX = "Cordoba "


def material(name):
    full = MATERIAL_PREFIX + name
    mat = bpy.data.materials.get(full)
    if mat is None:
        colour, roughness, metallic = MATERIALS[name]
        mat = bpy.data.materials.new(full)
        mat[ROLE_KEY] = HALL_ROLE
        bsdf = mat.node_tree.nodes.get("Principled BSDF")
        bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
        bsdf.inputs["Roughness"].default_value = roughness
        bsdf.inputs["Metallic"].default_value = metallic
        mat.diffuse_color = (*colour, 1.0)
    return mat


def mesh_from_parts(name, parts, material_names):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(parts.verts, [], parts.faces)
    for slot in material_names:
        mesh.materials.append(material(slot))
    mesh.polygons.foreach_set("material_index", parts.mats)
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bmesh.ops.recalc_face_normals(bm, faces=bm.faces)
    bm.to_mesh(mesh)
    bm.free()
    mesh.update()
    mesh[ROLE_KEY] = HALL_ROLE
    return mesh


# material slot indices shared by every mesh of the builder
def remove_mosque(scene):
    """Remove every object, mesh and camera the builder made (tagged); lamps and user data stay."""
    meshes = set()
    for obj in list(bpy.data.objects):
        if obj.get(ROLE_KEY) == HALL_ROLE:
            if obj.data is not None:
                meshes.add(obj.data)
            bpy.data.objects.remove(obj, do_unlink=True)
    for data in meshes:
        if data.users == 0:
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            elif isinstance(data, bpy.types.Camera):
                bpy.data.cameras.remove(data)
    for mesh in list(bpy.data.meshes):
        if mesh.get(ROLE_KEY) == HALL_ROLE and mesh.users == 0:
            bpy.data.meshes.remove(mesh)


def _place(coll, root, name, data, location=(0.0, 0.0, 0.0), rotation_z=0.0):
    obj = bpy.data.objects.new(name, data)
    obj[ROLE_KEY] = HALL_ROLE
    obj.location = location
    obj.rotation_euler = (0.0, 0.0, rotation_z)
    obj.parent = root
    coll.objects.link(obj)
    return obj


def build_mosque(scene, plan, progress=None):
    """Build (or rebuild) the hall section of ``plan`` in ``scene``. Returns a stats dict."""
    plan.validate()
    started = time.perf_counter()
    remove_mosque(scene)
    coll = role_collection(scene, COLLECTION, HALL_ROLE)
    root = bpy.data.objects.new(ROOT_NAME, None)
    root[ROLE_KEY] = HALL_ROLE
    root.empty_display_type = "ARROWS"
    root.rotation_euler = (0.0, 0.0, math.radians(180.0 - plan.qibla_azimuth_deg))
    coll.objects.link(root)

    unit_meshes = {
        (kind, shaft): mesh_from_parts(f"Cordoba unit {kind} {shaft}", arcade_unit_parts(plan, shaft, kind), SLOTS)
        for kind in ("standard", "terminal", "maqsura_interlace", "maqsura_plain")
        for shaft in ("marble_grey", "marble_pink")
    }
    bounds = plan.nave_bounds()
    d = plan.bay_depth
    x0, x1, y0, y1 = plan.section_extent()
    m_first, m_last, m_depth = plan.maqsura_range()
    rows = [r for r in range(plan.first_nave, plan.last_nave + 2) if 0 < r < plan.naves]
    north_end = plan.first_bay + plan.bays == plan.total_bays
    placed = 0
    total = len(rows) * (plan.bays + 1)
    for r in rows:
        for k in range(plan.first_bay, plan.first_bay + plan.bays + 1):
            shaft = "marble_grey" if (r + k) % 2 == 0 else "marble_pink"
            if k == plan.first_bay + plan.bays:
                if north_end:
                    continue
                kind = "terminal"
            elif m_first <= r <= m_last + 1 and k < m_depth:
                kind = "maqsura_interlace" if k < m_depth - 1 else "maqsura_plain"
            else:
                kind = "standard"
            _place(coll, root, f"Cordoba arcade {r}.{k}", unit_meshes[(kind, shaft)], (bounds[r], k * d, 0.0))
            placed += 1
            if progress is not None:
                progress(placed, total)

    t = plan.wall_thickness
    shell = MeshParts()
    wx0 = x0 - (t if plan.first_nave == 0 else 0.0)
    wx1 = x1 + (t if plan.last_nave == plan.naves - 1 else 0.0)
    wy0 = y0 - (t if plan.first_bay == 0 else 0.0)
    wy1 = y1 + (t if north_end else 0.0)
    shell.add_box(wx0, wx1, wy0, wy1, -0.1, 0.0, S["floor"])
    shell.add_box(wx0, wx1, wy0, wy1, plan.roof_height, plan.roof_height + 0.25, S["wood"])
    # timber beams across every nave at each column line, under the ceiling (estimate: 0.3 × 0.25 m)
    for k in range(plan.first_bay, plan.first_bay + plan.bays + 1):
        shell.add_box(x0, x1, k * d - 0.15, k * d + 0.15, plan.roof_height - 0.25, plan.roof_height, S["wood"])
    if plan.first_nave == 0:
        shell.add_box(x0 - t, x0, wy0, wy1, 0.0, plan.roof_height, S["stone"])
    if plan.last_nave == plan.naves - 1:
        shell.add_box(x1, x1 + t, wy0, wy1, 0.0, plan.roof_height, S["stone"])
    if north_end:
        shell.add_box(wx0, wx1, y1, y1 + t, 0.0, plan.roof_height, S["stone"])
    if plan.first_bay == 0:
        shell.extend(qibla_wall_parts(plan, wx0, wx1))
    if plan.first_bay < m_depth <= plan.first_bay + plan.bays and plan.first_nave <= m_first and m_last <= plan.last_nave:
        shell.extend(maqsura_front_parts(plan))
    _place(coll, root, "Cordoba shell", mesh_from_parts("Cordoba shell", shell, SLOTS))

    camera_data = bpy.data.cameras.new("Cordoba camera")
    camera_data[ROLE_KEY] = HALL_ROLE
    camera_data.lens = 18.0
    camera_data.clip_end = 500.0
    eye_y = min(y1 - 0.5, y0 + 10.0 * d)      # up to ten bays from the qibla, looking at the mihrab
    camera_x = 0.0 if bounds[plan.first_nave] < 0.0 < bounds[plan.last_nave + 1] else 0.5 * (x0 + x1)
    camera = _place(coll, root, "Cordoba camera", camera_data, (camera_x, eye_y, 1.7))
    camera.rotation_euler = (math.radians(94.0), 0.0, math.radians(180.0))   # along -y to the qibla, a little up
    scene.camera = camera
    world = scene.world or bpy.data.worlds.new("Cordoba night")
    scene.world = world
    background = world.node_tree.nodes.get("Background") if world.node_tree else None
    if background is not None:
        background.inputs["Strength"].default_value = 0.0     # a night: the lamps are the only light
    world.color = (0.0, 0.0, 0.0)
    # a fixed exposure that shows the architecture; Night View (blender/night_view.py, render.py
    # --night-view) sets the exposure a night-adapted eye needs from the view's measured luminance
    scene.view_settings.exposure = 9.0
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 64
    scene.render.resolution_x, scene.render.resolution_y = 1280, 720
    scene[PLAN_KEY] = json.dumps(plan.to_dict())
    scene.unit_settings.system = "METRIC"
    return {"objects": sum(1 for o in coll.objects), "arcade_units": placed,
            "unique_meshes": len(unit_meshes) + 1, "seconds": time.perf_counter() - started,
            "faces": sum(len(o.data.polygons) for o in coll.objects if o.type == "MESH")}


class CAUSTIC_CONES_OT_build_mosque(bpy.types.Operator):
    """Build (or rebuild) the prayer hall of the Great Mosque of Córdoba; lamps and other objects are kept"""

    bl_idname = "caustic_cones.build_mosque"
    bl_label = "Build Córdoba Prayer Hall"
    bl_options = {"REGISTER", "UNDO"}

    section: bpy.props.EnumProperty(
        name="Section",
        items=[("full", "Full hall", "every nave and bay of al-Hakam II's hall"),
               ("maqsura", "Maqsura", "the three naves in front of the mihrab, the maqsura's bays and one more"),
               ("test", "Test", "two naves by two bays at the mihrab (fast)")],
        default="full", description="How much of the hall to build (the command line's `mosque` builds the full "
                                    "hall too)")
    total_bays: bpy.props.IntProperty(name="Hall Bays", default=12, min=1, max=40,
                                      description="bays of the whole hall (12: al-Hakam II's extension)")
    bays: bpy.props.IntProperty(name="Bays", default=0, min=0, max=40, description="bays to build (0: the section's default)")
    first_bay: bpy.props.IntProperty(name="First Bay", default=0, min=0, max=39, description="0 = the bay at the qibla wall")
    naves: bpy.props.StringProperty(name="Naves", default="", description="'A-B' (0-based; the axial nave is 5), empty: the section's")
    roof_height: bpy.props.FloatProperty(name="Roof Height", default=10.0, min=9.0, max=12.0, unit="LENGTH",
                                         description="Height of the timber roof above the floor")
    qibla_azimuth: bpy.props.FloatProperty(name="Qibla Azimuth", default=math.radians(150.0), min=0.0,
                                           max=2.0 * math.pi, subtype="ANGLE",
                                           description="Direction of the qibla wall, clockwise from north (world +y)")

    def execute(self, context):
        try:
            plan = plan_for_section(self.section, naves=self.naves or None, bays=self.bays or None,
                                    first_bay=self.first_bay, total_bays=self.total_bays,
                                    roof_height=self.roof_height, qibla_azimuth_deg=math.degrees(self.qibla_azimuth))
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 1)
        try:
            stats = build_mosque(context.scene, plan, progress=lambda i, n: wm.progress_update(i / max(n, 1)))
        finally:
            wm.progress_end()
        self.report({"INFO"}, f"Córdoba hall: {stats['arcade_units']} arcade units, {stats['faces']} faces, {stats['seconds']:.2f} s")
        return {"FINISHED"}


classes = (CAUSTIC_CONES_OT_build_mosque,)


# Registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)


__all__ = ["build_mosque", "remove_mosque", "SECTIONS", "CAUSTIC_CONES_OT_build_mosque"]
