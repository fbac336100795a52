"""Blender hard cases, run once in a child process by test_hard_cases.py (one bpy start-up for all).

    python tests/hard_cases/blender_cases.py OUT.json

Each case renders tiny maps (<= 16 x 16) and records numbers, or the exception's
type and message; the assertions live in test_hard_cases.py. Every case starts
from a factory-fresh file (``render_floor_map`` and ``headless.fresh_file``
reset it).
"""
import json
import math
import os
import sys
import time
import traceback

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from caustic_cones.core.errors import InputError  # noqa: E402
from caustic_cones.core.profile import CausticConeProfile  # noqa: E402


def ring_profile():
    """A bright ring at 25 deg over a flat 1/(4 pi) background, W/sr per W."""
    return CausticConeProfile.from_function(
        lambda t: 1 / (4 * math.pi) * (1 + 4 * np.exp(-0.5 * ((t - math.radians(25)) / math.radians(3)) ** 2)),
        samples=361, fixture="round", fill=0.9)


def fold_profile():
    """A fold caustic: a near-singular peak (width 0.05 deg, 1000x the background) at 20 deg."""
    theta = np.unique(np.r_[np.linspace(0, math.pi, 181), math.radians(20) + math.radians(0.05) * np.array([-1, 0, 1])])
    intensity = np.where(np.isclose(theta, math.radians(20)), 1000.0, 1.0) / (4 * math.pi)
    return CausticConeProfile(theta=theta, intensity=intensity, fixture="round", fill=0.9)


def stats(image):
    image = np.asarray(image, dtype=np.float64)
    return {"finite": bool(np.isfinite(image).all()), "min": float(np.nanmin(image)), "max": float(np.nanmax(image)),
            "sum": float(np.nansum(image)), "shape": list(image.shape)}


def cone_map(profile, engine="cycles", **kwargs):
    from caustic_cones.blender.measure.floor_render import render_floor_map
    settings = dict(power=1.0, apex_height=0.5, extent=1.2, res=8, engine=engine, samples=1)
    settings.update(kwargs)
    image, _ = render_floor_map(profile, **settings)
    return np.asarray(image, dtype=np.float64)


def case_power_extremes(engine):
    profile = ring_profile()
    # A near-white flame (6500 K: R, G, B within a few per cent of 1): linearity in the power is the question.
    # At the default 1850 K (R, G, B = 2.71, 0.59, 0) EEVEE's half-float film flushes the green channel of a
    # 1e-6 W lamp's floor to 0 and the luminance read is the red channel's share alone (0.59 of it, measured).
    maps = {p: cone_map(profile, engine=engine, power=p, samples=1 if engine == "cycles" else 4,
                        light_settings={"flame_temperature": 6500.0})
            for p in (1e-6, 1.0, 1e6)}
    out = {f"stats_{p:g}": stats(m) for p, m in maps.items()}
    base = maps[1.0]
    lit = base > 1e-3 * base.max()
    out["ratio_small"] = float(np.median(maps[1e-6][lit] / base[lit]))
    out["ratio_large"] = float(np.median(maps[1e6][lit] / base[lit]))
    return out


def case_apex_heights():
    profile = ring_profile()
    tiny = cone_map(profile, apex_height=1e-4, res=16, samples=4)
    far = cone_map(profile, apex_height=10.0, res=4, extent=0.4, samples=16)
    down_flux = 2 * math.pi * np.trapz(profile.intensity[profile.theta <= math.pi / 2] *
                                       np.sin(profile.theta[profile.theta <= math.pi / 2]),
                                       profile.theta[profile.theta <= math.pi / 2])
    return {"tiny": stats(tiny), "tiny_flux": float(tiny.sum() * (1.2 / 16) ** 2), "down_flux": down_flux,
            "far": stats(far), "far_centre_expected": float(profile.evaluate(0.0) / 100.0),
            "far_centre": float(far.mean())}


def case_tilt80():
    image = cone_map(ring_profile(), tilt_rad=math.radians(80), res=8, samples=4)
    return {"stats": stats(image), "left": float(image[:, :4].sum()), "right": float(image[:, 4:].sum())}


def case_fold():
    """The fold profile as a Cycles light: its curve table's flux, and a render."""
    from caustic_cones.blender.light import cycles
    profile = fold_profile()
    theta, relative, peak = cycles.table(profile)
    table = CausticConeProfile(theta=theta, intensity=np.asarray(relative) * peak)
    image = cone_map(profile, res=16, samples=4)
    return {"stats": stats(image), "table_flux": table.total_flux(), "profile_flux": profile.total_flux()}


