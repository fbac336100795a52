"""What the jar lamp's central wick tube, left out of the optics, does to its Caustic Cone (bpy-free, numpy).

The any-vessel optics has one outer and one inner glass surface of revolution per vessel. The period jar
lamp (``data/period_lamps.toml``, ``jar_lamp``) also holds a hollow glass tube on its axis, standing on the
inner bottom and holding the wick. Here the tube is added to the traced configuration as one more glass
annulus (estimates: outer radius ``TUBE_OUTER`` m, wall ``TUBE_WALL`` m, from the inner bottom up to
``TUBE_BELOW_OIL`` m under the oil surface; its bore filled with the liquid around it):

    outer wall  r = R_o:  glass inside, water/oil outside (normal +r)
    inner wall  r = R_i:  glass inside, the bore's water/oil outside (normal -r)
    top annulus z = z_1:  glass inside, oil outside (normal +z)

(its foot, fused to the vessel's bottom, is no interface; the vessel's own inner bottom under the foot's
thin ring stays, an area of pi (R_o^2 - R_i^2)). The floor irradiance E(r) at the hanging height with and
without the tube, from the same rays (seed), is compared as

    change = || E_tube - E_none ||_2 / || E_none ||_2      over annuli of equal angle up to 80 degrees,

beside the Monte Carlo noise of the same quantity between two seeds without the tube (/ sqrt 2 per map).
``python -m caustic_cones.evaluate.period_tube`` writes reports/period/tube.md and tube.json.
"""
from __future__ import annotations

import json
import math
import os
import sys

import numpy as np

from ..core.apparatus import Interface, load_apparatus
from ..data import PERIOD_LAMPS
from ..lamp_profiles import description

TUBE_OUTER = 0.005       # m, estimate: a tube that takes a wick of a few mm
TUBE_WALL = 0.001        # m, estimate
TUBE_BELOW_OIL = 0.001   # m: the tube's top under the oil surface (the wick rises from it to the flame)
FIXTURE = "jar_lamp"


def _annulus_interfaces(configuration):
    """The tube's interfaces in the frame of ``configuration`` (its glass index, its liquid levels)."""
    glass = configuration.interfaces[0].ior_inside
    by_medium = {i.inside: i.ior_inside for i in configuration.interfaces if i.inside in ("water", "oil")}
    bottom = configuration.height + configuration.fixture.inner_bottom_z
    top = configuration.oil_z - TUBE_BELOW_OIL
    inner = TUBE_OUTER - TUBE_WALL
    # the vessel's inner bottom under the foot sits a little higher off the axis (a round bottom)
    foot = max(bottom, _inner_z_at(configuration, TUBE_OUTER))
    levels = [foot] + ([configuration.water_z] if configuration.has_water and foot < configuration.water_z < top else []) + [top]
    pieces = []
    for lo, hi in zip(levels[:-1], levels[1:]):
        medium = "water" if configuration.has_water and hi <= configuration.water_z + 1e-12 else "oil"
        for radius, sign, name in ((TUBE_OUTER, 1.0, "tube_outer"), (inner, -1.0, "tube_inner")):
            pieces.append(Interface(f"{name}_{medium}", np.array([radius, radius]), np.array([lo, hi]),
                                    np.array([sign, sign]), np.array([0.0, 0.0]), "glass", medium, glass,
                                    by_medium[medium]))
    pieces.append(Interface("tube_top", np.array([inner, TUBE_OUTER]), np.array([top, top]), np.array([0.0, 0.0]),
                            np.array([1.0, 1.0]), "glass", "oil", glass, by_medium["oil"]))
    return pieces


def _inner_z_at(configuration, radius):
    """The inner bottom's height (world) at ``radius``: the lowest z of the inner profile reaching it."""
    r, z = configuration.fixture.inner.polyline()
    index = int(np.searchsorted(r, radius))
    index = min(max(index, 1), len(r) - 1)
    w = (radius - r[index - 1]) / max(r[index] - r[index - 1], 1e-300)
    return configuration.height + float(z[index - 1] + w * (z[index] - z[index - 1]))


def with_tube(configuration):
    """A copy of ``configuration`` with the wick tube's interfaces added."""
    import dataclasses

    return dataclasses.replace(configuration, interfaces=list(configuration.interfaces) + _annulus_interfaces(configuration))


