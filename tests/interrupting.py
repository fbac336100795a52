"""Interrupting a real command at a moment read from its own output (the kill tests' machinery).

A command runs in a subprocess (a signal needs a process of its own); the test waits until its
stdout or stderr shows ``pattern`` (progress lines may end in \\r), or until a path appears, sends
the signal and collects the exit status and output. ``error_lines`` are the lines a user sees as
the command's verdict.
"""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def start(*args, ignore_sigint=False, env=None):
    """``python -m caustic_cones ARGS`` in the project root, stdout and stderr piped."""
    # a background job of a non-interactive shell starts with SIGINT ignored
    preexec = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    return subprocess.Popen([sys.executable, "-m", "caustic_cones", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=preexec,
                            env=None if env is None else {**os.environ, **env})


def wait_for(process, pattern=None, timeout=180, path=None):
    """Read the run's output until ``pattern`` (bytes regex) appears in it, or ``path`` exists (or ``path()``
    is true); return what was read."""
    seen, deadline = b"", time.monotonic() + timeout
    streams = (process.stdout, process.stderr)
    for stream in streams:
        os.set_blocking(stream.fileno(), False)

    def arrived():
        if pattern is not None and re.search(pattern, seen):
            return True
        return path is not None and (path() if callable(path) else os.path.exists(path))

    while not arrived():
        assert process.poll() is None, f"the run ended before {pattern or path!r}: {seen[-500:]!r}"
        assert time.monotonic() < deadline, f"no {pattern or path!r} within {timeout} s: {seen[-500:]!r}"
        for stream in streams:
            seen += stream.read() or b""
        time.sleep(0.005 if path is not None else 0.05)
    return seen


def staging(parent, name):
    """A ``wait_for`` path: true once a private staging folder for ``parent/name`` (``.tmp-<name>-*``) exists."""
    return lambda: any(entry.startswith(f".tmp-{name}-") for entry in os.listdir(parent))


def finish(process, seen, timeout=180):
    """(exit status, everything the run printed) once it has ended."""
    for stream in (process.stdout, process.stderr):
        os.set_blocking(stream.fileno(), True)
    out, err = process.communicate(timeout=timeout)
    return process.returncode, (seen + out + err).decode(errors="replace")


def interrupt(process, signum, seen):
    process.send_signal(signum)
    return finish(process, seen)


def error_lines(output):
    return [line for line in output.replace("\r", "\n").splitlines() if line.startswith("error:")]


def tree(folder):
    """Every file under ``folder`` (relative path -> bytes): to show a folder is exactly as it was."""
    folder = Path(folder)
    if not folder.exists():
        return None
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
