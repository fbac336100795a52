"""IES LM-63 photometric files for Caustic Cone profiles.

What is written (LM-63-2002): photometric type C, ``TILT=NONE`` on its own line
after the keyword lines, vertical angles 0..180 degrees (0 = straight down), one
horizontal angle (a radially symmetric light), absolute photometry (lumens per
lamp = -1), units type 2 (metres), CR LF line endings, at most 10 numbers a line.

Conversion (the only place it happens; ``core.units`` holds the constant):

    candela = I [W/sr per W of flame flux] * flame_power [W] * 683 lm/W

so a file written for ``flame_power_w`` reads back to the same profile; the power
is recorded in the ``[_FLAME_POWER_W]`` keyword. A file without that keyword (a
foreign luminaire) is read with the power given to ``read_ies`` (default 1 W).

What is read: every LM-63 edition Blender's IES Texture node renders, read the way
Cycles reads it (``intern/cycles/util/ies.cpp``), which finds the ``TILT=`` line
and takes everything before it as header:

* Header. The first line may name the edition: ``IESNA:LM-63-1995``,
  ``IESNA:LM-63-2002`` (also ``IESNA: LM-63-2002``), ``IESNA91``, Radiance's
  ``IESNA94``-style ``IESNAyy``, ``IES:LM-63-2019``; a file without one is an
  LM-63-1986 file, whose header lines are free text. ``[KEYWORD] value`` lines are
  kept as keywords; any other header line (1986 free text, Radiance's ``GEOM=`` or
  ``SCCSid`` lines) is kept as an ``[OTHER]`` keyword, the lines after it as
  ``[MORE]``, so a read file written again keeps its header text.
* ``TILT=NONE``; ``TILT=INCLUDE`` (lamp-to-luminaire geometry, the count of tilt
  angles, the angles, the multiplying factors: read, checked, kept in
  ``provenance['ies_tilt']``, not applied); ``TILT=<file>`` (the name is kept in
  ``provenance['ies_tilt_file']``, the file is not read). Tilt factors are the
  change of a lamp's output with the tilt of the whole luminaire from its
  photometric position; a Caustic Cone hangs in that position, and Cycles skips
  the table too (its light and a Caustic Cone read from the same file match).
* Candela = the file's candela x the candela multiplier x the ballast factor x the
  ballast-lamp photometric factor, as Cycles multiplies them (LM-63-1986 to
  -1995 define the third factor; LM-63-2002 calls the field "future use", normally
  1). LM-63-2019 made that field the *file generation type* (1.00001, 1.10000 ...),
  a code, not a factor: it is not applied to an LM-63-2019 file, while Cycles 5.0
  still multiplies it in, so Cycles renders such a file by that code brighter
  (10 % for 1.10000); ``provenance['ies_factors']`` records what was applied.
  Numbers of lamps and lumens per lamp do not scale candela (Cycles ignores them).
* Photometric type C only (type B and A files are refused by name; Cycles renders
  type B, but a radially symmetric profile is defined around type C's vertical axis).
* Vertical angles 0..180, 0..90 or 90..180 (also any increasing range inside
  0..180): outside the range the light is dark, as in Cycles. Horizontal angles
  one, 0..90, 0..180, 90..270 or 0..360 degrees (also 0..360 minus its last step,
  which Cycles closes to 360): they are mirrored to the full circle as type C
  symmetry says and averaged over azimuth (the trapezoid mean over the circle, which
  is the mean of Cycles' periodic cubic interpolation for evenly spaced planes),
  because a Caustic Cone is radially symmetric.
* Between the vertical angles: a file this module wrote (it carries
  ``[_FLAME_POWER_W]``) holds the samples of a piecewise-linear profile and reads
  back to exactly that profile. Any other file is read as Cycles reads it: the
  Catmull-Rom cubic through the values (:func:`cycles_vertical_curve`), sampled every
  ``CUBIC_STEP_DEG`` degrees. Coarse files differ a lot between the two readings (the
  LM-63-2002 example, 22.5 deg steps: 9 % on a floor read linearly, measured by
  ``python -m caustic_cones.blender.measure.ies_check``), and a Caustic Cone from a file
  should light a scene as Blender's own IES light of that file does.
* The numbers after the header are parted by spaces, line breaks or commas. Text
  after the last candela value (some generators end with ``END``) is ignored, as
  Cycles ignores it; more numbers than the counts announce are refused.

Malformed files raise :class:`InputError` naming the problem.
"""
import math
import re