def floor_irradiance(escaped, flame_height):
    """E(r) (W/m^2 per W) on annuli of 1 degree seen from the flame, up to 80 degrees."""
    edges = flame_height * np.tan(np.arange(0.0, description.THETA_FLOOR + description.STEP / 2, description.STEP))
    radius, weight = escaped.landing_radius(flame_height)
    return np.histogram(radius, bins=edges, weights=weight)[0] / (math.pi * np.diff(edges ** 2))


def _relative_l2(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def measure(fill=0.5, height=3.0, rays=400000, workers=2, path=None):
    """{change, noise, peak ratio, ...}: the tube's effect on the jar lamp's floor at ``fill`` and ``height``."""
    apparatus = load_apparatus(path or PERIOD_LAMPS)
    at_zero = apparatus.configuration(FIXTURE, fill, 0.0)
    flame_height = float(apparatus.configuration(FIXTURE, fill, height).flame_center[2])
    plain = floor_irradiance(description.trace_rays(at_zero, rays, description.SEED, workers), flame_height)
    other = floor_irradiance(description.trace_rays(at_zero, rays, description.SEED + 1, workers), flame_height)
    tube = floor_irradiance(description.trace_rays(with_tube(at_zero), rays, description.SEED, workers),
                            flame_height)
    theta = np.arange(len(plain)) * description.STEP + description.STEP / 2
    disc = flame_height ** 2 * np.diff(np.tan(np.arange(0.0, description.THETA_FLOOR + description.STEP / 2,
                                                        description.STEP)) ** 2) * math.pi
    return {"fixture": FIXTURE, "fill": fill, "height_m": height, "rays": rays, "flame_height_m": flame_height,
            "tube": {"outer_radius_m": TUBE_OUTER, "wall_m": TUBE_WALL, "top_below_oil_m": TUBE_BELOW_OIL},
            "relative_l2_change": _relative_l2(tube, plain),
            "relative_l2_noise": _relative_l2(other, plain) / math.sqrt(2),
            "floor_flux_ratio": float((tube * disc).sum() / (plain * disc).sum()),
            "central_irradiance_ratio": float(tube[theta < math.radians(10)].mean()
                                              / plain[theta < math.radians(10)].mean())}


def write_report(result, folder):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "tube.json"), "w") as stream:
        json.dump(result, stream, indent=2)
    lines = [
        "# The jar lamp's wick tube, left out of the optics: what it changes",
        "",
        "Written by `python -m caustic_cones.evaluate.period_tube` (caustic_cones/evaluate/period_tube.py: the",
        "formulas). The period jar lamp of `caustic_cones/data/period_lamps.toml` traced with and without a",
        f"glass tube on its axis (outer radius {TUBE_OUTER * 1000:.0f} mm, wall {TUBE_WALL * 1000:.0f} mm, from the inner",
        f"bottom to {TUBE_BELOW_OIL * 1000:.0f} mm under the oil; estimates), the same {result['rays']} rays, fill",
        f"{result['fill']}, hung {result['height_m']} m (flame {result['flame_height_m']:.3f} m above the floor).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| floor E(r) change, relative L2 (0-80 deg) | {result['relative_l2_change']:.4f} |",
        f"| Monte Carlo noise of one map, relative L2 | {result['relative_l2_noise']:.4f} |",
        f"| floor flux with / without the tube | {result['floor_flux_ratio']:.4f} |",
        f"| mean E within 10 deg of straight down, with / without | {result['central_irradiance_ratio']:.4f} |",
        "",
        "Two independent maps differ by about sqrt 2 x the noise of one "
        f"({math.sqrt(2) * result['relative_l2_noise']:.4f}): the tube's change is "
        + ("within" if result['relative_l2_change'] <= math.sqrt(2) * result['relative_l2_noise'] else "beyond")
        + " that, so at this ray count "
        + ("the tube is not resolved: it changes the cone by less than the trace's own noise." if
           result['relative_l2_change'] <= math.sqrt(2) * result['relative_l2_noise'] else
           "the tube's change is resolved."),
        "",
        "The handles (three small glass loops outside the body) are not traced: they are not surfaces of",
        "revolution, and are not measured here.",
        "",
    ]
    with open(os.path.join(folder, "tube.md"), "w") as stream:
        stream.write("\n".join(lines))


if __name__ == "__main__":
    outcome = measure()
    write_report(outcome, os.path.join(sys.argv[1] if len(sys.argv) > 1 else "reports", "period"))
    print(json.dumps(outcome))
