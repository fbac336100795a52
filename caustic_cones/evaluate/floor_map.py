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

from ..core import checks
from ..core.checks import MAX_LENGTH_M as MAX_EXTENT_M, MAX_RENDER_SAMPLES as MAX_SAMPLES, MAX_TILT_DEG
from ..core.atomic import check_file_target, check_outputs
from ..core.errors import InputError
from ..core.stdio import stdout_to_stderr
from ..data import PROFILES

# the project's fits (``python -m caustic_cones fit``), else the add-on's built-ins
FITTED_FOLDERS = (os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                               "captures", "fits"), PROFILES)

ENGINES = ("model", "cycles", "eevee")
# A rendered map is a point sample at each pixel centre (the renders' filter is 0.01 px), the model's a pixel
# average. The caustic ring is a few centimetres wide for a lamp near the floor and widens with the height:
# Cycles' flux agrees with the model's within ~1 % with pixels up to 0.05 m at height 0.3 m and up to a sixth of
# the height above (0.17 m at 1 m, 0.5 m at 3 m), where at 0.1 m and height 0.3 m it was 10 % off and at
# 0.6 m (extent 40 m, res 64) 80 % (flat at height 0 differs by 5-11 % at any pixel up to 0.05 m).
MIN_RENDERED_PIXEL_BOUND_M = 0.05
RENDERED_PIXEL_PER_HEIGHT = 1 / 6


def max_rendered_pixel(height):
    """The coarsest pixel (m) a rendered floor map may have at a mounting height (m)."""
    return max(MIN_RENDERED_PIXEL_BOUND_M, RENDERED_PIXEL_PER_HEIGHT * height)
SOURCES = ("auto", "photographs", "description")
# 4096^2 float64 pixels are 128 MB a map; the model's few working copies of it stay within a few GB of the
# machine's 24 GB, where 8192 (four times that) would not beside a Blender render of the same size.
MAX_RES = 4096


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
    parser.add_argument("--tilt", type=float, default=0.0,
                        help=f"floor tilt about world y in degrees, within +-{MAX_TILT_DEG:g} (default 0)")
    parser.add_argument("--extent", type=float, default=1.2, help=f"side of the square map in metres, at most {MAX_EXTENT_M:g} (default 1.2)")
    parser.add_argument("--res", type=int, default=256, help=f"pixels per side, 1..{MAX_RES} (default 256)")
    parser.add_argument("--engine", choices=ENGINES, default="model",
                        help=f"model (default), or a render: cycles or eevee, with pixels (extent / res) of at most "
                        f"{MIN_RENDERED_PIXEL_BOUND_M:g} m or a sixth of the height")
    parser.add_argument("--samples", type=int, default=None, help=f"render samples (cycles/eevee), 1..{MAX_SAMPLES}")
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
    checks.fill("--fill", args.fill)
    checks.height("--height", args.height)
    checks.in_range("--tilt", args.tilt, -MAX_TILT_DEG, MAX_TILT_DEG, unit=" degrees")
    checks.positive("--extent", args.extent, high=MAX_EXTENT_M, unit=" m")
    checks.count("--res", args.res, high=MAX_RES)
    if args.samples is not None:
        checks.count("--samples", args.samples, high=MAX_SAMPLES)
    pixel, coarsest = args.extent / args.res, max_rendered_pixel(args.height)
    if args.engine != "model" and pixel > coarsest:
        raise InputError(f"--extent {args.extent:g} m over --res {args.res} is a {pixel:.3g} m pixel: --engine "
                         f"{args.engine} samples each pixel at its centre and past {coarsest:.3g} m at height "
                         f"{args.height:g} m steps over the caustic ring (use --res "
                         f"{math.ceil(args.extent / coarsest)} or more)")
    if not args.out.lower().endswith(".exr"):
        raise InputError(f"--out {args.out} must name an .exr file")
    check_file_target(args.out)
    check_outputs({"--out": args.out}, {"--apparatus": args.apparatus, "--profiles": args.profiles})


def _apparatus(args):
    """The apparatus to predict with: ``--apparatus``, else the profiles' captures folder's own file."""
    from ..core.apparatus import load_apparatus

    if args.apparatus is not None:
        if not os.path.exists(args.apparatus):
            raise InputError(f"--apparatus {args.apparatus}: no such file")
        return load_apparatus(args.apparatus)
    return _fitted_from(args)


def choose_source(args, apparatus):
    """(source, ProfileSet or None): ``photographs`` when the fixture has fitted profiles made from this
    description (or ``--source photographs``), else ``description``."""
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
    # the fits answer for the fixture as they saw it: a --apparatus that draws it otherwise (its own outer and
    # inner, another glass) is answered by that description
    same = args.apparatus is None or _same_description(apparatus, _fitted_from(args), args.fixture)
    return ("photographs", profiles) if fitted and same else ("description", None)


def _fitted_from(args):
    """The description the fits were made from: the --profiles folder's captures' own file, else the project's."""
    from ..core.apparatus import load_apparatus

    if args.profiles:
        own = os.path.join(os.path.dirname(os.path.abspath(args.profiles)), "apparatus.toml")
        if os.path.isfile(own):
            return load_apparatus(own)
    return load_apparatus()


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
