"""Write a file or a folder of results all at once: readers see the old one or the complete new one.

``replacing_file(path)`` yields a fresh temporary path beside ``path`` (same folder, same
extension, so writers that choose the format by the extension -- OpenImageIO, OpenCV,
Blender -- still do); the caller's writer creates it, and when the block succeeds it gets
the mode a plain ``open()`` gives a new file (0666 less the umask: 0644 under the usual 022,
where ``tempfile.mkstemp`` alone leaves 0600) and replaces ``path``. If the block raises (or
is interrupted) the temporary file is removed and ``path`` is untouched. ``write_text`` is
the common case. ``replacing_folder`` does the same for a folder; ``staged_files`` for a set of
files in folders the run shares with files it does not own.
"""
import contextlib
import os
import shutil
import tempfile

from . import interrupts


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def replacing_file(path):
    """Yield a temporary path beside ``path`` (not yet existing); on success it becomes ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=folder)
    os.close(handle)
    # the name is reserved; the writer makes the file (Blender, for one, backs up a file it overwrites)
    os.remove(temporary)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)


def write_text(path, text, encoding="utf-8", newline=None):
    """Write ``text`` to ``path`` all at once (see :func:`replacing_file`)."""
    with replacing_file(path) as temporary:
        with open(temporary, "w", encoding=encoding, newline=newline) as stream:
            stream.write(text)


@contextlib.contextmanager
def replacing_folder(final):
    """Yield an empty ``.tmp-<name>`` folder beside ``final``; on success it becomes ``final``.

    Whatever was at ``final`` is replaced only after the block succeeds; if the block
    raises (or is interrupted), the temporary folder is removed and ``final`` is untouched.
    """
    parent, name = os.path.split(os.path.abspath(final))
    temporary = os.path.join(parent, f".tmp-{name}")
    shutil.rmtree(temporary, ignore_errors=True)
    os.makedirs(temporary)
    try:
        yield temporary
        shutil.rmtree(final, ignore_errors=True)
        os.rename(temporary, final)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


@contextlib.contextmanager
def staged_files(*finals):
    """Yield a list of empty staging folders, one per folder in ``finals``; on success move every file staged there into
    its final folder, with the same relative path, all or none.

    For outputs that share their folder with files the run does not own (``captures/fits`` holds other
    groups' fits, ``reports/bench`` the hand-written notes): files the run did not write are kept. A signal
    (SIGINT, SIGTERM) arriving while the files are moved is held until the last one is in place, so an
    interrupt leaves either the previous outputs or the complete new set, never a mix; if the block raises
    or is interrupted, nothing is moved and the staging folders are removed.
    """
    stages = []
    try:
        for final in finals:
            parent, name = os.path.split(os.path.abspath(final))
            os.makedirs(parent, exist_ok=True)
            stage = os.path.join(parent, f".tmp-{name}")
            shutil.rmtree(stage, ignore_errors=True)
            os.makedirs(stage)
            stages.append(stage)
        yield stages
        moves = []
        for stage, final in zip(stages, finals):
            for folder, _, files in os.walk(stage):
                for file in files:
                    source = os.path.join(folder, file)
                    moves.append((source, os.path.join(final, os.path.relpath(source, stage))))
        with interrupts.held():
            for source, target in moves:
                os.makedirs(os.path.dirname(target), exist_ok=True)
                os.replace(source, target)
    finally:
        for stage in stages:
            shutil.rmtree(stage, ignore_errors=True)
