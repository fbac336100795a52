"""Keep bundles consistent with what the user does to the objects.

After each depsgraph update: EEVEE bundle lights whose Caustic Cone was deleted
are deleted too (otherwise they would keep lighting EEVEE renders), a
Caustic Cone object without its bundle (a fresh duplicate) gets one, and a cone
whose light- or shadow-linking collections, ``hide_viewport`` or collections changed passes them
to its bundle (each of these changes tags the cone for a shading update), and a lamp hidden in the view
layer (H) hides its bundle (that tags the lamp's children). Lamps linked from a library
are left alone (they cannot be edited here). After a file is loaded, an overridden lamp's light gets
its flame temperature's colour again (an override cannot keep ``Light.color``).

Both events tag the objects concerned for a transform update (a child losing its
parent, a new object), so the handler looks only at the depsgraph's
updated objects instead of every object in the file: an update that
adds one lamp to a scene of N costs O(updated objects), not O(N) Python calls.
:func:`repair` without a depsgraph is the full rescan.
"""
import bpy
from bpy.app.handlers import persistent

from . import eevee

_busy = {"flag": False}


def _updated_objects(depsgraph):
    """(transform-updated, shading-updated, all updated) original objects of ``depsgraph``'s updates.

    Read all at once, before anything is changed: an update's evaluated ID points at its original, and once a
    repair removes an object (a rebuilt bundle's old lights) the updates that named it point at freed memory
    (Blender then returned a bare ``ID`` or crashed).
    """
    transformed, shaded, updated = [], [], []
    for update in depsgraph.updates:
        evaluated = update.id
        if not isinstance(evaluated, bpy.types.Object):
            continue
        original = evaluated.original
        if not isinstance(original, bpy.types.Object):
            continue
        if update.is_updated_transform:
            transformed.append(original)
        if update.is_updated_shading:
            shaded.append(original)
        updated.append(original)
    return transformed, shaded, updated


def _alive(obj):
    """False if ``obj`` was removed since it was listed (its Python wrapper then raises ReferenceError)."""
    try:
        obj.name
    except ReferenceError:
        return False
    return True


def repair(scene=None, depsgraph=None):
    """Delete orphaned bundle lights and rebuild missing bundles; returns (deleted, rebuilt).

    With a ``depsgraph`` only its updated objects are checked, otherwise every object.
    A cone whose light other objects share (a linked duplicate) gets its own bundle only; a cone
    with a light of its own (a full duplicate) is rebuilt whole (its copied tree's drivers
    still read the light it was copied from).
    """
    from . import lights
    if depsgraph is None:
        candidates = shaded = list(bpy.data.objects)
        updated = []
    else:
        candidates, shaded, updated = _updated_objects(depsgraph)
    cones = [obj for obj in candidates if eevee.BUNDLE_KEY not in obj.keys() and lights.is_caustic_cone(obj)
             and lights.is_editable(obj)]
    orphans = [obj for obj in candidates if eevee.BUNDLE_KEY in obj.keys() and obj.parent is None and obj.is_editable]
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
            if obj.data.users > 1:
                lights.rebuild_bundle(obj)
            else:
                lights.sync(obj)
            rebuilt += 1
    for obj in shaded:
        if _alive(obj) and lights.is_caustic_cone(obj) and eevee.BUNDLE_KEY not in obj.keys() \
                and lights.is_editable(obj):
            eevee.follow_lamp(obj)
    _follow_hidden(updated, lights)
    return len(orphans), rebuilt


def _follow_hidden(updated, lights):
    """Hide (H) or unhide the bundle lights of a lamp hidden or unhidden in the view layer, as its children.

    Hiding a lamp tags its children, not the lamp, so the bundle lights among the updated objects are the ones
    to check."""
    view_layer = bpy.context.view_layer
    for child in updated:
        if not (_alive(child) and eevee.BUNDLE_KEY in child.keys() and child.parent is not None
                and child.is_editable and lights.is_caustic_cone(child.parent)):
            continue
        hidden = child.parent.hide_get(view_layer=view_layer)
        if child.hide_get(view_layer=view_layer) != hidden:
            child.hide_set(hidden, view_layer=view_layer)


@persistent
def _on_depsgraph_update(scene, depsgraph=None):
    if _busy["flag"]:
        return
    _busy["flag"] = True
    try:
        repair(scene, depsgraph)
    finally:
        _busy["flag"] = False


def recolour_overrides():
    """Give every overridden Caustic Cone light the colour of its flame temperature; returns how many changed.

    A library override keeps the temperature (an overridable setting) but not ``Light.color``, which Blender
    does not let an override change: on reopen the light had the library's colour again."""
    from . import cycles, lights
    changed = 0
    for light in bpy.data.lights:
        if light.override_library is not None and light.is_editable and light.caustic_cone.is_caustic_cone \
                and any(abs(have - want) > 1e-6 for have, want in zip(light.color, cycles.flame_rgb(light))):
            lights.on_colour_changed(light)
            changed += 1
    return changed


@persistent
def _on_load(*_):
    recolour_overrides()


def register():
    bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)
    bpy.app.handlers.load_post.append(_on_load)


def unregister():
    for handlers, handler in ((bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
                              (bpy.app.handlers.load_post, _on_load)):
        if handler in handlers:
            handlers.remove(handler)
