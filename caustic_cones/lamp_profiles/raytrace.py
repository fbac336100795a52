"""3-D ray optics of the apparatus with a finite flame (bpy-free, numpy): the physical prior of the fit.

The lamp is rotationally symmetric, but a flame of finite size is not a point on
the axis, so its rays are not meridional: they are traced in 3-D here. Every
interface of ``core.apparatus`` is a profile polyline (r_i, z_i) revolved about the
z axis; each profile step is a frustum (a cone piece; a cylinder if r is constant, a
flat annulus if z is constant)

    x^2 + y^2 = (c + k z)^2,   k = (r1 - r0)/(z1 - z0),  c = r0 - k z0,   z0 <= z <= z1,

intersected exactly with the ray p + t d (a quadratic in t; the nappe c + k z < 0 is
rejected). The surface normal is the profile normal interpolated linearly along the
step (smooth shading, as the reference meshes have), turned to 3-D by the azimuth
of the hit. At each hit the unpolarised Fresnel reflectance

    R = (R_s + R_p)/2,  R_s = ((n1 ci - n2 ct)/(n1 ci + n2 ct))^2,  R_p = ((n1 ct - n2 ci)/(n1 ct + n2 ci))^2

chooses reflection with probability R, refraction (Snell) otherwise (total internal
reflection: R = 1), so every ray keeps its weight (Russian roulette, unbiased).
The wick holder (a disc) and the flame sphere itself absorb.

Emission: the flame is a Lambertian sphere of radius r_f and flux Phi: points uniform
on the sphere, directions cosine-distributed about the outward normal, each ray
carrying Phi / N. A ray that leaves the lamp is recorded with its last position and
direction: from these follow, with no photograph involved,

* the far-field intensity I(theta) = (flux leaving into the cell) / (its solid angle),
  W/sr per W, theta from straight down;
* the floor irradiance at any mounting height h (the lamp moved up by h, the ray lines
  cut with z = 0), as an azimuthal radial profile E(r) = flux in the annulus / its area;
* the crossing cone's apexes (:mod:`caustic_cones.fit.cone`): per direction cell, equal-flux quantiles
  of the signed offset x0 at which the rays' lines cross the flame's plane (along their
  horizontal direction), each an apex a = -x0/tan(theta) below the flame: on a floor F
  below the flame such a ray lands at x0 + F tan(theta).

Limits: no absorption or scattering in the liquids (none in the apparatus), the
``MAX_BOUNCES``-th bounce ends a ray (its flux is lost, < 1e-3 of the total), Monte
Carlo noise of order 1/sqrt(rays per cell).
"""
import math
from dataclasses import dataclass

import numpy as np

from .rayoptics import fresnel_split

MAX_BOUNCES = 40
CHUNK = 6000
T_MIN = 1e-7          # m: ignore hits this close to the ray origin (the surface it starts on)
NUDGE = 1e-8          # m: a new ray starts this far off the surface it leaves
GROUP = 8             # profile steps per bounding box (rays are tested only against the boxes they can meet)
HEAP_TOP_PAD = 64 * 2 ** 20     # bytes glibc's malloc keeps at the top of the heap (:func:`_keep_freed_heap`)
M_TOP_PAD = -2                  # glibc's mallopt parameter number (malloc.h)
_heap_kept = False


