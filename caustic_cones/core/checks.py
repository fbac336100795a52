"""Checks of the numbers users give (arguments, fields, file contents) and the limits they are held to.

Every check raises :class:`~caustic_cones.core.errors.InputError` with one message style:

    [<file>: ]<field> must be <requirement>, got <value>

so a message names where the number came from (the file, when there is one), which field it is,
what it must be and what it was. A value is a number when it is a real number that is not a bool
(a JSON ``true`` is not 1) and not a string (a TOML ``"1.5"`` is a typo, not a number); Python ints
too large for a float (an ``apex_offset`` of 401 digits) are refused here, not left to overflow later.

The limits below are the project's ranges, each defined once and imported where it is checked.
"""
import math
import numbers
import sys

import numpy as np

from .errors import InputError

FILL_RANGE = (0.0, 1.0)            # the water level as a fraction of the vessel's usable depth
HEIGHT_RANGE_M = (0.0, 10.0)       # mounting height of a lamp above the floor, metres (the hall's roof is 9-12 m)
MAX_TILT_DEG = 89.0                # a floor tilted 90 degrees is a wall the map's frame cannot follow
MAX_TILT = math.radians(MAX_TILT_DEG)
# Refractive indices of real glass and oils lie in 1.3-2.0; above 4 (germanium in the infrared) a vessel
# reflects nearly everything and the traced cone is black, which is never what a description meant.
IOR_RANGE = (1.0, 4.0)
# Lengths read from descriptions (vessel points, radii, offsets): a lamp is a few decimetres, and a
# kilometre is already far past any apparatus while squares of it stay finite in float64.
MAX_LENGTH_M = 1e3
# Render samples per pixel (Cycles, EEVEE): past 65536 a map is converged many times over and takes hours
MAX_RENDER_SAMPLES = 65536
MAX_BOUNCES = 1024               # Cycles' own limit on every bounce count
# Seeds: Mitsuba's sampler takes a 32-bit unsigned one; the flicker series keep to the same range (a seed names
# a series: four billion names are plenty, and a seed of 1e23 is a typo)
MAX_SEED = 2 ** 32 - 1
# The biggest file the pipeline reads whole into memory (profiles, analyses, models, TOML): the largest
# real one is a few MB; 256 MB keeps a read of /dev/zero or a stray video from filling the 24 GB machine.
MAX_READ_BYTES = 256 << 20


def _place(name, source):
    return f"{source}: {name}" if source else str(name)


def _shown(value):
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def fail(name, requirement, value, source=None):
    """Raise the one-line InputError of the house style."""
    raise InputError(f"{_place(name, source)} must be {requirement}, got {_shown(value)}")


def number(name, value, source=None):
    """``value`` as a float: any real number (int, float, numpy scalar) but a bool or a string."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.number)):
        fail(name, "a number", value, source)
    try:
        return float(value)
    except (OverflowError, ValueError):     # an int past the float range; Python's int-to-str digit limit
        raise InputError(f"{_place(name, source)} must be a number within the float range, got an integer of "
                         f"{_digits(value)} digits") from None


def _digits(value):
    try:
        return len(str(abs(int(value))))
    except ValueError:                       # past sys.get_int_max_str_digits()
        return f"more than {sys.get_int_max_str_digits()}"


def finite(name, value, source=None):
    """A finite float."""
    result = number(name, value, source)
    if not math.isfinite(result):
        fail(name, "a finite number", value, source)
    return result


def positive(name, value, source=None, high=None, unit=""):
    """A finite float > 0 (and <= ``high`` when given)."""
    result = number(name, value, source)
    if not (math.isfinite(result) and result > 0 and (high is None or result <= high)):
        fail(name, "a finite number > 0" if high is None else f"a finite number in (0, {high:g}]{unit}", value, source)
    return result


def non_negative(name, value, source=None, high=None, unit=""):
    """A finite float >= 0 (and <= ``high`` when given)."""
    result = number(name, value, source)
    if not (math.isfinite(result) and result >= 0 and (high is None or result <= high)):
        fail(name, "a finite number >= 0" if high is None else f"a finite number in [0, {high:g}]{unit}", value,
             source)
    return result


def in_range(name, value, low, high, source=None, unit=""):
    """A finite float in [low, high]."""
    result = number(name, value, source)
    if not (math.isfinite(result) and low <= result <= high):
        fail(name, f"a finite number in [{low:g}, {high:g}]{unit}", value, source)
    return result


def fill(name, value, source=None):
    return in_range(name, value, *FILL_RANGE, source)


def height(name, value, source=None):
    return in_range(name, value, *HEIGHT_RANGE_M, source, unit=" m")


def count(name, value, low=1, high=None, source=None):
    """An integer in [low, high] (a size: pixels, samples, points). A float with an integer value is
    refused too: 2.0 pixels is a typo in a file, and 1e23 is not an integer seed."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        fail(name, "an integer", value, source)
    if value < low or (high is not None and value > high):
        fail(name, f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]", value, source)
    return int(value)


