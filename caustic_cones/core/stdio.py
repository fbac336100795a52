"""What C and C++ libraries print themselves, kept out of a command's one-line contract.

Blender, OpenEXR and libav write to file descriptors 1 and 2 directly, where Python's
``sys.stdout``/``sys.stderr`` cannot hold it back: Blender's ``Saved: '...'`` would precede the
one JSON line `floor-map` prints, and a damaged file would give OpenEXR's or Blender's own
error lines before the command's one ``error:`` line. C stdio buffers are flushed before a
descriptor is restored, or the library's lines would come out at exit, after the command's.
"""
import contextlib
import ctypes
import os
import sys
import tempfile


def _flush():
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def stdout_to_stderr():
    """Send whatever is written on descriptor 1 inside the block to descriptor 2."""
    _flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        _flush()
        os.dup2(saved, 1)
        os.close(saved)


@contextlib.contextmanager
def captured(*descriptors):
    """Collect what is written on ``descriptors`` (default 1 and 2) inside the block: yields a list that
    holds the text, whitespace folded into single spaces, once the block has ended."""
    descriptors = descriptors or (1, 2)
    _flush()
    collected = []
    with tempfile.TemporaryFile() as sink:
        saved = [os.dup(fd) for fd in descriptors]
        for fd in descriptors:
            os.dup2(sink.fileno(), fd)
        try:
            yield collected
        finally:
            _flush()
            for fd, copy in zip(descriptors, saved):
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            collected.append(" ".join(sink.read().decode(errors="replace").split()))
