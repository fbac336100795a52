"""A glass vessel of revolution as two half-profiles, the outer and the inner glass surface (bpy-free).

Units: metres. A half-profile is a list of points (r_i, z_i) in the fixture's own frame
(z = 0 its lowest outer point, r >= 0 the distance from the axis) that goes up from the
axis at the bottom to the rim: the outer profile from (0, 0), the inner one from
(0, inner_bottom_z). Along a profile z never decreases (a step may be horizontal: a flat
bottom, a shoulder), so at every height the cavity has one radius and

    inner_radius(z) = the inner profile's r at height z (linear along its steps),

which is all the ``[liquid]`` formulas need (``inner_bottom_z`` = the inner profile's
first z, ``rim_z`` = its last z). The rim is the straight piece from the last outer point
to the last inner one.

Smooth pieces and corners. Where the profile turns by more than ``corner_angle_deg``
(default 45 degrees) it has a corner; between corners the glass is smooth. A smooth run of
n >= 3 points is n - 1 straight steps with the profile normal at each interior point the
bisector of its two steps' normals (dz, -dr)/|(dr, dz)| (smooth shading, which both the
ray optics and the Mitsuba meshes interpolate linearly along a step), and each end step's
own normal at the run's ends (the axis normal (0, -1) where a smooth run starts on the
axis); a run of two points is a straight piece with its constant normal. The normal rule (dz, -dr) makes the outer profile's normals point into the air and
the inner profile's into the glass (``core.apparatus`` orientation).

Bad profiles raise :class:`InputError` naming the file, the fixture and the cause: fewer
than two points, a first point off the axis, a step that goes down, a profile that crosses
itself or touches the axis again, an inner wall outside the outer (or above the outer rim,
or an inner bottom at or below the outer bottom).

The three shapes of the capture study (sphere, truncated cone, cylinder) are built here from
their shorthand keys as exactly the polylines they always had (a 96-point sphere meridian,
12-point flat disks, 2-point straight walls).
"""
from __future__ import annotations

import math

import numpy as np

from . import checks
from .checks import MAX_LENGTH_M
from .errors import InputError

# Number of profile points used to sample a curved (spherical) wall.
ARC_POINTS = 96
DISK_POINTS = 12
DEFAULT_CORNER_ANGLE_DEG = 45.0
# samples per span of a drawn smooth run: fine enough that each step's own normal and the smooth
# (bisector) normals differ by a few degrees, which the Mitsuba rig's shading-normal light tracing needs
SPLINE_STEPS = 6
# a profile that turns by more than this between two points is a fold, not a wall
MAX_TURN_DEG = 179.0
# points of a drawn half-profile: a few hundred draw any real vessel; past 20 000 the ray optics' and the
# meshes' per-step work (and a mesh of revolution of 20 000 x segments vertices) is no longer interactive
MAX_POINTS = 20000


def segment(r0, z0, r1, z1, points=2):
    """Straight profile piece from (r0, z0) to (r1, z1) with its constant normal (dz, -dr)/|.|."""
    r = np.linspace(r0, r1, points)
    z = np.linspace(z0, z1, points)
    length = math.hypot(r1 - r0, z1 - z0)
    return r, z, np.full(points, (z1 - z0) / length), np.full(points, -(r1 - r0) / length)


def arc(center_z, radius, z0, z1, points=ARC_POINTS):
    """Sphere meridian (centre on the axis) from height z0 up to z1, outward normals.

    Going up the meridian (angle from the bottom increasing) the rule n = (dz, -dr)
    gives the outward radial direction, so the inside is the ball.
    """
    a0 = math.acos(np.clip((center_z - z0) / radius, -1, 1))
    a1 = math.acos(np.clip((center_z - z1) / radius, -1, 1))
    angle = np.linspace(a0, a1, points)
    r = radius * np.sin(angle)
    z = center_z - radius * np.cos(angle)
    r[np.abs(r) < 1e-12] = 0.0
    return r, z, np.sin(angle), -np.cos(angle)


