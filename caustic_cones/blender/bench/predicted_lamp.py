"""`python -m caustic_cones.blender.bench.predicted_lamp`: the cost of a lamp predicted at a fill.

In a fresh process (nothing predicted or loaded before) with a factory-fresh file and the add-on registered,
one Caustic Cone is made the way the Light panel's *Light Pattern From › Lamp* and the placement operators
make it: ``lights.load_profile("PREDICTED", lamp=(fixture, fill, height))`` (the fitted profiles and, at a fill
no capture saw, the shipped fill grid's ray optics, ``lamp_profiles.fill_grid``) and
``lights.add_caustic_cone`` (its Cycles curve and EEVEE bundle). Prints one JSON line: wall and process time
of the prediction and of the whole lamp. ``caustic_cones.evaluate.bench.anyfill`` runs it per fill.
"""
import argparse
import json
import sys
import time


def measure(fixture, fill, height):
    import bpy

    from ..headless import fresh_file
    from ..light import lights

    scene = fresh_file(register=True)
    wall, cpu = time.perf_counter(), time.process_time()
    profile = lights.load_profile("PREDICTED", lamp=(fixture, fill, height))
    predicted = time.perf_counter() - wall, time.process_time() - cpu
    lamp = lights.add_caustic_cone(scene, profile, power=0.015, location=(0.0, 0.0, height), fixture=fixture,
                                   fill=fill, height=height)
    made = time.perf_counter() - wall, time.process_time() - cpu
    assert lamp.name in bpy.data.objects
    return {"fixture": fixture, "fill": fill, "height": height, "predict_wall_s": predicted[0],
            "predict_cpu_s": predicted[1], "lamp_wall_s": made[0], "lamp_cpu_s": made[1],
            "source": (profile.provenance or {}).get("from", {}).get("kind", "")}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixture", default="round")
    parser.add_argument("--fill", type=float, required=True)
    parser.add_argument("--height", type=float, default=3.0)
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.fixture, args.fill, args.height)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