def vector(name, value, length=3, source=None, high=None):
    """``length`` finite numbers (each of magnitude <= ``high`` when given) as a float64 array."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        fail(name, f"{length} finite numbers", value, source)
    if array.shape != (length,) or not np.isfinite(array).all():
        fail(name, f"{length} finite numbers", value, source)
    if high is not None and np.abs(array).max() > high:
        fail(name, f"{length} finite numbers within +-{high:g}", value, source)
    return array


def array(name, value, source=None, high=None, finite=True):
    """A float64 array of numbers (any shape): finite unless ``finite`` is False (a caller that says which
    element is not), each of magnitude <= ``high`` when given."""
    try:
        given = np.asarray(value)
        if given.dtype.kind not in "iuf":        # strings, None, nested objects, ints past 64 bits
            raise TypeError
        result = given.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        fail(name, "an array of numbers", value, source)
    if finite and not np.isfinite(result).all():
        bad = np.argwhere(~np.isfinite(result))[0]
        fail(name, "finite numbers", f"{result[tuple(bad)]} at {bad.tolist()}", source)
    if high is not None and result.size and np.abs(result).max() > high:
        fail(name, f"numbers within +-{high:g}", float(np.abs(result).max()), source)
    return result


def read_bounded(path, limit=MAX_READ_BYTES, what="file"):
    """The bytes of ``path``, refused past ``limit`` bytes before reading more than limit + 1 (a device such as
    /dev/zero has no size to stat, so the read itself is bounded)."""
    with open(path, "rb") as stream:
        data = stream.read(limit + 1)
    if len(data) > limit:
        raise InputError(f"{path}: the {what} is larger than {limit >> 20} MB (at most {limit >> 20} MB is read)")
    return data


def load_toml(path, what="file"):
    """The parsed TOML of ``path``; InputError naming it for every way a file can be unreadable: missing, a
    folder, unreadable, past MAX_READ_BYTES, not UTF-8, not TOML, nested past Python's recursion limit, an
    integer past Python's digit limit."""
    import tomllib

    return _parsed(path, what, tomllib.loads, tomllib.TOMLDecodeError, "TOML")


def load_json(path, what="file"):
    """The parsed JSON of ``path``; InputError naming it as :func:`load_toml` does."""
    import json

    return _parsed(path, what, json.loads, json.JSONDecodeError, "JSON")


def _parsed(path, what, parse, decode_error, language):
    try:
        return parse(read_bounded(path, what=what).decode("utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as error:
        raise InputError(f"{path}: cannot read the {what} ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise InputError(f"{path}: not a UTF-8 text file (byte {error.start}: {error.reason})") from None
    except decode_error as error:
        detail = f"{error.msg} at line {error.lineno}" if hasattr(error, "lineno") else str(error)
        raise InputError(f"{path}: not valid {language} ({detail})") from None
    except RecursionError:
        raise InputError(f"{path}: not valid {language} (nested too deeply to read)") from None
    except InputError:
        raise
    except ValueError as error:          # Python's limit on the digits of an integer
        raise InputError(f"{path}: not a readable {what} ({error})") from None
