"""IES LM-63-2002 photometric files for Caustic Cone profiles.

What is written: photometric type C, ``TILT=NONE`` on its own line after the
keyword lines, vertical angles 0..180 degrees (0 = straight down), one horizontal
angle (a radially symmetric light), absolute photometry (lumens per lamp = -1),
units type 2 (metres), CR LF line endings, at most 10 numbers per line.

Conversion (the only place it happens; ``core.units`` holds the constant):

    candela = I [W/sr per W of flame flux] * flame_power [W] * 683 lm/W

so a file written for ``flame_power_w`` reads back to the same profile; the power
is recorded in the ``[_FLAME_POWER_W]`` keyword. A file without that keyword (a
foreign luminaire) is read with the power given to ``read_ies`` (default 1 W).

What is read: LM-63-1995/2002 (and 1986 files without the first line), type C,
``TILT=NONE`` only. A half-range file (0..90 or 90..180) is zero in the missing
hemisphere; several horizontal angles are averaged over azimuth (the profile is
radially symmetric). Malformed files raise :class:`InputError` naming the problem.
"""
import math
import re

import numpy as np

from .atomic import write_text
from .errors import InputError
from .profile import CausticConeProfile
from .units import LUMENS_PER_WATT

HEADER = "IESNA:LM-63-2002"
_NEWLINE = "\r\n"
_VALUES_PER_LINE = 10
_DEFAULT_KEYWORDS = (("TEST", "Caustic Cones profile"), ("TESTLAB", "Caustic Cones"),
                     ("ISSUEDATE", "n/a"), ("MANUFAC", "Caustic Cones"))
_PROFILE_KEYWORDS = ("_FIXTURE", "_FILL", "_HEIGHT_M", "_APEX_OFFSET_M", "_SOURCE_RADIUS_M", "_FLAME_POWER_W")
# Angles closer than this (degrees) to the hemisphere edge bound the zero half of a half-range file.
_EDGE_STEP_DEG = 1e-6


def _number(value):
    return f"{value:.7g}"


