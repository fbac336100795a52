"""Single-channel float EXR read/write through OpenImageIO (it ships with Blender).

Floor maps follow the layout of APPARATUS.md: a 2-D float array, row 0 at +y,
column 0 at -x, seen from above, values in W/m^2 per W of flame flux.

Writes are atomic (a temporary file in the same folder, then ``os.replace``), so an
interrupted run never leaves a half-written map.
"""
import importlib.util
import os
import sys

import numpy as np

from .atomic import replacing_file
from .errors import InputError


def _oiio():
    try:
        import OpenImageIO
    except ImportError:
        # The pip `bpy` module bundles OpenImageIO's Python binding in its own
        # site-packages folder; inside Blender it is already on sys.path.
        spec = importlib.util.find_spec("bpy")
        if spec is None or spec.origin is None:
            raise
        version_dirs = [d for d in os.listdir(os.path.dirname(spec.origin)) if d[:1].isdigit()]
        for version in version_dirs:
            bundled = os.path.join(os.path.dirname(spec.origin), version, "python", "lib",
                                   f"python{sys.version_info[0]}.{sys.version_info[1]}", "site-packages")
            if os.path.isdir(os.path.join(bundled, "OpenImageIO")) and bundled not in sys.path:
                sys.path.append(bundled)
        import OpenImageIO
    return OpenImageIO


def write_exr(path, image, half=False):
    """Write a 2-D array (H, W) or (H, W, C) as EXR; float32 unless ``half``."""
    oiio = _oiio()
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
    """Read an image as float32 (H, W) for one channel, else (H, W, C)."""
    oiio = _oiio()
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise InputError(f"{path}: not a readable image ({oiio.geterror().strip()})")
    spec = inp.spec()
    data = inp.read_image(format=oiio.FLOAT)
    inp.close()
    if data is None:
        raise InputError(f"{path}: cannot read pixels")
    array = np.asarray(data, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return array[:, :, 0] if spec.nchannels == 1 else array
