"""Hang jar lamps and polycandela in the Córdoba hall, each cup a Caustic Cone light.

Lamp light: each lamp is a Caustic Cone light (``lights.add_caustic_cone``) at the
profile's apex. Lamps with the same profile share one Light datablock (one
Cycles node tree, one EEVEE bundle fit) and one set of bundle light datablocks;
only the objects differ, so a thousand lamps cost a thousand small objects, not a
thousand fits. (Sharing means lamps of one profile flicker together; pass
``share=False`` for independent lights.)

Flame power. A small oil-lamp flame gives about 5–13 lm (the project brief; for
scale, a standard candle is 1 cd, about 4 pi = 12.6 lm); the default is 10 lm,
i.e. 10 / 683 W with Blender's 683 lm/W (``core.units``).

Lamp models: the glass, water, oil, wick holder, wick and flame of the apparatus and
the chains they hang from (``core.lamp_model``; jar lamps on three chains joined at
a ring, trays on four) are seen by camera, glossy and transmission rays but cast no
shadow and are not seen by diffuse rays, and the flame is not sampled as a light,
because the Caustic Cone already is the light that leaves the lamp (``lamps.models``).
Polycandelon trays are drawn the same way: a pierced bronze disc, a hole where each cup hangs
through it; the light they block is in the cups' profiles (:mod:`caustic_cones.scene.tray_occlusion`).

Fixtures: the study's photographed vessels (round, cone, flat of the shipped apparatus) by default,
or any fixture of an apparatus file (``apparatus``: the period's lamps, ``data/period_lamps.toml``,
or the user's drawing), whose cone then comes from its drawing alone
(``lamp_profiles.lamp.described_lamp_profile``: one trace for all lamps of a kind) and whose model is
drawn from the same description. A fixture the hall cannot hang (too wide for a bay or for the
tray's holes, no flame at the fill: ``scene.layout``, ``core.apparatus``) is refused before anything
is removed or made.

EEVEE influence distance: each lamp's bundle lights share the distance R at
which EEVEE's fade-out window removes at most ``eevee_threshold_lux`` from any
surface (``core.spot_bundle.influence_distance``: R = sqrt(1.0887 I_peak P / E_t)).
Beyond R EEVEE neither shades nor shadows the lamp; with the default influence
distance of 100 m every lamp in the hall touches every pixel, and EEVEE's shadow
update (tile-map passes repeated for each batch of 64 shadow views, each pass over
all lights' tile-maps) grows with the square of the lamp count (reports/mosque).
Cycles ignores the influence distance.

Every object carries ``obj["cc_role"]`` = "jar_lamp" or "polycandelon" and lives in
its own collection; re-running an operator removes exactly its own role's
objects (cone lights with their bundles, models, trays, rods) and nothing else.
"""
import math
import os
import time

import bpy

from ...core import checks
from ...core.apparatus import load_apparatus
from ...core.errors import InputError
from ...core.units import lumens_to_watts
from ...data import APPARATUS
from ...lamp_profiles.lamp import described_lamp_profile, predicted_profile
from ...scene.layout import (CUP_SPACING, TRAY_TYPES, check_cup_fits, check_jar_fits, jar_lamp_positions,
                             polycandelon_stations, tray_profiles)
from ..light import lights
from ..light.lights import DEFAULT_LUMENS
from ..tags import JAR_ROLE, MODEL_ROLE, POLY_ROLE, ROLE_KEY, hall_root, role_collection, stored_plan
from .cones import DEFAULT_EEVEE_THRESHOLD_LUX, ConeFactory
from . import models as lamp_models
from .lod import clear_lod

COLLECTIONS = {JAR_ROLE: "Cordoba Jar Lamps", POLY_ROLE: "Cordoba Polycandela"}
FIXTURES = ("round", "cone", "flat")
FIXTURE_KEY = "cc_fixture"     # on the role's collection: which fixture (and file) the lamps are, for the panel


