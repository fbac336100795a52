"""`python -m caustic_cones floor-map`: the floor-map contract of APPARATUS.md.

    floor-map --fixture NAME --fill W --height H [--tilt DEG] [--extent E] [--res N]
              [--apparatus FILE] [--source auto|photographs|description]
              [--engine model|cycles|eevee] [--samples S] --out map.exr

``NAME`` is any fixture the apparatus file (default captures/apparatus.toml) describes.
Where the cone comes from (``source`` in the JSON line): ``photographs`` — the fitted cones
of the captures (below), when the fixture has them and its description is the one they were
fitted from (the project's own, or any file when ``--profiles`` names the fits); otherwise
``description`` — the ray optics of the description alone (:mod:`caustic_cones.lamp_profiles.description`), flagged
``"validated_by_photographs": false`` with its uncertainty (how far a description alone is from a real lamp), and
``extrapolated`` true (no capture covers it).

``--apparatus`` names the description; without it, a ``--profiles`` folder's captures folder's own
``apparatus.toml`` (beside the fits) is used when present, else the project's own.

Writes a single-channel float EXR (W/m^2 per W of flame flux; row 0 at +y, column 0
at -x seen from above, pixel centres; on a tilted floor u = (cos t, 0, -sin t),
v = y) and prints one JSON line {"engine", "seconds", "fixture", "fill", "height",
"extrapolated", ...}. ``model`` evaluates the fitted near-field cone analytically
(:mod:`caustic_cones.evaluate.model_maps`); ``cycles``/``eevee`` render the same profile as a Caustic Cone
light at the same apex over a diffuse floor (``caustic_cones.blender.measure.floor_render``,
bpy imported only then). The source blur of the near-field model is applied to the
rendered map too, so all engines answer for the same light.

Bad arguments: exit status 2, one line, nothing written.
"""
import json
import math
import os
import sys
import time

from ..core.atomic import check_file_target, check_outputs
from ..core.errors import InputError
from ..core.stdio import stdout_to_stderr
from ..data import PROFILES

# the project's fits (``python -m caustic_cones fit``), else the add-on's built-ins
FITTED_FOLDERS = (os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                               "captures", "fits"), PROFILES)

ENGINES = ("model", "cycles", "eevee")
SOURCES = ("auto", "photographs", "description")
MAX_RES = 4096
MAX_TILT_DEG = 89.0


def add_arguments(parser):
    parser.add_argument("--fixture", required=True, help="a fixture of the apparatus file: round, cone, flat "
                        "(the captured ones) or any other [fixtures.NAME] it describes")
    parser.add_argument("--apparatus", default=None, help="apparatus TOML describing the vessels (default: the "
                        "apparatus.toml beside the --profiles folder, else the project's captures/apparatus.toml)")
    parser.add_argument("--source", choices=SOURCES, default="auto",
                        help="photographs: the fitted cones; description: ray optics of the description alone; "
                        "auto (default): photographs when the fixture has fits of this description")
    parser.add_argument("--fill", required=True, type=float, help="fill in [0, 1] (none 0, medium 0.5, high 0.9)")
    parser.add_argument("--height", required=True, type=float, help="mounting height in metres, 0..10")
    parser.add_argument("--tilt", type=float, default=0.0, help="floor tilt about world y in degrees (default 0)")
    parser.add_argument("--extent", type=float, default=1.2, help="side of the square map in metres (default 1.2)")
    parser.add_argument("--res", type=int, default=256, help="pixels per side (default 256)")
    parser.add_argument("--engine", choices=ENGINES, default="model")
    parser.add_argument("--samples", type=int, default=None, help="render samples (cycles/eevee)")
    parser.add_argument("--profiles", default=None, help="folder of fitted profile JSON files "
                        "(default captures/fits, else the add-on's built-ins)")
    parser.add_argument("--interpolation", choices=("physical", "guided", "displacement", "linear"),
                        default="physical",
                        help="how fills between captured ones are predicted: the 3-D ray optics of the apparatus "
                        "at that fill times the neighbouring fits' photo corrections (default; quantile displacement "
                        "for profiles without ray optics), quantile displacement guided by the point-flame ray "
                        "optics, plain quantile displacement, or a linear blend of I")
    parser.add_argument("--out", required=True, help="output EXR path")


