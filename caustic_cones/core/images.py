"""Reading 8-bit photographs and video frames (OpenCV), refusing damaged files by name.

OpenCV decodes a truncated JPEG without an error: libjpeg prints "Premature end of JPEG
file" and fills the missing rows with grey, which a bracket check then blames on the
exposures and a flicker series takes for a flash. A JPEG must therefore end with its
end-of-image marker (FF D9) in its last bytes; entropy-coded data cannot hold that pair
(0xFF is stuffed as FF 00 there), so a file cut anywhere in its scan lacks it.
"""
import os

import numpy as np

from . import checks
from .errors import InputError

JPEG_SUFFIXES = (".jpg", ".jpeg")
_JPEG_START, _JPEG_END = b"\xff\xd8", b"\xff\xd9"
_TAIL_BYTES = 4096   # writers may pad after the end marker (some cameras add a few kB)
# a photograph or frame as a file: the rig's 768 px JPEGs are ~100 kB, a camera's raw-size PNG ~100 MB;
# 512 MB is past any 8-bit image OpenCV decodes and keeps a read of /dev/zero from filling the memory
MAX_IMAGE_BYTES = 512 << 20


def read_image(path, what="image"):
    """The file as a uint8 BGR array (H, W, 3); InputError naming the file and the cause."""
    import cv2

    try:
        data = checks.read_bounded(path, MAX_IMAGE_BYTES, what)
    except OSError as error:
        raise InputError(f"{path}: cannot read {what} ({error.strerror or error})") from None
    if not data:
        raise InputError(f"{path}: {what} file is empty")
    if os.fspath(path).lower().endswith(JPEG_SUFFIXES):
        if not data.startswith(_JPEG_START):
            raise InputError(f"{path}: not a JPEG file")
        if _JPEG_END not in data[-_TAIL_BYTES:]:
            raise InputError(f"{path}: JPEG is truncated (no end-of-image marker; {len(data)} bytes)")
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: not a readable {what}")
    return image
