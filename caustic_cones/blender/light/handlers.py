"""Keep bundles consistent with what the user does to the objects.

After each depsgraph update: EEVEE bundle lights whose Caustic Cone was deleted
are deleted too (otherwise they would keep lighting EEVEE renders), and a
Caustic Cone object without its bundle (a fresh duplicate) gets one.

Both events tag the objects concerned for a transform update (a child losing its
parent, a new object), so the handler looks only at the depsgraph's
transform-updated objects instead of every object in the file: an update that
adds one lamp to a scene of N costs O(updated objects), not O(N) Python calls.
:func:`repair` without a depsgraph is the full rescan.
"""
import bpy
from bpy.app.handlers import persistent

from . import eevee

_busy = {"flag": False}


def _transform_updated_objects(depsgraph):
    return [update.id.original for update in depsgraph.updates
            if update.is_updated_transform and isinstance(update.id, bpy.types.Object)]


def repair(scene=None, depsgraph=None):
    """Delete orphaned bundle lights and rebuild missing bundles; returns (deleted, rebuilt).

    With a ``depsgraph`` only its transform-updated objects are checked, otherwise every object.
    """
    from . import lights
    candidates = list(bpy.data.objects) if depsgraph is None else _transform_updated_objects(depsgraph)
    cones = [obj for obj in candidates if eevee.BUNDLE_KEY not in obj.keys() and lights.is_caustic_cone(obj)]
    orphans = [obj for obj in candidates if eevee.BUNDLE_KEY in obj.keys() and obj.parent is None]
    for obj in orphans:
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            bpy.data.lights.remove(data)
    if depsgraph is None:       # objects from the depsgraph are in the view layer, so linked
        cones = [obj for obj in cones if obj.users_collection]
    if len(cones) > 1:          # one pass over the file instead of one obj.children scan per cone
        counts = {}
        for obj in bpy.data.objects:
            if obj.parent is not None and eevee.BUNDLE_KEY in obj.keys():
                counts[obj.parent.name] = counts.get(obj.parent.name, 0) + 1
        bundle_size = {obj.name: counts.get(obj.name, 0) for obj in cones}
    else:
        bundle_size = {obj.name: len(eevee.bundle_children(obj)) for obj in cones}
    rebuilt = 0
    for obj in cones:
        settings = obj.data.caustic_cone
        if settings.profile_json and bundle_size[obj.name] != settings.bundle_size:
            lights.sync(obj)
            rebuilt += 1
    return len(orphans), rebuilt


@persistent
def _on_depsgraph_update(scene, depsgraph=None):
    if _busy["flag"]:
        return
    _busy["flag"] = True
    try:
        repair(scene, depsgraph)
    finally:
        _busy["flag"] = False


def register():
    bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)


def unregister():
    if _on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_depsgraph_update)