class LampKind:
    """The vessel a role hangs: its apparatus (the shipped one, or ``path``'s), fixture and whether its cone is
    the photographed study's (``photographed``) or its drawing's."""

    def __init__(self, fixture, apparatus, what):
        shipped = load_apparatus(APPARATUS)
        if apparatus is None:
            if fixture not in FIXTURES:
                raise InputError(f"{what}: fixture must be one of {', '.join(FIXTURES)} (or a fixture of an "
                                 f"apparatus file), got {fixture!r}")
            self.path, self.apparatus = None, shipped
        else:
            self.path = os.path.abspath(os.fspath(apparatus))
            self.apparatus = load_apparatus(self.path)
            self.apparatus.fixture(fixture)
        self.fixture = fixture
        same = (fixture in FIXTURES and fixture in self.apparatus.fixtures
                and self.apparatus.fixtures[fixture] == shipped.fixtures[fixture]
                and all(getattr(self.apparatus, k) == getattr(shipped, k)
                        for k in ("materials", "flame", "wick_holder", "liquid")))
        self.photographed = same
        if same:
            self.path = None       # the study's own vessel: its fits, its shipped model

    def profile(self, fill, height):
        if self.photographed:
            return predicted_profile(self.fixture, fill, height)
        return described_lamp_profile(self.apparatus, self.fixture, fill, height)

    def recipe(self, **fields):
        """A model recipe of this vessel (``lamps.models``): the apparatus file named when it is not the shipped."""
        recipe = {"fixture": self.fixture, **fields}
        if self.path is not None:
            recipe["apparatus"] = self.path
        return recipe

    @property
    def label(self):
        return self.fixture if self.path is None else f"{self.fixture} ({os.path.basename(self.path)}, drawn)"


def remove_lamps(scene, role):
    """Delete every object of ``role`` (cone lights with their bundles, models, trays, rods); returns the count."""
    clear_lod(scene)          # the level of detail refers to the lamps; drop it before they go
    # collect first: removing a cone also removes its (untagged) bundle children
    targets = [obj for obj in bpy.data.objects if obj.get(ROLE_KEY) == role]
    for obj in targets:
        if obj.type == "LIGHT" and lights.is_caustic_cone(obj):
            lights.remove_caustic_cone(obj)
        else:
            bpy.data.objects.remove(obj, do_unlink=True)
    removed = len(targets)
    # shared lamp-model meshes and flame materials no lamp uses any more (their drivers name removed lights)
    for mesh in list(bpy.data.meshes):
        if mesh.get(ROLE_KEY) in (role, MODEL_ROLE) and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    for material in list(bpy.data.materials):
        if material.get(ROLE_KEY) == MODEL_ROLE and material.users == 0:
            bpy.data.materials.remove(material)
    return removed


TRAY_THICKNESS = 0.006     # m, the bronze disc (estimate)
TRAY_SEGMENTS = 96
HOLE_SEGMENTS = 16


def _tray_mesh(role, radius, holes, hole_radius):
    """A pierced bronze disc of ``radius``, ``TRAY_THICKNESS`` thick (z 0 to t), a hole of ``hole_radius`` at each
    of ``holes`` ((x, y), m): top and bottom faces tessellated around the holes, walls at the rim and in each hole
    (normals out of the bronze)."""
    from mathutils import Vector
    from mathutils.geometry import tessellate_polygon

    name = f"Cordoba polycandelon tray {radius:.2f} m {len(holes)} holes {hole_radius * 1000:.0f} mm"
    mesh = bpy.data.meshes.get(name)
    if mesh is not None:
        return mesh

    def loop(cx, cy, r, n):
        return [(cx + r * math.cos(2 * math.pi * i / n), cy + r * math.sin(2 * math.pi * i / n)) for i in range(n)]

    loops = [loop(0.0, 0.0, radius, TRAY_SEGMENTS)] + [loop(x, y, hole_radius, HOLE_SEGMENTS) for x, y in holes]
    flat = [p for ring in loops for p in ring]
    n = len(flat)
    verts = [(x, y, 0.0) for x, y in flat] + [(x, y, TRAY_THICKNESS) for x, y in flat]
    faces = []
    for a, b, c in tessellate_polygon([[Vector((x, y, 0.0)) for x, y in ring] for ring in loops]):
        (ax, ay), (bx, by), (cx, cy) = flat[a], flat[b], flat[c]
        if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < 0:
            b, c = c, b
        faces.append((n + a, n + b, n + c))          # top, facing up
        faces.append((c, b, a))                      # bottom, facing down
    start = 0
    for index, ring in enumerate(loops):
        m = len(ring)
        for i in range(m):
            j = (i + 1) % m
            quad = (start + i, start + j, n + start + j, n + start + i)   # counter-clockwise ring: faces outward
            faces.append(quad if index == 0 else quad[::-1])              # a hole's wall faces into the hole
        start += m
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(lamp_models._solid("Cordoba bronze", (0.45, 0.28, 0.12), 1.0, 0.45))
    mesh.update()
    mesh[ROLE_KEY] = role
    return mesh


