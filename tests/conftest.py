"""bpy fixtures: every Blender test starts from a factory-fresh empty file.

``blender`` gives the ``bpy`` module after ``read_factory_settings(use_empty=True)``;
``addon`` also registers the extension (``caustic_cones.register()``) and
unregisters it afterwards. Tests that use neither never import bpy.
"""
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


def datablock_counts(bpy):
    """How many of each kind of datablock the file holds (to prove nothing was left behind)."""
    kinds = ("objects", "lights", "texts", "meshes", "materials", "images", "node_groups", "collections", "worlds")
    return {kind: len(getattr(bpy.data, kind)) for kind in kinds}
