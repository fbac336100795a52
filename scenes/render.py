"""Render a scene's frames headless, for a workstation or a render farm.

Two ways to run it (same arguments):

    blender -b scenes/cordoba.blend -P scenes/render.py -- --engine cycles --samples 64 --frames 1-10 --out renders/
    python scenes/render.py scenes/cordoba.blend --engine cycles --samples 64 --frames 1-10 --out renders/

(the second with the ``bpy`` module installed, e.g. this project's .venv; it also takes
Blender's own form, ``python scenes/render.py scenes/cordoba.blend -- --engine cycles ...``).

``--night-view`` shows the scene as a night-adapted eye saw it (the model and its sources
in ``caustic_cones/core/night_view.py`` and ``core/mesopic.py``, whose formulas and node
tree this script carries a copy of — tests keep them equal — because a farm has no
add-on): it renders the camera's view small (48 px wide, 256 samples), takes its
log-average photopic and scotopic luminance as the eye's adaptation, sets the "Standard"
view and Ward's exposure, makes the scene's compositing node group the mesopic mixing of
cones and rods (CIE 191:2010's weight; ``--no-rods``: the exposure only), and writes the
choice into the render's metadata (Blender's stamp Note field, PNG/EXR metadata, not
burnt into the image) and one line ``night view ...`` to stdout.
``--display-white`` is the display's white in cd/m^2 (default 100).

``--frames`` takes a farm chunk: "5", "1-10", "1-10,20,30-32" (at most MAX_FRAMES frames, numbers
in Blender's FRAME_RANGE). One progress line per frame goes to stdout, ``frame F (i/n) S s -> PATH``,
flushed at once so a farm manager (Flamenco, Deadline) can follow it.

A chunk lands all at once: its frames are rendered into a private folder inside ``--out``
(``tempfile.mkdtemp``), each read back and checked complete (a full disk or a file size limit
leaves a truncated image while Blender reports the render finished), and moved over the
previous ones (``os.replace``) only when every frame of the chunk is there, so ``--out`` holds
the previous frames or all of this run's, never a truncated frame or a mix. SIGINT and SIGTERM
end the run within milliseconds whatever Blender is doing (a thread woken by the signal's byte
on Python's wakeup descriptor removes the private folder and ends the process: Blender runs no
Python while it renders and swallows an exception raised in its callbacks), with the shell's
status, 130 or 143; while the finished frames are moved in, the signal waits for the move.

Bad arguments and unreadable files print one line and exit with status 2; a frame that fails
to render or to be written exits with status 1.

The script needs nothing but Blender: the scenes this project saves carry their
Caustic Cone lights baked into plain Blender data (node trees, spot lights), so the
add-on need not be installed on the farm.
"""
import argparse
import math
import os
import re
import shutil
import signal
import struct
import sys
import tempfile
import threading
import time
import zlib

LUMENS_PER_WATT = 683.0
NIGHT_MEASURE_WIDTH, NIGHT_MEASURE_SAMPLES = 48, 256     # as caustic_cones.blender.night_view (why: there)
NIGHT_NODE_GROUP = "Night View (mesopic eye)"
# copies of caustic_cones.core.mesopic's constants (sources there)
RGB_TO_XYZ = ((0.4124, 0.3576, 0.1805), (0.2126, 0.7152, 0.0722), (0.0193, 0.1192, 0.9505))
SCOTOPIC_GAIN, SCOTOPIC_OFFSET = 1.33, 1.68
ROD_TO_CONE = 683.0 / 1699.0
MES2_A, MES2_B = 0.7670, 0.3334
ROD_TINT_PUBLISHED = (1.05, 0.97, 1.27)
ENGINES = {"cycles": "CYCLES", "eevee": "BLENDER_EEVEE", "workbench": "BLENDER_WORKBENCH"}
FORMATS = {"png": "PNG", "exr": "OPEN_EXR", "jpeg": "JPEG"}
EXTENSIONS = {"png": ".png", "exr": ".exr", "jpeg": ".jpg"}
SAMPLES_RANGE = (1, 1 << 20)
THREADS_RANGE = (0, 1024)           # Blender's BLENDER_MAX_THREADS
FRAME_RANGE = (-1048574, 1048574)   # Blender's MINAFRAME, MAXFRAME
MAX_FRAMES = 10000                  # per run: a farm chunk, not a film
MAX_PREFIX_BYTES = 200              # with _FRAME.ext inside a file name's 255 bytes
# A .blend starts with "BLENDER" (uncompressed), or is a zstd (Blender 3.0+) or gzip (older) stream.
BLEND_MAGIC = (b"BLENDER", b"\x28\xb5\x2f\xfd", b"\x1f\x8b")
STAGE_PREFIX = ".tmp-render-"
UNCHANGED = "no frame of this run was written, --out holds what it held before"


