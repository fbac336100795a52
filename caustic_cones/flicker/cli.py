"""`python -m caustic_cones flicker analyze|synthesize ...`.

analyze VIDEO [--fps F] [--out series.json]
    Segment the flame in every frame of a video file (MP4/AVI) or frame folder and write
    the analysis JSON (series, Welch and AR spectra, dominant frequency); one summary
    JSON line goes to stdout.  Without --out the whole analysis goes to stdout.
synthesize ANALYSIS.json [--frames N] [--count K] [--seed S] [--fps F] [--out FILE] [--model-out model.json]
    Fit the generative model to an analysis (or read a model JSON) and synthesize K
    series of N frames with seeds S, S+1, ..., S+K-1 at F fps (default: the video's).
    FILE ending in .npz gets numpy arrays (count, frames) per channel, otherwise JSON.

Bad input (unreadable or empty video, no flame, bad JSON) raises InputError: the CLI
prints one line and exits 2, and nothing is written.
"""
import json
import os
import sys

import numpy as np

from ..core import checks
from ..core.atomic import check_file_target, check_outputs, replacing_file, staged_files
from ..core.errors import InputError
from .model import MAX_SYNTHESIS_SAMPLES, MIN_LENGTH
from .spectrum import check_fps

# Every series is synthesized at least MIN_LENGTH model frames long, and all of them at once at most
# MAX_SYNTHESIS_SAMPLES frames (1 GB of float64): that many series at the most.
MAX_SERIES = MAX_SYNTHESIS_SAMPLES // MIN_LENGTH
# JSON holds each value as text (~20 bytes) and Python floats while it is written (~60 bytes): 2 Mi frames of
# the four channels are ~0.5 GB; an .npz holds as many as the synthesis does.
MAX_JSON_FRAMES = 1 << 21


def add_arguments(parser):
    verbs = parser.add_subparsers(dest="flicker_verb", required=True, metavar="{analyze,synthesize}")
    analyze = verbs.add_parser("analyze", help="flame video -> time series + spectra (JSON)")
    analyze.add_argument("video", help="MP4/AVI file or folder of numbered frames")
    analyze.add_argument("--fps", type=float, help="frame rate (required for a frame folder; overrides the file's)")
    analyze.add_argument("--out", help="analysis JSON to write (default: print it)")
    synthesize = verbs.add_parser("synthesize", help="analysis -> seeded synthetic flicker series")
    synthesize.add_argument("analysis", help="analysis JSON (from `flicker analyze`) or model JSON")
    synthesize.add_argument("--frames", type=int, default=1000, help="frames per series (default 1000; count x "
                            f"frames at most {MAX_SYNTHESIS_SAMPLES}, or {MAX_JSON_FRAMES} written as JSON)")
    synthesize.add_argument("--count", type=int, default=1, help=f"number of series, 1..{MAX_SERIES} (default 1)")
    synthesize.add_argument("--seed", type=int, default=0,
                            help=f"seed of the first series, 0..{checks.MAX_SEED} (default 0)")
    synthesize.add_argument("--fps", type=float, help="frame rate of the series (default: the video's)")
    synthesize.add_argument("--out", help=".json or .npz file to write (default: print JSON)")
    synthesize.add_argument("--model-out", help="also write the fitted model as JSON")


def load_model(path):
    """FlickerModel from an analysis JSON or a model JSON."""
    from .analyze import FlickerAnalysis, read_json
    from .model import FlickerModel

    data = read_json(path)
    kind = data.get("kind") if isinstance(data, dict) else None
    try:
        if kind == "caustic_cones.flicker.model":
            return FlickerModel.from_dict(data)
        if kind == "caustic_cones.flicker.analysis":
            return FlickerModel.from_analysis(FlickerAnalysis.from_dict(data))
    except ValueError as error:    # InputError too: the reader's message says what, this says which file
        raise InputError(f"{path}: {error}") from None
    raise InputError(f"{path}: key 'kind' must be caustic_cones.flicker.analysis or caustic_cones.flicker.model")


def _write_npz_atomic(path, arrays):
    with replacing_file(path) as temporary:
        np.savez_compressed(temporary, **arrays)


def run(args):
    from .analyze import analyze_video, write_json_atomic

    if args.flicker_verb == "analyze":
        if args.out:
            check_file_target(args.out)
            check_outputs({"--out": args.out}, {"video": args.video}, sealed=("video",))
        if args.fps is not None:
            check_fps(args.fps, "--fps")
        analysis = analyze_video(args.video, fps=args.fps)
        if args.out:
            analysis.save_json(args.out)
            print(json.dumps(analysis.summary()))
        else:
            json.dump(analysis.to_dict(), sys.stdout)
            print()
        return 0

    outputs = [("--out", args.out), ("--model-out", args.model_out)]
    for label, path in outputs:
        if path:
            check_file_target(path, label)
    check_outputs(outputs, {"analysis": args.analysis})
    checks.count("--count", args.count, high=MAX_SERIES)
    checks.count("--frames", args.frames, high=MAX_SYNTHESIS_SAMPLES)
    checks.count("--seed", args.seed, low=0, high=checks.MAX_SEED - args.count + 1)
    if not (args.out or "").lower().endswith(".npz") and args.count * args.frames > MAX_JSON_FRAMES:
        raise InputError(f"--count {args.count} x --frames {args.frames} is more than {MAX_JSON_FRAMES} frames "
                         "written as JSON (write an .npz --out, or fewer)")
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    model = load_model(args.analysis)
    seeds = list(range(args.seed, args.seed + args.count))
    series = model.synthesize(args.frames, seeds, fps=args.fps)
    fps = model.fps if args.fps is None else float(args.fps)
    summary = {"series": args.count, "frames": args.frames, "fps": fps, "seeds": [seeds[0], seeds[-1]],
               "model_dominant_frequency_hz": model.dominant_peak()[0],
               "brightness_variance": float(series["brightness"].var(axis=1).mean())}
    document = {"kind": "caustic_cones.flicker.synthesis", "fps": fps, "seeds": seeds,
                "series": {name: values.tolist() for name, values in series.items()}}
    if not args.out:
        if args.model_out:
            write_json_atomic(args.model_out, model.to_dict())
        json.dump(document, sys.stdout)
        print()
        return 0
    # the series and the model replace the previous ones together (an interrupt leaves both as they were)
    outputs = [args.out] + ([args.model_out] if args.model_out else [])
    folders = sorted({os.path.dirname(os.path.abspath(path)) for path in outputs})
    with staged_files(*folders) as stages:
        staged = dict(zip(folders, stages))

        def aside(path):
            return os.path.join(staged[os.path.dirname(os.path.abspath(path))], os.path.basename(path))

        if args.model_out:
            write_json_atomic(aside(args.model_out), model.to_dict())
        if args.out.lower().endswith(".npz"):
            _write_npz_atomic(aside(args.out), dict(series, fps=np.array(fps), seeds=np.array(seeds)))
        else:
            write_json_atomic(aside(args.out), document)
    print(json.dumps(summary))
    return 0
