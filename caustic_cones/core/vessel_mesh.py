"""The visible lamp model of a configuration: its glass, water and oil as closed meshes of revolution (bpy-free).

Every optical interface of a :class:`~caustic_cones.core.apparatus.Configuration` separates
two media and its normal points to its ``outside`` one. The body of a medium M is bounded by
the interfaces that have M on one side:

    body(M) = {interfaces with inside == M}  +  {interfaces with outside == M, flipped}

so every face of a body is wound counter-clockwise seen from outside the body and its
normals point out of it (glass: outer wall and rim as they are, the inner wall flipped;
water: its wall, bottom and surface; oil: its wall and surface, and the water surface
flipped under it, or the inner bottom when the vessel holds no water). World coordinates
(the configuration's height), metres. Pieces meet along shared rings of vertices that are
not merged (each piece keeps its own normals across a corner).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .apparatus import revolve

BODIES = ("glass", "water", "oil")


@dataclass
class BodyMesh:
    """One medium's closed surface: vertices (V, 3), triangles (F, 3) int32, vertex normals (V, 3), its index."""
    medium: str
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    ior: float


def body_meshes(configuration, azimuth_segments=64):
    """{medium: BodyMesh} of the glass, water and oil of ``configuration`` (water absent at fill 0)."""
    out = {}
    for medium in BODIES:
        vertices, faces, normals, ior = [], [], [], None
        count = 0
        for interface in configuration.interfaces:
            if medium not in (interface.inside, interface.outside):
                continue
            v, f, n = revolve(interface.r, interface.z, interface.normal_r, interface.normal_z, azimuth_segments)
            if interface.outside == medium:
                f, n = f[:, ::-1], -n
                ior = interface.ior_outside
            else:
                ior = interface.ior_inside
            vertices.append(v)
            faces.append(f + count)
            normals.append(n)
            count += len(v)
        if vertices:
            out[medium] = BodyMesh(medium, np.concatenate(vertices), np.concatenate(faces).astype(np.int32),
                                   np.concatenate(normals), float(ior))
    return out
