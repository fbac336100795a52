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
