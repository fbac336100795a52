"""How a script, a verb, a bench or a test starts: a factory-fresh empty file, the add-on registered in it."""
import bpy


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
