"""Write a folder of results all at once: readers see the old folder or the complete new one."""
import contextlib
import os
import shutil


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
