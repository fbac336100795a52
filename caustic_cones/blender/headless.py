"""How a script, a verb, a bench or a test starts: a factory-fresh empty file, the add-on registered in it;
and how it renders and saves so that a signal stops it."""
import contextlib
import os
import time

import bpy

from ..core import interrupts

# Blender swallows an exception raised in Python it runs inside an operator: a signal waits until the call returns
interrupts.defer_inside(type(bpy.ops.wm.read_factory_settings).__call__.__code__)


def ensure_registered():
    """Register the extension in this bpy session unless it is (its classes survive factory resets).

    Returns True when this call registered it (the caller may then unregister it)."""
    if hasattr(bpy.types.Light, "caustic_cone"):
        return False
    from . import register

    register()
    return True


def fresh_file(register=False):
    """Reset to a factory-fresh empty file and return its scene; ``register``: the add-on registered first."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if register:
        ensure_registered()
    return bpy.context.scene


@contextlib.contextmanager
def rendered_still(scene, prefix, name):
    """Render ``scene`` to the file ``name`` in a private temporary folder (``prefix``, removed when the block ends);
    yields (its path, the render's wall seconds). Blender swallows an interrupt raised inside the render and runs
    no Python until it has ended, so a signal ends the process at once
    (:func:`caustic_cones.core.interrupts.exits_at_once`), removing the folder and Blender's session temporary
    folder, which its own exit would have removed."""
    with interrupts.temporary_folder(prefix) as folder:
        path = os.path.join(folder, name)
        scene.render.filepath = path
        started = time.perf_counter()
        with interrupts.exits_at_once(folder, bpy.app.tempdir):
            bpy.ops.render.render(write_still=True, scene=scene.name)
        yield path, time.perf_counter() - started


def save_file(path, **options):
    """Save the open file as ``path``, a temporary name (``core.atomic.replacing_file``'s); a signal ends the
    process at once as in :func:`rendered_still`, removing ``path`` and the ``PATH@`` Blender writes first."""
    with interrupts.exits_at_once(path, path + "@", bpy.app.tempdir):
        bpy.ops.wm.save_as_mainfile(filepath=path, **options)
