"""One rule for every output: readers see the old output or the complete new one, and a run
deletes nothing it did not create.

The rule, in the order a write meets it:

1. **Outputs are not inputs.** :func:`check_outputs` refuses an output that is one of the run's
   inputs (the same path, a link to it, the same file under another name: ``os.path.samefile``),
   an output folder that holds one of the inputs, and two outputs that are the same path. Every
   verb calls it before it reads or writes anything.
2. **Private staging.** Each output is written first under a name no other run can pick: a file
   made by ``tempfile.mkstemp`` (same folder, same extension, so writers that choose the format
   by the extension -- OpenImageIO, OpenCV, Blender -- still do), or a folder made by
   ``tempfile.mkdtemp``, beside the target (``.tmp-<name>-<random>``); a staging folder for files
   that go into an existing folder falls back to that folder itself when its parent is not
   writable. A folder that cannot be written into is one line: ``cannot write into /proc:
   Permission denied``.
3. **One lock per output.** A run takes an exclusive ``fcntl.flock`` on ``.<name>.lock`` beside the
   target before it stages anything (:func:`staged_files`: on the folder itself, and on each file's
   lock while it moves the files in), and drops it (removing the lock file) when it is done; a second run into the same output refuses at once
   with ``<target> is being written by another run (pid N)``. The kernel releases the lock of a
   killed run, so a stale lock file never blocks the next one.
4. **Nothing the run did not create is deleted.** :func:`replacing_folder` replaces an existing
   folder only if it is empty, or if it was made by this tool and holds nothing else: every file
   in it is named by its manifest (``.manifest.json``, see below). Any other folder is refused in
   one line naming a file the tool did not write. Outputs that share a folder with files the run
   does not own (``captures/fits``, ``reports/bench``) go through :func:`staged_files`, which moves
   the run's own files in and keeps every other file.
5. **All or none.** :func:`staged_files` checks every target before the first move (a folder
   where a file goes, a file where a folder goes), moves each previous file aside before putting
   the new one in its place, and if any move fails puts back every file it had moved; the moves
   run inside :func:`caustic_cones.core.interrupts.held`, so SIGINT/SIGTERM lands before or after
   the set. :func:`replacing_folder` moves the old folder aside, renames the new one in, and
   removes the old one only after that rename succeeded.
6. **A failed write names its file.** A full disk, a quota or a file-size limit (``ulimit -f``:
   ``[Errno 27] File too large``) while a block writes becomes :class:`InputError` naming the
   output (``cannot write <path>: File too large``); the staging is removed and the previous
   output is untouched.
7. **Manifests.** A folder written by :func:`replacing_folder` holds ``.manifest.json``: the size
   and SHA-256 of every other file in it, written last into the staging folder, so it appears
   with the folder's single rename. :func:`manifest_problem` says why a folder cannot be trusted
   (no manifest, a file missing, of another size or hash, a file it does not list) or returns
   None; a verb that skips finished outputs (``rig``) skips only folders whose manifest checks.

A finished file gets the mode a plain ``open()`` gives a new file (0666 less the umask: 0644
under the usual 022, where ``mkstemp`` alone leaves 0600); a finished folder 0777 less the umask.
A run killed by SIGKILL leaves its staging behind (``.tmp-*``); no later run deletes it, because
no run may delete what it did not create.
"""
import contextlib
import errno
import fcntl
import hashlib
import json
import os
import shutil
import tempfile

from . import interrupts
from .errors import InputError

MANIFEST = ".manifest.json"
_WRITE_ERRORS = (errno.EFBIG, errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM)
_CHUNK = 1 << 20


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _cause(error):
    return error.strerror or str(error)


def _split(target):
    parent, name = os.path.split(os.path.abspath(os.fspath(target)))
    return parent, name


def _make_parent(parent):
    """``os.makedirs(parent)``; a failure names the folder and the cause in one line."""
    try:
        os.makedirs(parent, exist_ok=True)
    except FileExistsError:
        raise InputError(f"cannot write into {parent}: a file of that name is in the way") from None
    except OSError as error:
        raise InputError(f"cannot write into {parent}: {_cause(error)}") from None


