"""Arch, column and wall geometry of the mosque as plain vertex/face lists (bpy-free).

Arches are drawn in a vertical plane with coordinates (u, z): u along the arcade,
z up. An arch of clear span ``s`` springing at height ``z0`` has its intrados on a
circle of radius R about (u_c, z_c):

    horseshoe (excess angle a below the centre line):  R = (s/2) / cos a,
        z_c = z0 + R sin a, intrados angles phi in [-a, pi + a];
    round: a = 0;  polylobed: r(phi) = R * (1 - lobe_depth * |sin(k phi')|), with
        phi' the angle rescaled to [0, pi] and k lobes, so cusps point inwards
        between k scallops.

A ``rise`` factor < 1 flattens the arch vertically (an elliptical arch) so that
two-bay interlacing arches fit under the roof. Each voussoir is a radial segment
of the ring between intrados and extrados, extruded across the arcade
(thickness ``t``); voussoirs alternate between two material slots. Every solid
is emitted as closed quads; normals are recomputed when the Blender mesh is made.

The hall's solids, in hall-local metres (:mod:`caustic_cones.scene.plan`), each face with a material slot of
``SLOTS``: one arcade unit (``arcade_unit_parts``: column with base, shaft, capital, impost block and upper
pier, the lower horseshoe arch, the upper round arch and the wall above it up to the roof; lobed and
interlacing in the maqsura), the maqsura's transverse screen (``maqsura_front_parts``) and the qibla wall with
the mihrab's opening and octagonal chamber (``qibla_wall_parts``). ``blender.hall.build`` makes them meshes.
"""
import math


