"""Light energies follow the flame power through drivers (no Python needed to evaluate).

value = power * coefficient (a light's energy, or a node input), with ``power`` the owning Caustic Cone light's
``caustic_cone.power`` (W of flame flux) and the coefficient in W per W. The
expression is a Blender "simple expression", so it runs without auto-run
scripts and during renders; a keyframed (flickering) power animates every light.
"""


def drive_energy(target_light, cone_light, coefficient):
    """Drive ``target_light.energy`` = ``cone_light.caustic_cone.power`` * ``coefficient``."""
    return drive(target_light, "energy", cone_light, coefficient)


def drive(owner, data_path, cone_light, coefficient):
    """Drive ``owner.<data_path>`` = ``cone_light.caustic_cone.power`` * ``coefficient``.

    ``owner`` must not be ``cone_light`` itself (a driver reading its own ID's
    parameters is a dependency cycle); the cone light's own factor sits on its
    node tree instead.
    """
    fcurve = _power_driver(owner, data_path)
    if fcurve is None:
        owner.driver_remove(data_path)
        fcurve = owner.driver_add(data_path)
        for modifier in list(fcurve.modifiers):
            fcurve.modifiers.remove(modifier)
        # Blender 5.0 gives a new driver F-curve two Bezier keys (0,0), (1,1) that remap the
        # driver's value: below ~1e-4 it evaluated to 0 (a 1e-6 W flame rendered black).
        fcurve.keyframe_points.clear()
        driver = fcurve.driver
        driver.type = "SCRIPTED"
        variable = driver.variables.new()
        variable.name = "power"
        variable.type = "SINGLE_PROP"
    else:     # re-point the existing driver: adding one scans all animation data in the file
        driver = fcurve.driver
        variable = driver.variables[0]
    variable.targets[0].id_type = "LIGHT"
    variable.targets[0].id = cone_light
    variable.targets[0].data_path = "caustic_cone.power"
    driver.expression = f"power * {coefficient!r}" if coefficient >= 0 else f"power * ({coefficient!r})"
    _set(owner, data_path, cone_light.caustic_cone.power * coefficient)
    return fcurve


def lock(owner, data_path, value):
    """Hold ``owner.<data_path>`` at ``value`` with a driver that reads nothing (a constant simple expression).

    Blender shows a driven value as driven and puts it back on every evaluation, so an
    edit cannot silently disagree with what renders; it evaluates without Python and
    without the add-on, so baking leaves it in place.
    """
    animation = owner.animation_data
    fcurve = animation.drivers.find(data_path) if animation is not None else None
    if fcurve is None or fcurve.driver.variables or fcurve.modifiers or fcurve.keyframe_points:
        owner.driver_remove(data_path)
        fcurve = owner.driver_add(data_path)
        for modifier in list(fcurve.modifiers):
            fcurve.modifiers.remove(modifier)
        fcurve.keyframe_points.clear()      # see drive(): the default keys would remap small values
        fcurve.driver.type = "SCRIPTED"
    fcurve.driver.expression = repr(float(value))
    _set(owner, data_path, value)
    return fcurve


def follow(owner, data_path, source, index=None):
    """Drive ``owner.<data_path>`` (its ``index`` component for an array) = the same property of ``source`` (an ID).

    A simple expression reading a built-in property: it evaluates without Python and without the add-on, so
    baking leaves it in place, and Blender shows the follower's value as driven.
    """
    path = data_path if index is None else f"{data_path}[{index}]"
    animation = owner.animation_data
    fcurve = animation.drivers.find(data_path, index=index or 0) if animation is not None else None
    if fcurve is None:
        fcurve = owner.driver_add(data_path) if index is None else owner.driver_add(data_path, index)
        for modifier in list(fcurve.modifiers):
            fcurve.modifiers.remove(modifier)
        fcurve.keyframe_points.clear()      # see drive(): the default keys would remap small values
        fcurve.driver.type = "SCRIPTED"
        fcurve.driver.expression = "value"
        variable = fcurve.driver.variables.new()
        variable.name = "value"
        variable.type = "SINGLE_PROP"
    variable = fcurve.driver.variables[0]
    variable.targets[0].id_type = source.id_type
    variable.targets[0].id = source
    variable.targets[0].data_path = path
    value = getattr(source, data_path)
    if index is None:
        setattr(owner, data_path, value)
    else:
        getattr(owner, data_path)[index] = value[index]
    return fcurve


def _power_driver(owner, data_path):
    """The existing driver of ``owner.<data_path>`` if it has exactly the shape :func:`drive` makes, else None."""
    animation = owner.animation_data
    fcurve = animation.drivers.find(data_path) if animation is not None else None
    if fcurve is None or fcurve.modifiers or fcurve.keyframe_points:
        return None
    driver = fcurve.driver
    if driver.type != "SCRIPTED" or len(driver.variables) != 1:
        return None
    variable = driver.variables[0]
    return fcurve if variable.name == "power" and variable.type == "SINGLE_PROP" else None


def _set(owner, data_path, value):
    """Write the driven value now too, so it is right before the next depsgraph evaluation."""
    if "." in data_path:
        head, _, attribute = data_path.rpartition(".")
        setattr(owner.path_resolve(head), attribute, value)
    else:
        setattr(owner, data_path, value)