def _private(make, parent, name, suffix=""):
    """A private staging name from ``make`` (mkstemp or mkdtemp) in ``parent``; one line if it cannot be made."""
    try:
        return make(prefix=f".tmp-{name}-", suffix=suffix, dir=parent)
    except OSError as error:
        raise InputError(f"cannot write into {parent}: {_cause(error)}") from None


# --- 1. outputs are not inputs ---------------------------------------------------------------------------------

def _same(a, b):
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _inside(path, folder):
    path, folder = os.path.realpath(path), os.path.realpath(folder)
    return path.startswith(folder.rstrip(os.sep) + os.sep)


def check_outputs(outputs, inputs=None, sealed=()):
    """Refuse (InputError) an output that is an input, holds an input, or is another output, and one inside an
    input folder labelled in ``sealed`` (a folder read whole, such as a video's frames: a file added there would
    be read next time).

    ``outputs`` and ``inputs`` map a label (the flag, e.g. ``"--out"``, or the argument's name) to a
    path, or are sequences of (label, path); ``None`` paths are ignored. An output inside any other input
    folder is allowed (``fit`` writes ``captures/fits`` by default)."""
    def pairs(mapping):
        items = mapping.items() if hasattr(mapping, "items") else (mapping or ())
        return [(label, os.fspath(path)) for label, path in items if path not in (None, "")]

    outs, ins = pairs(outputs), pairs(inputs or {})
    for i, (label, out) in enumerate(outs):
        for other_label, other in outs[:i]:
            if _same(out, other):
                raise InputError(f"{label} {out} is also {other_label}: two outputs cannot be one file")
        for in_label, source in ins:
            if _same(out, source):
                raise InputError(f"{label} {out} is the input {in_label} {source}: writing it would destroy the "
                                 f"input; choose another {label}")
            if _inside(source, out):
                raise InputError(f"{label} {out} holds the input {in_label} {source}: writing it could destroy "
                                 f"the input; choose another {label}")
            if in_label in sealed and os.path.isdir(source) and _inside(out, source):
                raise InputError(f"{label} {out} is inside the input folder {in_label} {source}, which is read "
                                 f"whole: choose another {label}")


