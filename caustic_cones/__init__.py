"""Caustic Cones: water-filled glass oil lamps as fitted spot lights for Blender.

This file is the extension's entry point. It stays importable without Blender so
that `python -m caustic_cones ...` and the bpy-free core work in a plain
interpreter; only `register()` reaches into the Blender adapter.
"""


def register():
    from .blender import register as register_blender

    register_blender()


def unregister():
    from .blender import unregister as unregister_blender

    unregister_blender()
