"""Interrupts (SIGINT as Ctrl-C sends it, SIGTERM) as an exception, raised only where it is safe.

The CLI installs :func:`handler` for both signals; a signal then raises :class:`Interrupted` in the
main thread at the next Python instruction, so every output written through
:mod:`caustic_cones.core.atomic` is left as it was. Two places must not take it:

* the initialisation of a binary extension (an import): nanobind, under Mitsuba and Dr.Jit, cannot
  pass a Python exception out of a module's initialisation and aborts the process (SIGABRT, no
  message). Inside an import the signal is delivered again 50 ms later, until the import is done.
* a block in :func:`held` (moving a finished set of outputs into place): the signal is raised when
  the block has ended, so an interrupt leaves the previous outputs or the complete new ones.

Signal masks cannot do this: Python runs a handler in the main thread whichever thread the kernel
delivers the signal to, and libraries start threads (OpenBLAS, Mitsuba) whose masks are their own.
"""
import contextlib
import os
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
REDELIVERY_SECONDS = 0.05

received = []      # every signal that arrived, in order (the CLI reads the last)
_held = []
_hold_depth = 0


class Interrupted(KeyboardInterrupt):
    """The command received ``signum``; raised from the signal handler."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _in_import(frame):
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def handler(signum, frame):
    received.append(signum)
    if _hold_depth:
        _held.append(signum)
        return
    if _in_import(frame):
        timer = threading.Timer(REDELIVERY_SECONDS, os.kill, (os.getpid(), signum))
        timer.daemon = True
        timer.start()
        return
    raise Interrupted(signum)


def install():
    """Handle SIGINT and SIGTERM (also when SIGINT was inherited ignored, as a background job's is);
    returns the handlers they had, for :func:`restore`."""
    received.clear()
    _held.clear()
    return {signum: signal.signal(signum, handler) for signum in SIGNALS}


def restore(previous):
    for signum, old in previous.items():
        signal.signal(signum, old)


@contextlib.contextmanager
def held():
    """Run the block to its end whatever signal arrives; a signal that did is raised after it."""
    global _hold_depth
    _hold_depth += 1
    try:
        yield
    finally:
        _hold_depth -= 1
    if not _hold_depth and _held:
        signum = _held[-1]
        _held.clear()
        raise Interrupted(signum)
