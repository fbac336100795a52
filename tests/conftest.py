"""bpy fixtures: every Blender test starts from a factory-fresh empty file.

``blender`` gives the ``bpy`` module after ``read_factory_settings(use_empty=True)``;
``addon`` also registers the extension (``caustic_cones.register()``) and
unregisters it afterwards. Tests that use neither never import bpy.
"""
import contextlib

import pytest


@pytest.fixture
def blender():
    bpy = pytest.importorskip("bpy")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.fixture
def addon(blender):
    import caustic_cones

    caustic_cones.register()
    try:
        yield blender
    finally:
        caustic_cones.unregister()


@contextlib.contextmanager
def reopened_after_bake(bpy, scene, path):
    """Bake ``scene``, save it to ``path`` and reopen it with the add-on unregistered (as a farm without it would);
    afterwards a factory-fresh file with the add-on registered again."""
    import caustic_cones
    from caustic_cones.blender.light import bake

    bake.bake_scene(scene)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    caustic_cones.unregister()
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path))
        yield
    finally:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        caustic_cones.register()


def datablock_counts(bpy):
    """How many of each kind of datablock the file holds (to prove nothing was left behind)."""
    kinds = ("objects", "lights", "texts", "meshes", "materials", "images", "node_groups", "collections", "worlds")
    return {kind: len(getattr(bpy.data, kind)) for kind in kinds}
