"""Keep bundles consistent with what the user does to the objects.

After each depsgraph update: EEVEE bundle lights whose Caustic Cone was deleted
are deleted too (otherwise they would keep lighting EEVEE renders), and a
Caustic Cone object without its bundle (a fresh duplicate) gets one.
"""
import bpy
from bpy.app.handlers import persistent

from . import eevee

_busy = {"flag": False}


def repair(scene=None):
    """Delete orphaned bundle lights and rebuild missing bundles; returns (deleted, rebuilt)."""
    from . import lights
    orphans = [obj for obj in bpy.data.objects if eevee.BUNDLE_KEY in obj.keys() and obj.parent is None]
    for obj in orphans:
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            bpy.data.lights.remove(data)
    rebuilt = 0
    for obj in list(bpy.data.objects):
        if not lights.is_caustic_cone(obj) or eevee.BUNDLE_KEY in obj.keys() or not obj.users_collection:
            continue
        settings = obj.data.caustic_cone
        if settings.profile_json and len(eevee.bundle_children(obj)) != settings.bundle_size:
            lights.sync(obj.data)
            rebuilt += 1
    return len(orphans), rebuilt


@persistent
def _on_depsgraph_update(scene, depsgraph=None):
    if _busy["flag"]:
        return
    _busy["flag"] = True
    try:
        repair(scene)
    finally:
        _busy["flag"] = False


def register():
    bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)


def unregister():
    if _on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_depsgraph_update)