def disk(z, radius, up):
    """Horizontal disk; ``up`` = normal +z (profile goes from the rim to the axis)."""
    if up:
        return segment(radius, z, 0.0, z, points=DISK_POINTS)
    return segment(0.0, z, radius, z, points=DISK_POINTS)


class Line:
    """A straight piece from (r0, z0) up to (r1, z1); ``points`` samples it when it is not cut."""

    def __init__(self, name, r0, z0, r1, z1, points=2):
        self.name, self.r0, self.z0, self.r1, self.z1, self.points = name, r0, z0, r1, z1, points

    @property
    def horizontal(self):
        return abs(self.z1 - self.z0) < 1e-15

    @property
    def z_range(self):
        return self.z0, self.z1

    def radius_at(self, z):
        if self.horizontal:
            return max(self.r0, self.r1)
        return self.r0 + (self.r1 - self.r0) * (z - self.z0) / (self.z1 - self.z0)

    def sample(self):
        return segment(self.r0, self.z0, self.r1, self.z1, self.points)

    def between(self, low, high):
        return segment(self.radius_at(low), low, self.radius_at(high), high)


class Arc:
    """A sphere meridian (centre on the axis) from z0 up to z1."""

    def __init__(self, name, center_z, radius, z0, z1, points=ARC_POINTS):
        self.name, self.center_z, self.radius, self.z0, self.z1, self.points = name, center_z, radius, z0, z1, points
        self.horizontal = False

    @property
    def z_range(self):
        return self.z0, self.z1

    def radius_at(self, z):
        return math.sqrt(max(self.radius ** 2 - (z - self.center_z) ** 2, 0.0))

    def sample(self):
        return arc(self.center_z, self.radius, self.z0, self.z1, self.points)

    def between(self, low, high):
        return arc(self.center_z, self.radius, low, high,
                   points=max(4, int(self.points * (high - low) / (self.z1 - self.z0)) + 2))


