"""`python -m caustic_cones VERB ...`: one entry point for every pipeline step.

Each verb lives in the module that owns it; that module defines
``add_arguments(parser)`` and ``run(args) -> int``. Only the chosen verb's module
is imported, so `floor-map --engine model` never loads Mitsuba or Blender.

Bad input exits with status 2 and one line on stderr: argparse does that for
malformed arguments, and :class:`caustic_cones.core.errors.InputError` (or a
``ValueError``/``OSError`` raised while reading user data) does it for the rest.
"""
import argparse
import importlib
import sys

from .core.errors import InputError

# verb -> (module, one-line help)
VERBS = {
    "floor-map": ("caustic_cones.evaluate.floor_map", "floor irradiance map of a lamp (model, Cycles or EEVEE)"),
    "rig": ("caustic_cones.rig.captures", "simulate the capture experiment (Mitsuba light tracing)"),
    "fit": ("caustic_cones.fit.pipeline", "fit Caustic Cone profiles from the captures' photographs"),
    "validate": ("caustic_cones.evaluate.validate", "validate predictions against ground truth"),
    "flicker": ("caustic_cones.flicker.cli", "analyse flame videos and synthesize flicker"),
    "mosque": ("caustic_cones.blender.verbs.mosque", "build the Mosque of Cordoba scene"),
    "lux-map": ("caustic_cones.blender.verbs.lux_map", "reading-light illuminance map of a scene"),
    "bench": ("caustic_cones.evaluate.bench", "speed against error of every method"),
}


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    top = argparse.ArgumentParser(
        prog="python -m caustic_cones",
        description="Caustic Cones pipeline.",
        epilog="verbs: " + "; ".join(f"{v}: {h}" for v, (_, h) in VERBS.items()),
    )
    top.add_argument("verb", choices=sorted(VERBS))
    top.add_argument("rest", nargs=argparse.REMAINDER)
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0 if argv else 2
    ns = top.parse_args(argv[:1])
    module = importlib.import_module(VERBS[ns.verb][0])
    parser = argparse.ArgumentParser(prog=f"python -m caustic_cones {ns.verb}", description=VERBS[ns.verb][1])
    module.add_arguments(parser)
    args = parser.parse_args(argv[1:])
    try:
        return int(module.run(args) or 0)
    except (InputError, ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