class MeshParts:
    """Accumulates vertices, quads/ngons and a material index per face."""

    def __init__(self):
        self.verts = []
        self.faces = []
        self.mats = []

    def add_solid(self, verts, faces, mat):
        base = len(self.verts)
        self.verts.extend(verts)
        self.faces.extend(tuple(base + i for i in face) for face in faces)
        self.mats.extend([mat] * len(faces))

    def extend(self, other):
        base = len(self.verts)
        self.verts.extend(other.verts)
        self.faces.extend(tuple(base + i for i in face) for face in other.faces)
        self.mats.extend(other.mats)

    def add_box(self, x0, x1, y0, y1, z0, z1, mat):
        v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
             (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
        f = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
        self.add_solid(v, f, mat)

    def add_prism(self, polygon_uz, axis, offset, thickness, mat, origin=(0.0, 0.0)):
        """Extrude a convex or simple (u, z) polygon across the plane.

        axis 'y': u runs along world y, the prism spans x in offset ± t/2 (an arcade
        between naves); axis 'x': u along x, spans y in offset ± t/2 (a transverse
        screen or the qibla wall). ``origin`` shifts u and z.
        """
        half = thickness / 2.0
        pts = [(u + origin[0], z + origin[1]) for u, z in polygon_uz]
        if axis == "y":
            front = [(offset - half, u, z) for u, z in pts]
            back = [(offset + half, u, z) for u, z in pts]
        else:
            front = [(u, offset - half, z) for u, z in pts]
            back = [(u, offset + half, z) for u, z in pts]
        n = len(pts)
        faces = [tuple(range(n)), tuple(range(2 * n - 1, n - 1, -1))]
        faces += [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
        self.add_solid(front + back, faces, mat)

    def add_cylinder(self, x, y, z0, z1, r0, r1, mat, segments=16):
        ring0 = [(x + r0 * math.cos(2 * math.pi * i / segments), y + r0 * math.sin(2 * math.pi * i / segments), z0)
                 for i in range(segments)]
        ring1 = [(x + r1 * math.cos(2 * math.pi * i / segments), y + r1 * math.sin(2 * math.pi * i / segments), z1)
                 for i in range(segments)]
        faces = [tuple(range(segments - 1, -1, -1)), tuple(range(segments, 2 * segments))]
        faces += [(i, (i + 1) % segments, segments + (i + 1) % segments, segments + i) for i in range(segments)]
        self.add_solid(ring0 + ring1, faces, mat)

    def translated(self, dx, dy, dz):
        out = MeshParts()
        out.verts = [(x + dx, y + dy, z + dz) for x, y, z in self.verts]
        out.faces = list(self.faces)
        out.mats = list(self.mats)
        return out


def arch_curve(span, springing, excess_deg=0.0, rise=1.0, lobes=0, lobe_depth=0.0, ring=0.3, samples=None):
    """Intrados and extrados points of an arch centred on u = 0.

    Returns (inner, outer): lists of (u, z) from the left springing to the right one.
    ``excess_deg`` > 0 makes a horseshoe, ``lobes`` > 0 a polylobed intrados.
    The extrados follows the same circle at radius R + ring (not lobed).
    """
    if span <= 0 or ring <= 0:
        raise ValueError(f"arch_curve: span and ring must be > 0, got span={span}, ring={ring}")
    a = math.radians(excess_deg)
    radius = (span / 2.0) / math.cos(a)
    z_c = springing + radius * math.sin(a) * rise
    count = samples or max(9, 2 * lobes * 4 + 1 if lobes else 17)
    inner, outer = [], []
    for i in range(count):
        s = i / (count - 1)
        phi = (math.pi + a) - s * (math.pi + 2 * a)   # left (pi + a) to right (-a)
        r = radius
        if lobes:
            r = radius * (1.0 - lobe_depth * abs(math.sin(lobes * math.pi * s)))
        inner.append((r * math.cos(phi), z_c + rise * r * math.sin(phi)))
        outer.append(((radius + ring) * math.cos(phi), z_c + rise * (radius + ring) * math.sin(phi)))
    return inner, outer


def add_arch(parts, axis, offset, u_center, span, springing, thickness, mats, voussoirs=15,
             excess_deg=0.0, rise=1.0, lobes=0, lobe_depth=0.0, ring=0.3, spandrel_top=None, spandrel_mat=None,
             spandrel_half_width=None):
    """One arch into ``parts``: voussoir prisms alternating ``mats``; optional spandrel wall.

    The spandrel fills the wall above the extrados up to ``spandrel_top`` between
    u_center ± spandrel_half_width (default: the extrados' half width), as vertical
    strips, so the arcade wall above an arch is closed.
    """
    samples = voussoirs + 1
    if lobes:
        samples = voussoirs * 3 + 1
    inner, outer = arch_curve(span, springing, excess_deg, rise, lobes, lobe_depth, ring, samples=samples)
    step = (len(inner) - 1) // voussoirs
    for v in range(voussoirs):
        i0, i1 = v * step, (v + 1) * step if v < voussoirs - 1 else len(inner) - 1
        polygon = inner[i0:i1 + 1] + outer[i0:i1 + 1][::-1]
        parts.add_prism(polygon, axis, offset, thickness, mats[v % len(mats)], origin=(u_center, 0.0))
    if spandrel_top is not None:
        half = spandrel_half_width if spandrel_half_width is not None else abs(outer[0][0])
        ext = outer
        # vertical strips from the extrados up; beside the extrados, strips from the springing up
        left = (-half, springing)
        right = (half, springing)
        for (u0, z0), (u1, z1) in zip(ext[:-1], ext[1:]):
            polygon = [(u0, z0), (u1, z1), (u1, spandrel_top), (u0, spandrel_top)]
            parts.add_prism(polygon, axis, offset, thickness, spandrel_mat, origin=(u_center, 0.0))
        if ext[0][0] > left[0] + 1e-6:
            parts.add_prism([left, (ext[0][0], springing), (ext[0][0], spandrel_top), (left[0], spandrel_top)],
                            axis, offset, thickness, spandrel_mat, origin=(u_center, 0.0))
        if ext[-1][0] < right[0] - 1e-6:
            parts.add_prism([(ext[-1][0], springing), right, (right[0], spandrel_top), (ext[-1][0], spandrel_top)],
                            axis, offset, thickness, spandrel_mat, origin=(u_center, 0.0))
    return inner, outer


# The hall's solids (hall-local metres, :mod:`caustic_cones.scene.plan`); SLOTS names the material of each
# face's index, S the index of each name.
IMPOST_HALF_U = 0.5      # impost block half-length along the arcade (m, estimate)
IMPOST_HALF_T = 0.35     # ... half-width across it
PIER_HALF = 0.3          # upper pier half-size (m, estimate)
WALL_T = 0.6             # thickness of the arcade wall and upper arches (m, estimate)
LOWER_T = 0.5            # thickness of the lower horseshoe arches (m, estimate)
HORSESHOE_DEG = 20.0

SLOTS = ["brick", "stone", "plaster", "marble_grey", "marble_pink", "capital", "wood", "floor", "gold"]
S = {name: i for i, name in enumerate(SLOTS)}


def _column(parts, plan, shaft_mat, impost_along="y"):
    """Column with base, shaft, capital, impost block and upper pier, at the origin."""
    base_h, capital_h, impost_h = 0.25, 0.35, 0.25
    shaft_top = plan.column_height - capital_h - impost_h
    parts.add_cylinder(0, 0, 0.0, base_h, 0.28, 0.24, S["capital"])
    parts.add_cylinder(0, 0, base_h, shaft_top, 0.20, 0.18, S[shaft_mat])
    parts.add_cylinder(0, 0, shaft_top, shaft_top + capital_h, 0.20, 0.34, S["capital"], segments=8)
    hu, ht = (IMPOST_HALF_T, IMPOST_HALF_U) if impost_along == "y" else (IMPOST_HALF_U, IMPOST_HALF_T)
    parts.add_box(-hu, hu, -ht, ht, plan.column_height - impost_h, plan.column_height, S["capital"])
    parts.add_box(-PIER_HALF, PIER_HALF, -PIER_HALF, PIER_HALF, plan.column_height, plan.arcade_top, S["stone"])


def _lower_arch(parts, plan, axis, u_center, span_between_columns, lobes=0):
    add_arch(parts, axis, 0.0, u_center, span_between_columns - 2 * IMPOST_HALF_U, plan.column_height, LOWER_T,
             [S["stone"], S["brick"]], voussoirs=15 if not lobes else 10,
             excess_deg=HORSESHOE_DEG if not lobes else 12.0, lobes=lobes, lobe_depth=0.12 if lobes else 0.0,
             ring=0.4)


def _interlacing_rise(plan, span):
    """Vertical scale of a two-bay interlacing arch so its extrados stays 0.3 m under the roof."""
    radius = span / 2.0
    room = plan.roof_height - 0.3 - plan.arcade_top - 0.3
    return min(1.0, room / radius)


def arcade_unit_parts(plan, shaft_mat, kind="standard"):
    """One arcade unit at u = 0 (a column) spanning to the next column at u = d.

    kind: "standard" (horseshoe + round arch + wall to the roof), "terminal" (column only),
    "maqsura_interlace" (lobed lower arch, a two-bay interlacing lobed upper arch),
    "maqsura_plain" (lobed lower arch, wall strip above the interlacing crowns).
    """
    parts = MeshParts()
    d = plan.bay_depth
    _column(parts, plan, shaft_mat)
    if kind == "terminal":
        return parts
    if kind == "standard":
        _lower_arch(parts, plan, "y", d / 2, d)
        add_arch(parts, "y", 0.0, d / 2, d - 2 * PIER_HALF, plan.arcade_top, WALL_T, [S["brick"], S["stone"]],
                 voussoirs=13, ring=PIER_HALF, spandrel_top=plan.roof_height, spandrel_mat=S["plaster"],
                 spandrel_half_width=d / 2)
        return parts
    _lower_arch(parts, plan, "y", d / 2, d, lobes=5)
    span = 2 * d - 2 * PIER_HALF
    rise = _interlacing_rise(plan, span)
    crown_top = plan.arcade_top + rise * (span / 2 + 0.3)
    if kind == "maqsura_interlace":
        add_arch(parts, "y", 0.0, d, span, plan.arcade_top, WALL_T * 0.8, [S["brick"], S["stone"]],
                 voussoirs=14, rise=rise, lobes=7, lobe_depth=0.08, ring=0.3)
    parts.add_box(-WALL_T / 2, WALL_T / 2, 0.0, d, crown_top, plan.roof_height, S["plaster"])
    return parts


def maqsura_front_parts(plan):
    """The transverse screen closing the maqsura: intermediate columns, lobed and interlacing arches."""
    first, last, depth = plan.maqsura_range()
    bounds = plan.nave_bounds()
    y = depth * plan.bay_depth
    # side naves split in two, the axial nave in three so its middle stays open towards the mihrab
    stations, boundaries = [], set()
    for nave in range(first, last + 1):
        parts_count = 3 if nave == plan.axial_nave else 2
        width = bounds[nave + 1] - bounds[nave]
        boundaries.add(len(stations))
        stations += [bounds[nave] + width * j / parts_count for j in range(parts_count)]
    boundaries.add(len(stations))
    stations.append(bounds[last + 1])
    parts = MeshParts()
    for i, x in enumerate(stations):
        if i not in boundaries:   # the nave boundaries already have their arcade columns
            column = MeshParts()
            _column(column, plan, "marble_pink", impost_along="x")
            parts.extend(column.translated(x, y, 0.0))
    for x0, x1 in zip(stations[:-1], stations[1:]):
        add_arch(parts, "x", y, 0.5 * (x0 + x1), x1 - x0 - 2 * IMPOST_HALF_U, plan.column_height, LOWER_T,
                 [S["stone"], S["brick"]], voussoirs=10, excess_deg=12.0, lobes=5, lobe_depth=0.12, ring=0.4)
    tops = []
    for x0, x2 in zip(stations[:-2], stations[2:]):
        span = x2 - x0 - 2 * PIER_HALF
        rise = _interlacing_rise(plan, span)
        tops.append(plan.arcade_top + rise * (span / 2 + 0.3))
        add_arch(parts, "x", y, 0.5 * (x0 + x2), span, plan.arcade_top, WALL_T * 0.8, [S["brick"], S["stone"]],
                 voussoirs=14, rise=rise, lobes=7, lobe_depth=0.08, ring=0.3)
    parts.add_box(stations[0], stations[-1], y - WALL_T / 2, y + WALL_T / 2, max(tops), plan.roof_height, S["plaster"])
    return parts


def qibla_wall_parts(plan, x0, x1):
    """The qibla wall across x0..x1 (y in [-T, 0]) with the mihrab's opening and chamber if in range."""
    parts = MeshParts()
    t = plan.wall_thickness
    if not (x0 < 0.0 < x1):
        parts.add_box(x0, x1, -t, 0.0, 0.0, plan.roof_height, S["stone"])
        return parts
    opening, springing = 2.0, 3.2
    alfiz_half, alfiz_top = 1.5, plan.mihrab_height
    parts.add_box(x0, -alfiz_half, -t, 0.0, 0.0, plan.roof_height, S["stone"])
    parts.add_box(alfiz_half, x1, -t, 0.0, 0.0, plan.roof_height, S["stone"])
    parts.add_box(-alfiz_half, -opening / 2, -t, 0.0, 0.0, springing, S["stone"])
    parts.add_box(opening / 2, alfiz_half, -t, 0.0, 0.0, springing, S["stone"])
    add_arch(parts, "x", -t / 2, 0.0, opening, springing, t, [S["gold"], S["brick"]], voussoirs=19,
             excess_deg=HORSESHOE_DEG, ring=0.35, spandrel_top=alfiz_top, spandrel_mat=S["gold"],
             spandrel_half_width=alfiz_half)
    parts.add_box(-alfiz_half, alfiz_half, -t, 0.0, alfiz_top, plan.roof_height, S["stone"])
    # the octagonal chamber behind: width W across x, from the wall's back face to depth D
    w, back, front = plan.mihrab_width, -plan.mihrab_depth, -t
    cx, cy = 0.2 * w, 0.29 * (front - back)
    octagon = [(-w / 2 + cx, front), (-w / 2, front - cy), (-w / 2, back + cy), (-w / 2 + cx, back),
               (w / 2 - cx, back), (w / 2, back + cy), (w / 2, front - cy), (w / 2 - cx, front)]
    wall = 0.4
    for (ax, ay), (bx, by) in zip(octagon[:-1], octagon[1:]):
        length = math.hypot(bx - ax, by - ay)
        nx, ny = (by - ay) / length, -(bx - ax) / length
        centre_y = 0.5 * (front + back)
        if nx * 0.5 * (ax + bx) + ny * (0.5 * (ay + by) - centre_y) < 0:   # make the normal point outwards
            nx, ny = -nx, -ny
        verts = [(ax, ay, 0.0), (bx, by, 0.0), (bx + wall * nx, by + wall * ny, 0.0), (ax + wall * nx, ay + wall * ny, 0.0)]
        verts += [(vx, vy, plan.mihrab_height) for vx, vy, _ in verts]
        parts.add_solid(verts, [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)], S["gold"])
    n = len(octagon)
    for z0, z1, mat in ((plan.mihrab_height, plan.mihrab_height + 0.3, S["gold"]), (-0.1, 0.0, S["floor"])):
        verts = [(x, y, z0) for x, y in octagon] + [(x, y, z1) for x, y in octagon]
        faces = [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
        faces += [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
        parts.add_solid(verts, faces, mat)
    return parts
