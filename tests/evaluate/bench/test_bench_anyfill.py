"""`python -m caustic_cones.evaluate.bench.anyfill`: the any-fill rows alone, as a table (the rows themselves
are timed processes: `make bench`, and `bench --quick` in tests/evaluate/test_bench.py)."""
import os
import subprocess
import sys

import pytest

from caustic_cones.evaluate.bench import anyfill as bench_anyfill


def test_main_prints_the_rows_it_was_asked_for(monkeypatch, capsys):
    calls = []

    def rows(repeats, quick=False, lamps=True):
        calls.append((repeats, quick, lamps))
        return [{"method": "floor-map process, any fill", "param": "round fill 0.25, 2 m, tilt 30°",
                 "seconds_median": 0.5, "seconds_min": 0.25, "seconds_max": 0.75, "note": "process CPU 0.40 s"}]

    monkeypatch.setattr(bench_anyfill, "rows", rows)
    assert bench_anyfill.main(["--repeats", "2", "--no-lamps"]) == 0
    assert calls == [(2, False, False)]
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("| case |") and len(lines) == 3
    assert lines[2] == ("| floor-map process, any fill: round fill 0.25, 2 m, tilt 30° | 0.500 (0.250-0.750) | "
                        "process CPU 0.40 s |")


def test_main_refuses_no_repeats(capsys):
    with pytest.raises(SystemExit) as stop:
        bench_anyfill.main(["--repeats", "0"])
    assert stop.value.code == 2 and "--repeats 0" in capsys.readouterr().err


def test_compile_package_writes_bytecode_that_imports_then_read(tmp_path, monkeypatch):
    # the environment may forbid the import system to write bytecode; compileall still writes it, and a process
    # with that setting reads it instead of compiling the source again
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    package = tmp_path / "compiled_here"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "module.py").write_text("VALUE = 7\n")
    bench_anyfill.compile_package(str(package))
    cached = [p for p in (package / "__pycache__").iterdir() if p.name.startswith("module.") and p.suffix == ".pyc"]
    assert len(cached) == 1, sorted((package / "__pycache__").iterdir())
    done = subprocess.run([sys.executable, "-v", "-c", "import compiled_here.module as m; print(m.VALUE)"],
                          cwd=tmp_path, capture_output=True, text=True, env=os.environ.copy())
    assert done.returncode == 0 and done.stdout.strip() == "7"
    assert f"code object from '{cached[0]}'" in done.stderr