import numpy as np

from . import checks
from .atomic import write_text
from .errors import InputError
from .profile import CausticConeProfile
from .units import LUMENS_PER_WATT

# An IES file is a few kB to a few hundred (thousands of candela values): 16 MB is past any photometric file
MAX_IES_BYTES = 16 << 20

HEADER = "IESNA:LM-63-2002"
# Cycles turns candela into its light units with 4 pi / 177.83 (the luminous efficacy of D65,
# ``intern/cycles/util/ies.cpp``): a point light of power P whose Emission strength is an IES
# Texture node has the radiant intensity P / (4 pi) * candela * 4 pi / 177.83 = P * candela / 177.83
# W/sr. A Caustic Cone read from the same file has candela / 683 W/sr per W of flame flux, so the
# plain light matches it at P = 177.83 / 683 = 0.2604 W per W of flame (measured on real files:
# tests/blender/light/test_ies_cycles.py).
CYCLES_IES_CANDELA_FACTOR = 0.0706650768394
CYCLES_IES_WATTS_PER_FLAME_WATT = 4.0 * math.pi / (LUMENS_PER_WATT * CYCLES_IES_CANDELA_FACTOR)
_NEWLINE = "\r\n"
_VALUES_PER_LINE = 10
_DEFAULT_KEYWORDS = (("TEST", "Caustic Cones profile"), ("TESTLAB", "Caustic Cones"),
                     ("ISSUEDATE", "n/a"), ("MANUFAC", "Caustic Cones"))
_PROFILE_KEYWORDS = ("_FIXTURE", "_FILL", "_HEIGHT_M", "_APEX_OFFSET_M", "_SOURCE_RADIUS_M", "_FLAME_POWER_W")
# Angles closer than this (degrees) to the hemisphere edge bound the zero half of a half-range file.
_EDGE_STEP_DEG = 1e-6
# Foreign files are resampled along Cycles' cubic between their vertical angles at this step (degrees).
CUBIC_STEP_DEG = 0.25


def _number(value):
    return f"{value:.7g}"


def _angle(value):
    # Enough digits for the 1e-6 degree edge of a part-range profile (90 and 90.000001 stay apart).
    return f"{value:.10g}"


def _wrap(values, form=_number):
    values = list(values)
    return [" ".join(form(v) for v in values[i:i + _VALUES_PER_LINE])
            for i in range(0, len(values), _VALUES_PER_LINE)]


def ies_text(profile, flame_power_w=1.0):
    """The LM-63-2002 text of ``profile`` at ``flame_power_w`` watts of flame flux."""
    if not (math.isfinite(flame_power_w) and flame_power_w > 0):
        raise ValueError(f"IES: flame power {flame_power_w} W must be > 0")
    keywords = [tuple(k) for k in profile.provenance.get("ies_keywords", _DEFAULT_KEYWORDS)]
    own = {"_FIXTURE": profile.fixture or None,
           "_FILL": None if profile.fill is None else _number(profile.fill),
           "_HEIGHT_M": None if profile.height is None else _number(profile.height),
           "_APEX_OFFSET_M": _number(profile.apex_offset),
           "_SOURCE_RADIUS_M": _number(profile.source_radius),
           "_FLAME_POWER_W": _number(flame_power_w)}
    lines = [HEADER]
    lines += [f"[{key}] {value}".rstrip() for key, value in keywords]
    lines += [f"[{key}] {value}" for key, value in own.items() if value is not None]
    lines.append("TILT=NONE")
    # A negative width and length declare a circular luminous opening of that diameter (LM-63-2002).
    opening = _number(-2.0 * profile.source_radius) if profile.source_radius > 0 else "0"
    lines.append(" ".join(["1", "-1", "1", str(profile.theta.size), "1", "1", "2", opening, opening, "0"]))
    lines.append(f"1 1 {_number(flame_power_w)}")
    lines += _wrap(np.degrees(profile.theta), _angle)
    lines.append("0")
    lines += _wrap(profile.intensity * flame_power_w * LUMENS_PER_WATT)
    return _NEWLINE.join(lines) + _NEWLINE


def write_ies(profile, path, flame_power_w=1.0):
    """Write ``profile`` as an IES file, atomically."""
    write_text(path, ies_text(profile, flame_power_w), encoding="ascii", newline="")


