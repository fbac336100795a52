"""Meshes of a lamp a camera sees, from the apparatus description (bpy-free, numpy).

Units: metres. Fixture-local coordinates: z up, the vessel's axis is the z axis, its
lowest outer point at z = 0 (build the ``Configuration`` at height 0).

The vessel is the ``Configuration``'s optical interfaces (``core.apparatus``) revolved
(``core.apparatus.revolve``), so what the camera sees is the glass, water and oil the
cone was fitted to. Each interface separates two media; a renderer that knows one
surface at a time (Cycles' Glass BSDF) refracts correctly at a nested interface when
the surface's IOR is the *relative* index

    ior = n_inside / n_outside

with its normal pointing to the outside medium (the revolve winding guarantees that):
glass|air 1.52, water inside glass 1.333/1.52 = 0.877, oil on water 1.47/1.333, ...

Inside the vessel: the wick holder (a float disk, ``wick_holder.radius``, 2 mm thick at
``holder_center``), the wick (a 1 mm cylinder from the holder to the flame) and the flame,
a teardrop of revolution whose widest radius is the apparatus flame radius with its
widest ring at the flame centre; its base, ``FLAME_BASE`` radii below the centre, is the point
a flickering flame grows and leans from (``flame_part(..., from_base=True)``). A flame of flux
Phi on an emitting surface of area A has radiance

    L = Phi / (pi * A)          [W m^-2 sr^-1]    (Lambertian; the apparatus sphere is A = 4 pi r^2)

Suspension (period practice: Córdoba's glass jar lamps hung from three chains joined at
a ring, a necked jar lamp's chains from three glass handles on its shoulder (``handle_parts``), polycandelon trays from chains joined above the tray): chains are rows of
interlocking oval links, alternate links turned 90 degrees about the chain's axis;
``detail="far"`` replaces each chain by a thin rod and uses fewer segments
(level of detail). Every function returns ``Part`` tuples (name, material key,
vertices (V,3) float, faces (F,k) int) in the frame given.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .apparatus import revolve
from .planes import perpendicular_frame

HOLDER_THICKNESS = 0.002       # m
WICK_RADIUS = 0.001            # m
FLAME_TIP = 3.0                # flame height above its centre, in flame radii (a candle-like teardrop)
FLAME_BASE = 1.0               # flame depth below its centre, in flame radii
CHAIN_LINK = 0.035             # m, outer length of one chain link
CHAIN_WIRE = 0.0025            # m, wire radius of a link
ROD_RADIUS = 0.003             # m, the far-detail stand-in for a chain
RING_RADIUS = 0.03             # m, the ring the three jar-lamp chains meet at
JAR_CHAIN_RISE = 0.35          # m, from the jar's rim up to the ring
HANDLE_RADIUS = 0.012          # m, outer radius of a glass handle loop (estimate, period jar lamps)
HANDLE_WIRE = 0.003            # m, radius of the glass rod a handle is drawn from (estimate)
NECK_NARROWING = 0.8           # a waist narrower than this fraction of the widest body is a neck
SHOULDER = 0.9                 # the handles sit where the body above its widest point has narrowed to this
LINK_ASPECT = 3.5              # a link's outer length over its half-width
DETAILS = ("near", "far")
SEGMENTS = {"near": 24, "far": 8}


class Part(NamedTuple):
    name: str
    material: str
    vertices: np.ndarray
    faces: np.ndarray


def _check_detail(detail):
    if detail not in DETAILS:
        raise ValueError(f"detail must be one of {', '.join(DETAILS)}, got {detail!r}")


def interface_material(interface):
    """Material key of an interface: 'inside|outside' media."""
    return f"{interface.inside}|{interface.outside}"


def relative_ior(interface):
    """The IOR a one-surface glass shader needs at this interface: n_inside / n_outside."""
    return interface.ior_inside / interface.ior_outside


def _revolved(name, material, r, z, segments):
    r, z = np.asarray(r, float), np.asarray(z, float)
    dr, dz = np.gradient(r), np.gradient(z)
    length = np.hypot(dr, dz)
    v, f, _ = revolve(r, z, dz / length, -dr / length, segments)
    return Part(name, material, v, f)


def vessel_parts(config, detail="near"):
    """The glass, water and oil surfaces of ``config`` (one Part per interface)."""
    _check_detail(detail)
    segments = SEGMENTS[detail]
    parts = []
    for interface in config.interfaces:
        v, f, _ = revolve(interface.r, interface.z, interface.normal_r, interface.normal_z, segments)
        parts.append(Part(interface.name, interface_material(interface), v, f))
    return parts


def holder_part(config, detail="near"):
    """The wick holder: a closed disk of the apparatus radius, centred at ``holder_center``."""
    _check_detail(detail)
    r, (_, _, z) = config.holder_radius, config.holder_center
    lo, hi = z - HOLDER_THICKNESS / 2, z + HOLDER_THICKNESS / 2
    # profile from the axis at the bottom, out, up and back to the axis at the top (outward normals)
    return _revolved("wick holder", "holder", [0.0, r, r, 0.0], [lo, lo, hi, hi], SEGMENTS[detail])


def wick_part(config, detail="near"):
    """The wick: a cylinder from the top of the holder to the flame's base."""
    _check_detail(detail)
    z0 = config.holder_center[2] + HOLDER_THICKNESS / 2
    z1 = config.flame_center[2] - 0.5 * FLAME_BASE * config.flame_radius
    return _revolved("wick", "wick", [0.0, WICK_RADIUS, WICK_RADIUS, 0.0], [z0, z0, z1, z1], 6)


