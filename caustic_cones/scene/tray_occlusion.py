"""How much of a polycandelon cup's cone its bronze tray blocks (bpy-free).

A polycandelon is a flat opaque tray of radius R_t at height z_t with round holes
of radius r_h; each glass cup hangs in a hole, its cone apex at height z_a on the
hole's axis. A ray from the apex at polar angle theta (from straight down) and
azimuth phi meets the tray plane if it travels towards it (down when z_a > z_t,
up when z_a < z_t), at the horizontal offset

    rho = |z_a - z_t| * |tan theta|   from the cup's axis,

i.e. at p = c + rho (cos phi, sin phi), c the hole centre. It is blocked when p
lies on the bronze: |p| <= R_t and p is outside every hole. The light of the cone
is radially symmetric, so the occlusion enters the profile azimuthally averaged:

    I_tray(theta) = I(theta) * (1 - f(theta)),   f = fraction of phi in [0, 2 pi) blocked,

evaluated with ``azimuths`` equally spaced phi per theta. The averaging keeps the
flux exact (the blocked power of every theta ring is right) but spreads it over
the ring: the tray's shadow pattern between cups is smoothed out (an
approximation; the tray itself casts no shadow in the scene so the light is not
blocked twice).
"""
import math

import numpy as np

from ..core.profile import CausticConeProfile


def blocked_fraction(theta, cup_xy, apex_z, tray_z, tray_radius, hole_centres, hole_radius, azimuths=256):
    """f(theta): fraction of azimuths whose ray from the cup's apex hits the tray's bronze."""
    theta = np.asarray(theta, dtype=np.float64)
    holes = np.asarray(hole_centres, dtype=np.float64).reshape(-1, 2)
    dz = apex_z - tray_z
    phi = 2.0 * math.pi * (np.arange(azimuths) + 0.5) / azimuths
    directions = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    fraction = np.zeros_like(theta)
    towards = (np.cos(theta) > 1e-9) if dz > 0 else (np.cos(theta) < -1e-9)
    rho = np.abs(dz) * np.abs(np.tan(np.where(towards, theta, 0.0)))
    for i in np.nonzero(towards)[0]:
        points = np.asarray(cup_xy)[None, :] + rho[i] * directions
        on_tray = np.hypot(points[:, 0], points[:, 1]) <= tray_radius
        in_hole = (np.hypot(points[:, None, 0] - holes[None, :, 0], points[:, None, 1] - holes[None, :, 1])
                   < hole_radius).any(axis=1)
        fraction[i] = np.mean(on_tray & ~in_hole)
    return fraction


def occluded_profile(profile, fraction_of_theta, note):
    """The profile times (1 - f), resampled on a 0.125 degree grid (fine enough for the tray's edges)."""
    theta = np.linspace(0.0, math.pi, 1441)
    fraction = np.clip(fraction_of_theta(theta), 0.0, 1.0)
    provenance = dict(profile.provenance)
    provenance["tray_occlusion"] = note
    return CausticConeProfile(theta=theta, intensity=profile.evaluate(theta) * (1.0 - fraction),
                              apex_offset=profile.apex_offset, source_radius=profile.source_radius,
                              fixture=profile.fixture, fill=profile.fill, height=profile.height,
                              provenance=provenance)


def ring_layout(ring_radii, cup_spacing):
    """Cup centres on concentric rings: floor(2 pi R / spacing) cups per ring, rings rotated by half a step."""
    cups = []
    for index, radius in enumerate(ring_radii):
        count = max(1, int(2.0 * math.pi * radius / cup_spacing)) if radius > 0 else 1
        offset = 0.5 * (index % 2) * 2.0 * math.pi / count
        cups.append([(radius * math.cos(offset + 2.0 * math.pi * k / count),
                      radius * math.sin(offset + 2.0 * math.pi * k / count)) for k in range(count)])
    return cups
