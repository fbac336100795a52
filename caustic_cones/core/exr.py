"""Float EXR files: written by this module (numpy and zlib), read through OpenImageIO (Blender ships it;
outside, the pinned wheel).

The writer makes a single-part scanline OpenEXR 2 file (openexr.com, "OpenEXR File Layout"): the magic number
20000630, version 2, a header of the eight required attributes (channels, compression ZIP, dataWindow =
displayWindow = (0, 0)-(W-1, H-1), lineOrder increasing y, pixelAspectRatio 1, screenWindowCenter (0, 0),
screenWindowWidth 1), the offset table (one uint64 file position per chunk), then the chunks: 16 scanlines each,
every scanline its channels in name order (a little-endian 32-bit float, or 16-bit half, per pixel), the
bytes split into even and odd positions, each byte replaced by its difference from the previous one plus 128
(mod 256), deflated (zlib); a chunk that does not shrink is stored as it is, as OpenEXR's own writer does.
Why not OpenImageIO's writer: loading its library costs a fresh `floor-map` process up to a tenth
of its CPU budget, for a few hundred kilobytes of output.

Floor maps follow the layout of APPARATUS.md: a 2-D float array, row 0 at +y,
column 0 at -x, seen from above, values in W/m^2 per W of flame flux.

Writes are atomic (a temporary file in the same folder, then ``os.replace``), so an
interrupted run never leaves a half-written map.
"""
import os
import struct
import zlib

import numpy as np

from .atomic import replacing_file
from .errors import InputError
from .stdio import captured


def _oiio():
    """OpenImageIO's Python binding: Blender's own inside Blender, the pinned wheel (requirements.txt) outside."""
    try:
        import OpenImageIO
    except ImportError:
        raise InputError("EXR files need OpenImageIO: install the pinned requirements "
                         "(pip install -r requirements.txt) or run inside Blender") from None
    return OpenImageIO


EXR_MAGIC = 20000630
EXR_VERSION = 2                   # single-part scanline file, no long names
ZIP_COMPRESSION = 3               # the compression attribute's value for zlib over 16-scanline chunks
ZIP_LINES = 16
ZIP_LEVEL = 4                     # OpenEXR's own default
PIXEL_TYPES = {np.dtype("<f2"): 1, np.dtype("<f4"): 2}     # HALF, FLOAT


def write_exr(path, image, half=False):
    """Write a 2-D array (H, W) or (H, W, C), C <= 4 (channels Y, or R G B A), as EXR; float32 unless ``half``."""
    path = os.fspath(path)
    array = np.asarray(image, dtype=np.float32)
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or not 1 <= array.shape[2] <= 4:
        raise ValueError(f"write_exr: expected a 2-D array or a 3-D one of 1-4 channels, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"write_exr: refusing to write non-finite values to {path}")
    data = _exr_bytes(array.astype("<f2" if half else "<f4"))
    with replacing_file(path) as tmp:
        with open(tmp, "wb") as stream:
            stream.write(data)


def _exr_bytes(array):
    """The EXR file (module docstring) of a (H, W, C) little-endian float16/float32 array."""
    height, width, channels = array.shape
    names = ("Y",) if channels == 1 else tuple("RGBA"[:channels])
    order = sorted(range(channels), key=lambda c: names[c])          # the file's channels are in name order
    pixel_type = PIXEL_TYPES[array.dtype]

    def attribute(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value

    channel_list = b"".join(names[c].encode() + b"\0" + struct.pack("<iB3xii", pixel_type, 0, 1, 1)
                            for c in order) + b"\0"
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = (struct.pack("<ii", EXR_MAGIC, EXR_VERSION)
              + attribute("channels", "chlist", channel_list)
              + attribute("compression", "compression", bytes([ZIP_COMPRESSION]))
              + attribute("dataWindow", "box2i", window)
              + attribute("displayWindow", "box2i", window)
              + attribute("lineOrder", "lineOrder", bytes([0]))
              + attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0))
              + attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
              + attribute("screenWindowWidth", "float", struct.pack("<f", 1.0))
              + b"\0")
    # per scanline, each channel's row of pixels in turn
    lines = np.ascontiguousarray(array[:, :, order].transpose(0, 2, 1)).view(np.uint8).reshape(height, -1)
    chunks = []
    for first in range(0, height, ZIP_LINES):
        raw = lines[first:first + ZIP_LINES].ravel()
        split = np.concatenate([raw[0::2], raw[1::2]])
        split[1:] = np.diff(split) + np.uint8(128)                   # uint8: mod 256
        packed = zlib.compress(split.tobytes(), ZIP_LEVEL)
        chunks.append(struct.pack("<ii", first, min(len(packed), raw.size))
                      + (packed if len(packed) < raw.size else raw.tobytes()))
    offsets, position = [], len(header) + 8 * len(chunks)
    for chunk in chunks:
        offsets.append(position)
        position += len(chunk)
    return header + struct.pack(f"<{len(offsets)}Q", *offsets) + b"".join(chunks)


def read_exr(path):
    """Read an image as float32 (H, W) for one channel, else (H, W, C); InputError naming the file
    and the cause (in one line: the libraries' own messages go into it, not onto stderr)."""
    oiio = _oiio()
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    with captured(2) as printed:
        inp = oiio.ImageInput.open(path)
        spec = data = None
        if inp is not None:
            spec = inp.spec()
            data = inp.read_image(format=oiio.FLOAT)
            inp.close()
        error = oiio.geterror().strip()
    detail = " ".join((error or printed[0]).split())
    if inp is None:
        raise InputError(f"{path}: not a readable image ({detail})")
    if data is None:
        raise InputError(f"{path}: cannot read pixels, the file is damaged or truncated ({detail[:300]})")
    array = np.asarray(data, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return array[:, :, 0] if spec.nchannels == 1 else array