class ArgumentError(Exception):
    pass


def integer(text):
    """argparse's int, with a short message for a number of any length."""
    if not re.fullmatch(r"\s*[-+]?\d{1,20}\s*", text):
        raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}{'...' if len(text) > 40 else ''}")
    return int(text)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise ArgumentError(message)


def parse_frames(text):
    """'1-3,7' -> [1, 2, 3, 7] (sorted, unique); ArgumentError on anything else, and on frames outside
    FRAME_RANGE or more than MAX_FRAMES of them (checked before the list is made)."""
    ranges = []
    for part in str(text).split(","):
        match = re.fullmatch(r"\s*(-?\d{1,20})\s*(?:-\s*(-?\d{1,20})\s*)?", part)
        if match is None:
            raise ArgumentError(f"--frames: expected N, A-B or a comma list of them, got {text[:80]!r}")
        first = int(match.group(1))
        last = int(match.group(2)) if match.group(2) is not None else first
        if last < first:
            raise ArgumentError(f"--frames: range {part.strip()!r} ends before it starts")
        for frame in (first, last):
            if not FRAME_RANGE[0] <= frame <= FRAME_RANGE[1]:
                raise ArgumentError(f"--frames: frame {frame} is outside Blender's range {FRAME_RANGE[0]}..{FRAME_RANGE[1]}")
        ranges.append((first, last))
    count = sum(last - first + 1 for first, last in ranges)
    if count > MAX_FRAMES:
        raise ArgumentError(f"--frames: {count} frames asked for, at most {MAX_FRAMES} in one run (split the chunk)")
    return sorted({frame for first, last in ranges for frame in range(first, last + 1)})


def check_prefix(prefix):
    """A file name prefix, not a path: nothing may be written outside --out."""
    separators = {"/", "\\", os.sep, os.altsep} - {None}
    if (not prefix or prefix in (".", "..") or "\0" in prefix or any(c in prefix for c in separators)
            or os.path.isabs(prefix)):
        raise ArgumentError(f"--prefix: {prefix[:80]!r} is not a plain file name (no folder, no path separator)")
    if len(prefix.encode("utf-8", "surrogateescape")) > MAX_PREFIX_BYTES:
        raise ArgumentError(f"--prefix: longer than {MAX_PREFIX_BYTES} bytes")
    return prefix


def check_blend(path):
    """Refuse, naming the file, what Blender would fail to open (with a traceback) or open wrongly."""
    if not path.endswith(".blend"):
        raise ArgumentError(f"blend: {path!r} is not a .blend file name")
    try:
        with open(path, "rb") as stream:
            head = stream.read(8)
    except FileNotFoundError:
        raise ArgumentError(f"blend: no such .blend file {path!r}") from None
    except IsADirectoryError:
        raise ArgumentError(f"blend: {path!r} is a folder, not a .blend file") from None
    except OSError as error:
        raise ArgumentError(f"blend: cannot read {path!r} ({error.strerror or error})") from None
    if not head:
        raise ArgumentError(f"blend: {path!r} is empty")
    if not head.startswith(BLEND_MAGIC):
        raise ArgumentError(f"blend: {path!r} is not a Blender file (it does not start with BLENDER or a "
                            f"compressed stream)")


