"""The exposure time a camera wrote into a JPEG: EXIF ExposureTime (tag 0x829A, a RATIONAL, seconds).

A JPEG's APP1 segment starting ``Exif\\0\\0`` holds a TIFF structure: byte order ("II" little, "MM" big
endian), 42, the offset of IFD0; IFD0's tag 0x8769 points to the Exif sub-IFD, where ExposureTime lives
(some writers put it in IFD0 itself: both are searched). Offsets count from the TIFF header. OpenCV
drops metadata when it decodes, hence this reader (standard library only).
"""
import struct

from ..core.errors import InputError

EXPOSURE_TIME = 0x829A
EXIF_IFD = 0x8769
RATIONAL = 5
LONG = 4


def _segments(data):
    """(marker, payload) of the JPEG's header segments up to the start of the scan."""
    position = 2
    while position + 4 <= len(data):
        if data[position] != 0xFF:
            return
        marker = data[position + 1]
        if marker == 0xDA:      # start of scan: no metadata past here
            return
        length = struct.unpack(">H", data[position + 2:position + 4])[0]
        yield marker, data[position + 4:position + 2 + length]
        position += 2 + length


def _ifd(tiff, offset, order):
    """{tag: (type, count, value-or-offset bytes)} of the IFD at ``offset``."""
    count = struct.unpack(order + "H", tiff[offset:offset + 2])[0]
    entries = {}
    for k in range(count):
        entry = tiff[offset + 2 + 12 * k:offset + 14 + 12 * k]
        if len(entry) < 12:
            raise ValueError("IFD entry past the end")
        tag, kind, number = struct.unpack(order + "HHI", entry[:8])
        entries[tag] = (kind, number, entry[8:12])
    return entries


def exposure_time(path):
    """ExposureTime in seconds from the JPEG at ``path``, or None when it has no EXIF or no such tag.

    InputError naming the file when the EXIF is there but damaged or the time is not positive."""
    try:
        with open(path, "rb") as stream:
            data = stream.read(1 << 20)
    except OSError as error:
        raise InputError(f"{path}: cannot read photograph ({error.strerror or error})") from None
    if not data.startswith(b"\xff\xd8"):
        return None
    for marker, payload in _segments(data):
        if marker != 0xE1 or not payload.startswith(b"Exif\x00\x00"):
            continue
        tiff = payload[6:]
        try:
            order = {b"II": "<", b"MM": ">"}[tiff[:2]]
            ifd0 = _ifd(tiff, struct.unpack(order + "I", tiff[4:8])[0], order)
            tables = [ifd0]
            if EXIF_IFD in ifd0 and ifd0[EXIF_IFD][0] == LONG:
                tables.append(_ifd(tiff, struct.unpack(order + "I", ifd0[EXIF_IFD][2])[0], order))
            for table in tables:
                if EXPOSURE_TIME in table:
                    kind, _, where = table[EXPOSURE_TIME]
                    if kind != RATIONAL:
                        raise ValueError(f"ExposureTime of type {kind}, not RATIONAL")
                    offset = struct.unpack(order + "I", where)[0]
                    numerator, denominator = struct.unpack(order + "II", tiff[offset:offset + 8])
                    if numerator == 0 or denominator == 0:
                        raise InputError(f"{path}: EXIF ExposureTime is {numerator}/{denominator} s "
                                         "(not a positive time)")
                    return numerator / denominator
        except (KeyError, ValueError, struct.error) as error:
            raise InputError(f"{path}: damaged EXIF ({error or 'truncated'})") from None
    return None
