"""`python -m caustic_cones render FILE.blend --frames 1-240 --out DIR [render.py's options]`: frames on Dask.

Each task renders a chunk of frames (``--chunk``, default 1) by running ``scenes/render.py`` (the
farm script: a baked file needs no add-on) in a fresh process on a worker, into a private
temporary folder, and sends the frames' bytes back; this process writes each frame into DIR
at once (``core.atomic``), so a frame file is complete or absent, and a frame already in DIR is
not rendered again (a rerun resumes). The workers need bpy (or the `blender` binary: ``--blender``),
the .blend at the same path, and ``scenes/render.py`` (``--script``); not the add-on, nor a
shared output folder. render.py's options (``--engine``, ``--samples``, ``--resolution``,
``--format``, ``--night-view``...) go to it unchanged and are checked here first, with its own
parser; ``--frames``, ``--out``, ``--prefix`` and ``--threads`` are this verb's.

Frame names are render.py's: ``<prefix>_<frame:04d>.<ext>`` (prefix: the .blend's name).
"""
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import CancelledError

from ...core.atomic import locked, replacing_file
from ...core.errors import InputError
from .cluster import add_cluster_arguments, check_cluster_arguments, cluster, lost_line, quiet_dask, refusal

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SCRIPT = os.path.join(ROOT, "scenes", "render.py")
EXTENSIONS = {"png": ".png", "exr": ".exr", "jpeg": ".jpg"}
# render.py's options passed through (it checks them; this verb sets --frames, --out, --prefix, --threads)
RENDER_OPTIONS = (("--engine", str, "cycles | eevee | workbench (default cycles)"),
                  ("--samples", int, "samples per pixel (default: the file's)"),
                  ("--resolution", str, "WxH (default: the file's)"),
                  ("--percent", int, "resolution percentage 1..100"),
                  ("--camera", str, "camera object name (default: the scene's)"),
                  ("--format", str, "png | exr | jpeg (default png)"),
                  ("--night-view", bool, "exposure for a night-adapted eye"),
                  ("--no-rods", bool, "with --night-view: the exposure only"),
                  ("--display-white", float, "display white, cd/m^2, for --night-view (default 100)"))


def add_arguments(parser):
    parser.add_argument("blend", help="the .blend file (baked: the workers need no add-on)")
    parser.add_argument("--frames", required=True, help="frames: N, A-B or a comma list of them (render.py's form)")
    parser.add_argument("--out", required=True, help="folder of the frames (frames already there are skipped)")
    parser.add_argument("--chunk", type=int, default=1, help="frames per task (default 1: one Blender per frame)")
    parser.add_argument("--script", default=SCRIPT, help="render.py as the workers see it (default: this "
                                                         "checkout's scenes/render.py)")
    parser.add_argument("--blender", default=None, help="the Blender binary on the workers (default: this Python "
                                                        "with the bpy module)")
    add_cluster_arguments(parser, "frames")
    for option, kind, text in RENDER_OPTIONS:
        if kind is bool:
            parser.add_argument(option, action="store_true", help=f"render.py's {option}: {text}")
        else:
            parser.add_argument(option, type=kind, default=None, help=f"render.py's {option}: {text}")


def _render_args(args):
    """The options given for render.py, as its command line."""
    out = []
    for option, kind, _ in RENDER_OPTIONS:
        value = getattr(args, option[2:].replace("-", "_"))
        if kind is bool and value:
            out.append(option)
        elif kind is not bool and value is not None:
            out += [option, str(value)]
    return out


def _render_script(path):
    spec = importlib.util.spec_from_file_location("caustic_cones_render_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def render_chunk(command, frames, prefix, extension):
    """Render ``frames`` with ``command`` (render.py, without --frames/--out) into a private folder; returns
    [(file name, bytes)] of every frame, or raises RuntimeError with render.py's last line."""
    folder = tempfile.mkdtemp(prefix="caustic-cones-frames-")
    try:
        text = ",".join(str(frame) for frame in frames)
        child = subprocess.run([*command, "--frames", text, "--out", folder, "--prefix", prefix],
                               capture_output=True, text=True)
        names = [f"{prefix}_{frame:04d}{extension}" for frame in frames]
        if child.returncode != 0 or not all(os.path.isfile(os.path.join(folder, name)) for name in names):
            lines = [line for line in (child.stderr or child.stdout or "").splitlines() if line.strip()]
            raise RuntimeError(f"frames {text} failed (status {child.returncode}): "
                               f"{lines[-1] if lines else 'no message'}")
        out = []
        for name in names:
            with open(os.path.join(folder, name), "rb") as stream:
                out.append((name, stream.read()))
        return out
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def run(args):
    started = time.perf_counter()
    check_cluster_arguments(args, {"blend": args.blend, "--script": args.script})
    if not 1 <= args.chunk <= 10000:
        raise InputError(f"--chunk must be in [1, 10000], got {args.chunk}")
    if not (args.blend.endswith(".blend") and os.path.isfile(args.blend)):
        raise InputError(f"{args.blend}: no such .blend file")
    if not os.path.isfile(args.script):
        raise InputError(f"--script: no such file {args.script!r}")
    script = _render_script(args.script)
    render_args = _render_args(args)
    try:
        frames = script.parse_frames(args.frames)
        options = script.parse([os.path.abspath(args.blend), *render_args], need_blend=True)
    except script.ArgumentError as error:
        raise InputError(f"{args.blend}: {error}") from None
    extension = EXTENSIONS[options.format]
    prefix = os.path.splitext(os.path.basename(args.blend))[0]
    missing = [f for f in frames if not os.path.isfile(os.path.join(args.out, f"{prefix}_{f:04d}{extension}"))]
    chunks = [missing[i:i + args.chunk] for i in range(0, len(missing), args.chunk)]
    runner = [args.blender, "-b", os.path.abspath(args.blend), "-P", args.script, "--"] if args.blender else \
        [sys.executable, args.script, os.path.abspath(args.blend)]
    failures, lost, written = [], None, 0
    with quiet_dask(), locked(args.out):
        if chunks:
            from distributed import KilledWorker, as_completed

            with cluster(args, len(chunks), args.blend) as (client, threads):
                command = [*runner, *render_args, "--threads", str(threads)]
                futures = {client.submit(render_chunk, command, chunk, prefix, extension, pure=False,
                                         key=f"frames-{prefix}-{chunk[0]}-{chunk[-1]}"): chunk for chunk in chunks}
                for future in as_completed(futures, loop=client.loop):
                    try:
                        files = future.result()
                    except (RuntimeError, KilledWorker) as error:    # its Blender failed, or it killed every worker
                        failures.append(str(error))
                        continue
                    except (CancelledError, OSError) as error:
                        lost = lost_line(error)
                        break
                    for name, data in files:
                        with replacing_file(os.path.join(args.out, name)) as temporary:
                            with open(temporary, "wb") as stream:
                                stream.write(data)
                        written += 1
                        print(f"frame {name} ({len(frames) - len(missing) + written}/{len(frames)})", flush=True)
    there = len(frames) - len(missing) + written
    status = refusal(args.blend, args, lost, failures, there, len(frames), "frames")
    if status is not None:
        return status
    print(f"{there} of {len(frames)} frames in {args.out} ({written} rendered, {len(frames) - len(missing)} already "
          f"there) in {time.perf_counter() - started:.1f} s")
    return 0
