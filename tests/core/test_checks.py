"""core.checks: one message style ("[file: ]field must be ..., got ..."), every kind of bad number refused."""
import math

import numpy as np
import pytest

from caustic_cones.core import checks
from caustic_cones.core.errors import InputError


@pytest.mark.parametrize("value, requirement", [
    (math.nan, "a finite number"), (math.inf, "a finite number"), (-math.inf, "a finite number"),
    ("1.5", "a number"), (None, "a number"), ([1.0], "a number"), (True, "a number"), (np.bool_(True), "a number"),
    (10 ** 400, "a number within the float range"),
])
def test_finite_refuses_what_is_not_a_finite_number(value, requirement):
    with pytest.raises(InputError, match=f"^lamps.toml: glass_ior must be {requirement}") as caught:
        checks.finite("glass_ior", value, "lamps.toml")
    assert "\n" not in str(caught.value)


def test_an_integer_past_the_digit_limit_is_an_input_error():
    huge = int("9" * 4000) * 10 ** 1100       # more digits than int() may turn into text
    with pytest.raises(InputError, match="apex_offset must be a number within the float range, got an integer of "
                                         "more than"):
        checks.finite("apex_offset", huge, "a.json")


def test_numbers_of_every_kind_are_floats():
    assert checks.finite("x", 2) == 2.0 and isinstance(checks.finite("x", np.float32(0.5)), float)
    assert checks.positive("x", 1e-300) == 1e-300
    assert checks.in_range("fill", 1, 0, 1) == 1.0
    assert checks.non_negative("x", 0) == 0.0


@pytest.mark.parametrize("call, message", [
    (lambda: checks.positive("power", 0), r"power must be a finite number > 0, got 0"),
    (lambda: checks.positive("power", 2e6, high=1e6, unit=" W"), r"power must be a finite number in \(0, 1e\+06\] W"),
    (lambda: checks.non_negative("r", -1e-9), r"r must be a finite number >= 0"),
    (lambda: checks.fill("--fill", 1.1), r"--fill must be a finite number in \[0, 1\], got 1.1"),
    (lambda: checks.height("--height", 11), r"--height must be a finite number in \[0, 10\] m, got 11"),
    (lambda: checks.count("--res", 0, high=4096), r"--res must be an integer in \[1, 4096\], got 0"),
    (lambda: checks.count("--res", 2.0), r"--res must be an integer, got 2.0"),
    (lambda: checks.count("--seed", 1e23, low=0), r"--seed must be an integer, got 1e\+23"),
    (lambda: checks.count("n", True), r"n must be an integer, got True"),
    (lambda: checks.vector("apex", (0, 1)), r"apex must be 3 finite numbers, got \(0, 1\)"),
    (lambda: checks.vector("apex", (0, math.nan, 1)), r"apex must be 3 finite numbers"),
    (lambda: checks.vector("apex", ("a", 0, 1)), r"apex must be 3 finite numbers"),
    (lambda: checks.vector("p", (0, 0, 5), high=1), r"p must be 3 finite numbers within \+-1"),
    (lambda: checks.array("heights_m", ["a", "b"], "fit.json"), r"fit.json: heights_m must be an array of numbers"),
    (lambda: checks.array("offset_m", [0.0, math.nan], "fit.json"), r"fit.json: offset_m must be finite numbers, "
                                                                    r"got 'nan at \[1\]'"),
    (lambda: checks.array("spread", [1e300], high=1e3), r"spread must be numbers within \+-1000, got 1e\+300"),
])
def test_each_check_says_what_the_field_must_be_and_what_it_was(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_a_long_value_is_shortened_in_the_message():
    with pytest.raises(InputError) as caught:
        checks.finite("x", "y" * 5000)
    assert len(str(caught.value)) < 120


def test_the_limits_are_the_ones_every_module_uses():
    from caustic_cones.core import planes
    from caustic_cones.evaluate import floor_map

    assert planes.MAX_TILT is checks.MAX_TILT and floor_map.MAX_TILT_DEG is checks.MAX_TILT_DEG
    assert math.isclose(checks.MAX_TILT, math.radians(checks.MAX_TILT_DEG))


def test_a_read_is_bounded_on_a_device_without_a_size(tmp_path):
    with pytest.raises(InputError, match=r"^/dev/zero: the analysis is larger than 1 MB"):
        checks.read_bounded("/dev/zero", 1 << 20, "analysis")
    path = tmp_path / "small.json"
    path.write_bytes(b"{}")
    assert checks.read_bounded(path, 2) == b"{}"