def parse_resolution(text):
    try:
        width, height = (int(v) for v in re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", text).groups())
    except AttributeError:
        raise ArgumentError(f"--resolution: expected WxH, got {text[:40]!r}") from None
    if width < 1 or height < 1 or width > 16384 or height > 16384:
        raise ArgumentError(f"--resolution: {text!r} out of 1..16384")
    return width, height


def build_parser(need_blend):
    parser = _Parser(prog="render.py", description="Render frames of a .blend headless.")
    if need_blend:
        parser.add_argument("blend", help="the .blend file to render")
    parser.add_argument("--engine", default="cycles", help="cycles | eevee | workbench (default cycles)")
    parser.add_argument("--samples", type=integer, default=None,
                        help=f"samples per pixel, {SAMPLES_RANGE[0]}..{SAMPLES_RANGE[1]} (default: the file's)")
    parser.add_argument("--frames", default=None,
                        help=f"frames to render: N, A-B, comma list; at most {MAX_FRAMES}, numbers in "
                             f"{FRAME_RANGE[0]}..{FRAME_RANGE[1]} (default: the current frame)")
    parser.add_argument("--out", default="renders/",
                        help="output folder (default renders/); a run's frames land in it together")
    parser.add_argument("--resolution", default=None, help="WxH, each 1..16384 (default: the file's)")
    parser.add_argument("--percent", type=integer, default=None, help="resolution percentage 1..100")
    parser.add_argument("--camera", default=None, help="camera object name (default: the scene's)")
    parser.add_argument("--format", default="png", help="png | exr | jpeg (default png)")
    parser.add_argument("--threads", type=integer, default=0,
                        help=f"render threads, {THREADS_RANGE[0]}..{THREADS_RANGE[1]}, 0 = all cores")
    parser.add_argument("--prefix", default=None,
                        help="file name prefix, a plain name without folders (default: the .blend's name)")
    parser.add_argument("--night-view", action="store_true",
                        help="exposure for a night-adapted eye from the view's measured luminance (Ward 1994)")
    parser.add_argument("--no-rods", action="store_true",
                        help="with --night-view: the exposure only, without the rods' loss of colour")
    parser.add_argument("--display-white", type=float, default=100.0,
                        help="luminance of display white, cd/m^2, for --night-view (default 100)")
    return parser


def parse(argv, need_blend):
    args = build_parser(need_blend).parse_args(argv)
    if args.engine not in ENGINES:
        raise ArgumentError(f"--engine: expected one of {', '.join(ENGINES)}, got {args.engine!r}")
    if args.format not in FORMATS:
        raise ArgumentError(f"--format: expected one of {', '.join(FORMATS)}, got {args.format!r}")
    if args.samples is not None and not SAMPLES_RANGE[0] <= args.samples <= SAMPLES_RANGE[1]:
        raise ArgumentError(f"--samples: {args.samples} is outside the allowed range {SAMPLES_RANGE[0]}..{SAMPLES_RANGE[1]}")
    if args.percent is not None and not 1 <= args.percent <= 100:
        raise ArgumentError(f"--percent: must be in 1..100, got {args.percent}")
    if not (args.display_white == args.display_white and 1.0 <= args.display_white <= 10000.0):
        raise ArgumentError(f"--display-white: must be in 1..10000 cd/m^2, got {args.display_white}")
    if not THREADS_RANGE[0] <= args.threads <= THREADS_RANGE[1]:
        raise ArgumentError(f"--threads: {args.threads} is outside the allowed range "
                            f"{THREADS_RANGE[0]}..{THREADS_RANGE[1]} (0 = all cores)")
    args.frames = parse_frames(args.frames) if args.frames is not None else None
    args.resolution = parse_resolution(args.resolution) if args.resolution else None
    if args.prefix is not None:
        check_prefix(args.prefix)
    if need_blend:
        check_blend(args.blend)
    return args


def check_out(out):
    """(the absolute path of the output folder, the folders made for it, deepest first); ArgumentError naming
    it and the cause."""
    path = os.path.abspath(out)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ArgumentError(f"--out: {out!r} exists and is not a folder")
    made, missing = [], path
    while not os.path.exists(missing):
        made.append(missing)
        missing = os.path.dirname(missing)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise ArgumentError(f"--out: cannot make the folder {out!r} ({error.strerror or error})") from None
    return path, made


def remove_empty(folders):
    """Remove the folders a failed run made, deepest first, where they are still empty."""
    for folder in folders:
        try:
            os.rmdir(folder)
        except OSError:
            return


def configure(scene, args):
    """Apply the arguments to the scene's render settings; ArgumentError if the scene cannot."""
    import bpy

    engine = ENGINES[args.engine]
    engines = {item.identifier for item in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items}
    if engine not in engines and engine == "BLENDER_EEVEE" and "BLENDER_EEVEE_NEXT" in engines:
        engine = "BLENDER_EEVEE_NEXT"       # Blender 4.2-4.4 name of EEVEE
    scene.render.engine = engine
    if args.camera is not None:
        camera = bpy.data.objects.get(args.camera)
        if camera is None or camera.type != "CAMERA":
            raise ArgumentError(f"--camera: no camera object named {args.camera!r}")
        scene.camera = camera
    if scene.camera is None:
        raise ArgumentError("the scene has no camera; pass --camera NAME")
    if args.samples is not None:
        if engine == "CYCLES":
            scene.cycles.samples = args.samples
            scene.cycles.device = "CPU" if scene.cycles.device == "GPU" and not _has_gpu() else scene.cycles.device
        elif engine.startswith("BLENDER_EEVEE"):
            scene.eevee.taa_render_samples = args.samples
    if args.resolution is not None:
        scene.render.resolution_x, scene.render.resolution_y = args.resolution
    if args.percent is not None:
        scene.render.resolution_percentage = args.percent
    scene.render.threads_mode = "FIXED" if args.threads else "AUTO"
    if args.threads:
        scene.render.threads = args.threads
    scene.render.image_settings.file_format = FORMATS[args.format]
    if args.format == "exr":
        scene.render.image_settings.color_depth = "32"


def ward_exposure_ev(adaptation, display_white=100.0):
    """EV that shows luminance adapted to ``adaptation`` cd/m^2 as Ward's contrast-based scale factor
    does (copy of caustic_cones.core.night_view.exposure_ev; tests/scenes keep them equal)."""
    def threshold(luminance):
        return 0.0594 * (1.219 + luminance ** 0.4) ** 2.5
    return math.log2(LUMENS_PER_WATT * threshold(display_white / 2.0) / threshold(adaptation) / display_white)


def cone_weight(photopic, scotopic):
    """CIE 191:2010's adaptation coefficient m (copy of caustic_cones.core.mesopic.cone_weight)."""
    m = 0.5
    for _ in range(200):
        mesopic = (m * photopic + (1.0 - m) * scotopic * ROD_TO_CONE) / (m + (1.0 - m) * ROD_TO_CONE)
        updated = min(1.0, max(0.0, MES2_A + MES2_B * math.log10(mesopic)))
        if abs(updated - m) < 1e-10:
            return updated
        m = updated
    raise ArgumentError(f"night view: CIE 191's iteration did not converge for L_p = {photopic:g}, L_s = {scotopic:g}")


def channel_factors(m):
    """(cone, rod_r, rod_g, rod_b) of the mixing (copy of caustic_cones.core.mesopic.channel_factors)."""
    tint_luminance = sum(a * b for a, b in zip(RGB_TO_XYZ[1], ROD_TINT_PUBLISHED))
    norm = m + (1.0 - m) * ROD_TO_CONE
    rod = (1.0 - m) * ROD_TO_CONE / norm
    return (m / norm, *(rod * c / tint_luminance for c in ROD_TINT_PUBLISHED))


def build_mesopic_nodes(tree, m):
    """The mesopic mixing as compositor nodes (copy of caustic_cones.blender.night_view.build_mesopic_nodes)."""
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    if "Image" not in [item.name for item in tree.interface.items_tree]:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    layers = nodes.new("CompositorNodeRLayers")
    separate = nodes.new("CompositorNodeSeparateColor")
    combine = nodes.new("CompositorNodeCombineColor")
    output = nodes.new("NodeGroupOutput")
    links.new(layers.outputs["Image"], separate.inputs["Image"])

    def node_math(operation, *inputs):
        node = nodes.new("ShaderNodeMath")
        node.operation = operation
        for socket, value in zip(node.inputs, inputs):
            if isinstance(value, (int, float)):
                socket.default_value = float(value)
            else:
                links.new(value, socket)
        return node.outputs[0]

    rgb = [node_math("MAXIMUM", separate.outputs[name], 0.0) for name in ("Red", "Green", "Blue")]
    x, y, z = (node_math("MULTIPLY_ADD", rgb[2], row[2],
                         node_math("MULTIPLY_ADD", rgb[1], row[1], node_math("MULTIPLY", rgb[0], row[0])))
               for row in RGB_TO_XYZ)
    ratio = node_math("DIVIDE", node_math("ADD", y, z), x)
    scotopic = node_math("MULTIPLY", y, node_math("MULTIPLY_ADD", ratio, SCOTOPIC_GAIN, SCOTOPIC_GAIN - SCOTOPIC_OFFSET))
    cone, *rod = channel_factors(m)
    for channel, name, rod_factor in zip(rgb, ("Red", "Green", "Blue"), rod):
        links.new(node_math("MULTIPLY_ADD", scotopic, rod_factor, node_math("MULTIPLY", channel, cone)), combine.inputs[name])
    links.new(separate.outputs["Alpha"], combine.inputs["Alpha"])
    links.new(combine.outputs["Image"], output.inputs[0])
    return tree


def night_note(photopic, scotopic, display_white, rods=True):
    """The metadata line (as caustic_cones.core.mesopic.NightMapping.describe / core.night_view.describe)."""
    ev = ward_exposure_ev(photopic, display_white)
    if not rods:
        return (f"night view (Ward 1994, Blackwell threshold): eye adapted to {photopic:.4g} cd/m2, "
                f"display white {display_white:g} cd/m2, exposure {ev:+.2f} EV")
    return (f"night view (Ward 1994 exposure, CIE 191:2010 mesopic rods, Larson 1997 scotopic): eye adapted to "
            f"{photopic:.4g} cd/m2 (scotopic {scotopic:.4g}), cone weight {cone_weight(photopic, scotopic):.3f}, "
            f"display white {display_white:g} cd/m2, exposure {ev:+.2f} EV")


def measure_adaptation(scene, folder):
    """Log-average photopic and scotopic luminance (cd/m^2) of a small linear Cycles render of the camera's view,
    rendered into ``folder`` (the run's private folder)."""
    import bpy
    import numpy as np

    render, view = scene.render, scene.view_settings
    saved = (render.engine, render.resolution_x, render.resolution_y, render.resolution_percentage, render.filepath,
             render.image_settings.file_format, render.image_settings.color_depth, scene.cycles.samples,
             scene.cycles.use_denoising, view.view_transform, view.look, view.exposure, view.gamma,
             render.use_compositing, render.use_file_extension)
    path = os.path.join(folder, "night-view-measure.exr")
    try:
        aspect = render.resolution_y / max(render.resolution_x, 1)
        render.engine = "CYCLES"
        render.resolution_x = NIGHT_MEASURE_WIDTH
        render.resolution_y = max(1, round(NIGHT_MEASURE_WIDTH * aspect))
        render.resolution_percentage = 100
        render.image_settings.file_format, render.image_settings.color_depth = "OPEN_EXR", "32"
        scene.cycles.samples, scene.cycles.use_denoising = NIGHT_MEASURE_SAMPLES, False
        view.view_transform, view.look, view.exposure, view.gamma = "Standard", "None", 0.0, 1.0
        render.use_compositing, render.use_file_extension = False, False
        render.filepath = path
        bpy.ops.render.render(write_still=True)
        check_written(path, "exr", "the night view's measuring render")
        image = bpy.data.images.load(path)
        pixels = np.array(image.pixels[:], dtype=np.float64).reshape(-1, image.channels)
        bpy.data.images.remove(image)
    finally:
        (render.engine, render.resolution_x, render.resolution_y, render.resolution_percentage, render.filepath,
         render.image_settings.file_format, render.image_settings.color_depth, scene.cycles.samples,
         scene.cycles.use_denoising, view.view_transform, view.look, view.exposure, view.gamma,
         render.use_compositing, render.use_file_extension) = saved
        if os.path.exists(path):
            os.remove(path)
    luminance = LUMENS_PER_WATT * (0.2126 * pixels[:, 0] + 0.7152 * pixels[:, 1] + 0.0722 * pixels[:, 2])
    luminance = np.where(np.isfinite(luminance), np.maximum(luminance, 0.0), 0.0)
    rgb = np.maximum(np.where(np.isfinite(pixels[:, :3]), pixels[:, :3], 0.0), 0.0)
    x, y, z = (rgb @ np.array(RGB_TO_XYZ).T).T
    ratio = np.divide(y + z, x, out=np.zeros_like(x), where=x > 0)
    scotopic = LUMENS_PER_WATT * y * (SCOTOPIC_GAIN * (1.0 + ratio) - SCOTOPIC_OFFSET)
    return float(np.exp(np.mean(np.log(1e-4 + luminance)))), float(np.exp(np.mean(np.log(1e-4 + scotopic))))


def apply_night_view(scene, display_white, folder, rods=True):
    """Measure (in ``folder``), set exposure, the mesopic compositing (``rods``) and metadata; returns the
    metadata line."""
    import bpy

    photopic, scotopic = measure_adaptation(scene, folder)
    scene.view_settings.view_transform, scene.view_settings.look = "Standard", "None"
    scene.view_settings.exposure = ward_exposure_ev(photopic, display_white)
    if rods:
        tree = bpy.data.node_groups.get(NIGHT_NODE_GROUP) or bpy.data.node_groups.new(NIGHT_NODE_GROUP, "CompositorNodeTree")
        scene.compositing_node_group = build_mesopic_nodes(tree, cone_weight(photopic, scotopic))
        scene.render.use_compositing = True
    note = night_note(photopic, scotopic, display_white, rods)
    scene.render.use_stamp_note = True
    scene.render.stamp_note_text = note
    return note


def _has_gpu():
    try:
        import bpy

        prefs = bpy.context.preferences.addons["cycles"].preferences
        return prefs.compute_device_type not in ("", "NONE")
    except (KeyError, AttributeError):
        return False


class RenderError(Exception):
    """A frame that did not render or was not written whole (exit status 1)."""


# --- is a written image whole? (Blender reports a render finished when the disk was full) -----------------------

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXR_MAGIC = b"\x76\x2f\x31\x01"
EXR_TILED_DEEP_OR_MULTIPART = 0x200 | 0x800 | 0x1000      # bits of the version word
EXR_LINES_PER_BLOCK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}   # by compression
EXR_HEADER_LIMIT = 1 << 20


