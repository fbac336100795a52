"""The Caustic Cone of a vessel nobody photographed, from its description alone (bpy-free, numpy).

No capture, no fit: the 3-D ray optics of the apparatus description (:mod:`.raytrace`: a
finite Lambertian flame traced through the vessel's glass, water and oil, Fresnel-weighted)
gives the rays that leave the lamp. The lamp hangs with its lowest outer point at ``height``,
so the flame centre is h_f above the floor; each ray line is cut with the floor and

    E(r) = (flux landing in the annulus r0..r1) / (pi (r1^2 - r0^2))        W/m^2 per W

on annuli seen from the flame at equal angle steps (r = h_f tan(theta), ``STEP``). The profile
is the single-apex Caustic Cone at the flame centre that reproduces E on the level floor (the
paper's cone: one profile per vessel, fill and height),

    I(theta) = E(h_f tan theta) h_f^2 / cos^3(theta),      theta <= THETA_FLOOR,

and past THETA_FLOOR (far floor, walls, ceiling) the far-field intensity of the same rays,
(flux into the cell) / (its solid angle). Its floor map is then E = I cos^3/h_f^2 at each pixel
(:func:`caustic_cones.core.planes.profile_floor_map`, any tilt) — the same light a Blender Caustic Cone
made from this profile gives.

Noise: Monte Carlo, of order 1/sqrt(rays per cell), reduced by emitting from a shifted low-discrepancy
sequence (``raytrace.LowDiscrepancy``); ``RAYS`` (over ``WORKERS`` processes) is chosen so that a prediction takes <= 5 s on the
project machine's 2 cores. ``make vessels`` measures the time and the map noise (relative L2
between two seeds / sqrt 2) and writes them to reports/validation/vessels.md.

Uncertainty (``DESCRIPTION_UNCERTAINTY``): how far a description alone is from a real lamp, as
the departed-lamp study measured it (reports/validation/README.md, section 8: eleven lamps that
depart from their description, six in its own numbers at once and five redrawn in ways no setting of
them draws, each predicted from the nominal description and scored against its own light-traced floor): the
median relative L2 in the far field (1 m and 2.5 m), where hanging lamps are. Beside it, the
median change when the description is off only by a museum drawing's tolerances
(``caustic_cones.evaluate.validate.vessels``, reports/validation/vessels.md): a lamp built to its drawing.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.errors import InputError
from ..core.profile import CausticConeProfile

STEP = math.radians(1.0)                  # angle cells of the near-floor profile, from the flame
THETA_FLOOR = math.radians(80.0)          # the floor-fitted part of the profile ends here
FAR_STEP = math.radians(1.0)              # cells of the far-field part
RAYS = 120000
QUASI = True
WORKERS = 2                               # processes sharing the rays (the machine's 2 cores)
SEED = 2009
# Filled in from reports/validation/results.json (departed_summary, ``make validate``) and
# reports/validation/vessels.json (``make vessels``); tests/lamp_profiles/test_description.py checks them.
DESCRIPTION_UNCERTAINTY = {
    "relative_l2": 0.333,
    "captured_heights_relative_l2": 0.293,
    "drawing_tolerance_relative_l2": 0.0664,
    "meaning": "median relative L2 between the cone of a description alone and the light-traced floor of a "
               "lamp that departs from it (11 departed lamps, 5 of them outside the description's family, "
               "1 m and 2.5 m; 0.293 at the capture heights; reports/validation/README.md section 8); a lamp "
               "built within a drawing's tolerances: 0.066 (reports/validation/vessels.md)",
}


def _trace_part(job):
    from . import raytrace

    configuration, rays, seed = job
    return raytrace.trace(configuration, rays, seed, quasi=QUASI)


def trace_rays(configuration, rays, seed=SEED, workers=WORKERS):
    """:func:`raytrace.trace` of ``rays`` rays split over ``workers`` processes (seeds [seed, k]; the same rays
    for the same seed and workers); ``workers`` 1 traces in this process (inside Blender)."""
    from .raytrace import EscapedRays

    workers = max(1, int(workers))
    jobs = [(configuration, rays // workers + (k < rays % workers), [seed, k]) for k in range(workers)]
    if workers == 1:
        parts = [_trace_part(jobs[0])]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
            parts = list(pool.map(_trace_part, jobs))
    # each part carried flux/part_rays per ray; together every ray carries flux/rays
    lost = sum(part.lost * job[1] for part, job in zip(parts, jobs)) / rays
    return EscapedRays(np.concatenate([p.position for p in parts]), np.concatenate([p.direction for p in parts]),
                       np.full(sum(p.weight.size for p in parts), configuration.flame_flux / rays),
                       parts[0].flame_z, lost)


def described_profile(apparatus, fixture, fill, height, rays=None, seed=SEED, workers=None):
    """(CausticConeProfile with its apex at the flame centre, configuration) from the description alone
    (``rays`` default ``RAYS``, ``workers`` default ``WORKERS``)."""
    rays = RAYS if rays is None else int(rays)
    workers = WORKERS if workers is None else int(workers)
    configuration = apparatus.configuration(fixture, fill, height)
    flame_height = float(configuration.flame_center[2])
    if not flame_height > 0:
        raise InputError(f"the flame must be above the floor, got {flame_height} m")
    escaped = trace_rays(apparatus.configuration(fixture, fill, 0.0), int(rays), seed, workers)
    near_edges = np.arange(0.0, THETA_FLOOR + STEP / 2, STEP)
    radius_edges = flame_height * np.tan(near_edges)
    radius, weight = escaped.landing_radius(flame_height)
    flux = np.histogram(radius, bins=radius_edges, weights=weight)[0]
    irradiance = flux / (math.pi * np.diff(radius_edges ** 2))
    near_theta = 0.5 * (near_edges[:-1] + near_edges[1:])
    near = irradiance * flame_height ** 2 / np.cos(near_theta) ** 3
    far_edges = np.r_[THETA_FLOOR, np.arange(THETA_FLOOR + FAR_STEP, math.pi - FAR_STEP / 2, FAR_STEP), math.pi]
    far = escaped.intensity(far_edges)
    far_theta = 0.5 * (far_edges[:-1] + far_edges[1:])
    theta = np.r_[0.0, near_theta, far_theta, math.pi]
    intensity = np.r_[near[0], near, far, far[-1]]
    provenance = {
        "kind": "description", "source": "description", "validated_by_photographs": False,
        "apparatus": apparatus.label, "flame_height_m": flame_height,
        "ray_optics": {"rays": int(rays), "seed": int(seed), "lost_flux": float(escaped.lost),
                       "method": "caustic_cones.lamp_profiles.description: E(r) of the traced rays on the floor, "
                                 "I = E h^2 / cos^3 up to 80 deg, far-field cells beyond"},
        "uncertainty": dict(DESCRIPTION_UNCERTAINTY),
    }
    profile = CausticConeProfile(theta=theta, intensity=np.maximum(intensity, 0.0), apex_offset=0.0,
                                 source_radius=0.0, fixture=fixture, fill=float(configuration.fill),
                                 height=float(configuration.height), provenance=provenance)
    return profile, configuration


def apparatus_floor_map(apparatus, fixture, fill, height, tilt=0.0, extent=1.2, res=256, rays=None, seed=SEED,
              supersample=2, workers=None):
    """(irradiance (res, res), profile) of a described vessel; tilt in radians."""
    from ..core import planes

    profile, configuration = described_profile(apparatus, fixture, fill, height, rays, seed, workers)
    image = planes.profile_floor_map(profile, configuration.flame_center[2], extent, res, tilt, supersample=supersample)
    return image, profile