def _link(coll, root, role, name, data, location):
    obj = bpy.data.objects.new(name, data)
    obj[ROLE_KEY] = role
    obj.parent = root
    obj.location = location
    lamp_models.seen_not_lighting(obj)
    coll.objects.link(obj)
    return obj


CLOSE_UP = {JAR_ROLE: "Jar lamp close-up camera", POLY_ROLE: "Polycandelon close-up camera"}


def _close_up_camera(coll, root, role, eye, target, lens):
    """A camera (tagged ``role``, so it goes with the lamps) at ``eye`` looking at ``target`` (hall frame)."""
    from mathutils import Vector

    data = bpy.data.cameras.new(CLOSE_UP[role])
    data.lens = lens
    data.clip_start = 0.01
    camera = _link(coll, root, role, CLOSE_UP[role], data, eye)
    camera.rotation_euler = (Vector(target) - Vector(eye)).to_track_quat("-Z", "Y").to_euler()
    return camera


def _nearest(items, point):
    return min(items, key=lambda item: (item[0] - point[0]) ** 2 + (item[1] - point[1]) ** 2)


def _hall_eye(scene, root):
    camera = scene.camera
    if camera is None:
        return (0.0, 0.0)
    local = root.matrix_world.inverted() @ camera.matrix_world.translation
    return (local.x, local.y)


def _require_hall(scene):
    plan = stored_plan(scene)
    root = hall_root(scene)
    if root is None:
        raise InputError("the Córdoba hall's root object 'Cordoba' is missing; rebuild the hall")
    return plan, root


def _check_threshold(lux):
    if lux is not None:
        checks.in_range("EEVEE threshold (lx)", lux, 1e-6, 100.0)