def png_problem(data):
    """Why ``data`` is not a whole PNG (every chunk's CRC, the IEND chunk at the end), or None."""
    if not data.startswith(PNG_SIGNATURE):
        return "no PNG signature"
    at = len(PNG_SIGNATURE)
    while at + 12 <= len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        end = at + 12 + length
        if end > len(data):
            return f"cut inside its {kind.decode('latin-1')} chunk"
        if zlib.crc32(data[at + 4:end - 4]) != struct.unpack(">I", data[end - 4:end])[0]:
            return f"its {kind.decode('latin-1')} chunk fails its CRC"
        if kind == b"IEND":
            return None if end == len(data) else "bytes after its IEND chunk"
        at = end
    return "cut before its IEND chunk"


def jpeg_problem(data):
    if not data.startswith(b"\xff\xd8"):
        return "no JPEG start-of-image marker"
    return None if data.endswith(b"\xff\xd9") else "cut before its end-of-image marker"


def exr_problem(stream, size):
    """Why the single-part scanline OpenEXR in ``stream`` (``size`` bytes) is not whole (its header, its offset
    table, its last block), or None; a layout Blender's single-layer EXR does not have is not checked."""
    head = stream.read(min(size, EXR_HEADER_LIMIT))
    if not head.startswith(EXR_MAGIC):
        return "no OpenEXR magic number"
    if len(head) < 8:
        return "cut inside its header"
    if int.from_bytes(head[4:8], "little") & EXR_TILED_DEEP_OR_MULTIPART:
        return None
    at, attributes = 8, {}
    while True:
        name_end = head.find(b"\0", at)
        if name_end < 0:
            return "cut inside its header"
        if name_end == at:
            break
        type_end = head.find(b"\0", name_end + 1)
        if type_end < 0 or type_end + 5 > len(head):
            return "cut inside its header"
        length = int.from_bytes(head[type_end + 1:type_end + 5], "little")
        value_end = type_end + 5 + length
        if value_end > len(head):
            return "cut inside its header"
        attributes[head[at:name_end]] = head[type_end + 5:value_end]
        at = value_end
    compression, window = attributes.get(b"compression", b""), attributes.get(b"dataWindow", b"")
    if len(compression) != 1 or len(window) != 16:
        return "no compression or data window in its header"
    lines = EXR_LINES_PER_BLOCK.get(compression[0])
    if lines is None:
        return None
    _, y_min, _, y_max = struct.unpack("<4i", window)
    blocks = -(-(y_max - y_min + 1) // lines)
    stream.seek(at + 1)
    table = stream.read(8 * blocks)
    if len(table) < 8 * blocks:
        return "cut inside its offset table"
    offsets = struct.unpack(f"<{blocks}Q", table)
    last = max(offsets)
    if min(offsets) < at + 1 + 8 * blocks or last + 8 > size:
        return "its offset table points past its end (cut, or never filled in)"
    stream.seek(last + 4)
    length = int.from_bytes(stream.read(4), "little")
    return None if last + 8 + length <= size else "cut inside its last block"


def image_problem(path, file_format):
    """Why the image at ``path`` is not whole, or None."""
    size = os.path.getsize(path)
    if size == 0:
        return "empty"
    with open(path, "rb") as stream:
        if file_format == "exr":
            return exr_problem(stream, size)
        data = stream.read()
    return png_problem(data) if file_format == "png" else jpeg_problem(data)


def check_written(path, file_format, what):
    """RenderError naming ``what`` unless ``path`` holds a whole image."""
    if not os.path.isfile(path):
        raise RenderError(f"{what} was not written; {UNCHANGED}")
    try:
        problem = image_problem(path, file_format)
    except OSError as error:
        raise RenderError(f"{what}: cannot read it back ({error.strerror or error})") from None
    if problem is not None:
        raise RenderError(f"{what} was written incomplete ({problem}), a full disk or a file size limit?; {UNCHANGED}")


# --- signals: the run ends at once, with nothing of its own left behind ------------------------------------------

class Stop:
    """SIGINT and SIGTERM end the run from a thread, within milliseconds whatever the main thread is in (a
    render holds no Python lock but runs no Python either; an exception raised in one of Blender's Python
    callbacks would be printed and swallowed): Python writes the signal's number on the wakeup socket, the
    thread removes the run's private folder and Blender's session folder (its normal exit removes that) and
    ends the process with status 128 + signum. The main thread holds ``lock`` while it makes the private
    folder and while it moves the finished frames into place, so a signal then waits for it."""

    def __init__(self):
        self.lock = threading.Lock()
        self.stage = None
        self.blender_temp = None
        self.made = []                  # the folders made for --out, removed if the run ends before its frames land
        self.published = False

    def start(self):
        import socket

        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda signum, frame: None)    # a Python handler, so Python wakes the thread
        if hasattr(signal, "SIGXFSZ"):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)        # past a file size limit the write fails, not the run
        self.stderr = os.dup(2)         # the run's stderr, whatever a render has made of descriptor 2
        self.wakeup, wake = socket.socketpair()                  # (a socket: what Windows takes too)
        wake.setblocking(False)
        self._wake = wake
        signal.set_wakeup_fd(wake.fileno(), warn_on_full_buffer=False)
        threading.Thread(target=self._watch, daemon=True).start()
        with self.lock:
            tempfile.gettempdir()       # its first call writes a probe file there, which an exit would leave

    def _watch(self):
        while True:
            for signum in self.wakeup.recv(64):
                if signum in (signal.SIGINT, signal.SIGTERM):
                    self._end(signum)

    def _end(self, signum):
        with self.lock:
            try:
                for folder in (self.stage, self.blender_temp):
                    # the abandoned render may still be writing a frame into it: again, a little later, until gone
                    for _ in range(20 if folder else 0):
                        shutil.rmtree(folder, ignore_errors=True)
                        if not os.path.lexists(folder):
                            break
                        time.sleep(0.025)
                if not self.published:
                    remove_empty(self.made)
                outcome = "after this run's frames were moved into --out" if self.published else UNCHANGED
                os.write(self.stderr, f"error: interrupted ({signal.Signals(signum).name}); {outcome}\n".encode())
            finally:            # (a closed stderr, as when the caller has gone, must not keep the run going)
                os._exit(128 + signum)