def flame_profile(radius, center_z, points=12):
    """(r, z) of the teardrop meridian, from its base on the axis to its tip on the axis."""
    t = np.linspace(0.0, 1.0, points)
    below = t <= 0.25            # a quarter of the meridian rounds the base, the rest tapers to the tip
    r = np.where(below, radius * np.sin(np.pi * 2 * np.minimum(t, 0.25)),
                 radius * np.cos(np.pi / 2 * (t - 0.25) / 0.75) ** 1.5)
    z = np.where(below, center_z - FLAME_BASE * radius * np.cos(np.pi * 2 * np.minimum(t, 0.25)),
                 center_z + FLAME_TIP * radius * (t - 0.25) / 0.75)
    r[0] = r[-1] = 0.0
    return r, z


def flame_base_z(config):
    """z (m, fixture-local) of the flame's lowest point on the axis: the point it grows and leans from."""
    return config.flame_center[2] - FLAME_BASE * config.flame_radius


def flame_part(config, detail="near", from_base=False):
    """The teardrop flame; ``from_base``: in the flame's own frame, its base (``flame_base_z``) at the origin
    (the frame a flickering flame is scaled and tilted in)."""
    _check_detail(detail)
    centre_z = config.flame_center[2] - (flame_base_z(config) if from_base else 0.0)
    r, z = flame_profile(config.flame_radius, centre_z, 12 if detail == "near" else 6)
    return _revolved("flame", "flame", r, z, 12 if detail == "near" else 6)


def surface_area(vertices, faces):
    """Total area (m^2) of a triangle or quad mesh."""
    v = np.asarray(vertices, float)
    f = np.asarray(faces)
    area = 0.0
    for k in range(1, f.shape[1] - 1):
        a, b, c = v[f[:, 0]], v[f[:, k]], v[f[:, k + 1]]
        area += 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    return float(area)


def flame_radiance(flux, part):
    """Radiance (W m^-2 sr^-1) of a Lambertian flame ``part`` emitting ``flux`` W: Phi / (pi A)."""
    return flux / (math.pi * surface_area(part.vertices, part.faces))