def _wrap(values):
    values = list(values)
    return [" ".join(_number(v) for v in values[i:i + _VALUES_PER_LINE])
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
    lines += _wrap(np.degrees(profile.theta))
    lines.append("0")
    lines += _wrap(profile.intensity * flame_power_w * LUMENS_PER_WATT)
    return _NEWLINE.join(lines) + _NEWLINE


def write_ies(profile, path, flame_power_w=1.0):
    """Write ``profile`` as an IES file, atomically."""
    write_text(path, ies_text(profile, flame_power_w), encoding="ascii", newline="")


def read_ies(path, flame_power_w=1.0):
    """Read an IES file into a profile; errors name the file."""
    try:
        with open(path, encoding="latin-1", newline="") as stream:
            text = stream.read()
    except OSError as error:
        raise InputError(f"{path}: cannot read IES file ({error.strerror or error})") from None
    try:
        return parse_ies(text, flame_power_w)
    except InputError as error:
        raise InputError(f"{path}: {error}") from None


def parse_ies(text, flame_power_w=1.0):
    """Parse LM-63 text into a CausticConeProfile (see the module docstring)."""
    lines = text.splitlines()
    if not lines:
        raise InputError("IES: empty file")
    start = 1 if lines[0].strip().upper().startswith("IESNA") else 0
    keywords, tilt_index = [], None
    for index in range(start, len(lines)):
        line = lines[index].strip()
        if line.upper().startswith("TILT"):
            tilt_index = index
            break
        match = re.match(r"\[([^\]]+)\]\s*(.*)$", line)
        if match:
            keywords.append((match.group(1).strip().upper(), match.group(2).strip()))
        elif line:
            raise InputError(f"IES: line {index + 1} is neither a [KEYWORD] line nor TILT= ({line[:40]!r})")
    if tilt_index is None:
        raise InputError("IES: missing the TILT= line after the keywords")
    tilt = lines[tilt_index].strip().replace(" ", "").upper()
    if tilt != "TILT=NONE":
        raise InputError(f"IES: only TILT=NONE is supported, found {lines[tilt_index].strip()!r}")

    tokens = []
    for index in range(tilt_index + 1, len(lines)):
        for token in lines[index].replace(",", " ").split():
            try:
                tokens.append(float(token))
            except ValueError:
                raise InputError(f"IES: line {index + 1}: {token!r} is not a number") from None
    if len(tokens) < 13:
        raise InputError(f"IES: expected at least 13 numbers after TILT=NONE, found {len(tokens)}")
    if not all(math.isfinite(t) for t in tokens):
        raise InputError("IES: a number after TILT=NONE is not finite")
    _, _, multiplier, n_vertical, n_horizontal, photometric_type = tokens[:6]
    n_vertical, n_horizontal = int(n_vertical), int(n_horizontal)
    if n_vertical < 2 or n_horizontal < 1:
        raise InputError(f"IES: need >= 2 vertical and >= 1 horizontal angles, got {n_vertical} and {n_horizontal}")
    if int(photometric_type) != 1:
        raise InputError(f"IES: photometric type {int(photometric_type)} is not type C (1)")
    expected = 13 + n_vertical + n_horizontal + n_vertical * n_horizontal
    if len(tokens) != expected:
        raise InputError(f"IES: wrong count of values: {n_vertical} vertical x {n_horizontal} horizontal angles "
                         f"need {expected} numbers after TILT=NONE, found {len(tokens)}")
    data = np.array(tokens[13:], dtype=np.float64)
    vertical = data[:n_vertical]
    horizontal = data[n_vertical:n_vertical + n_horizontal]
    candela = data[n_vertical + n_horizontal:].reshape(n_horizontal, n_vertical) * multiplier
    if (candela < 0).any():
        raise InputError("IES: negative candela value")
    if (np.diff(vertical) <= 0).any() or (n_horizontal > 1 and (np.diff(horizontal) <= 0).any()):
        raise InputError("IES: angles must increase strictly")
    if vertical[0] < 0 or vertical[-1] > 180:
        raise InputError(f"IES: vertical angles {vertical[0]:g}..{vertical[-1]:g} are outside 0..180")

    mean_candela = _azimuthal_mean(horizontal, candela)
    vertical, mean_candela = _full_range(vertical, mean_candela)

    fields = {key: value for key, value in keywords if key in _PROFILE_KEYWORDS}
    others = [[key, value] for key, value in keywords if key not in _PROFILE_KEYWORDS]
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
    if not power > 0:
        raise InputError(f"IES: flame power {power} W must be > 0")
    try:
        return CausticConeProfile(theta=np.radians(vertical), intensity=mean_candela / LUMENS_PER_WATT / power,
                                  provenance={"ies_keywords": others}, **profile_fields)
    except ValueError as error:
        raise InputError(f"IES: {error}") from None


def _azimuthal_mean(horizontal, candela):
    """Mean over azimuth of candela[h, v], trapezoid-weighted over the horizontal angles given."""
    if len(horizontal) == 1:
        return candela[0]
    weights = np.zeros(len(horizontal))
    spans = np.diff(horizontal)
    weights[:-1] += spans / 2
    weights[1:] += spans / 2
    return weights @ candela / weights.sum()


def _full_range(vertical, candela):
    """Extend a half-range (0..90 or 90..180) distribution to 0..180 with zeros in the missing hemisphere."""
    if vertical[0] > 0:
        vertical = np.concatenate([[0.0, vertical[0] - _EDGE_STEP_DEG], vertical])
        candela = np.concatenate([[0.0, 0.0], candela])
    if vertical[-1] < 180:
        vertical = np.concatenate([vertical, [vertical[-1] + _EDGE_STEP_DEG, 180.0]])
        candela = np.concatenate([candela, [0.0, 0.0]])
    return vertical, candela
