"""`python -m caustic_cones mosque`: build the Córdoba prayer hall and save it as a .blend.

Runs through the `bpy` module (no Blender UI). Optionally places jar lamps and
polycandela with the same functions as the operators, and bakes the Caustic Cone
lights to plain Blender data so the file renders without the add-on.
"""
import json

from ...core.atomic import replacing_file
from ...core.errors import InputError


def add_arguments(parser):
    parser.add_argument("--out", required=True, help="the .blend to write")
    parser.add_argument("--section", default="full", help="full | maqsura | test (default full)")
    parser.add_argument("--naves", default=None, help="A-B, 0-based inclusive (axial nave = 5); default: the section's")
    parser.add_argument("--bays", type=int, default=None, help="number of bays to build (default: the section's)")
    parser.add_argument("--first-bay", type=int, default=None, help="first bay, 0 = at the qibla wall")
    parser.add_argument("--total-bays", type=int, default=None, help="bays of the whole hall (default 12, al-Hakam II's extension)")
    parser.add_argument("--roof-height", type=float, default=10.0, help="m, in [9, 12]")
    parser.add_argument("--qibla-azimuth", type=float, default=150.0, help="degrees clockwise from north")
    parser.add_argument("--jar-lamps", action="store_true", help="hang jar lamps in the lateral bays (operator defaults)")
    parser.add_argument("--polycandela", action="store_true", help="hang polycandela along the axial nave (operator defaults)")
    parser.add_argument("--lamp-spacing", type=float, default=None, help="jar lamp grid spacing, m")
    parser.add_argument("--bake", action="store_true", help="bake lights to plain Blender data (render without the add-on)")


def run(args):
    if not args.out.endswith(".blend"):
        raise InputError(f"--out: expected a .blend path, got {args.out!r}")
    from ...scene.plan import plan_for_section

    plan = plan_for_section(args.section, naves=args.naves, bays=args.bays, first_bay=args.first_bay,
                            total_bays=args.total_bays, roof_height=args.roof_height,
                            qibla_azimuth_deg=args.qibla_azimuth)
    import bpy

    from ..hall.build import build_mosque
    from ..headless import fresh_file

    scene = fresh_file(register=True)
    stats = build_mosque(scene, plan)
    report = {"out": args.out, "build_seconds": round(stats["seconds"], 3), "arcade_units": stats["arcade_units"],
              "faces": stats["faces"], "objects": stats["objects"]}
    if args.jar_lamps or args.polycandela:
        from ..lamps import place as lamps_place

        if args.jar_lamps:
            kwargs = {} if args.lamp_spacing is None else {"spacing": args.lamp_spacing}
            report["jar_lamps"] = lamps_place.place_jar_lamps(scene, **kwargs)["lamps"]
        if args.polycandela:
            report["polycandela_cones"] = lamps_place.place_polycandela(scene)["cones"]
    if args.bake:
        from ..light import bake as lamps_bake

        report["baked"] = lamps_bake.bake_scene(scene)
    with replacing_file(args.out) as temporary:
        bpy.ops.wm.save_as_mainfile(filepath=temporary, compress=True)
    print(json.dumps(report))
    return 0
