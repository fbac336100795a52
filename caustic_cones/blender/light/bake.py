"""Bake Caustic Cone lights to plain Blender data, so a .blend renders without the add-on.

What the add-on leaves in a file is already plain data except the drivers: the
Cycles representation is a light node tree with the profile as a Float Curve, the EEVEE
representation is child spot lights with node trees that silence them in Cycles,
and the engines' influence factors keep each representation to its engine. The
drivers (energy = ``caustic_cone.power`` x coefficient; also the emission of the lamp
models' flames and of the flicker flames) read a property that only exists while the
add-on is registered; on a farm without it they evaluate to
nothing and the lights go dark. Baking evaluates every such driver and replaces
it by its value: a constant, or — when some flame power is animated (flicker) —
one keyframe per frame of the scene's range (linear interpolation, so frame
values are exact).

After baking, editing a light's flame power in the add-on no longer changes its
energies (re-run the placement operator, or bake a fresh copy).
"""
import bpy

BAKED_KEY = "cc_baked"


def _fcurves(idblock):
    """Every F-curve of an ID's action (legacy and slotted/layered actions)."""
    data = idblock.animation_data
    if data is None or data.action is None:
        return []
    action = data.action
    if hasattr(action, "layers") and getattr(data, "action_slot", None) is not None:
        from bpy_extras import anim_utils
        bag = anim_utils.action_get_channelbag_for_slot(action, data.action_slot)
        return list(bag.fcurves) if bag is not None else []
    return list(getattr(action, "fcurves", []))


def _reads_caustic_cone(fcurve):
    return any(target.data_path.startswith("caustic_cone.")
               for variable in fcurve.driver.variables for target in variable.targets)


def _driven_ids():
    """Lights and their node trees (energies, node inputs), materials' node trees (the lamp
    models' flames) and objects (the flicker flames' strength property)."""
    for light in bpy.data.lights:
        yield light
        if light.node_tree is not None:
            yield light.node_tree
    for material in bpy.data.materials:
        if material.node_tree is not None:
            yield material.node_tree
    yield from bpy.data.objects


def driven_properties():
    """(id, data_path, index, fcurve) of every driver that reads a Caustic Cone setting."""
    found = []
    for idblock in _driven_ids():
        if idblock.animation_data is None:
            continue
        for fcurve in idblock.animation_data.drivers:
            if _reads_caustic_cone(fcurve):
                found.append((idblock, fcurve.data_path, fcurve.array_index, fcurve))
    return found


def power_is_animated():
    return any(fc.data_path.startswith("caustic_cone.") for light in bpy.data.lights for fc in _fcurves(light))


def _read(idblock, path, index):
    value = idblock.path_resolve(path)
    return value[index] if hasattr(value, "__len__") else value


def _write(idblock, path, index, value):
    if path.startswith('["') and path.endswith('"]'):     # a custom property of the ID itself
        idblock[path[2:-2]] = value
        return
    owner_path, _, attribute = path.rpartition(".")
    owner = idblock.path_resolve(owner_path) if owner_path else idblock
    if hasattr(getattr(owner, attribute), "__len__"):
        getattr(owner, attribute)[index] = value
    else:
        setattr(owner, attribute, value)


def bake_scene(scene):
    """Replace the add-on's drivers by values/keyframes. Returns {"drivers": n, "frames": n_keyframed}."""
    driven = driven_properties()
    animated = power_is_animated()
    frames = list(range(scene.frame_start, scene.frame_end + 1)) if animated else [scene.frame_current]
    current = scene.frame_current
    values = [[] for _ in driven]
    for frame in frames:
        scene.frame_set(frame)
        for key, (idblock, path, index, _) in enumerate(driven):
            values[key].append(_read(idblock, path, index))
    scene.frame_set(current)
    for key, (idblock, path, index, fcurve) in enumerate(driven):
        idblock.animation_data.drivers.remove(fcurve)
        if animated:
            for frame, value in zip(frames, values[key]):
                _write(idblock, path, index, value)
                is_array = hasattr(idblock.path_resolve(path), "__len__")
                idblock.keyframe_insert(data_path=path, index=index if is_array else -1, frame=frame)
            for curve in _fcurves(idblock):
                if curve.data_path == path:
                    for point in curve.keyframe_points:
                        point.interpolation = "LINEAR"
        else:
            _write(idblock, path, index, values[key][0])
    scene[BAKED_KEY] = True
    return {"drivers": len(driven), "frames": len(frames) if animated else 0}
