"""`python -m caustic_cones VERB ...`: one entry point for every pipeline step.

Each verb lives in the module that owns it; that module defines
``add_arguments(parser)`` and ``run(args) -> int``. Only the chosen verb's module
is imported, so `floor-map --engine model` never loads Mitsuba or Blender.

Bad input exits with status 2 and one line on stderr: argparse does that for
malformed arguments, and :class:`caustic_cones.core.errors.InputError` (or a
``ValueError``/``OSError`` raised while reading user data) does it for the rest.

An interrupt (SIGINT, as Ctrl-C sends, or SIGTERM) ends every verb the same way: it is
raised as :class:`caustic_cones.core.interrupts.Interrupted` wherever the verb is (except inside an import, while finished
outputs are moved into place, or during a Blender render, which ends the process at once:
:mod:`caustic_cones.core.interrupts`), so each output written through
:mod:`caustic_cones.core.atomic` is left as it was before, and the command prints one
line and exits with the shell's status for that signal (130, 143). SIGINT is handled even
when the process was started with it ignored (a background job of a non-interactive
shell inherits SIG_IGN), because Mitsuba's renderer catches it during a render anyway and
the verb must react to it the same way at any moment.
"""
import argparse
import importlib
import signal
import sys

from .core import interrupts
from .core.errors import InputError

# verb -> (module, one-line help)
VERBS = {
    "floor-map": ("caustic_cones.evaluate.floor_map", "floor irradiance map of a lamp (model, Cycles or EEVEE)"),
    "rig": ("caustic_cones.rig.captures", "simulate the capture experiment (Mitsuba light tracing)"),
    "fit": ("caustic_cones.fit.pipeline", "fit Caustic Cone profiles from the captures' photographs"),
    "validate": ("caustic_cones.evaluate.validate.run", "validate predictions against ground truth"),
    "flicker": ("caustic_cones.flicker.cli", "analyse flame videos and synthesize flicker"),
    "mosque": ("caustic_cones.blender.verbs.mosque", "build the Mosque of Cordoba scene"),
    "lux-map": ("caustic_cones.blender.verbs.lux_map", "reading-light illuminance map of a scene"),
    "compare": ("caustic_cones.blender.verbs.compare", "two lamp set-ups of the hall compared, with uncertainty"),
    "sweep": ("caustic_cones.blender.verbs.sweep", "a study: every set-up of its axes on Dask workers, resumable"),
    "render": ("caustic_cones.blender.verbs.render", "frames of a baked .blend spread over Dask workers, resumable"),
    "bench": ("caustic_cones.evaluate.bench.run", "speed against error of every method"),
    "markers": ("caustic_cones.fit.marker_sheet", "the capture's marker sheet as a PDF printable at true scale"),
}


def _signal_behind(error):
    """The signal that caused ``error``, or None. Once a signal has arrived, whatever the verb
    raises is its consequence: a library may re-raise the interrupt as another exception (Dr.Jit
    turns one that lands while its binary extension loads into an ImportError)."""
    if isinstance(error, KeyboardInterrupt):
        # a Mitsuba pass cancelled by SIGINT arrives as the tracer's RenderInterrupted, without a signum
        return getattr(error, "signum", signal.SIGINT)
    return interrupts.received[-1] if interrupts.received else None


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
    previous = interrupts.install()
    try:
        return int(module.run(args) or 0)
    except BaseException as error:
        signum = _signal_behind(error)
        if signum is not None:
            print(interrupts.message(signum), file=sys.stderr)
            return 128 + signum
        if isinstance(error, (InputError, ValueError, OSError)):
            print(f"error: {error}", file=sys.stderr)
            return 2
        raise
    finally:
        # a caller of main() in the same process (a test, a script) gets its own handlers back
        interrupts.restore(previous)
