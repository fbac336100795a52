"""Single-channel float EXR read/write through OpenImageIO (Blender ships it; outside, the pinned wheel).

Floor maps follow the layout of APPARATUS.md: a 2-D float array, row 0 at +y,
column 0 at -x, seen from above, values in W/m^2 per W of flame flux.

Writes are atomic (a temporary file in the same folder, then ``os.replace``), so an
interrupted run never leaves a half-written map.
"""
import os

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


def write_exr(path, image, half=False):
    """Write a 2-D array (H, W) or (H, W, C) as EXR; float32 unless ``half``."""
    oiio = _oiio()
    path = os.fspath(path)
    array = np.asarray(image, dtype=np.float32)
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3:
        raise ValueError(f"write_exr: expected a 2-D or 3-D array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"write_exr: refusing to write non-finite values to {path}")
    height, width, channels = array.shape
    with replacing_file(path) as tmp:
        out = oiio.ImageOutput.create(tmp)
        spec = oiio.ImageSpec(width, height, channels, oiio.HALF if half else oiio.FLOAT)
        spec.channelnames = ("Y",) if channels == 1 else tuple("RGBA"[:channels]) if channels <= 4 else spec.channelnames
        spec.attribute("compression", "zip")
        if not out.open(tmp, spec) or not out.write_image(array):
            raise OSError(f"cannot write {path}: {oiio.geterror()}")
        out.close()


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
