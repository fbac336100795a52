"""`python -m caustic_cones floor-map`: the floor-map contract of APPARATUS.md.

    floor-map --fixture {round,cone,flat} --fill W --height H [--tilt DEG] [--extent E]
              [--res N] [--engine model|cycles|eevee] [--samples S] [--apparatus FILE] --out map.exr

Writes a single-channel float EXR (W/m^2 per W of flame flux; row 0 at +y, column 0
at -x seen from above, pixel centres; on a tilted floor u = (cos t, 0, -sin t),
v = y) and prints one JSON line {"engine", "seconds", "fixture", "fill", "height",
"extrapolated", ...}. ``model`` evaluates the fitted near-field cone analytically
(:mod:`.predict`); ``cycles``/``eevee`` render the same profile as a Caustic Cone
light at the same apex over a diffuse floor (``caustic_cones.blender.measure.floor_render``,
bpy imported only then). The source blur of the near-field model is applied to the
rendered map too, so all engines answer for the same light.

Bad arguments: exit status 2, one line, nothing written.
"""
import json
import math
import os
import time

from ..core.errors import InputError
from ..data import PROFILES

# the project's fits (``python -m caustic_cones fit``), else the add-on's built-ins
FITTED_FOLDERS = (os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                               "captures", "fits"), PROFILES)

FIXTURES = ("round", "cone", "flat")
ENGINES = ("model", "cycles", "eevee")
MAX_RES = 4096
MAX_TILT_DEG = 89.0


def add_arguments(parser):
    parser.add_argument("--fixture", required=True, choices=FIXTURES)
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
    parser.add_argument("--apparatus", default=None,
                        help="the lamp description (default: the apparatus.toml of the captures folder the profiles "
                             "were fitted in, else the project's captures/apparatus.toml)")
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


def description(args):
    """The apparatus to predict with: ``--apparatus``, else the profiles' captures folder's own file."""
    import os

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


def render(args):
    """(irradiance, seconds, extrapolated) for parsed arguments."""
    from ..fit import floor_maps
    from ..lamp_profiles import predict

    profiles = predict.ProfileSet.load(args.profiles or FITTED_FOLDERS, apparatus=description(args))
    tilt = math.radians(args.tilt)
    start = time.perf_counter()
    if args.engine == "model":
        image, extrapolated, _ = floor_maps.floor_map(profiles, args.fixture, args.fill, args.height, tilt, args.extent,
                                                    args.res, args.interpolation)
        return image, time.perf_counter() - start, extrapolated
    fitted, fill_outside = profiles.profile(args.fixture, args.fill, args.interpolation)
    apex, flame_z = profiles.apex_height(fitted, args.fixture, args.fill, args.height)
    # A Blender light has one apex: give it the profile that reproduces the crossing cone at this height.
    profile = predict.light_profile(fitted, flame_z)
    if profile is not fitted:
        apex = flame_z
    low, high = profiles.captured_heights(args.fixture)
    extrapolated = fill_outside or not (low - 1e-9 <= args.height <= high + 1e-9) or abs(tilt) > 1e-12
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
    return image, seconds, extrapolated


def run(args):
    import numpy as np

    from ..core.exr import write_exr

    check_arguments(args)
    image, seconds, extrapolated = render(args)
    image = np.asarray(image, dtype=np.float32)
    if image.shape != (args.res, args.res) or not np.isfinite(image).all():
        raise InputError(f"{args.engine}: produced a {image.shape} map with non-finite values" if image.ndim == 2
                         else f"{args.engine}: produced an array of shape {image.shape}")
    write_exr(args.out, np.maximum(image, 0.0))
    print(json.dumps({"engine": args.engine, "seconds": round(float(seconds), 4), "fixture": args.fixture,
                      "fill": args.fill, "height": args.height, "extrapolated": bool(extrapolated),
                      "tilt_deg": args.tilt, "extent": args.extent, "res": args.res}))
    return 0