def place_jar_lamps(scene, spacing=3.1, height=3.0, fill=0.5, fixture="round", lumens=DEFAULT_LUMENS,
                    naves=None, models=True, share=True, eevee_tolerance=0.02, count=None, progress=None,
                    eevee_threshold_lux=DEFAULT_EEVEE_THRESHOLD_LUX, eevee_shadows=True, eevee_max_spots=12,
                    apparatus=None):
    """Hang jar lamps in the lateral bays (replacing the previous jar lamps). Returns stats.

    ``count``: keep only this many grid positions, evenly spread over the grid (benchmarks).
    ``eevee_threshold_lux``: the EEVEE influence distance's irradiance threshold (module
    docstring); None keeps the light's default distance. ``eevee_shadows`` False: the lamps'
    EEVEE bundles cast no shadows (fast with hundreds of lamps). ``eevee_max_spots``: the most
    spots of a lamp's EEVEE bundle (1 skips the bundle fit, most of the placing time, for scenes
    only Cycles renders, such as the lux maps of `compare`). ``apparatus``: the file ``fixture`` is drawn in
    (None: the study's photographed vessels).
    """
    started = time.perf_counter()
    lamp = LampKind(fixture, apparatus, "jar lamps")
    spacing = checks.in_range("spacing (m)", spacing, 0.5, 50.0)
    height = checks.in_range("hanging height (m)", height, 2.0, 4.0)
    fill = checks.fill("fill", fill)
    lumens = checks.in_range("flame lumens", lumens, 0.1, 1000.0)
    _check_threshold(eevee_threshold_lux)
    plan, root = _require_hall(scene)
    if naves is not None:
        bad = [n for n in naves if not plan.first_nave <= n <= plan.last_nave]
        if bad:
            raise InputError(f"naves {bad} are outside the built section {plan.first_nave}-{plan.last_nave}")
    config = lamp.apparatus.configuration(fixture, fill, 0.0)      # InputError: no flame at this fill
    check_jar_fits(config.fixture, plan, spacing, f"jar lamps: {lamp.label}")
    positions = jar_lamp_positions(plan, spacing, naves)
    if not positions:
        raise InputError("no lateral bay in the built section (it holds only the axial nave); use polycandela there")
    if count is not None:
        if not (isinstance(count, int) and 1 <= count <= len(positions)):
            raise InputError(f"count must be a whole number in 1..{len(positions)} (grid positions at this spacing), got {count!r}")
        step = len(positions) / count
        positions = [positions[int(i * step)] for i in range(count)]
    power = lumens_to_watts(lumens)
    profile = lamp.profile(fill, height)
    remove_lamps(scene, JAR_ROLE)
    coll = role_collection(scene, COLLECTIONS[JAR_ROLE], JAR_ROLE)
    coll[FIXTURE_KEY] = lamp.label
    factory = ConeFactory(scene, coll, root, JAR_ROLE, share=share, eevee_tolerance=eevee_tolerance,
                           eevee_threshold_lux=eevee_threshold_lux, eevee_shadows=eevee_shadows,
                           eevee_max_spots=eevee_max_spots)
    apex_z = height + config.flame_center[2] - profile.apex_offset
    chains = lamp.recipe(kind="jar_suspension", fill=fill,
                         drop=max(plan.roof_height - height - config.fixture.rim_z, 0.05))
    for index, (nave, bay, x, y) in enumerate(positions):
        cone = factory.make(("jar", lamp.label, fill, height), profile, power, (x, y, apex_z), f"Jar lamp {nave}.{bay}.{index}")
        cone["cc_bay"] = (nave, bay)
        if models:
            vessel = lamp.recipe(kind="vessel", fill=fill, light=cone.data.name)
            lamp_models.add_model(coll, root, JAR_ROLE, f"Jar lamp glass {nave}.{bay}.{index}", vessel, (x, y, height))
            lamp_models.add_model(coll, root, JAR_ROLE, f"Jar lamp chains {nave}.{bay}.{index}", chains, (x, y, height))
        if progress is not None:
            progress(index + 1, len(positions))
    if models:
        _, _, x, y = _nearest([(p[2], p[3], p) for p in positions], _hall_eye(scene, root))[2]
        centre = height + 0.5 * config.fixture.rim_z
        _close_up_camera(coll, root, JAR_ROLE, (x + 0.45, y + 0.55, centre + 0.18), (x, y, centre + 0.03), 50.0)
    return {"lamps": len(positions), "lumens_per_lamp": lumens, "power_w_per_lamp": power,
            "profile": profile.provenance.get("stand_in") or profile.provenance.get("predicted_by")
            or profile.provenance.get("source", "?"), "fixture": lamp.label,
            "seconds": time.perf_counter() - started}