def read_ies(path, flame_power_w=1.0):
    """Read an IES file into a profile; errors name the file."""
    try:
        text = checks.read_bounded(path, MAX_IES_BYTES, "IES file").decode("latin-1")
    except OSError as error:
        raise InputError(f"{path}: cannot read IES file ({error.strerror or error})") from None
    try:
        return parse_ies(text, flame_power_w)
    except InputError as error:
        raise InputError(f"{path}: {error}") from None


_EDITION = re.compile(r"^IES(?:NA)?\s*:?\s*(?:LM-63-)?(\d{2}(?:\d{2})?)\b", re.IGNORECASE)
_KEYWORD = re.compile(r"^\[([^\]]+)\]\s*(.*)$")
_TILT = re.compile(r"^TILT\s*=\s*(.*)$", re.IGNORECASE)
_TYPE_NAMES = {1: "C", 2: "B", 3: "A"}
_TYPE_C = ("type C (1) is read: vertical angles from the luminaire's downward axis, horizontal angles "
           "around it - the photometry of a hanging lamp and of a radially symmetric profile")


def edition(first_line):
    """The LM-63 edition a file's first line names ('1991', '1995', '2002', '2019', ...), or '1986' if none."""
    match = _EDITION.match(first_line.strip())
    if not match:
        return "1986"
    year = match.group(1)
    return year if len(year) == 4 else ("19" if int(year) > 50 else "20") + year


def _header(lines):
    """(keywords, tilt line index): [KEYWORD] lines and free text before the TILT= line."""
    keywords = []
    first = 1 if lines and edition(lines[0]) != "1986" else 0
    for index in range(first, len(lines)):
        line = lines[index].strip()
        if _TILT.match(line):
            return keywords, index
        match = _KEYWORD.match(line)
        if match:
            keywords.append((match.group(1).strip().upper(), match.group(2).strip()))
        elif line:
            previous_free = keywords and keywords[-1][0] in ("OTHER", "MORE") and index > first \
                and not _KEYWORD.match(lines[index - 1].strip()) and lines[index - 1].strip()
            keywords.append(("MORE" if previous_free else "OTHER", line))
    raise InputError("IES: missing the TILT= line after the header")


class _Numbers:
    """The numbers after the TILT= line, read one at a time; errors name the line and what was expected."""

    def __init__(self, lines, start):
        self.tokens = [(index + 1, token) for index in range(start, len(lines))
                       for token in lines[index].replace(",", " ").split()]
        self.position = 0

    def take(self, what):
        if self.position >= len(self.tokens):
            raise InputError(f"IES: the file ends before the {what}")
        line, token = self.tokens[self.position]
        try:
            value = float(token)
        except ValueError:
            raise InputError(f"IES: line {line}: {token!r} is not a number (expected the {what})") from None
        if not math.isfinite(value):
            raise InputError(f"IES: line {line}: the {what} {token!r} is not finite")
        self.position += 1
        return value

    def take_many(self, count, what):
        return np.array([self.take(what) for _ in range(count)], dtype=np.float64)

    def count(self, what, minimum):
        value = self.take(what)
        if value != int(value) or value < minimum:
            raise InputError(f"IES: the {what} must be a whole number >= {minimum}, got {value:g}")
        return int(value)

    def check_end(self, counts):
        """Text after the last value is ignored (as Cycles does); another number means the counts are wrong."""
        for line, token in self.tokens[self.position:]:
            try:
                float(token)
            except ValueError:
                continue
            raise InputError(f"IES: wrong count of values: {counts} announce fewer numbers than the file has "
                             f"(line {line} holds more)")


def _tilt(value, numbers):
    """provenance entries for the TILT= value; TILT=INCLUDE's table is read and checked."""
    value = value.strip()
    if value.upper() == "NONE":
        return {}
    if value.upper() != "INCLUDE":
        return {"ies_tilt_file": value}
    geometry = numbers.count("TILT=INCLUDE lamp-to-luminaire geometry", 1)
    count = numbers.count("TILT=INCLUDE number of tilt angles", 1)
    angles = numbers.take_many(count, "TILT=INCLUDE tilt angles")
    factors = numbers.take_many(count, "TILT=INCLUDE tilt multiplying factors")
    if (np.diff(angles) <= 0).any() or (factors < 0).any():
        raise InputError("IES: TILT=INCLUDE angles must increase and its factors be >= 0")
    return {"ies_tilt": {"lamp_to_luminaire_geometry": geometry, "angles_deg": angles.tolist(),
                         "factors": factors.tolist(), "applied": False}}


