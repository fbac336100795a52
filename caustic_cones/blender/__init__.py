"""The Blender adapter: the only package that imports ``bpy``.

``modules`` lists the sub-modules that have ``register()``/``unregister()``, in
registration order (unregistration runs in reverse; when one fails to register, those
registered before it are unregistered again).
"""
import importlib

modules = [
    "light.properties",
    "light.operators",
    "light.convert",
    "light.overlay",
    "lamps.from_profile",
    "light.panels",
    "light.handlers",
    "flicker.build",
    "hall.build",
    "hall.operators",
    "hall.lux_view",
    "night_view",
    "menus",
]


def _loaded():
    return [importlib.import_module(f"{__name__}.{name}") for name in modules]


# The modules registered now, in order: unregister() undoes exactly these, so a second call does nothing.
_registered = []


def register():
    done = []
    try:
        for module in _loaded():
            module.register()
            done.append(module)
    except Exception:
        for module in reversed(done):
            module.unregister()
        raise
    _registered[:] = done


def unregister():
    done, _registered[:] = list(_registered), []
    for module in reversed(done):
        module.unregister()
