"""register()/unregister() for a module's classes and the menu entry it appends to one of Blender's menus.

Classes register in order and unregister in reverse (``bpy.utils.register_classes_factory``); the menu entry is
appended after the classes exist and removed before they go, so Blender never draws an entry for an operator
that is not registered.
"""
import bpy


def classes_and_menu(classes, menu, draw):
    """(register, unregister) for ``classes`` and the ``draw`` function appended to ``bpy.types.<menu>``."""
    register_classes, unregister_classes = bpy.utils.register_classes_factory(classes)

    def register():
        register_classes()
        getattr(bpy.types, menu).append(draw)

    def unregister():
        getattr(bpy.types, menu).remove(draw)
        unregister_classes()

    return register, unregister
