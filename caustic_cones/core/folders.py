"""Write results all at once: readers see the old outputs or the complete new ones, never a mix."""
import contextlib
import os
import shutil

from . import interrupts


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