def check_arguments(args):
    """Raise InputError naming the first bad argument."""
    if not (math.isfinite(args.fill) and 0.0 <= args.fill <= 1.0):
        raise InputError(f"--fill {args.fill} must be a number in [0, 1]")
    if not (math.isfinite(args.height) and 0.0 <= args.height <= 10.0):
        raise InputError(f"--height {args.height} must be a number of metres in [0, 10]")
    if not (math.isfinite(args.tilt) and abs(args.tilt) <= MAX_TILT_DEG):
        raise InputError(f"--tilt {args.tilt} must be a number of degrees in [-{MAX_TILT_DEG:g}, {MAX_TILT_DEG:g}]")
    if not (math.isfinite(args.extent) and args.extent > 0):
        raise InputError(f"--extent {args.extent} must be a positive number of metres")
    if not 1 <= args.res <= MAX_RES:
        raise InputError(f"--res {args.res} must be an integer in [1, {MAX_RES}]")
    if args.samples is not None and args.samples < 1:
        raise InputError(f"--samples {args.samples} must be >= 1")
    if not args.out.lower().endswith(".exr"):
        raise InputError(f"--out {args.out} must name an .exr file")
    check_file_target(args.out)
    check_outputs({"--out": args.out}, {"--apparatus": args.apparatus, "--profiles": args.profiles})


def _apparatus(args):
    """The apparatus to predict with: ``--apparatus``, else the profiles' captures folder's own file."""
    from ..core.apparatus import load_apparatus

    if args.apparatus is not None:
        if not os.path.isfile(args.apparatus):
            raise InputError(f"--apparatus {args.apparatus}: no such file")
        return load_apparatus(args.apparatus)
    if args.profiles:
        own = os.path.join(os.path.dirname(os.path.abspath(args.profiles)), "apparatus.toml")
        if os.path.isfile(own):
            return load_apparatus(own)
    return load_apparatus()


def choose_source(args, apparatus):
    """(source, ProfileSet or None): ``photographs`` when the fixture has fitted profiles made from this
    description (or ``--source photographs``), else ``description``."""
    from ..core.apparatus import load_apparatus
    from ..lamp_profiles import predict

    apparatus.fixture(args.fixture)
    if args.source == "description":
        return "description", None
    try:
        profiles = predict.ProfileSet.load(args.profiles or FITTED_FOLDERS, apparatus)
    except InputError:
        if args.source == "photographs" or args.profiles:   # fits the user named must be readable
            raise
        return "description", None
    fitted = args.fixture in profiles.profiles
    if args.source == "photographs":
        if not fitted:
            raise InputError(f"--source photographs: no fitted profile for fixture {args.fixture!r} "
                             f"(have {', '.join(sorted(profiles.profiles))})")
        return "photographs", profiles
    same = args.profiles is not None or args.apparatus is None or _same_description(apparatus, load_apparatus(),
                                                                                      args.fixture)
    return ("photographs", profiles) if fitted and same else ("description", None)


def _same_description(apparatus, fitted_from, fixture):
    """Is ``fixture`` (vessel, materials, flame, holder, liquid) described in ``apparatus`` as the fits saw it?"""
    if fixture not in fitted_from.fixtures:
        return False
    a, b = apparatus.to_dict(), fitted_from.to_dict()
    return a["fixtures"][fixture] == b["fixtures"][fixture] and all(
        a[k] == b[k] for k in ("materials", "flame", "wick_holder", "liquid"))