def _link(centre, axis, side, half_length, half_width, wire, path_points=8, tube_points=4):
    """One oval link (a tube along a stadium-like ellipse) in the plane of ``axis`` and ``side``."""
    a = 2 * np.pi * np.arange(path_points) / path_points
    b = 2 * np.pi * np.arange(tube_points) / tube_points
    normal = np.cross(axis, side)
    verts = []
    for ai in a:
        p = centre + axis * (half_length - wire) * np.cos(ai) + side * (half_width - wire) * np.sin(ai)
        radial = axis * np.cos(ai) * half_width + side * np.sin(ai) * half_length
        radial /= np.linalg.norm(radial)
        for bi in b:
            verts.append(p + wire * (radial * np.cos(bi) + normal * np.sin(bi)))
    verts = np.array(verts)
    i, j = np.meshgrid(np.arange(path_points), np.arange(tube_points), indexing="ij")
    i1, j1 = (i + 1) % path_points, (j + 1) % tube_points
    faces = np.stack([i * tube_points + j, i1 * tube_points + j, i1 * tube_points + j1, i * tube_points + j1],
                     axis=-1).reshape(-1, 4)
    return verts, faces


def _rod(start, end, radius, sides=6):
    axis = end - start
    length = np.linalg.norm(axis)
    axis = axis / length
    u, w = perpendicular_frame(axis)
    a = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(a)[:, None] * u + np.sin(a)[:, None] * w
    verts = np.concatenate([start + radius * ring, end + radius * ring])
    faces = np.array([(i, (i + 1) % sides, sides + (i + 1) % sides, sides + i) for i in range(sides)])
    return verts, faces


def _merge(pieces):
    verts, faces, base = [], [], 0
    for v, f in pieces:
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def chain_part(start, end, detail="near", name="chain", link_length=CHAIN_LINK, wire=CHAIN_WIRE):
    """A chain from ``start`` to ``end`` (3-vectors, m): interlocking links, or a rod when far."""
    _check_detail(detail)
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    if not length > 0:
        raise ValueError("a chain needs two different end points")
    if detail == "far":
        v, f = _rod(start, end, ROD_RADIUS)
        return Part(name, "chain", v, f)
    axis = (end - start) / length
    u, w = perpendicular_frame(axis)
    pitch = link_length - 2.0 * wire * 1.5           # each link reaches into the next by a wire's width
    count = max(1, int(math.ceil((length - link_length) / pitch)) + 1)
    step = (length - link_length) / max(count - 1, 1)
    pieces = [_link(start + axis * (link_length / 2 + k * step), axis, u if k % 2 == 0 else w,
                    link_length / 2, link_length / LINK_ASPECT, wire) for k in range(count)]
    v, f = _merge(pieces)
    return Part(name, "chain", v, f)


def far_detail_deviation(max_radius):
    """The most (m) a model's far mesh departs from its near one, for vessels up to ``max_radius`` (m).

    A body of revolution of radius r with n sides reaches in by r (1 - cos(pi / n)) between its
    vertices, so going from 24 to 8 sides moves its silhouette by up to r (cos(pi/24) - cos(pi/8));
    a chain's far rod (``ROD_RADIUS``) stands for links of half-width ``CHAIN_LINK / LINK_ASPECT``."""
    polygon = max_radius * (math.cos(math.pi / SEGMENTS["near"]) - math.cos(math.pi / SEGMENTS["far"]))
    return max(polygon, CHAIN_LINK / LINK_ASPECT - ROD_RADIUS)


def ring_part(centre, radius, wire=CHAIN_WIRE, detail="near", name="ring"):
    """A horizontal ring (torus) of ``radius`` around ``centre``."""
    _check_detail(detail)
    centre = np.asarray(centre, float)
    v, f = _link(centre, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), radius, radius, wire,
                 path_points=16 if detail == "near" else 8, tube_points=4)
    return Part(name, "chain", v, f)


def shoulder(fixture):
    """(r, z) fixture-local where the handles of a necked vessel sit, or None for a vessel without a neck.

    A neck: above the outer profile's widest point the profile narrows below ``NECK_NARROWING`` of that
    width and opens again before the rim (a round body with a funnel neck). The shoulder is the first
    point above the widest one where the body has narrowed to ``SHOULDER`` of its width."""
    r, z = fixture.outer.polyline()
    widest = int(np.argmax(r))
    waist = widest + int(np.argmin(r[widest:]))
    if not (waist < len(r) - 1 and r[waist] < NECK_NARROWING * r[widest] and r[-1] > r[waist]):
        return None
    target = SHOULDER * r[widest]
    k = widest + int(np.argmax(r[widest:waist + 1] <= target))
    w = (r[k - 1] - target) / max(r[k - 1] - r[k], 1e-300)
    return float(target), float(z[k - 1] + w * (z[k] - z[k - 1]))