@dataclass
class EscapedRays:
    """Rays that left the lamp: last position (N,3) in the lamp frame (floor at z = -height), direction (N,3),
    weight (N,) in W per W of flame flux; ``flame_z`` = the flame centre's z in the same frame."""
    position: np.ndarray
    direction: np.ndarray
    weight: np.ndarray
    flame_z: float
    lost: float

    def theta(self):
        return np.arccos(np.clip(-self.direction[:, 2], -1.0, 1.0))

    def intensity(self, edges):
        """Far-field I(theta) on the cells ``edges`` (radians), W/sr per W."""
        counts = np.histogram(self.theta(), bins=edges, weights=self.weight)[0]
        return counts / (2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:])))

    def landing_radius(self, flame_height):
        """(radius on the floor, weight) of the downward rays when the flame centre is ``flame_height`` above it."""
        down = self.direction[:, 2] < -1e-12
        p, d = self.position[down], self.direction[down]
        z = p[:, 2] - self.flame_z + flame_height          # height above the floor
        t = -z / d[:, 2]
        ok = t >= 0
        x = p[ok, 0] + t[ok] * d[ok, 0]
        y = p[ok, 1] + t[ok] * d[ok, 1]
        return np.hypot(x, y), self.weight[down][ok]

    def radial_profile(self, flame_height, radius):
        """Floor irradiance E(r) at the evenly spaced bin centres ``radius``, W/m^2 per W."""
        radius = np.asarray(radius, dtype=np.float64)
        step = float(radius[1] - radius[0])
        edges = np.r_[radius - step / 2, radius[-1] + step / 2]
        edges[0] = max(edges[0], 0.0)
        r, w = self.landing_radius(flame_height)
        flux = np.histogram(r, bins=edges, weights=w)[0]
        return flux / (math.pi * (edges[1:] ** 2 - edges[:-1] ** 2))


def _merged_steps(r, z, nr, nz):
    """Indices of the profile points that remain when runs of steps on one straight line with one constant
    normal (a flat disk sampled at 12 points) become a single step: the same surface and the same normals, so
    the same hits, with fewer frustums to test every ray against."""
    keep = [0]
    for i in range(1, len(r) - 1):
        a = (r[keep[-1]], z[keep[-1]])
        collinear = abs((r[i] - a[0]) * (z[i + 1] - a[1]) - (z[i] - a[1]) * (r[i + 1] - a[0])) <= 1e-24
        same_normal = nr[i] == nr[keep[-1]] == nr[i + 1] and nz[i] == nz[keep[-1]] == nz[i + 1]
        if not (collinear and same_normal):
            keep.append(i)
    keep.append(len(r) - 1)
    return np.asarray(keep)


def _surfaces(configuration):
    """Per profile step: r0, z0, r1, z1, nr0, nz0, nr1, nz1, ior_inside, ior_outside (arrays of length S)."""
    cols = [[] for _ in range(10)]
    for interface in configuration.interfaces:
        r, z = np.asarray(interface.r, float), np.asarray(interface.z, float)
        nr, nz = np.asarray(interface.normal_r, float), np.asarray(interface.normal_z, float)
        keep = _merged_steps(r, z, nr, nz)
        r, z, nr, nz = r[keep], z[keep], nr[keep], nz[keep]
        count = len(r) - 1
        for column, values in zip(cols, (r[:-1], z[:-1], r[1:], z[1:], nr[:-1], nz[:-1], nr[1:], nz[1:],
                                         np.full(count, interface.ior_inside),
                                         np.full(count, interface.ior_outside))):
            column.append(values)
    return [np.concatenate(c) if c else np.zeros(0) for c in cols]


FLAT = 1e-12          # m: a step whose z changes by less than this is a flat annulus


def _nearest_cone(px, py, pz, dx, dy, dz, r0, z0, r1, z1):
    """Nearest hit of rays (columns px .. dz, shape (m, 1)) with the frustum steps (none flat) in each row
    (r0 .. z1, shape (m, k) or (k,)): (t (m,), index of the step in its row (m,), s along it (m,)); t = inf where
    none is hit. Both roots of the quadratic are candidates, the nearer root's first (ties keep it)."""
    k = (r1 - r0) / (z1 - z0)
    c = r0 - k * z0
    radius_at_p = c + k * pz
    kdz = k * dz
    qa = dx * dx + dy * dy - kdz * kdz
    qb = 2 * (px * dx + py * dy - kdz * radius_at_p)
    qc = px * px + py * py - radius_at_p * radius_at_p
    disc = qb * qb - 4 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    q = -0.5 * (qb + np.where(qb >= 0, root, -root))
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(np.abs(qa) > 1e-300, q / qa, np.inf)
        t2 = np.where(np.abs(q) > 1e-300, qc / q, np.inf)
    zlo, zhi = np.minimum(z0, z1), np.maximum(z0, z1)
    real = disc >= 0
    times, along = [], []
    for t in (t1, t2):
        z = pz + t * dz
        ok = real & (t > T_MIN) & np.isfinite(t) & (z >= zlo) & (z <= zhi) & (c + k * z >= 0)
        times.append(np.where(ok, t, np.inf))
        along.append((z - z0) / (z1 - z0))
    return _nearest_of(np.concatenate(times, axis=1), np.concatenate(along, axis=1), times[0].shape[1])