def parse_ies(text, flame_power_w=1.0):
    """Parse LM-63 text into a CausticConeProfile (see the module docstring)."""
    lines = text.splitlines()
    if not lines or not text.strip():
        raise InputError("IES: empty file")
    year = edition(lines[0])
    keywords, tilt_index = _header(lines)
    numbers = _Numbers(lines, tilt_index + 1)
    provenance = _tilt(_TILT.match(lines[tilt_index].strip()).group(1), numbers)

    numbers.take("number of lamps")
    numbers.take("lumens per lamp")
    multiplier = numbers.take("candela multiplier")
    n_vertical = numbers.count("number of vertical angles", 2)
    n_horizontal = numbers.count("number of horizontal angles", 1)
    photometric_type = numbers.take("photometric type")
    if photometric_type != 1:
        name = _TYPE_NAMES.get(int(photometric_type), "unknown") if photometric_type == int(photometric_type) \
            else "unknown"
        raise InputError(f"IES: photometric type {photometric_type:g} ({name}) is not supported; only {_TYPE_C}")
    numbers.take("units type")
    for what in ("luminous width", "luminous length", "luminous height"):
        numbers.take(what)
    ballast = numbers.take("ballast factor")
    third = numbers.take("ballast-lamp photometric factor" if year < "2019" else "file generation type")
    numbers.take("input watts")
    vertical = numbers.take_many(n_vertical, "vertical angles")
    horizontal = numbers.take_many(n_horizontal, "horizontal angles")
    candela = numbers.take_many(n_vertical * n_horizontal, "candela values").reshape(n_horizontal, n_vertical)
    numbers.check_end(f"{n_vertical} vertical x {n_horizontal} horizontal angles")

    ballast_lamp = third if year < "2019" else 1.0
    factor = multiplier * ballast * ballast_lamp
    provenance["ies_standard"] = f"LM-63-{year}"
    provenance["ies_factors"] = {"candela_multiplier": multiplier, "ballast_factor": ballast,
                                 "ballast_lamp_photometric_factor": ballast_lamp, "applied": factor}
    if year >= "2019":
        provenance["ies_factors"]["file_generation_type"] = third
    if not factor > 0:
        raise InputError(f"IES: candela multiplier x ballast factor x ballast-lamp factor = {factor:g}: the lamp "
                         "emits no light")
    candela = candela * factor
    if (candela < 0).any():
        raise InputError("IES: negative candela value")
    if not candela.any():
        raise InputError("IES: every candela value is 0: the lamp emits no light")
    if (np.diff(vertical) <= 0).any() or (n_horizontal > 1 and (np.diff(horizontal) <= 0).any()):
        raise InputError("IES: angles must increase strictly")
    if vertical[0] < 0 or vertical[-1] > 180:
        raise InputError(f"IES: vertical angles {vertical[0]:g}..{vertical[-1]:g} are outside 0..180")

    mean_candela = _azimuthal_mean(horizontal, candela)
    fields = {key: value for key, value in keywords if key in _PROFILE_KEYWORDS}
    if "_FLAME_POWER_W" in fields:       # written by write_ies: the samples of a piecewise-linear profile
        provenance["ies_interpolation"] = "linear"
    else:                                # any other file: between its angles as Cycles reads it
        provenance["ies_interpolation"] = "cubic (Cycles)"
        vertical, mean_candela = cycles_vertical_curve(vertical, mean_candela)
    vertical, mean_candela = _full_range(vertical, mean_candela)

    provenance["ies_keywords"] = [[key, value] for key, value in keywords if key not in _PROFILE_KEYWORDS]
    try:
        power = float(fields.get("_FLAME_POWER_W", flame_power_w))
        profile_fields = dict(
            fixture=fields.get("_FIXTURE", ""),
            fill=float(fields["_FILL"]) if "_FILL" in fields else None,
            height=float(fields["_HEIGHT_M"]) if "_HEIGHT_M" in fields else None,
            apex_offset=float(fields.get("_APEX_OFFSET_M", 0.0)),
            source_radius=float(fields.get("_SOURCE_RADIUS_M", 0.0)))
    except ValueError as error:
        raise InputError(f"IES: a Caustic Cones keyword is not a number ({error})") from None
    if not (math.isfinite(power) and power > 0):
        raise InputError(f"IES: flame power {power} W must be a finite number > 0")
    provenance["ies_flame_power_w"] = power      # candela / 683 / this = the profile's W/sr per W of flame
    try:
        return CausticConeProfile(theta=np.radians(vertical), intensity=mean_candela / LUMENS_PER_WATT / power,
                                  provenance=provenance, **profile_fields)
    except ValueError as error:
        raise InputError(f"IES: {error}") from None