def handle_parts(config, detail="near"):
    """Three glass loops on the shoulder of a necked vessel, 120 degrees apart, in its radial planes (``shoulder``;
    none for a vessel without a neck), fixture-local; material key "handle"."""
    _check_detail(detail)
    place = shoulder(config.fixture)
    if place is None:
        return []
    r, z = place
    pieces = []
    for k in range(3):
        a = 2 * math.pi * k / 3
        radial = np.array([math.cos(a), math.sin(a), 0.0])
        centre = radial * (r + HANDLE_RADIUS - HANDLE_WIRE) + np.array([0.0, 0.0, z + config.height])
        pieces.append(_link(centre, np.array([0.0, 0.0, 1.0]), radial, HANDLE_RADIUS, HANDLE_RADIUS, HANDLE_WIRE,
                            path_points=16 if detail == "near" else 8, tube_points=6 if detail == "near" else 4))
    v, f = _merge(pieces)
    return [Part("handles", "handle", v, f)]


def chain_anchors(config):
    """The three points (fixture-local) the jar's chains hang from: the tops of its handles (``handle_parts``),
    or, for a vessel without a neck, its rim."""
    place = shoulder(config.fixture)
    if place is None:
        r, z = config.fixture.outer_radius(config.fixture.rim_z), config.fixture.rim_z
    else:
        r, z = place[0] + HANDLE_RADIUS - HANDLE_WIRE, place[1] + HANDLE_RADIUS - HANDLE_WIRE
    return [(r * math.cos(2 * math.pi * k / 3), r * math.sin(2 * math.pi * k / 3), z + config.height)
            for k in range(3)]


def jar_suspension(config, drop, detail="near"):
    """Three chains from the jar's handles (``chain_anchors``: the rim of a vessel without a neck, 120 degrees
    apart) to a ring ``JAR_CHAIN_RISE`` above the rim, the handles themselves, and one chain from the ring up
    ``drop`` m (to the ceiling), fixture-local."""
    _check_detail(detail)
    rim_z = config.fixture.rim_z + config.height
    ring_z = rim_z + JAR_CHAIN_RISE
    parts = [ring_part((0.0, 0.0, ring_z), RING_RADIUS, detail=detail)] + handle_parts(config, detail)
    for k, anchor in enumerate(chain_anchors(config)):
        a = 2 * math.pi * k / 3
        top = (RING_RADIUS * math.cos(a), RING_RADIUS * math.sin(a), ring_z)
        parts.append(chain_part(anchor, top, detail, name=f"chain {k + 1}"))
    if drop > JAR_CHAIN_RISE:
        parts.append(chain_part((0.0, 0.0, ring_z + RING_RADIUS), (0.0, 0.0, rim_z + drop), detail,
                                name="hanging chain"))
    return parts


def tray_suspension(tray_radius, drop, chains=4, rise=0.8, detail="near"):
    """``chains`` chains from the tray's rim (z = 0) to a ring ``rise`` above its centre, then one up to ``drop``."""
    _check_detail(detail)
    parts = [ring_part((0.0, 0.0, rise), RING_RADIUS, detail=detail)]
    for k in range(chains):
        a = 2 * math.pi * k / chains
        anchor = (0.95 * tray_radius * math.cos(a), 0.95 * tray_radius * math.sin(a), 0.0)
        top = (RING_RADIUS * math.cos(a), RING_RADIUS * math.sin(a), rise)
        parts.append(chain_part(anchor, top, detail, name=f"chain {k + 1}"))
    if drop > rise + RING_RADIUS:
        parts.append(chain_part((0.0, 0.0, rise + RING_RADIUS), (0.0, 0.0, drop), detail, name="hanging chain"))
    return parts


def lamp_parts(config, detail="near"):
    """Everything of the vessel and in it but the flame: glass/water/oil surfaces, holder, wick (the flame is
    its own part, ``flame_part``, so that it can change height and lean while the vessel stays)."""
    return vessel_parts(config, detail) + [holder_part(config, detail), wick_part(config, detail)]