def render_frames(stop, scene, args, prefix):
    """Render every frame into the run's private folder, each checked whole; returns their file names."""
    import bpy

    frames = args.frames if args.frames is not None else [scene.frame_current]
    out = os.path.abspath(args.out)
    names = []
    for index, frame in enumerate(frames, 1):
        started = time.perf_counter()
        scene.frame_set(frame)
        name = f"{prefix}_{frame:04d}{EXTENSIONS[args.format]}"
        path = os.path.join(stop.stage, name)
        scene.render.filepath = path
        scene.render.use_file_extension = False
        with kept_apart(stop.lock, 2) as printed:
            try:
                result = bpy.ops.render.render(write_still=True)
            except RuntimeError as error:      # (a JPEG that cannot be written whole: Blender raises)
                result = blender_reason(error)
        if "FINISHED" not in result:
            raise RenderError(f"frame {frame} did not render or was not written ({result}); {UNCHANGED}")
        printed.release()
        check_written(path, args.format, f"frame {frame}")
        names.append(name)
        print(f"frame {frame} ({index}/{len(frames)}) {time.perf_counter() - started:.2f} s -> "
              f"{os.path.join(out, name)}", flush=True)
    return names


def publish(stop, names, out):
    """Move the finished frames from the run's private folder into ``out`` together (a signal waits until they
    all are)."""
    folders = [name for name in names if os.path.isdir(os.path.join(out, name))]
    if folders:
        raise RenderError(f"--out: {os.path.join(out, folders[0])} is a folder; {UNCHANGED}")
    with stop.lock:
        for name in names:
            os.replace(os.path.join(stop.stage, name), os.path.join(out, name))
        stop.published = True


