"""Interrupts (SIGINT as Ctrl-C sends it, SIGTERM) as an exception, raised only where it is safe.

The CLI installs :func:`handler` for both signals; a signal then raises :class:`Interrupted` in the
main thread at the next Python instruction, so every output written through
:mod:`caustic_cones.core.atomic` is left as it was. Two places must not take it:

* the initialisation of a binary extension (an import): nanobind, under Mitsuba and Dr.Jit, cannot
  pass a Python exception out of a module's initialisation and aborts the process (SIGABRT, no
  message). Inside an import the signal is delivered again 50 ms later, until the import is done.
* Python that C code runs and whose exceptions it swallows: Blender prints an exception raised in a
  Python callback inside an operator (a factory reset runs the add-ons' ``register``, startup code
  and update handlers) and goes on, so the verb would finish and exit 0. Below a frame of a
  function given to :func:`defer_inside` (``blender.headless`` gives ``bpy.ops``' call) the signal
  is delivered again 50 ms later, as inside an import.
* a block in :func:`held` (moving a finished set of outputs into place): the signal is raised when
  the block has ended, so an interrupt leaves the previous outputs or the complete new ones.
* a block in :func:`exits_at_once` (a Blender render): Blender runs no Python in the main thread
  until the render has ended (minutes), and prints and swallows an exception raised in a Python
  callback inside it. The signal's byte on Python's wakeup file descriptor wakes a watcher thread
  instead (Blender's render runs with the GIL released), which removes the block's temporary files,
  prints the interrupt line and ends the process with the signal's status at once.

Signal masks cannot do this: Python runs a handler in the main thread whichever thread the kernel
delivers the signal to, and libraries start threads (OpenBLAS, Mitsuba) whose masks are their own.
"""
import contextlib
import os
import shutil
import signal
import tempfile
import threading
import time

SIGNALS = (signal.SIGINT, signal.SIGTERM)
REDELIVERY_SECONDS = 0.05
REMOVE_TRIES, REMOVE_PAUSE_SECONDS = 20, 0.025

received = []      # every signal that arrived, in order (the CLI reads the last)
_held = []
_hold_depth = 0
_deferring = set()
_stderr = []        # a copy of descriptor 2 as install() found it
_temporaries = []   # what the enclosing blocks will remove when they end (temporary())
STOP_WATCHING = b"\0"     # no signal has number 0: the watcher's cue that the block has ended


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


def defer_inside(code):
    """Deliver a signal again later while Python code runs below a frame of ``code`` (a code object: a function
    that calls C code which runs Python callbacks and swallows their exceptions)."""
    _deferring.add(code)


def _below_deferring_call(frame):
    frame = frame.f_back if frame is not None else None
    while frame is not None:
        if frame.f_code in _deferring:
            return True
        frame = frame.f_back
    return False


def handler(signum, frame):
    received.append(signum)
    if _hold_depth:
        _held.append(signum)
        return
    if _in_import(frame) or _below_deferring_call(frame):
        timer = threading.Timer(REDELIVERY_SECONDS, os.kill, (os.getpid(), signum))
        timer.daemon = True
        timer.start()
        return
    raise Interrupted(signum)


def message(signum):
    """The one line an interrupted command prints."""
    return (f"error: interrupted ({signal.Signals(signum).name}); the output in progress was not written, "
            f"outputs finished before it are kept")


def install():
    """Handle SIGINT and SIGTERM (also when SIGINT was inherited ignored, as a background job's is);
    returns the handlers they had, for :func:`restore`. The command's stderr is kept for the line of
    :func:`exits_at_once`, whatever a block has made of descriptor 2 (``core.stdio.captured``)."""
    received.clear()
    _held.clear()
    _stderr.append(os.dup(2))
    return {signum: signal.signal(signum, handler) for signum in SIGNALS}


def restore(previous):
    for signum, old in previous.items():
        signal.signal(signum, old)
    if _stderr:
        os.close(_stderr.pop())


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


@contextlib.contextmanager
def temporary_folder(prefix):
    """A private folder (``tempfile.mkdtemp``) removed when the block ends, however it ends: a signal waits while
    the folder is made and while it is removed, so an interrupt never leaves it behind."""
    folder = None
    try:
        with held():
            folder = tempfile.mkdtemp(prefix=prefix)
        yield folder
    finally:
        if folder is not None:
            with held():
                _remove((folder,))      # as an at-once exit does: again until gone (rmtree ignores what it missed)


@contextlib.contextmanager
def temporary(*paths):
    """``paths`` (files or folders) are the block's own, removed when it ends: should :func:`exits_at_once` end
    the process inside the block, it removes them too (``core.atomic``'s locks and staging)."""
    _temporaries.extend(paths)
    try:
        yield
    finally:
        for path in paths:
            _temporaries.remove(path)


def _remove(paths):
    for path in paths:
        # the abandoned render may still be writing a file into the folder: try again, a little later, until it
        # is gone (at most REMOVE_TRIES x REMOVE_PAUSE_SECONDS, well inside the 2 s a signal may take)
        for _ in range(REMOVE_TRIES):
            if os.path.isdir(path):
                shutil.rmtree(path, ignore_errors=True)
            elif os.path.lexists(path):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(path)
            if not os.path.lexists(path):
                break
            time.sleep(REMOVE_PAUSE_SECONDS)


def _watch(wakeup, watching, temporaries):
    while True:
        for signum in os.read(wakeup, 64):
            if signum == STOP_WATCHING[0]:
                return
            if signum in SIGNALS:
                with watching["lock"]:
                    if not watching["active"]:
                        return        # the block has ended: the main thread raises the held signal
                    try:
                        _remove((*temporaries, *reversed(_temporaries)))
                        os.write(_stderr[-1] if _stderr else 2, (message(signum) + "\n").encode())
                    finally:          # (a closed stderr, as when the caller has gone, must not keep the run going)
                        os._exit(128 + signum)


@contextlib.contextmanager
def exits_at_once(*temporaries):
    """Run a block that Python cannot interrupt (a Blender render); a signal during it removes
    ``temporaries`` (files or folders the block writes into) and those of the enclosing blocks
    (:func:`temporary`), prints :func:`message` on the command's stderr and ends the process with status
    128 + signum within milliseconds. Nothing else may be half-written while the block runs. Without the
    CLI's handlers (Blender's own interface, a library caller) the block just runs."""
    if signal.getsignal(signal.SIGINT) is not handler or threading.current_thread() is not threading.main_thread():
        yield
        return
    # Held throughout: the handler must not raise inside one of Blender's Python callbacks, nor while the
    # watcher is armed (the watcher and the command would both end the run); a signal that arrives as the
    # block ends, once the watcher is disarmed, is raised after it.
    with held():
        wakeup, wake = os.pipe()
        os.set_blocking(wake, False)
        watching = {"lock": threading.Lock(), "active": True}
        watcher = threading.Thread(target=_watch, args=(wakeup, watching, temporaries), daemon=True)
        previous = signal.set_wakeup_fd(wake, warn_on_full_buffer=False)
        watcher.start()
        try:
            yield
        finally:
            with watching["lock"]:
                watching["active"] = False
            signal.set_wakeup_fd(previous)
            os.write(wake, STOP_WATCHING)
            watcher.join()
            os.close(wakeup)
            os.close(wake)