def _nearest_annulus(px, py, pz, dx, dy, dz, r0, z0, r1):
    """Nearest hit of rays (columns, (m, 1)) with flat annuli z = z0, r between r0 and r1 ((k,) each), as
    :func:`_nearest_cone`."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(dz) > 1e-15, (z0 - pz) / dz, np.inf)
    rho = np.hypot(px + t * dx, py + t * dy)
    ok = (t > T_MIN) & np.isfinite(t) & (rho >= np.minimum(r0, r1)) & (rho <= np.maximum(r0, r1))
    span = np.where(np.abs(r1 - r0) > 1e-15, r1 - r0, 1.0)
    return _nearest_of(np.where(ok, t, np.inf), (rho - r0) / span, r0.shape[-1])


def _nearest_of(t, s, steps):
    """(t, column mod ``steps``, s) of each row's smallest t (the first column of equal ones)."""
    rows = np.arange(t.shape[0])
    column = np.argmin(t, axis=1)
    return t[rows, column], column % steps, s[rows, column]


def _boxes(surf):
    """Bounding boxes (r_low, r_high, z_low, z_high) of consecutive groups of ``GROUP`` frustum steps (the flat
    annuli are tested apart), (G,) each, and the (G, GROUP) step indices of each group (-1 pads the last)."""
    r0, z0, r1, z1 = surf[:4]
    steps = np.flatnonzero(np.abs(z1 - z0) >= FLAT)
    groups = -(-steps.size // GROUP)
    index = np.full(groups * GROUP, -1)
    index[:steps.size] = steps
    index = index.reshape(groups, GROUP)
    valid = index >= 0
    take = np.where(valid, index, 0)

    def reduce(values, function, fill):
        return function(np.where(valid, values[take], fill), axis=1)
    rlo = reduce(np.minimum(r0, r1), np.min, np.inf)
    rhi = reduce(np.maximum(r0, r1), np.max, -np.inf)
    zlo = reduce(np.minimum(z0, z1), np.min, np.inf)
    zhi = reduce(np.maximum(z0, z1), np.max, -np.inf)
    return (rlo, rhi, zlo, zhi), index


def _box_candidates(p, d, boxes):
    """(ray, group) pairs whose ray can meet the group's box (a conservative test): the ray's distance from the
    axis, r^2(t) = |p_xy|^2 + 2 t p_xy.d_xy + t^2 |d_xy|^2 (convex), over the t where it is inside the box's z
    slab must reach the box's radii."""
    rlo, rhi, zlo, zhi = (b[None, :] for b in boxes)
    margin = 1e-9
    px, py, pz = p[:, 0:1], p[:, 1:2], p[:, 2:3]
    dx, dy, dz = d[:, 0:1], d[:, 1:2], d[:, 2:3]
    steep = np.abs(dz) > 1e-15
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = np.where(steep, (zlo - margin - pz) / dz, -np.inf)
        tb = np.where(steep, (zhi + margin - pz) / dz, np.inf)
    inside = (pz >= zlo - margin) & (pz <= zhi + margin)
    enter = np.where(steep, np.minimum(ta, tb), np.where(inside, -np.inf, np.inf))
    leave = np.where(steep, np.maximum(ta, tb), np.where(inside, np.inf, -np.inf))
    enter = np.maximum(enter, 0.0)
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    c = px * px + py * py

    def r2(t):
        with np.errstate(invalid="ignore", over="ignore"):
            return np.where(np.isinf(t), np.where(a > 0, np.inf, c), c + 2 * b * t + a * t * t)
    with np.errstate(divide="ignore", invalid="ignore"):
        turn = np.where(a > 0, -b / a, 0.0)
    nearest = np.clip(turn, enter, np.maximum(leave, enter))
    low = r2(nearest)
    high = np.maximum(r2(enter), r2(leave))
    ok = (leave >= enter) & (low <= (rhi + margin) ** 2) & (high >= np.maximum(rlo - margin, 0.0) ** 2)
    return np.nonzero(ok)


def _hit_frustums(p, d, surf, grouping=None):
    """Nearest hit of each ray with the revolved profile steps: (t (n,), segment index (n,), s along it (n,)).

    The frustum steps are tested as cones and the flat annuli as planes (each with only its own arithmetic).
    With ``grouping`` (:func:`_boxes`) only the frustum steps of the groups whose bounding box the ray can
    meet are tested (the same arithmetic on fewer steps, so the same hits); a frustum hit wins a tie with an
    annulus."""
    r0, z0, r1, z1 = surf[:4]
    n = p.shape[0]
    best_t = np.full(n, np.inf)
    best_j = np.zeros(n, dtype=np.int64)
    best_s = np.zeros(n)
    if r0.size == 0:
        return best_t, best_j, best_s
    flat = np.abs(z1 - z0) < FLAT
    columns = p[:, 0:1], p[:, 1:2], p[:, 2:3], d[:, 0:1], d[:, 1:2], d[:, 2:3]
    if grouping is None:
        cones = np.flatnonzero(~flat)
        if cones.size:
            t, j, s = _nearest_cone(*columns, r0[cones], z0[cones], r1[cones], z1[cones])
            best_t, best_j, best_s = t, cones[j], s
    else:
        boxes, index = grouping
        ray, group = _box_candidates(p, d, boxes)
        if ray.size:
            steps = index[group]
            valid = steps >= 0
            take = np.where(valid, steps, index[0, 0])
            # padding: a real step's z span with a negative radius (c + k z < 0 everywhere), never hit
            t, j, s = _nearest_cone(*(column[ray] for column in columns), np.where(valid, r0[take], -1.0),
                                    z0[take], np.where(valid, r1[take], -1.0), z1[take])
            order = np.lexsort((t, ray))
            first = np.unique(ray[order], return_index=True)[1]
            pick = order[first]
            rays = ray[pick]
            best_t[rays] = t[pick]
            best_j[rays] = take[pick, j[pick]]
            best_s[rays] = s[pick]
    annuli = np.flatnonzero(flat)
    if annuli.size:
        t, j, s = _nearest_annulus(*columns, r0[annuli], z0[annuli], r1[annuli])
        better = t < best_t
        best_t = np.where(better, t, best_t)
        best_j = np.where(better, annuli[j], best_j)
        best_s = np.where(better, s, best_s)
    return best_t, best_j, np.clip(best_s, 0.0, 1.0)


def _hit_sphere(p, d, centre, radius):
    offset = p - centre
    b = np.einsum("ij,ij->i", offset, d)
    c = np.einsum("ij,ij->i", offset, offset) - radius ** 2
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.where(-b - root > T_MIN, -b - root, -b + root)
    return np.where((disc >= 0) & (t > T_MIN), t, np.inf)


def _hit_disc(p, d, centre, radius):
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(d[:, 2]) > 1e-15, (centre[2] - p[:, 2]) / d[:, 2], np.inf)
    x, y = p[:, 0] + t * d[:, 0], p[:, 1] + t * d[:, 1]
    return np.where((t > T_MIN) & np.isfinite(t) & (x * x + y * y <= radius ** 2), t, np.inf)