def check_file_target(path, label="--out"):
    """Refuse (InputError) a file output whose path is a folder or lies under a file."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise InputError(f"{label} {path}: it is a folder, a file is written there")
    up = os.path.dirname(os.path.abspath(path))
    while up and not os.path.exists(up):
        up = os.path.dirname(up)
    if up and not os.path.isdir(up):
        raise InputError(f"{label} {path}: {up} is a file, not a folder")


# --- 3. one lock per output ------------------------------------------------------------------------------------

class OutputBusy(InputError):
    """Another run holds the lock of this output."""


def _lock_error(target, handle):
    try:
        handle.seek(0)
        pid = handle.read().strip()
    except OSError:
        pid = ""
    return OutputBusy(f"{target} is being written by another run (pid {pid or '?'}); wait for it or choose "
                      f"another output")


@contextlib.contextmanager
def locked(target):
    """Hold the lock of output ``target`` (file ``.<name>.lock`` beside it) for the block."""
    parent, name = _split(target)
    _make_parent(parent)
    lock = os.path.join(parent, f".{name}.lock")
    handle = None
    try:
        with interrupts.held():         # a signal lands once the lock is taken and its removal is certain
            handle = _acquire(lock, target)
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        with interrupts.temporary(lock):
            yield
    finally:
        if handle is not None:
            with contextlib.suppress(FileNotFoundError):
                os.remove(lock)
            handle.close()


def _acquire(lock, target):
    """The open, flocked lock file ``lock``; OutputBusy (naming the holder's pid) when another run holds it."""
    while True:
        try:
            handle = open(lock, "a+", encoding="ascii")
        except OSError as error:
            raise InputError(f"cannot write into {os.path.dirname(lock)}: {_cause(error)}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            error = _lock_error(target, handle)
            handle.close()
            raise error from None
        try:
            same = os.path.samestat(os.fstat(handle.fileno()), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            return handle
        handle.close()      # the run before removed the file between our open and our lock: take the new one


@contextlib.contextmanager
def _folder_locked(folder):
    """Hold an flock on the folder itself (no file made in it) for the block."""
    descriptor = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputBusy(f"{folder} is being written by another run; wait for it or choose another "
                             f"output") from None
        yield
    finally:
        os.close(descriptor)


# --- 6. a failed write names its file --------------------------------------------------------------------------

@contextlib.contextmanager
def _naming(path, stages=()):
    """Turn a full disk, a quota, a size limit or a refused write raised by the block into one line naming
    ``path`` (or, when the error names a staged file, the output that file was going to be); an error that
    names another file (an input the block reads) is left as it is. A message that names a staged path
    names the output instead."""
    try:
        yield
    except InputError as error:
        message = str(error)
        for stage, final in stages:
            message = message.replace(stage + os.sep, final + os.sep).replace(stage, final)
        if message == str(error):
            raise
        raise type(error)(message) from None
    except OSError as error:
        if error.errno not in _WRITE_ERRORS:
            raise
        failed = os.path.abspath(error.filename) if error.filename else _newest_file(stage for stage, _ in stages)
        named = os.fspath(path) if failed in (None, os.path.abspath(path)) else None
        for stage, final in stages:
            if failed == stage:
                named = final
            elif failed and failed.startswith(stage + os.sep):
                named = os.path.join(final, os.path.relpath(failed, stage))
        if named is None:
            raise
        raise InputError(f"cannot write {named}: {_cause(error)}") from None


def _newest_file(folders):
    """The file written last under ``folders`` (the one a write without a file name failed on), or None."""
    newest, latest = None, -1
    for folder in folders:
        for root, _, names in os.walk(folder):
            for name in names:
                path = os.path.join(root, name)
                with contextlib.suppress(OSError):
                    stamp = os.stat(path).st_mtime_ns
                    if stamp > latest:
                        newest, latest = path, stamp
    return newest


# --- 2. private staging of one file ----------------------------------------------------------------------------

@contextlib.contextmanager
def replacing_file(path):
    """Yield a private temporary path beside ``path`` (not yet existing); on success it becomes ``path``."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise InputError(f"cannot write {path}: it is a folder, a file is written there")
    parent, name = _split(path)
    with locked(path):
        handle, temporary = _private(tempfile.mkstemp, parent, name, os.path.splitext(path)[1])
        os.close(handle)
        # the name is reserved; the writer makes the file (Blender, for one, backs up a file it overwrites)
        os.remove(temporary)
        try:
            with interrupts.temporary(temporary), _naming(path, [(temporary, path)]):
                yield temporary
                if not os.path.isfile(temporary):
                    raise InputError(f"cannot write {path}: the writer made no file")
                os.chmod(temporary, 0o666 & ~_umask())
                os.replace(temporary, path)
        finally:
            if os.path.lexists(temporary):
                os.remove(temporary)


def write_text(path, text, encoding="utf-8", newline=None):
    """Write ``text`` to ``path`` all at once (see :func:`replacing_file`)."""
    with replacing_file(path) as temporary:
        with open(temporary, "w", encoding=encoding, newline=newline) as stream:
            stream.write(text)


# --- 7. manifests ----------------------------------------------------------------------------------------------

def _digest(path):
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _files(folder):
    """Every file under ``folder`` but its manifest, as sorted relative paths with '/'."""
    found = []
    for root, folders, names in os.walk(folder):
        folders.sort()
        for name in names:
            relative = os.path.relpath(os.path.join(root, name), folder).replace(os.sep, "/")
            if relative != MANIFEST:
                found.append(relative)
    return sorted(found)


def write_manifest(folder):
    """Write ``folder/.manifest.json``: {relative path: {"bytes": size, "sha256": hex}} of every other file."""
    entries = {}
    for relative in _files(folder):
        path = os.path.join(folder, relative)
        entries[relative] = {"bytes": os.path.getsize(path), "sha256": _digest(path)}
    write_text(os.path.join(folder, MANIFEST), json.dumps({"files": entries}, indent=1, sort_keys=True) + "\n")


def _manifest_entries(folder):
    path = os.path.join(folder, MANIFEST)
    try:
        with open(path, encoding="utf-8") as stream:
            entries = json.load(stream)["files"]
        if not isinstance(entries, dict):
            raise TypeError
        return entries
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def manifest_problem(folder):
    """Why ``folder`` is not the complete output a run wrote (one phrase), or None when its manifest checks."""
    entries = _manifest_entries(folder)
    if entries is None:
        return f"no {MANIFEST}"
    if not entries:
        return f"{MANIFEST} is unreadable"
    present = set(_files(folder))
    for relative, entry in sorted(entries.items()):
        path = os.path.join(folder, relative)
        if relative not in present:
            return f"{relative} is missing"
        if not isinstance(entry, dict) or os.path.getsize(path) != entry.get("bytes"):
            return f"{relative} has another size than when it was written"
        if _digest(path) != entry.get("sha256"):
            return f"{relative} has changed since it was written"
    extra = sorted(present - set(entries))
    if extra:
        return f"{extra[0]} was not written with it"
    return None


def redo_reason(folder):
    """None when ``folder`` is a finished output to keep (its manifest checks); else why it is to be written
    (again). A folder this run may not replace (see :func:`replacing_folder`) is refused (InputError) here."""
    if not os.path.lexists(folder):
        return "not written yet"
    problem = manifest_problem(folder) if os.path.isdir(folder) else "a file is in the way"
    if problem is not None:
        check_replaceable(folder)
    return problem


def _foreign_file(folder):
    """A file in ``folder`` this tool did not write there (not named by its manifest), or None."""
    present = _files(folder)
    if not present:
        return None
    entries = _manifest_entries(folder) or {}
    for relative in present:
        if relative not in entries:
            return relative
    return None


# --- 4. replacing a whole folder -------------------------------------------------------------------------------

@contextlib.contextmanager
def replacing_folder(final):
    """Yield a private empty folder beside ``final``; on success it gets a manifest and becomes ``final``.

    ``final`` may already exist only as an empty folder or as one this tool wrote (every file in it named
    by its manifest); anything else is refused before the block runs. Whatever was at ``final`` is replaced
    only after the block succeeds; if the block raises (or is interrupted), the staging folder is removed
    and ``final`` is untouched.
    """
    final = os.path.abspath(os.fspath(final))
    parent, name = _split(final)
    with locked(final):
        check_replaceable(final)
        temporary = _private(tempfile.mkdtemp, parent, name)
        aside = None
        try:
            with interrupts.temporary(temporary), _naming(final, [(temporary, final)]):
                yield temporary
                write_manifest(temporary)
            os.chmod(temporary, 0o777 & ~_umask())
            with interrupts.held():
                check_replaceable(final)
                if os.path.lexists(final):
                    aside = _private(tempfile.mkdtemp, parent, name + "-old")
                    os.rename(final, aside)
                try:
                    os.rename(temporary, final)
                except BaseException:
                    if aside is not None:
                        os.rename(aside, final)
                        aside = None
                    raise
        finally:
            shutil.rmtree(temporary, ignore_errors=True)
            if aside is not None:
                shutil.rmtree(aside, ignore_errors=True)


def check_replaceable(final):
    """Refuse (InputError) an existing ``final`` that :func:`replacing_folder` would not replace; a verb
    calls it before its work, so a refusal comes before minutes of rendering, not after."""
    final = os.path.abspath(os.fspath(final))
    if not os.path.lexists(final):
        return
    if not os.path.isdir(final) or os.path.islink(final):
        raise InputError(f"cannot write the folder {final}: a file of that name is in the way")
    foreign = _foreign_file(final)
    if foreign is not None:
        raise InputError(f"will not replace the folder {final}: it holds {foreign}, which this tool did not write "
                         f"there; choose another output or move that folder away")


# --- 4, 5. a run's own files moved into shared folders ---------------------------------------------------------

@contextlib.contextmanager
def staged_files(*finals):
    """Yield a list of empty private staging folders, one per folder in ``finals``; on success move every file
    staged there into its final folder, with the same relative path, all or none.

    For outputs that share their folder with files the run does not own (``captures/fits`` holds other
    groups' fits, ``reports/bench`` the hand-written notes): files the run did not write are kept. Every
    target is checked before the first move; a move that fails puts back every file moved before it. A
    signal (SIGINT, SIGTERM) arriving while the files are moved is held until the last one is in place; if
    the block raises or is interrupted, nothing is moved and the staging folders are removed.
    """
    finals = [os.path.abspath(os.fspath(final)) for final in finals]
    stages, made = [], []
    finished = False
    with contextlib.ExitStack() as stack:
        try:
            for final in finals:
                if os.path.lexists(final) and not os.path.isdir(final):
                    raise InputError(f"cannot write into {final}: it is a file, a folder is written there")
                if not os.path.isdir(final):
                    made.extend(_missing_folders(final))
                    _make_parent(final)
                if final not in finals[:len(stages)]:
                    stack.enter_context(_folder_locked(final))
                stages.append(_stage_for(final))
            with interrupts.temporary(*stages), _naming(finals[0] if finals else "", list(zip(stages, finals))):
                yield stages
                moves = _planned_moves(stages, finals)
                with interrupts.held(), contextlib.ExitStack() as locks:
                    for _, target, _ in moves:      # a file another run writes on its own (write_text) is refused
                        if os.path.isdir(os.path.dirname(target)):
                            locks.enter_context(locked(target))
                    _move_all(moves)
            finished = True
        finally:
            for stage in stages:
                shutil.rmtree(stage, ignore_errors=True)
            if not finished:
                for folder in made:          # deepest first; only the ones still empty
                    with contextlib.suppress(OSError):
                        os.rmdir(folder)


def _missing_folders(final):
    """The folders ``os.makedirs(final)`` would create, deepest first."""
    missing = []
    while not os.path.exists(final):
        missing.append(final)
        parent = os.path.dirname(final)
        if parent == final:
            break
        final = parent
    return missing


def _stage_for(final):
    parent, name = _split(final)
    try:
        return tempfile.mkdtemp(prefix=f".tmp-{name}-", dir=parent)
    except OSError:
        return _private(tempfile.mkdtemp, final, name)      # the parent is not writable: stage inside the folder


def _planned_moves(stages, finals):
    """(staged file, target, its stage) triples; refuses before any move a target that cannot take its file."""
    moves = []
    for stage, final in zip(stages, finals):
        for folder, folders, files in os.walk(stage):
            folders.sort()
            for file in sorted(files):
                source = os.path.join(folder, file)
                target = os.path.join(final, os.path.relpath(source, stage))
                if os.path.isdir(target) and not os.path.islink(target):
                    raise InputError(f"cannot write {target}: it is a folder, a file is written there")
                up = os.path.dirname(target)
                while len(up) > len(final):
                    if os.path.lexists(up) and not os.path.isdir(up):
                        raise InputError(f"cannot write {target}: {up} is a file, a folder is written there")
                    up = os.path.dirname(up)
                moves.append((source, target, stage))
    return moves


def _keep_aside(target, stage, index):
    """A hard link (or a copy) of the previous ``target`` in ``stage``, to put back if a later move fails."""
    previous = os.path.join(stage, f".previous-{index}")
    try:
        os.link(target, previous, follow_symlinks=False)
    except OSError:
        shutil.copy2(target, previous, follow_symlinks=False)
    return previous


def _move_all(moves):
    """Move every staged file to its target; on failure put back what was moved and re-raise."""
    done = []          # (target, the previous file kept aside or None, folders made for it)
    try:
        for index, (source, target, stage) in enumerate(moves):
            made = _missing_folders(os.path.dirname(target))
            os.makedirs(os.path.dirname(target), exist_ok=True)
            previous = _keep_aside(target, stage, index) if os.path.lexists(target) else None
            done.append((target, previous, made))
            os.replace(source, target)
    except BaseException:
        for target, previous, made in reversed(done):
            with contextlib.suppress(OSError):
                if previous is not None:
                    os.replace(previous, target)
                elif os.path.lexists(target):
                    os.remove(target)
                for folder in made:
                    os.rmdir(folder)
        raise