def place_polycandela(scene, height=3.5, fill=0.5, lumens=DEFAULT_LUMENS, large=4, models=True, share=True,
                      eevee_tolerance=0.02, progress=None, eevee_threshold_lux=DEFAULT_EEVEE_THRESHOLD_LUX,
                      eevee_shadows=True, fixture="cone", eevee_max_spots=12, apparatus=None):
    """Hang pierced bronze polycandela with glass cups (``fixture`` of ``apparatus``, default the study's cone)
    along the axial nave (replacing the previous ones). Returns stats."""
    started = time.perf_counter()
    lamp = LampKind(fixture, apparatus, "polycandela")
    height = checks.in_range("tray height (m)", height, 2.0, 6.0)
    fill = checks.fill("fill", fill)
    lumens = checks.in_range("flame lumens", lumens, 0.1, 1000.0)
    _check_threshold(eevee_threshold_lux)
    if not (isinstance(large, int) and large >= 0):
        raise InputError(f"large must be a whole number >= 0, got {large!r}")
    plan, root = _require_hall(scene)
    stations = polycandelon_stations(plan, large)
    if not stations:
        raise InputError("the built section has no axial-nave bay to hang polycandela in")
    power = lumens_to_watts(lumens)
    config = lamp.apparatus.configuration(fixture, fill, 0.0)      # InputError: no flame at this fill
    in_tray, hole_radius = check_cup_fits(config.fixture, f"polycandela: {lamp.label}")
    cup_bottom = height - in_tray
    base = lamp.profile(fill, cup_bottom)
    apex_local = config.flame_center[2] - base.apex_offset          # cup-local z of the apex
    remove_lamps(scene, POLY_ROLE)
    coll = role_collection(scene, COLLECTIONS[POLY_ROLE], POLY_ROLE)
    coll[FIXTURE_KEY] = lamp.label
    factory = ConeFactory(scene, coll, root, POLY_ROLE, share=share, eevee_tolerance=eevee_tolerance,
                           eevee_threshold_lux=eevee_threshold_lux, eevee_shadows=eevee_shadows,
                           eevee_max_spots=eevee_max_spots)
    per_type = {}
    for kind, radii in TRAY_TYPES.items():
        tray_radius = radii[-1] + CUP_SPACING * 0.6
        per_type[kind] = (tray_radius, tray_profiles(base, radii, tray_radius, apex_local - in_tray, hole_radius))
    total = sum(len(ring) for _, kind in stations for ring, _ in per_type[kind][1])
    done = 0
    for bay, kind in stations:
        x, y = 0.0, (bay + 0.5) * plan.bay_depth
        tray_radius, rings = per_type[kind]
        if models:
            holes = [cup for ring, _ in rings for cup in ring]
            _link(coll, root, POLY_ROLE, f"Polycandelon tray {bay}",
                  _tray_mesh(POLY_ROLE, tray_radius, holes, hole_radius), (x, y, height))
            lamp_models.add_model(coll, root, POLY_ROLE, f"Polycandelon chains {bay}",
                             {"kind": "tray_suspension", "tray_radius": round(tray_radius, 4),
                              "drop": round(plan.roof_height - height, 4)}, (x, y, height))
        for ring_index, (ring, profile) in enumerate(rings):
            for cup_index, (cx, cy) in enumerate(ring):
                name = f"Polycandelon {bay} cup {ring_index}.{cup_index}"
                cone = factory.make(("poly", kind, ring_index, lamp.label, fill), profile, power,
                                    (x + cx, y + cy, cup_bottom + apex_local), name)
                cone["cc_bay"] = (plan.axial_nave, bay)
                if models:
                    vessel = lamp.recipe(kind="vessel", fill=fill, light=cone.data.name)
                    lamp_models.add_model(coll, root, POLY_ROLE, name + " glass", vessel, (x + cx, y + cy, cup_bottom))
                done += 1
                if progress is not None:
                    progress(done, total)
    if models:
        eye = _hall_eye(scene, root)
        bay, kind = min(stations, key=lambda st: abs((st[0] + 0.5) * plan.bay_depth - eye[1]))
        y, tray_radius = (bay + 0.5) * plan.bay_depth, per_type[kind][0]
        _close_up_camera(coll, root, POLY_ROLE, (1.6 * tray_radius + 0.6, y + 1.2 * tray_radius + 0.5, height - 0.9),
                         (0.0, y, height - 0.05), 35.0)
    return {"trays": len(stations), "cones": total, "lumens_per_cup": lumens, "fixture": lamp.label,
            "profile": base.provenance.get("stand_in") or base.provenance.get("predicted_by")
            or base.provenance.get("source", "?"), "seconds": time.perf_counter() - started}