def _keep_freed_heap():
    """Let glibc's malloc keep ``HEAP_TOP_PAD`` bytes of freed memory at the top of the heap (once per process).

    A bounce allocates and frees tens of MB of temporaries; with glibc's default pad (128 KiB) every bounce
    handed those pages back to the kernel and faulted them in again, and a vessel prediction spent about as much
    system time as user time (measured in docs/reference.md, "Vessels nobody photographed"). Without glibc (no
    ``mallopt``) nothing changes."""
    global _heap_kept
    if _heap_kept:
        return
    _heap_kept = True
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):
        return
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt(M_TOP_PAD, HEAP_TOP_PAD)


def emit(configuration, rays, rng, quasi=None):
    """Points uniform on the flame sphere, Lambertian directions about the outward normal.

    ``quasi`` (a :class:`LowDiscrepancy` sequence): the four numbers of each ray (point z = 1 - 2 u,
    azimuth 2 pi v, then the direction's u1, u2) come from it instead of ``rng``, which spreads the rays
    evenly over the flame's phase space."""
    centre = np.asarray(configuration.flame_center, dtype=np.float64)
    if quasi is None:
        normal = rng.normal(size=(rays, 3))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        u1, u2 = rng.random(rays), rng.random(rays)
    else:
        u, v, u1, u2 = quasi.random(rays).T
        cos_n = 1 - 2 * u
        sin_n = np.sqrt(np.maximum(1 - cos_n ** 2, 0.0))
        normal = np.c_[sin_n * np.cos(2 * math.pi * v), sin_n * np.sin(2 * math.pi * v), cos_n]
    # cosine-weighted direction in the normal's frame
    sin_t, phi = np.sqrt(u1), 2 * math.pi * u2
    local = np.c_[sin_t * np.cos(phi), sin_t * np.sin(phi), np.sqrt(1 - u1)]
    helper = np.where(np.abs(normal[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    tangent = np.cross(helper, normal)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    bitangent = np.cross(normal, tangent)
    direction = local[:, :1] * tangent + local[:, 1:2] * bitangent + local[:, 2:3] * normal
    position = centre + (configuration.flame_radius + NUDGE) * normal
    return position, direction


class LowDiscrepancy:
    """The R_4 sequence x_n = frac(shift + n alpha), alpha_i = phi^-i with phi^5 = phi + 1 (Roberts' generalised
    golden ratio, a rank-1 lattice rule), under a random Cranley-Patterson shift: numpy only, any count."""

    def __init__(self, rng, dimension=4):
        phi = 1.0
        for _ in range(60):
            phi = (1 + phi) ** (1 / (dimension + 1))
        self.alpha = phi ** -np.arange(1.0, dimension + 1)
        self.shift = rng.random(dimension)
        self.count = 0

    def random(self, n):
        index = np.arange(self.count, self.count + n, dtype=np.float64)[:, None]
        self.count += n
        return np.mod(self.shift + index * self.alpha, 1.0)


def trace(configuration, rays=200000, seed=2009, quasi=False):
    """Escaped rays of the finite Lambertian flame through one configuration (deterministic for a seed);
    ``quasi``: emission from a shifted low-discrepancy sequence (:func:`emit`), the Fresnel choices from ``seed``."""
    _keep_freed_heap()
    rng = np.random.default_rng(seed)
    engine = LowDiscrepancy(np.random.default_rng([seed, 4])) if quasi else None
    surf = _surfaces(configuration)
    grouping = _boxes(surf) if surf[0].size > 2 * GROUP else None
    r0, z0, r1, z1, nr0, nz0, nr1, nz1, ior_in, ior_out = surf
    centre = np.asarray(configuration.flame_center, dtype=np.float64)
    holder = np.asarray(configuration.holder_center, dtype=np.float64)
    flux_per_ray = configuration.flame_flux / rays
    out_p, out_d = [], []
    lost = 0
    for start in range(0, rays, CHUNK):
        p, d = emit(configuration, min(CHUNK, rays - start), rng, engine)
        for _ in range(MAX_BOUNCES):
            if p.shape[0] == 0:
                break
            t, j, s = _hit_frustums(p, d, surf, grouping)
            t_absorb = np.minimum(_hit_sphere(p, d, centre, configuration.flame_radius),
                                  _hit_disc(p, d, holder, configuration.holder_radius))
            escaped = ~np.isfinite(t) & ~np.isfinite(t_absorb)
            out_p.append(p[escaped])
            out_d.append(d[escaped])
            keep = np.isfinite(t) & (t < t_absorb)
            p, d, t, j, s = p[keep], d[keep], t[keep], j[keep], s[keep]
            hit = p + t[:, None] * d
            rho = np.hypot(hit[:, 0], hit[:, 1])
            n_r = nr0[j] + s * (nr1[j] - nr0[j])
            n_z = nz0[j] + s * (nz1[j] - nz0[j])
            cos_az = np.where(rho > 1e-15, hit[:, 0] / np.maximum(rho, 1e-15), 1.0)
            sin_az = np.where(rho > 1e-15, hit[:, 1] / np.maximum(rho, 1e-15), 0.0)
            normal = np.c_[n_r * cos_az, n_r * sin_az, n_z]
            normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
            reflectance, _, reflected, refracted = fresnel_split(d, normal, ior_in[j], ior_out[j])
            reflect = rng.random(p.shape[0]) < reflectance
            d = np.where(reflect[:, None], reflected, refracted)
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            p = hit + NUDGE * d
        lost += p.shape[0]
    position, direction = np.concatenate(out_p), np.concatenate(out_d)
    return EscapedRays(position, direction, np.full(position.shape[0], flux_per_ray),
                       float(configuration.flame_center[2]), lost * flux_per_ray)


def flame_plane_offset(rays):
    """Signed distance from the axis, along each ray's horizontal direction, where its line crosses the flame's
    horizontal plane (negative: the ray is heading for the axis there). A ray at polar angle theta then reaches
    the radius x0 + F tan(theta) (plus its skew, the blur) on a floor F below the flame: the crossing cone with
    apex depth a = -x0 / tan(theta)."""
    p, d = rays.position, rays.direction
    horizontal = np.hypot(d[:, 0], d[:, 1])
    u = np.stack([d[:, 0], d[:, 1]], axis=1) / np.maximum(horizontal, 1e-300)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(d[:, 2]) > 1e-15, (rays.flame_z - p[:, 2]) / d[:, 2], 0.0)
    q = p[:, :2] + t[:, None] * d[:, :2]
    return np.einsum("ij,ij->i", q, u)


def skew_distance(rays):
    """How far each ray's line passes from the axis (0 for a meridional ray)."""
    d = rays.direction
    horizontal = np.hypot(d[:, 0], d[:, 1])
    return np.abs(rays.position[:, 0] * d[:, 1] - rays.position[:, 1] * d[:, 0]) / np.maximum(horizontal, 1e-300)


def skew_quantiles(rays, knots, count):
    """(K, count) equal-flux quantiles of :func:`skew_distance` at ``knots`` (radians, evenly spaced)."""
    theta, skew = rays.theta(), skew_distance(rays)
    levels = (np.arange(count) + 0.5) / count
    half = 0.5 * (knots[1] - knots[0])
    out = np.full((knots.size, count), np.nan)
    for k, centre in enumerate(knots):
        near = np.abs(theta - centre) <= half
        if near.sum() >= 4 * count:
            order = np.argsort(skew[near])
            cw = np.cumsum(rays.weight[near][order])
            out[k] = skew[near][order][np.minimum(np.searchsorted(cw, levels * cw[-1]), order.size - 1)]
    valid = np.isfinite(out[:, 0])
    if not valid.any():
        return np.zeros((knots.size, count))
    return np.stack([np.interp(knots, knots[valid], out[valid, q]) for q in range(count)], axis=1)


def offset_quantiles(rays, knots, count):
    """(K, count) equal-flux quantiles (mid-levels (q + 1/2)/count) of :func:`flame_plane_offset` at ``knots``
    (evenly spaced, radians) from the rays within half a step; knots with too few rays take their neighbours'.

    The offset, unlike the apex depth, stays bounded near the axis (a ray nearly parallel to it crosses the
    axis far away, but passes the flame plane within the lamp), so quantiles pooled over a knot's cell mix
    rays of neighbouring angles without flinging near-axis light outwards."""
    theta, offset = rays.theta(), flame_plane_offset(rays)
    levels = (np.arange(count) + 0.5) / count
    half = 0.5 * (knots[1] - knots[0])
    out = np.full((knots.size, count), np.nan)
    for k, centre in enumerate(knots):
        near = (np.abs(theta - centre) <= half) & np.isfinite(offset)
        if near.sum() >= 4 * count:
            order = np.argsort(offset[near])
            cw = np.cumsum(rays.weight[near][order])
            out[k] = offset[near][order][np.minimum(np.searchsorted(cw, levels * cw[-1]), order.size - 1)]
    valid = np.isfinite(out[:, 0])
    if not valid.any():
        return np.zeros((knots.size, count))
    return np.stack([np.interp(knots, knots[valid], out[valid, q]) for q in range(count)], axis=1)


def offset_depth_function(knots, offsets, skew=None):
    """a_q(theta) = -x0_q(theta) / tan(theta), x0_q interpolated linearly between ``knots``: (n, Q).

    With ``skew`` (K, B), equal-flux quantiles of the distance b at which the lines pass the axis (taken
    as independent of x0), the function returns (a, b), both (n, Q B) (every pair of quantiles), and a ray
    lands at sqrt(b^2 + ((F - a) tan(theta))^2) (``cone_model.design_matrix``)."""
    knots = np.asarray(knots, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.float64)

    def interpolate(theta, table):
        return np.stack([np.interp(theta, knots, column) for column in np.asarray(table, dtype=np.float64).T],
                        axis=-1)

    def depth(theta):
        theta = np.asarray(theta, dtype=np.float64)
        apex = -interpolate(theta, offsets) / np.maximum(np.tan(theta), 1e-6)[..., None]
        if skew is None:
            return apex
        b = interpolate(theta, skew)
        return np.repeat(apex, b.shape[-1], axis=-1), np.tile(b, (1,) * (b.ndim - 1) + (apex.shape[-1],))

    return depth


PRIOR_STEP = math.radians(0.5)          # I(theta) cells of the prior (its nodes are the cell centres)
DEPTH_STEP = math.radians(1.0)          # knots of the apex spread a_q(theta)
DEPTH_QUANTILES = 32        # 8 lost 10-16 % rel. L2 of the floor at 6 in and on the ground (round-high, 300k rays)
SKEW_QUANTILES = 3
FIT_RAYS = 300000
SEED = 2009


@dataclass
class Prior:
    """The ray-optics crossing cone of one configuration: I(theta) on ``theta`` (0..pi) and, per direction,
    Q equal-flux quantiles of the flame-plane offset x0 (:func:`flame_plane_offset`) on ``depth_theta``
    (0..90 deg), i.e. Q apexes a_q = -x0_q / tan(theta), and B quantiles of the skew distance (``skew``,
    (K, B)); ``rays`` traced, ``lost`` flux."""
    theta: np.ndarray
    intensity: np.ndarray
    depth_theta: np.ndarray
    offsets: np.ndarray
    skew: np.ndarray
    rays: int
    lost: float

    def depth(self, with_skew=True):
        """a_q(theta) (and the skew b) as a function (``offset_depth_function``)."""
        return offset_depth_function(self.depth_theta, self.offsets, self.skew if with_skew else None)

    def warped(self, shift, spread):
        """This crossing cone as the photographs moved it (``fit.photo_fit``): every flame-plane offset
        x0_q' = m + spread (x0_q - m) + shift tan(theta) (m the mean of the quantiles: the lamp's optics ``shift``
        m above the described flame plane), every skew b' = spread b; I(theta) unchanged."""
        offsets = np.asarray(self.offsets, dtype=np.float64)
        mean = offsets.mean(axis=1, keepdims=True)
        tangent = np.tan(np.asarray(self.depth_theta, dtype=np.float64))[:, None]
        return Prior(self.theta, self.intensity, self.depth_theta,
                     mean + spread * (offsets - mean) + shift * tangent, spread * np.asarray(self.skew, dtype=np.float64),
                     self.rays, self.lost)

    def mean_depth(self, intensity=None, low=math.radians(5.0), high=math.radians(80.0)):
        """Flux-weighted mean apex depth over ``low``..``high`` (near the axis a = -x0/tan(theta) is ill-posed
        and its flux small)."""
        intensity = self.intensity if intensity is None else intensity
        band = (self.theta >= low) & (self.theta <= high)
        weights = intensity[band] * np.sin(self.theta[band])
        depth = self.depth(with_skew=False)(self.theta[band]).mean(axis=1)
        return float(np.sum(weights * depth) / max(np.sum(weights), 1e-300))

    def to_dict(self):
        return {"theta": self.theta.tolist(), "intensity": self.intensity.tolist(),
                "depth_theta": self.depth_theta.tolist(), "offsets": self.offsets.tolist(),
                "skew": self.skew.tolist(), "rays": self.rays, "lost": self.lost}

    @classmethod
    def from_dict(cls, d):
        return cls(np.array(d["theta"]), np.array(d["intensity"]), np.array(d["depth_theta"]),
                   np.array(d["offsets"]), np.array(d["skew"]), int(d["rays"]), float(d["lost"]))


def prior(configuration, rays=None, seed=SEED, quantiles=DEPTH_QUANTILES, cache=None):
    """Trace ``rays`` (default ``FIT_RAYS``) flame rays through ``configuration``, reduced to a :class:`Prior`
    with ``quantiles`` offset quantiles per direction.

    ``cache``: a folder of earlier priors, keyed by a hash of everything the trace depends on (the
    configuration's geometry and media, rays, seed, quantiles); a hit is read instead of traced, a miss is
    traced and written there (atomically). The trace is deterministic, so a hit equals a new trace, and an entry
    that cannot be read back (truncated by a full disk, edited) is a miss: traced again and rewritten, with one
    line on stderr naming it."""
    rays = FIT_RAYS if rays is None else int(rays)
    path = None
    if cache:
        import hashlib
        import json
        import os

        key = json.dumps({"configuration": configuration.to_dict(), "rays": rays, "seed": int(seed),
                          "quantiles": int(quantiles), "prior_step": PRIOR_STEP, "depth_step": DEPTH_STEP,
                          "skew": SKEW_QUANTILES, "bounces": MAX_BOUNCES}, sort_keys=True, default=float)
        path = os.path.join(cache, hashlib.sha256(key.encode()).hexdigest()[:32] + ".json")
        if os.path.isfile(path):
            try:
                with open(path, encoding="utf-8") as handle:
                    return Prior.from_dict(json.load(handle))
            except (OSError, ValueError, KeyError, TypeError, RecursionError) as error:
                import sys

                print(f"warning: the prior cache entry {path} is unreadable ({type(error).__name__}: "
                      f"{' '.join(str(error).split())[:120]}); tracing it again", file=sys.stderr)
    result = prior_from_rays(trace(configuration, rays, seed), rays, quantiles)
    if path is not None:
        from ..core.atomic import OutputBusy, write_text

        try:
            write_text(path, json.dumps(result.to_dict()))
        except OutputBusy:
            pass        # another run is writing this very entry: the trace is deterministic, its file equals ours
    return result


def prior_from_rays(escaped, rays, quantiles=DEPTH_QUANTILES):
    """The :class:`Prior` of traced rays (``rays`` = how many were emitted)."""
    theta = np.arange(0.0, math.pi + PRIOR_STEP / 2, PRIOR_STEP)
    edges = np.r_[0.0, 0.5 * (theta[:-1] + theta[1:]), math.pi]
    knots = np.arange(0.0, math.pi / 2 + DEPTH_STEP / 2, DEPTH_STEP)
    return Prior(theta, escaped.intensity(edges), knots, offset_quantiles(escaped, knots, quantiles),
                 skew_quantiles(escaped, knots, SKEW_QUANTILES), rays, escaped.lost)
