"""Write a file or a folder of results all at once: readers see the old one or the complete new one.

``replacing_file(path)`` yields a fresh temporary path beside ``path`` (same folder, same
extension, so writers that choose the format by the extension -- OpenImageIO, OpenCV,
Blender -- still do); the caller's writer creates it, and when the block succeeds it gets
the mode a plain ``open()`` gives a new file (0666 less the umask: 0644 under the usual 022,
where ``tempfile.mkstemp`` alone leaves 0600) and replaces ``path``. If the block raises (or
is interrupted) the temporary file is removed and ``path`` is untouched. ``write_text`` is
the common case. ``replacing_folder`` does the same for a folder.
"""
import contextlib
import os
import shutil
import tempfile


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
