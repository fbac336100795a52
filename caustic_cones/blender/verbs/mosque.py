"""`python -m caustic_cones mosque`: build the Córdoba prayer hall and save it as a .blend.

Runs through the `bpy` module (no Blender UI). Optionally places jar lamps and
polycandela with the same functions as the operators, and bakes the Caustic Cone
lights to plain Blender data so the file renders without the add-on.
"""
import json
import os
import sys

from ...core.atomic import replacing_file
from ...core.errors import InputError
from ...core.stdio import captured
from ...scene.plan import MAX_BAYS


def step(what):
    """A progress line on stderr (stdout holds only the JSON report)."""
    print(f"mosque: {what}", file=sys.stderr, flush=True)


def add_arguments(parser):
    parser.add_argument("--out", required=True, help="the .blend to write")
    parser.add_argument("--section", default="full", help="full | maqsura | test (default full)")
    parser.add_argument("--naves", default=None, help="A-B, 0-based inclusive (axial nave = 5); default: the section's")
    parser.add_argument("--bays", type=int, default=None,
                        help="number of bays to build, at most --total-bays (default: the section's)")
    parser.add_argument("--first-bay", type=int, default=None, help="first bay, 0 = at the qibla wall")
    parser.add_argument("--total-bays", type=int, default=None,
                        help=f"bays of the whole hall, 1..{MAX_BAYS} (default 12, al-Hakam II's extension)")
    parser.add_argument("--roof-height", type=float, default=10.0, help="m, in [9, 12]")
    parser.add_argument("--qibla-azimuth", type=float, default=150.0, help="degrees clockwise from north")
    parser.add_argument("--jar-lamps", action="store_true", help="hang jar lamps in the lateral bays (operator defaults)")
    parser.add_argument("--polycandela", action="store_true", help="hang polycandela along the axial nave (operator defaults)")
    parser.add_argument("--lamp-spacing", type=float, default=None, help="jar lamp grid spacing, m")
    parser.add_argument("--apparatus", default=None,
                        help="an apparatus file whose drawn fixtures --jar-fixture/--poly-fixture name (e.g. the "
                             "period's lamps, caustic_cones/data/period_lamps.toml): their cones come from the "
                             "drawing; default: the study's photographed vessels round, cone, flat")
    for kind, what in (("jar", "jar lamps"), ("poly", "polycandelon cups")):
        parser.add_argument(f"--{kind}-fixture", default=None,
                            help=f"glass of the {what}: round, cone or flat, or a fixture of --apparatus "
                                 f"(default {'round' if kind == 'jar' else 'cone'})")
        parser.add_argument(f"--{kind}-fill", type=float, default=None,
                            help=f"water fill of the {what}, 0 (none) to 1 (default 0.5)")
        parser.add_argument(f"--{kind}-lumens", type=float, default=None,
                            help=f"flame of each of the {what}, lm (default 10)")
        parser.add_argument(f"--{kind}-height", type=float, default=None,
                            help="hanging height of the jar lamps' lowest point, m (default 3)" if kind == "jar"
                            else "height of the polycandelon trays, m (default 3.5)")
    parser.add_argument("--bake", action="store_true", help="bake lights to plain Blender data (render without the add-on)")


def _given(args, kind, **extra):
    """The placement settings given on the command line for ``kind`` (the function's defaults for the rest);
    --apparatus goes with a fixture named for ``kind``."""
    given = {name: getattr(args, f"{kind}_{name}") for name in ("fixture", "fill", "lumens", "height")}
    given.update(extra)
    if given["fixture"] is not None and args.apparatus is not None:
        given["apparatus"] = args.apparatus
    return {name: value for name, value in given.items() if value is not None}