def render(args):
    """(irradiance, seconds, extrapolated, extra JSON fields) for parsed arguments."""
    from . import model_maps
    from ..lamp_profiles import description, predict

    apparatus = _apparatus(args)
    source, profiles = choose_source(args, apparatus)
    tilt = math.radians(args.tilt)
    start = time.perf_counter()
    extra = {"source": source, "validated_by_photographs": source == "photographs"}
    if source == "description":
        if args.engine == "model":
            image, profile = description.apparatus_floor_map(apparatus, args.fixture, args.fill, args.height, tilt,
                                                   args.extent, args.res)
            extra["uncertainty"] = profile.provenance["uncertainty"]
            return image, time.perf_counter() - start, True, extra
        profile, configuration = description.described_profile(apparatus, args.fixture, args.fill, args.height)
        extra["uncertainty"] = profile.provenance["uncertainty"]
        image, seconds = _render_light(args, profile, configuration.flame_center[2], tilt)
        return image, seconds, True, extra
    if args.engine == "model":
        image, extrapolated, _ = model_maps.profile_set_floor_map(profiles, args.fixture, args.fill, args.height, tilt, args.extent,
                                                    args.res, args.interpolation)
        return image, time.perf_counter() - start, extrapolated, extra
    fitted, fill_outside = profiles.profile(args.fixture, args.fill, args.interpolation)
    apex, flame_z = profiles.apex_height(fitted, args.fixture, args.fill, args.height)
    # A Blender light has one apex: give it the profile that reproduces the crossing cone at this height.
    profile = predict.light_profile(fitted, flame_z)
    if profile is not fitted:
        apex = flame_z
    low, high = profiles.captured_heights(args.fixture)
    extrapolated = fill_outside or not (low - 1e-9 <= args.height <= high + 1e-9) or abs(tilt) > 1e-12
    image, seconds = _render_light(args, profile, apex, tilt)
    return image, seconds, extrapolated, extra


def _render_light(args, profile, apex, tilt):
    """Render ``profile`` as a Caustic Cone light with its apex at ``apex`` (Cycles/EEVEE), source-blurred."""
    try:
        from ..blender.measure.floor_render import render_floor_map
    except ImportError as error:
        raise InputError(f"--engine {args.engine} needs Blender's bpy module ({error})") from None
    image, seconds = render_floor_map(profile, power=1.0, apex_height=apex, tilt_rad=tilt, extent=args.extent,
                                      res=args.res, engine=args.engine, samples=args.samples)
    sigma_px = profile.source_radius / 2 / (args.extent / args.res)
    if sigma_px >= 0.3:
        from scipy.ndimage import gaussian_filter

        image = gaussian_filter(image, sigma_px, mode="nearest")
    return image, seconds


def run(args):
    if args.engine == "model" and "numpy" not in sys.modules:
        # The model's linear algebra is a few small matrix products: OpenBLAS's worker threads, started when numpy
        # loads, cost this process more (system time for their buffers) than they ever save it.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import numpy as np

    from ..core.exr import write_exr

    check_arguments(args)
    if args.engine == "model":
        image, seconds, extrapolated, extra = render(args)
    else:
        with stdout_to_stderr():    # Blender prints "Saved: '...'"; the contract is one JSON line
            image, seconds, extrapolated, extra = render(args)
    image = np.asarray(image, dtype=np.float32)
    if image.shape != (args.res, args.res) or not np.isfinite(image).all():
        raise InputError(f"{args.engine}: produced a {image.shape} map with non-finite values" if image.ndim == 2
                         else f"{args.engine}: produced an array of shape {image.shape}")
    write_exr(args.out, np.maximum(image, 0.0))
    print(json.dumps({"engine": args.engine, "seconds": round(float(seconds), 4), "fixture": args.fixture,
                      "fill": args.fill, "height": args.height, "extrapolated": bool(extrapolated),
                      "tilt_deg": args.tilt, "extent": args.extent, "res": args.res, **extra}))
    return 0