def case_samples():
    from caustic_cones.core.planes import profile_floor_map
    profile = ring_profile()
    one = cone_map(profile, res=4, samples=1)
    many = cone_map(profile, res=4, samples=10000)
    # render_floor_map samples pixel centres (a 0.01-pixel filter): compare with the point-sampled map
    expected = profile_floor_map(profile, 0.5, 1.2, 4, supersample=1)
    return {"one": stats(one), "many": stats(many),
            "many_rel_l2": float(np.linalg.norm(many - expected) / np.linalg.norm(expected)),
            "one_rel_l2": float(np.linalg.norm(one - expected) / np.linalg.norm(expected))}


def _cone_scene(profile, positions, view_offset, res, samples):
    from caustic_cones.blender.bench import physical_lamp as pl
    from caustic_cones.blender.headless import fresh_file
    from caustic_cones.blender.lamps.cones import ConeFactory
    scene = fresh_file(register=True)
    factory = ConeFactory(scene, scene.collection, None, "hard_case")
    for k, position in enumerate(positions):
        factory.make("p", profile, 1.0, position, f"cone{k}")
    floor, camera = pl.add_floor_receiver(scene, 1.2, res)
    for obj in (floor, camera):
        obj.location.x += view_offset[0]
        obj.location.y += view_offset[1]
    pl.configure_cycles(scene, samples, seed=3)
    return pl.render_floor(scene)[0]


def case_far_from_origin():
    profile = ring_profile()
    here = _cone_scene(profile, [(0.0, 0.0, 0.5)], (0.0, 0.0), 16, 4)
    far = _cone_scene(profile, [(100.0, 100.0, 0.5)], (100.0, 100.0), 16, 4)
    return {"here": stats(here), "far": stats(far),
            "rel_diff": float(np.linalg.norm(far - here) / np.linalg.norm(here))}


def case_thousand_cones():
    profile = ring_profile()
    side = 32
    offsets = (np.arange(side) - (side - 1) / 2) * 0.05
    positions = [(x, y, 0.5) for y in offsets for x in offsets][:1000]
    start = time.perf_counter()
    image = _cone_scene(profile, positions, (0.0, 0.0), 16, 1)
    seconds = time.perf_counter() - start
    single = _cone_scene(profile, [(0.0, 0.0, 0.5)], (0.0, 0.0), 16, 1)
    return {"stats": stats(image), "seconds": seconds, "ratio_to_one": float(image.sum() / single.sum())}


def case_bad_profiles(folder):
    import bpy
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.headless import fresh_file
    out = {}
    for name, text in (("truncated", '{"theta_deg": [0, 90, 180], "intensity": [1, 2'),
                       ("nan", '{"theta_deg": [0, 90, 180], "intensity": [0.1, NaN, 0.1]}'),
                       ("negative", '{"theta_deg": [0, 90, 180], "intensity": [0.1, -1, 0.1]}'),
                       ("bad_ies", "IESNA:LM-63-2002\n[TEST] x\n1 1000 1 3 1 1 2 0 0 0\n1 1 1\n0 90 180\n0\n1 2 3\n")):
        path = os.path.join(folder, f"{name}.{'ies' if name.endswith('ies') else 'json'}")
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(text)
        scene = fresh_file(register=True)
        before = (len(bpy.data.objects), len(bpy.data.lights), len(bpy.data.texts), len(bpy.data.node_groups))
        try:
            lights.add_caustic_cone(scene, path)
            out[name] = {"raised": None}
        except Exception as error:  # noqa: BLE001 - the case records what was raised
            out[name] = {"raised": type(error).__name__, "input_error": isinstance(error, InputError),
                         "message": str(error)}
        after = (len(bpy.data.objects), len(bpy.data.lights), len(bpy.data.texts), len(bpy.data.node_groups))
        out[name]["left_behind"] = [a - b for a, b in zip(after, before)]
    return out


def main(out_path):
    import tempfile
    folder = tempfile.mkdtemp(prefix="hard-cases-")
    cases = {
        "power_extremes_cycles": lambda: case_power_extremes("cycles"),
        "power_extremes_eevee": lambda: case_power_extremes("eevee"),
        "apex_heights": case_apex_heights,
        "tilt80": case_tilt80,
        "fold": case_fold,
        "samples": case_samples,
        "far_from_origin": case_far_from_origin,
        "thousand_cones": case_thousand_cones,
        "bad_profiles": lambda: case_bad_profiles(folder),
    }
    results = {}
    for name, function in cases.items():
        start = time.perf_counter()
        try:
            results[name] = {"ok": True, **function()}
        except Exception as error:  # noqa: BLE001 - the test reports which case broke and how
            results[name] = {"ok": False, "error": f"{type(error).__name__}: {error}",
                             "where": traceback.format_exc().strip().splitlines()[-3:]}
        results[name]["case_seconds"] = time.perf_counter() - start
        with open(out_path, "w", encoding="utf-8") as stream:
            json.dump(results, stream)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