class kept_apart:
    """Collect what C code writes on descriptors ``fds`` inside the block (Blender's own lines about an error,
    which would stand beside the run's one ``error:`` line); ``release()`` writes it out where it was going.
    The unnamed temporary files are made under ``lock`` (Stop's), so an exit never leaves one with a name."""

    def __init__(self, lock, *fds):
        self.lock, self.fds = lock, fds

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        with self.lock:
            self.sinks = [tempfile.TemporaryFile() for _ in self.fds]
        self.saved = [os.dup(fd) for fd in self.fds]
        for fd, sink in zip(self.fds, self.sinks):
            os.dup2(sink.fileno(), fd)
        return self

    def __exit__(self, *exc):
        for fd, copy in zip(self.fds, self.saved):
            os.dup2(copy, fd)
            os.close(copy)

    def release(self):
        for fd, sink in zip(self.fds, self.sinks):
            sink.seek(0)
            os.write(fd, sink.read())
            sink.close()


def blender_reason(error):
    """The reason in a RuntimeError of ``bpy.ops`` ("Error: ..." lines), on one line."""
    return " ".join(str(error).replace("Error: ", "").split())


def open_blend(stop, bpy, path):
    """Open ``path``; ArgumentError with Blender's reason (its own lines about it kept out of the one error line)."""
    with kept_apart(stop.lock, 1, 2) as printed:
        try:
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
            failure = None
        except RuntimeError as error:
            failure = blender_reason(error)
    if failure is not None:
        raise ArgumentError(f"blend: Blender cannot open {path!r} ({failure})")
    printed.release()