def check_fixtures(args, plan):
    """Refuse, before the hall is built, an --apparatus file that does not load or lacks a named fixture, a fixture
    name that is not one of the study's without --apparatus, and a drawn fixture the hall cannot hang at the
    settings given (no flame at the fill, too wide for a bay or for the tray's holes)."""
    import inspect

    from ...core.apparatus import load_apparatus
    from ...scene.layout import check_cup_fits, check_jar_fits
    from ..lamps import place as lamps_place

    apparatus = load_apparatus(args.apparatus) if args.apparatus is not None else None
    for kind, placed, function in (("jar", args.jar_lamps, lamps_place.place_jar_lamps),
                                   ("poly", args.polycandela, lamps_place.place_polycandela)):
        name = getattr(args, f"{kind}_fixture")
        if name is None:
            continue
        if apparatus is None:
            if name not in lamps_place.FIXTURES:
                raise InputError(f"--{kind}-fixture: {name!r} is not one of the study's vessels "
                                 f"{', '.join(lamps_place.FIXTURES)} (a drawn fixture needs --apparatus FILE)")
            continue
        if name not in apparatus.fixtures:
            raise InputError(f"--{kind}-fixture: {apparatus.label} has no fixture {name!r}; it has "
                             f"{', '.join(apparatus.fixtures)}")
        if not placed:
            continue
        defaults = {key: p.default for key, p in inspect.signature(function).parameters.items()}
        fill = getattr(args, f"{kind}_fill")
        where = f"--{kind}-fixture {name} ({apparatus.label})"
        try:
            fixture = apparatus.configuration(name, defaults["fill"] if fill is None else fill, 0.0).fixture
        except InputError as error:
            raise InputError(f"{where}: {error}") from None
        if kind == "jar":
            spacing = defaults["spacing"] if args.lamp_spacing is None else args.lamp_spacing
            if spacing > 0:          # (a spacing out of range is the placement's to refuse)
                check_jar_fits(fixture, plan, spacing, where)
        else:
            check_cup_fits(fixture, where)


ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"
SEEKABLE_FOOTER = b"\xb1\xea\x92\x8f"    # the last bytes of the zstd seekable format Blender writes


def check_saved_blend(path, final):
    """Refuse a .blend Blender's save cut short: a full disk or a file-size limit (``ulimit -f``) truncates it and
    Blender reports success. A compressed file ends with the seekable-format footer, a plain one with its ENDB
    block."""
    with open(path, "rb") as stream:
        head = stream.read(8)
        stream.seek(max(0, os.path.getsize(path) - 64))
        tail = stream.read()
    complete = tail.endswith(SEEKABLE_FOOTER) if head.startswith(ZSTD_MAGIC) else (
        head.startswith(b"BLENDER") and b"ENDB" in tail)
    if not complete:
        raise InputError(f"cannot write {final}: Blender's save stopped after {os.path.getsize(path)} bytes "
                         "(a full disk or a file-size limit)")


def run(args):
    if not args.out.endswith(".blend"):
        raise InputError(f"--out: expected a .blend path, got {args.out!r}")
    from ...scene.plan import plan_for_section

    plan = plan_for_section(args.section, naves=args.naves, bays=args.bays, first_bay=args.first_bay,
                            total_bays=args.total_bays, roof_height=args.roof_height,
                            qibla_azimuth_deg=args.qibla_azimuth)
    check_fixtures(args, plan)
    import bpy  # noqa: F401  (loads bmesh and mathutils, which hall.build imports)

    from ..hall.build import build_mosque
    from ..headless import fresh_file, save_file

    scene = fresh_file(register=True)
    step("building the hall")
    stats = build_mosque(scene, plan)
    report = {"out": args.out, "build_seconds": round(stats["seconds"], 3), "arcade_units": stats["arcade_units"],
              "faces": stats["faces"], "objects": stats["objects"]}
    if args.jar_lamps or args.polycandela:
        from ..lamps import place as lamps_place

        if args.jar_lamps:
            step("placing jar lamps")
            kwargs = _given(args, "jar", spacing=args.lamp_spacing)
            placed = lamps_place.place_jar_lamps(scene, **kwargs)
            report["jar_lamps"], report["jar_fixture"] = placed["lamps"], placed["fixture"]
            report["jar_profile"] = placed["profile"]
        if args.polycandela:
            step("placing polycandela")
            placed = lamps_place.place_polycandela(scene, **_given(args, "poly"))
            report["polycandela_cones"], report["poly_fixture"] = placed["cones"], placed["fixture"]
            report["poly_profile"] = placed["profile"]
    if args.bake:
        from ..light import bake as lamps_bake

        step("baking the lights")
        report["baked"] = lamps_bake.bake_scene(scene)
    step(f"saving {args.out}")
    # Blender prints "Info: Saved as ..." on stdout, where the one JSON line goes: it is shown on stderr, and only
    # when the save is whole (a save cut short is one error line, not that one and the error)
    with replacing_file(args.out) as temporary:
        with captured() as printed:
            save_file(temporary, compress=True)
        check_saved_blend(temporary, args.out)
        if printed[0]:
            print(printed[0], file=sys.stderr)
    print(json.dumps(report))
    return 0
