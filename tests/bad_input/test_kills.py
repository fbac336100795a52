"""`fit`, `validate` and `bench --quick` killed by SIGINT or SIGTERM at several moments.

Each case runs the real command on small inputs (one capture's photographs; a 64 px fits
folder; the bench's quick plan), waits for a moment read from its own output (or for its
staging folder to appear, while it writes its outputs), sends the signal, and checks: the exit
status of that signal, one `error: interrupted` line, the previous outputs byte for byte as they
were, and no staging folder left behind. `rig` has its own in tests/rig/test_interrupts.py;
`mosque` and `lux-map` are in tests/bad_input/test_kills_blender.py.
"""
import os
import shutil
import signal

import pytest

import inputs
from interrupting import STATUS, error_lines, interrupt, staging, start, tree, wait_for

pytestmark = pytest.mark.slow    # (runs fit, validate and bench in subprocesses: `make check` leaves it out)

ROOT = inputs.ROOT


def _check(code, output, signum, parent, out, before):
    assert code == STATUS[signum], output[-1500:]
    lines = error_lines(output)
    assert len(lines) == 1 and "interrupted" in lines[0], output[-1500:]
    assert "Traceback" not in output, output[-1500:]
    assert tree(out) == before, "the previous outputs changed"
    leftovers = [name for name in os.listdir(parent) if name.startswith(".tmp-")]
    assert not leftovers, leftovers


# --- fit -------------------------------------------------------------------------------------------------------

@pytest.fixture
def fit_inputs(tmp_path):
    if not os.path.isdir(inputs.CAPTURE):
        pytest.skip(f"{inputs.CAPTURE} not rendered")
    captures = inputs.capture_copy(str(tmp_path))
    out = os.path.join(captures, "fits")
    os.makedirs(os.path.join(out, "measured"))
    previous = os.path.join(ROOT, "captures", "fits", "round-none.json")
    if os.path.isfile(previous):
        shutil.copy(previous, out)
    with open(os.path.join(out, "measured", "round-none-six_inch.json"), "w") as stream:
        stream.write('{"previous": true}\n')
    with open(os.path.join(out, "cone-high.json"), "w") as stream:
        stream.write("another group's fit\n")
    return captures, out


FIT_MOMENTS = {
    "while the photographs are measured, SIGINT": (rb"measure round-none", signal.SIGINT, False),
    "while the cone is fitted, SIGTERM": (rb"fit round-none", signal.SIGTERM, False),
    "while the cone is fitted, SIGINT to a background job": (rb"fit round-none", signal.SIGINT, True),
}


@pytest.mark.parametrize("moment", FIT_MOMENTS)
def test_fit_interrupted_keeps_the_previous_fits(fit_inputs, moment):
    captures, out = fit_inputs
    pattern, signum, background = FIT_MOMENTS[moment]
    before = tree(out)
    process = start("fit", "--captures", captures, "--out", out, ignore_sigint=background)
    code, output = interrupt(process, signum, wait_for(process, pattern))
    _check(code, output, signum, captures, out, before)


# --- validate --------------------------------------------------------------------------------------------------

@pytest.fixture
def validate_inputs(tmp_path):
    captures, fits = inputs.validation_inputs(str(tmp_path))
    out = tmp_path / "report"
    out.mkdir()
    (out / "README.md").write_text("# the previous report\n")
    (out / "results.json").write_text('{"previous": true}\n')
    (out / "intensity_curves.png").write_bytes(b"previous figure")
    return captures, fits, str(out)


VALIDATE_MOMENTS = {
    "while the predictions are scored, SIGINT": (rb"validate round-high", None, signal.SIGINT),
    "while the figures are written, SIGTERM": (None, "report", signal.SIGTERM),
}


@pytest.mark.parametrize("moment", VALIDATE_MOMENTS)
def test_validate_interrupted_keeps_the_previous_report(validate_inputs, tmp_path, moment):
    captures, fits, out = validate_inputs
    pattern, staged, signum = VALIDATE_MOMENTS[moment]
    before = tree(out)
    process = start("validate", "--captures", captures, "--fits", fits, "--out", out, "--skip-hdr",
                    "--references", tmp_path / "no-references")
    seen = wait_for(process, pattern, path=staged and staging(str(tmp_path), staged))
    code, output = interrupt(process, signum, seen)
    _check(code, output, signum, str(tmp_path), out, before)


# --- bench --quick ---------------------------------------------------------------------------------------------

BENCH_TRUTH = os.path.join(ROOT, "captures", "round-high-fifteen_inch", "floor.exr")

BENCH_MOMENTS = {
    "after the first batch of jobs, SIGINT": (rb"bench: \w+: \d+ jobs", None, signal.SIGINT),
    "while the tables and plots are written, SIGTERM": (None, "bench", signal.SIGTERM),
}


@pytest.mark.skipif(not os.path.isfile(BENCH_TRUTH), reason=f"{BENCH_TRUTH} not rendered")
@pytest.mark.parametrize("moment", BENCH_MOMENTS)
def test_bench_interrupted_keeps_the_previous_tables(tmp_path, moment):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "bench.csv").write_text("previous table\n")
    (out / "hard_cases.md").write_text("hand-written notes the bench does not own\n")
    pattern, staged, signum = BENCH_MOMENTS[moment]
    before = tree(out)
    process = start("bench", "--quick", "--out", out)
    seen = wait_for(process, pattern, path=staged and staging(str(tmp_path), staged), timeout=300)
    code, output = interrupt(process, signum, seen)
    _check(code, output, signum, str(tmp_path), str(out), before)