def script_arguments(argv):
    """(the script's arguments, run inside the Blender binary?) from ``sys.argv``.

    Inside Blender (``blender -b FILE -P render.py -- ARGS``) the script's arguments follow
    ``--``, which comes after Blender's own (at least ``-P render.py``); through the bpy
    module the file comes first, then the arguments, with or without a ``--`` between them
    (``python render.py FILE ARGS``, ``python render.py FILE -- ARGS``)."""
    if "--" not in argv:
        return list(argv[1:]), False
    dash = argv.index("--")
    if dash == 2 and not argv[1].startswith("-"):
        return [argv[1], *argv[3:]], False
    return list(argv[dash + 1:]), True


def fail(error):
    print(f"error: {error}", file=sys.stderr, flush=True)
    return 2 if isinstance(error, ArgumentError) else 1


def main(argv=None):
    argv = sys.argv if argv is None else argv
    stop = Stop()
    stop.start()
    script_args, inside_blender = script_arguments(argv)
    try:
        args = parse(script_args, need_blend=not inside_blender)
        out, made = check_out(args.out)
        stop.made = made
    except ArgumentError as error:
        return fail(error)
    status = 1
    try:
        with stop.lock:
            try:
                stop.stage = tempfile.mkdtemp(prefix=STAGE_PREFIX, dir=out)
            except OSError as error:
                raise ArgumentError(f"--out: cannot write in {args.out!r} ({error.strerror or error})") from None
        status = render(stop, args, out, inside_blender)
    except (ArgumentError, RenderError) as error:
        status = fail(error)
    except OSError as error:
        status = fail(RenderError(f"--out: {error}"))
    finally:
        with stop.lock:
            if stop.stage:
                shutil.rmtree(stop.stage, ignore_errors=True)
            stop.stage = None
            if status:
                remove_empty(made)
    return status


def render(stop, args, out, inside_blender):
    """Open (or take) the file, set it up, render the frames into the run's private folder, publish them."""
    with stop.lock:     # a signal waits until Blender's session folder, made as bpy loads, is known
        import bpy

        stop.blender_temp = bpy.app.tempdir
    if not inside_blender:
        open_blend(stop, bpy, args.blend)
    elif not bpy.data.filepath:
        raise ArgumentError("no .blend loaded; run blender -b FILE.blend -P render.py -- ...")
    scene = bpy.context.scene
    configure(scene, args)
    prefix = args.prefix or os.path.splitext(os.path.basename(bpy.data.filepath))[0] or "render"
    if args.night_view:
        print(apply_night_view(scene, args.display_white, stop.stage, rods=not args.no_rods), flush=True)
    publish(stop, render_frames(stop, scene, args, prefix), out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