def spline(r, z, steps):
    """Centripetal Catmull-Rom curve through the points (r_i, z_i), ``steps`` samples per span: (r, z).

    The run's end tangents come from phantom end points: the mirror image of the second point across
    the axis where the run starts on it (so the surface of revolution is smooth there), the straight
    continuation of the end step elsewhere (the run ends at a corner). z is kept non-decreasing.
    """
    p = np.c_[np.asarray(r, float), np.asarray(z, float)]
    first = np.array([-p[1, 0], p[1, 1]]) if p[0, 0] == 0.0 else 2 * p[0] - p[1]
    q = np.vstack([first, p, 2 * p[-1] - p[-2]])
    # every span at once: (spans, 1, 2) end points, (spans, steps, 1) parameters (as np.linspace makes them)
    p0, p1, p2, p3 = (q[k:len(q) - 3 + k, None, :] for k in range(4))

    def knot(a, b):
        return np.sqrt(np.sqrt(np.einsum("...i,...i->...", b - a, b - a)))[..., None]
    t1 = knot(p0, p1)
    t2 = t1 + knot(p1, p2)
    t3 = t2 + knot(p2, p3)
    t = np.arange(steps + 1)[None, :, None] * ((t2 - t1) / steps) + t1
    t[:, -1] = t2[:, 0]
    t = t[:, 1:]
    a1 = (t1 - t) / t1 * p0 + t / t1 * p1
    a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
    a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
    b1 = (t2 - t) / t2 * a1 + t / t2 * a2
    b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
    c = (t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2
    c[:, -1] = p2[:, 0]
    curve = np.vstack([p[:1], c.reshape(-1, 2)])
    return np.maximum(curve[:, 0], 0.0), np.maximum.accumulate(curve[:, 1])


class Smooth:
    """A smooth run of profile points (z non-decreasing) with bisector normals at its interior points;
    with ``steps`` the points are first joined by :func:`spline` (``steps`` samples per span)."""

    def __init__(self, name, r, z, steps=None):
        self.name = name
        self.r, self.z = (np.asarray(r, float), np.asarray(z, float)) if steps is None else spline(r, z, steps)
        dr, dz = np.diff(self.r), np.diff(self.z)
        length = np.hypot(dr, dz)
        step_r, step_z = dz / length, -dr / length
        nr = np.r_[step_r[0], step_r[:-1] + step_r[1:], step_r[-1]]
        nz = np.r_[step_z[0], step_z[:-1] + step_z[1:], step_z[-1]]
        if self.r[0] == 0.0:
            # a smooth surface of revolution crosses its axis level: normal along the axis (down, into the air
            # below the outer bottom or the glass below the inner one)
            nr[0], nz[0] = 0.0, -1.0
        norm = np.hypot(nr, nz)
        self.nr, self.nz = nr / norm, nz / norm
        self.horizontal = False

    @property
    def z_range(self):
        return float(self.z[0]), float(self.z[-1])

    def radius_at(self, z):
        return float(np.interp(z, self.z, self.r))

    def sample(self):
        return self.r.copy(), self.z.copy(), self.nr.copy(), self.nz.copy()

    def between(self, low, high):
        inside = (self.z > low) & (self.z < high)

        def at(value):
            nr, nz = np.interp(value, self.z, self.nr), np.interp(value, self.z, self.nz)
            norm = math.hypot(nr, nz)
            return self.radius_at(value), value, nr / norm, nz / norm

        ends = [at(low), at(high)]
        columns = [np.r_[ends[0][k], (self.r, self.z, self.nr, self.nz)[k][inside], ends[1][k]] for k in range(4)]
        return tuple(columns)


def _piece_radii(piece, z):
    """The piece's ``radius_at`` of every height of the array ``z``."""
    if isinstance(piece, Smooth):
        return np.interp(z, piece.z, piece.r)
    if isinstance(piece, Arc):
        return np.sqrt(np.maximum(piece.radius ** 2 - (z - piece.center_z) ** 2, 0.0))
    if piece.horizontal:
        return np.full(z.shape, max(piece.r0, piece.r1))
    return piece.r0 + (piece.r1 - piece.r0) * (z - piece.z0) / (piece.z1 - piece.z0)


class Meridian:
    """One glass surface's meridian (the outer or the inner half-profile, the curve its revolution sweeps):
    its smooth pieces, bottom to top. (Not a light's profile I(theta): ``core.profile``.)"""

    def __init__(self, pieces):
        self.pieces = list(pieces)

    @property
    def z_low(self):
        return self.pieces[0].z_range[0]

    @property
    def z_high(self):
        return self.pieces[-1].z_range[1]

    @property
    def top_radius(self):
        last = self.pieces[-1]
        return float(last.r[-1]) if isinstance(last, Smooth) else last.radius_at(last.z_range[1])

    def radii_at(self, z):
        """:meth:`radius_at` at every height of the array ``z`` at once."""
        z = np.asarray(z, dtype=np.float64)
        radii = np.full(z.shape, -np.inf)
        for piece in self.pieces:
            low, high = piece.z_range
            inside = (z >= low - 1e-15) & (z <= high + 1e-15)
            if not piece.horizontal and inside.any():
                radii[inside] = np.maximum(radii[inside], _piece_radii(piece, z[inside]))
        for piece in self.pieces:          # heights no sloping piece covers: the pieces that start there
            starting = np.isneginf(radii) & (np.abs(piece.z_range[0] - z) < 1e-15)
            if starting.any():
                radii[starting] = np.maximum(radii[starting], _piece_radii(piece, z[starting]))
        return np.where(np.isneginf(radii), 0.0, radii)

    def radius_at(self, z):
        """r of the profile at height z (the widest where a horizontal step sits at z; 0 outside its heights)."""
        values = [p.radius_at(z) for p in self.pieces
                  if p.z_range[0] - 1e-15 <= z <= p.z_range[1] + 1e-15 and not p.horizontal]
        if not values:
            values = [p.radius_at(z) for p in self.pieces if abs(p.z_range[0] - z) < 1e-15]
        return max(values) if values else 0.0

    def polyline(self):
        """(r, z) of every sample point, bottom to top (joints once)."""
        rs, zs = [], []
        for piece in self.pieces:
            r, z = piece.sample()[:2]
            start = 1 if rs else 0
            rs.extend(r[start:])
            zs.extend(z[start:])
        return np.asarray(rs), np.asarray(zs)


# ---------------------------------------------------------------- the study's shorthand shapes
SHORTHAND_KEYS = {
    "sphere": ("outer_sphere_radius", "inner_sphere_radius", "sphere_center_z", "rim_z", "inner_bottom_z"),
    "cone": ("outer_bottom_radius", "outer_top_radius", "rim_z", "wall", "inner_bottom_z"),
    "cylinder": ("outer_radius", "inner_radius", "rim_z", "inner_bottom_z"),
}
# the key that tells a shorthand shape apart
SHAPE_MARKERS = (("outer_sphere_radius", "sphere"), ("outer_bottom_radius", "cone"), ("outer_radius", "cylinder"))


def shorthand_shape(table):
    """The shorthand shape a fixture table uses, or None (it gives ``outer`` and ``inner`` profiles)."""
    for key, shape in SHAPE_MARKERS:
        if key in table:
            return shape
    return None


def check_shorthand(shape, p, where):
    """The study shapes' own consistency rules (``where`` = 'file: fixtures.name')."""
    if shape == "sphere":
        if not p["inner_sphere_radius"] < p["outer_sphere_radius"]:
            raise InputError(f"{where}.inner_sphere_radius must be < outer_sphere_radius")
        if abs(p["sphere_center_z"] - p["outer_sphere_radius"]) > 1e-9:
            raise InputError(f"{where}.sphere_center_z must equal outer_sphere_radius "
                             "(the lowest outer point is z = 0)")
        if abs(p["sphere_center_z"] - p["inner_sphere_radius"] - p["inner_bottom_z"]) > 1e-9:
            raise InputError(f"{where}.inner_bottom_z must equal sphere_center_z - inner_sphere_radius")
        if not p["inner_bottom_z"] < p["rim_z"] < p["sphere_center_z"] + p["inner_sphere_radius"]:
            raise InputError(f"{where}.rim_z must cut both spheres above inner_bottom_z")
    elif shape == "cone":
        if not p["wall"] < p["outer_bottom_radius"]:
            raise InputError(f"{where}.wall must be < outer_bottom_radius")
        if not p["inner_bottom_z"] < p["rim_z"]:
            raise InputError(f"{where}.inner_bottom_z must be < rim_z")
    else:
        if not p["inner_radius"] < p["outer_radius"]:
            raise InputError(f"{where}.inner_radius must be < outer_radius")
        if not p["inner_bottom_z"] < p["rim_z"]:
            raise InputError(f"{where}.inner_bottom_z must be < rim_z")


def shorthand_profiles(shape, p):
    """(outer, inner) profiles of a study shape: exactly the polylines the apparatus always traced."""
    rim, z0 = p["rim_z"], p["inner_bottom_z"]
    if shape == "sphere":
        outer = [Arc("outer_sphere", p["sphere_center_z"], p["outer_sphere_radius"], 0.0, rim)]
        inner = [Arc("inner_wall", p["sphere_center_z"], p["inner_sphere_radius"], z0, rim)]
        return Meridian(outer), Meridian(inner)
    if shape == "cone":
        bottom, top = p["outer_bottom_radius"], p["outer_top_radius"]

        def outer_radius(z):
            return bottom + (top - bottom) * z / rim
        inner_bottom, inner_top = outer_radius(z0) - p["wall"], outer_radius(rim) - p["wall"]
    else:
        def outer_radius(z):
            return p["outer_radius"]
        inner_bottom = inner_top = p["inner_radius"]
    outer = [Line("outer_bottom", 0.0, 0.0, outer_radius(0.0), 0.0, DISK_POINTS),
             Line("outer_wall", outer_radius(0.0), 0.0, outer_radius(rim), rim)]
    inner = [Line("inner_bottom", 0.0, z0, inner_bottom, z0, DISK_POINTS),
             Line("inner_wall", inner_bottom, z0, inner_top, rim)]
    return Meridian(outer), Meridian(inner)


# ---------------------------------------------------------------- drawn profiles
def read_points(value, where, key):
    """A profile's points from TOML: a list of 2 to MAX_POINTS [r, z] pairs of finite numbers, metres, each
    within MAX_LENGTH_M."""
    if not isinstance(value, list) or not 2 <= len(value) <= MAX_POINTS:
        raise InputError(f"{where}.{key} must be a list of 2 to {MAX_POINTS} [r, z] points (metres), got "
                         f"{len(value) if isinstance(value, list) else type(value).__name__}")
    points = []
    for i, item in enumerate(value):
        if not isinstance(item, list) or len(item) != 2:
            checks.fail(f"{where}.{key}[{i}]", "an [r, z] pair of numbers (metres)", item)
        points.append([checks.in_range(f"{where}.{key}[{i}] {axis}", v, -MAX_LENGTH_M, MAX_LENGTH_M, unit=" m")
                       for axis, v in zip("rz", item)])
    return np.asarray(points)


def _overlap_counts(low, high):
    """(order, counts): the intervals sorted by ``low``; how many of the following ones each overlaps (1e-15)."""
    order = np.argsort(low, kind="stable")
    ends = np.searchsorted(low[order], high[order] + 1e-15, side="right")
    return order, np.maximum(ends - np.arange(len(low)) - 1, 0)


def _overlapping_pairs(low, high, pairs_at_once=1 << 20):
    """Blocks of (i, j) index arrays of the segments whose bounding boxes (rows (r, z) of ``low`` and ``high``)
    overlap along one axis, that of r or z with the fewer such pairs. Sorted by an interval's low end, those a
    segment overlaps further on are a run of the next ones (searchsorted): O(n log n + pairs), where a profile's
    steps overlap in z only their neighbours but along flat runs, and in r only their neighbours along walls."""
    order, counts = min((_overlap_counts(low[:, axis], high[:, axis]) for axis in (0, 1)),
                        key=lambda pair: pair[1].sum())
    block_starts, total = [0], 0
    for k, c in enumerate(counts):
        if total + c > pairs_at_once and k > block_starts[-1]:
            block_starts.append(k)
            total = 0
        total += c
    block_starts.append(len(order))
    for start, stop in zip(block_starts[:-1], block_starts[1:]):
        c = counts[start:stop]
        if not c.sum():
            continue
        first = np.repeat(np.arange(start, stop), c)
        offset = np.arange(c.sum()) - np.repeat(np.cumsum(c) - c, c)
        yield order[first], order[first + 1 + offset]


def _orient(p, q, s):
    return (q[:, 0] - p[:, 0]) * (s[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (s[:, 0] - p[:, 0])


def _on(p, q, s):
    return ((np.minimum(p[:, 0], q[:, 0]) - 1e-15 <= s[:, 0]) & (s[:, 0] <= np.maximum(p[:, 0], q[:, 0]) + 1e-15)
            & (np.minimum(p[:, 1], q[:, 1]) - 1e-15 <= s[:, 1]) & (s[:, 1] <= np.maximum(p[:, 1], q[:, 1]) + 1e-15))


def _cross(a0, a1, b0, b1):
    """Do the closed segments a0-a1 and b0-b1 (rows of 2-D points) intersect? A proper crossing (each segment's
    ends on both sides of the other's line, past 1e-18) or an end on the other segment (collinear within 1e-18)."""
    scale = 1e-18
    d1, d2, d3, d4 = _orient(b0, b1, a0), _orient(b0, b1, a1), _orient(a0, a1, b0), _orient(a0, a1, b1)
    proper = ((((d1 > scale) & (d2 < -scale)) | ((d1 < -scale) & (d2 > scale)))
              & (((d3 > scale) & (d4 < -scale)) | ((d3 < -scale) & (d4 > scale))))
    touching = ((np.abs(d1) <= scale) & _on(b0, b1, a0)) | ((np.abs(d2) <= scale) & _on(b0, b1, a1)) \
        | ((np.abs(d3) <= scale) & _on(a0, a1, b0)) | ((np.abs(d4) <= scale) & _on(a0, a1, b1))
    return proper | touching


def first_crossing(points, others=None):
    """(r, z), the middle of the first step of the polyline ``points`` that crosses another of its steps (not its
    neighbour; or, given ``others``, a step of that polyline), or None. The candidate pairs are the steps whose
    ranges overlap (:func:`_overlapping_pairs`), tested at once with numpy."""
    a = np.asarray(points, dtype=np.float64)
    b = a if others is None else np.asarray(others, dtype=np.float64)
    starts = np.concatenate([a[:-1], b[:-1]]) if others is not None else a[:-1]
    ends = np.concatenate([a[1:], b[1:]]) if others is not None else a[1:]
    in_a = len(a) - 1
    low, high = np.minimum(starts, ends), np.maximum(starts, ends)
    first = None
    for i, j in _overlapping_pairs(low, high):
        i, j = np.minimum(i, j), np.maximum(i, j)
        keep = (j - i >= 2) if others is None else ((i < in_a) & (j >= in_a))
        i, j = i[keep], j[keep]
        near = ~((low[i] > high[j] + 1e-15).any(axis=1) | (low[j] > high[i] + 1e-15).any(axis=1))
        i, j = i[near], j[near]
        hits = i[_cross(starts[i], ends[i], starts[j], ends[j])]
        if hits.size and (first is None or hits.min() < first):
            first = int(hits.min())
    return None if first is None else tuple(0.5 * (a[first] + a[first + 1]))


def check_points(points, where, key):
    """Raise InputError (naming ``where``.``key``) unless the points are a valid half-profile."""
    r, z = points[:, 0], points[:, 1]
    if abs(r[0]) > 1e-12:
        raise InputError(f"{where}.{key} must start on the axis (r = 0), starts at r = {r[0]:g} m")
    if (r < 0).any():
        k = int(np.argmax(r < 0))
        raise InputError(f"{where}.{key}[{k}] has r = {r[k]:g} m < 0")
    if (r[1:] <= 1e-12).any():
        k = 1 + int(np.argmax(r[1:] <= 1e-12))
        raise InputError(f"{where}.{key}[{k}] touches the axis again (only the first point is on it)")
    steps = np.hypot(np.diff(r), np.diff(z))
    if (steps < 1e-9).any():
        k = 1 + int(np.argmax(steps < 1e-9))
        raise InputError(f"{where}.{key}[{k}] repeats the point before it")
    if (np.diff(z) < 0).any():
        k = 1 + int(np.argmax(np.diff(z) < 0))
        raise InputError(f"{where}.{key} goes down at point {k} (z {z[k - 1]:g} -> {z[k]:g} m): a profile rises "
                         "from the axis at the bottom to the rim")
    crossing = first_crossing(points)
    if crossing is not None:
        raise InputError(f"{where}.{key} crosses itself near r = {crossing[0]:.4g} m, z = {crossing[1]:.4g} m")
    turn = _turns(points)
    if (np.abs(turn) > math.radians(MAX_TURN_DEG)).any():
        k = 1 + int(np.argmax(np.abs(turn) > math.radians(MAX_TURN_DEG)))
        raise InputError(f"{where}.{key} folds back on itself at point {k}")


def _turns(points):
    """Signed turning angle (radians) at each interior point."""
    d = np.diff(points, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    return np.arctan2(cross, dot)


def drawn_profile(points, prefix, corner_angle_deg=DEFAULT_CORNER_ANGLE_DEG):
    """Pieces of a checked half-profile: split at corners; straight runs of two points become lines,
    longer runs smooth pieces; the first horizontal piece is the ``<prefix>_bottom``."""
    corners = [0] + [k + 1 for k, t in enumerate(_turns(points)) if abs(t) > math.radians(corner_angle_deg)] \
        + [len(points) - 1]
    pieces = []
    for start, end in zip(corners[:-1], corners[1:]):
        run = points[start:end + 1]
        horizontal = np.ptp(run[:, 1]) < 1e-15
        name = f"{prefix}_bottom" if start == 0 and horizontal else f"{prefix}_wall"
        if len(run) == 2 or horizontal or np.abs(_turns(run)).max() < 1e-12:
            pieces.append(Line(name, run[0, 0], run[0, 1], run[-1, 0], run[-1, 1]))
        else:
            pieces.append(Smooth(name, run[:, 0], run[:, 1], SPLINE_STEPS))
    return Meridian(pieces)


def check_vessel(outer, inner, where):
    """The inner profile must lie inside the outer one, below its rim, above its bottom."""
    r_out, z_out = outer.polyline()
    r_in, z_in = inner.polyline()
    if not z_in[0] > 1e-12:
        raise InputError(f"{where}: the inner bottom (z = {z_in[0]:g} m) must be above the outer bottom (z = 0)")
    if z_in[-1] > z_out[-1] + 1e-12:
        raise InputError(f"{where}: the inner wall rises above the outer rim (inner rim z = {z_in[-1]:g} m, "
                         f"outer rim z = {z_out[-1]:g} m)")
    outside = outer.radii_at(z_in)
    if not (r_in < outside).all():
        k = int(np.argmax(~(r_in < outside)))
        raise InputError(f"{where}: the inner wall is outside the outer one at z = {z_in[k]:.4g} m "
                         f"(inner r {r_in[k]:.4g} m >= outer r {outside[k]:.4g} m)")
    crossing = first_crossing(np.c_[r_in, z_in], np.c_[r_out, z_out])
    if crossing is not None:
        raise InputError(f"{where}: the inner wall crosses the outer one near r = {crossing[0]:.4g} m, "
                         f"z = {crossing[1]:.4g} m")


def inner_from_outer(outer_points, wall, bottom=None):
    """The inner half-profile of a glass ``wall`` thick (m) under the drawn outer one, ``bottom`` thick (default
    ``wall``) along the step that leaves the axis.

    Each outer step moves inward along its normal (dz, -dr)/|.| by its thickness; each inner point is where
    the moved lines of its two steps cross (the mitre: the glass keeps its thickness from both steps at a
    corner; nearly parallel steps move their joint along the bisector); the first inner point is where the
    first moved step meets the axis, the last where the last one reaches the outer rim's height. Returns the
    (n, 2) inner points; :func:`check_points` and :func:`check_vessel` still judge them (a wall thicker than
    a bend's radius folds)."""
    p = np.asarray(outer_points, float)
    for name, value in (("glass wall", wall), ("glass bottom", wall if bottom is None else bottom)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"the {name} must be a positive thickness in metres, got {value}")
    d = np.diff(p, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    if (length < 1e-9).any():
        raise InputError("the drawn profile repeats a point")
    u = d / length[:, None]
    n = np.c_[u[:, 1], -u[:, 0]]
    thickness = np.full(len(d), float(wall))
    thickness[0] = float(wall if bottom is None else bottom)
    base = p[:-1] - thickness[:, None] * n          # a point of each moved step's line

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]

    inner = np.empty_like(p)
    for i in range(1, len(p) - 1):
        denominator = cross(u[i - 1], u[i])
        if abs(denominator) < 1e-6:
            bisector = n[i - 1] + n[i]
            inner[i] = p[i] - thickness[i] * bisector / np.hypot(*bisector)
        else:
            t = cross(base[i] - base[i - 1], u[i]) / denominator
            inner[i] = base[i - 1] + t * u[i - 1]
    first = base[0] + (-base[0, 0] / u[0, 0]) * u[0] if abs(u[0, 0]) > 1e-9 else base[0]
    inner[0] = (0.0, first[1])
    last = len(d) - 1
    end = base[last] + length[last] * u[last]
    if u[last, 1] > 1e-9:
        end = end + (p[-1, 1] - end[1]) / u[last, 1] * u[last]
    inner[-1] = end
    return inner


def _merged(points, edges, tolerance):
    """Points closer than ``tolerance`` become one (a mesh's pieces keep their own copies of a joint)."""
    keys = np.round(points / tolerance).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    return points[first], [(inverse[a], inverse[b]) for a, b in edges if inverse[a] != inverse[b]]


def _drawn(points):
    """The drawn points as (n, 2) floats: finite, within MAX_LENGTH_M (a NaN vertex was blamed on the walls)."""
    points = checks.array("the drawn profile's points (r, z in metres)", points, high=MAX_LENGTH_M)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) > MAX_POINTS:
        raise InputError(f"the drawn profile must be 2 to {MAX_POINTS} points (r, z), got shape {list(points.shape)}")
    return points


def ordered_chain(points, edges, tolerance=1e-6):
    """The vertices ``points`` (n, 2) joined by ``edges`` (pairs of indices) as one line, from its end on the axis
    (r within ``tolerance`` of 0; the lower one if both are) to the other: (m, 2), axis ends snapped to r = 0.
    Vertices closer than 1e-7 m are one. InputError unless the edges form one unbranched open line with an
    end on the axis."""
    points, edges = _merged(_drawn(points), edges, 1e-7)
    neighbours = {i: set() for i in range(len(points))}
    for a, b in edges:
        neighbours[int(a)].add(int(b))
        neighbours[int(b)].add(int(a))
    used = [i for i, n in neighbours.items() if n]
    ends = [i for i in used if len(neighbours[i]) == 1]
    if not used or len(ends) != 2 or any(len(neighbours[i]) > 2 for i in used):
        raise InputError("the drawn profile must be one open line (no branches, no loops) from the axis to the rim")
    on_axis = [i for i in ends if abs(points[i, 0]) <= tolerance]
    if not on_axis:
        raise InputError(f"the drawn profile must start on the axis (x = 0 in the object's frame); its ends are at "
                         f"x = {points[ends[0], 0]:.4g} and {points[ends[1], 0]:.4g} m")
    start = min(on_axis, key=lambda i: points[i, 1])
    chain, previous = [start], None
    while len(chain) < len(used):
        following = [j for j in neighbours[chain[-1]] if j != previous]
        previous = chain[-1]
        chain.append(following[0])
    if len(set(chain)) != len(chain):
        raise InputError("the drawn profile must be one open line (no branches, no loops) from the axis to the rim")
    out = points[chain].copy()
    out[np.abs(out[:, 0]) <= tolerance, 0] = 0.0
    return out


def split_section(chain):
    """(outer, inner) of a vessel's whole half-section drawn as one line from the outer bottom on the axis, up
    the outer wall, across the rim (its highest points) and down the inner wall to the inner bottom on the
    axis; or (chain, None) when the line does not come back to the axis (an outer profile alone)."""
    chain = np.asarray(chain, float)
    if len(chain) < 4 or chain[-1, 0] != 0.0:
        return chain, None
    top = chain[:, 1].max()
    plateau = np.flatnonzero(chain[:, 1] >= top - 1e-9)
    first, last = plateau[0], plateau[-1]
    if last == first:
        last = first + 1
    return chain[:first + 1], chain[last:][::-1]


def drawn_fixture_table(points, wall, bottom=None, glass_ior=None, description="drawn in Blender"):
    """The ``[fixtures.NAME]`` table of a vessel drawn as one line (metres, :func:`ordered_chain` order): its whole
    half-section (:func:`split_section`), or its outer half-profile with an even glass ``wall`` and a ``bottom``
    thickness (:func:`inner_from_outer`)."""
    outer, inner = split_section(_drawn(points))
    if inner is None:
        inner = inner_from_outer(outer, wall, bottom)
    table = {"description": description, "outer": outer.tolist(), "inner": inner.tolist()}
    if glass_ior is not None:
        table["glass_ior"] = float(glass_ior)
    return table