def cycles_vertical_curve(vertical, candela, step_deg=CUBIC_STEP_DEG):
    """(angles, candela) sampling Cycles' interpolation of one plane between its vertical angles.

    ``kernel/svm/ies.h``: on the segment from angle v_i to v_i+1 at fraction t, the
    Catmull-Rom cubic of the values at indices i-1, i, i+1, i+2 (index 1 for i-1 at
    the first angle, the last index for i+2 past it), whatever the angles' spacing,
    and never below zero. Each segment is cut into pieces of at most ``step_deg``
    degrees; the file's own angles and values are kept.
    """
    values = np.asarray(candela, dtype=np.float64)
    count = len(values)
    angles, samples = [vertical[:1]], [values[:1]]
    for i in range(count - 1):
        a = values[1 if i == 0 else i - 1]
        b, c = values[i], values[i + 1]
        d = values[min(i + 2, count - 1)]
        pieces = max(1, int(math.ceil((vertical[i + 1] - vertical[i]) / step_deg)))
        t = np.arange(1, pieces + 1) / pieces
        cubic = 0.5 * (((d + 3.0 * (b - c) - a) * t + (2.0 * a - 5.0 * b + 4.0 * c - d)) * t + (c - a)) * t + b
        angles.append(vertical[i] + t * (vertical[i + 1] - vertical[i]))
        samples.append(np.maximum(cubic, 0.0))
    return np.concatenate(angles), np.concatenate(samples)


def _full_circle(horizontal, candela):
    """Horizontal angles and rows mirrored to 0..360 degrees as type C symmetry says (and as Cycles does)."""
    h = list(horizontal)
    rows = list(candela)
    if h[0] == 90.0:                     # a 90..270 file: the same planes, turned
        h = [angle - 90.0 for angle in h]
    if h[0] != 0.0:
        raise InputError(f"IES: horizontal angles must start at 0 or 90 degrees, got {horizontal[0]:g}")
    for edge in (90.0, 180.0):           # a quadrant, then a half: mirror about the last plane
        if h[-1] == edge:
            count = len(h)
            for index in range(count - 2, -1, -1):
                h.append(2 * edge - h[index])
                rows.append(rows[index])
    if h[-1] != 360.0:
        gap = 360.0 - h[-1]
        if not (np.isclose(gap, h[-1] - h[-2]) or np.isclose(gap, h[1] - h[0])):
            raise InputError(f"IES: horizontal angles 0..{horizontal[-1]:g} cover neither one plane, a quadrant, "
                             f"a half nor the full circle")
        h.append(360.0)
        rows.append(rows[0])
    return np.array(h), np.array(rows)


def _azimuthal_mean(horizontal, candela):
    """Mean over azimuth of candela[h, v]: the trapezoid rule over the full circle of mirrored planes."""
    if len(horizontal) == 1:
        return candela[0]
    h, rows = _full_circle(horizontal, candela)
    spans = np.diff(h)
    weights = np.zeros(len(h))
    weights[:-1] += spans / 2
    weights[1:] += spans / 2
    return weights @ rows / weights.sum()


def _full_range(vertical, candela):
    """Extend a part range (e.g. 0..90 or 90..180) to 0..180 with zeros outside it (dark there, as in Cycles)."""
    if vertical[0] > 0:
        vertical = np.concatenate([[0.0, vertical[0] - _EDGE_STEP_DEG], vertical])
        candela = np.concatenate([[0.0, 0.0], candela])
    if vertical[-1] < 180:
        vertical = np.concatenate([vertical, [vertical[-1] + _EDGE_STEP_DEG, 180.0]])
        candela = np.concatenate([candela, [0.0, 0.0]])
    return vertical, candela
