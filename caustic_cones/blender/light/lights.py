"""Python API of the Caustic Cone light (stable; the mosque and flicker builders call it).

    from caustic_cones.blender.light import lights
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=1.0, location=(0, 0, 2.5))
    obj.data.caustic_cone.power = 0.8      # drivers update every light's energy (keyframe it to flicker)
    lights.set_profile(obj.data, other_profile)   # re-reads and rebuilds both representations
    lights.sync(obj.data)                         # rebuild after changing settings by hand

The object sits at the profile's apex (the point the cone radiates from):
``apex_location(flame_centre, profile)`` converts a flame centre. Its -Z axis is
the lamp axis (theta = 0, straight down for an unrotated object).

Representations (both always present, so the same scene renders in either engine):
Cycles uses the light's own node tree (:mod:`.cycles`); EEVEE uses child
spot lights (:mod:`.eevee`), which Cycles ignores.

Bad input raises :class:`caustic_cones.core.errors.InputError` before anything is
created; if building fails halfway, everything created is removed again.
"""
import os

from ...lamp_profiles import builtins as profiles
from ...core import checks
from ...core.checks import MAX_LENGTH_M
from ...core.colour import KANG_RANGE_K, planckian_xy
from ...core.errors import InputError
from ...core.ies import read_ies
from ...core.profile import CausticConeProfile
from ...core.spot_bundle import fit_spot_bundle
from . import cycles, eevee

# Bundle fits by (profile JSON, tolerance, max spots): scenes with many lamps share a few profiles.
_bundle_cache = {}
_BUNDLE_CACHE_SIZE = 64

# Set while the API itself writes settings, so the update callbacks do not rebuild mid-way.
_updating = {"depth": 0}


class _Quiet:
    def __enter__(self):
        _updating["depth"] += 1

    def __exit__(self, *exc):
        _updating["depth"] -= 1


def load_profile(source, builtin="", filepath="", lamp=None):
    """The profile named by a source: 'BUILTIN' + name, 'JSON' or 'IES' + path, 'PREDICTED' + ``lamp``
    = (fixture, fill, height in m) (``lamp_profiles.lamp.predicted_profile``). Raises InputError."""
    if source == "BUILTIN":
        return profiles.load_builtin(builtin)
    if source == "PREDICTED":
        from ...lamp_profiles.lamp import predicted_profile
        fixture, fill, height = lamp
        if not height > 0:
            raise InputError(f"hanging height must be > 0 m, got {height!r}")
        return predicted_profile(fixture, fill, height)
    if source in ("JSON", "IES"):
        if not filepath:
            raise InputError(f"{source} profile: no file path given")
        import bpy
        path = bpy.path.abspath(filepath)
        if not os.path.isfile(path):
            raise InputError(f"{path}: profile file does not exist")
        if source == "JSON":
            return CausticConeProfile.load_json(path)
        return _emits_light(read_ies(path), path)
    raise InputError(f"profile source {source!r} is not BUILTIN, PREDICTED, JSON or IES")


def _emits_light(profile, where):
    """A light of zero flux renders black without a word (an IES file with a candela multiplier of 0, or
    whose [_FLAME_POWER_W] is inf); refuse it, naming where it came from."""
    if not profile.total_flux() > 0:
        raise InputError(f"{where}: profile emits no light (its intensities are all 0)")
    return profile


def resolve_profile(profile, source=None):
    """(source, builtin, filepath, CausticConeProfile) for a profile, built-in name or file path.

    ``source`` ('BUILTIN', 'JSON', 'IES') forces how a string is read; by default a
    string ending in .json or .ies is a file and anything else a built-in name.
    """
    if source in ("BUILTIN", "JSON", "IES"):
        if not isinstance(profile, str):
            raise InputError(f"{source} profile: expected a name or path, got {profile!r}")
        if source == "BUILTIN":
            return source, profile, "", load_profile(source, builtin=profile)
        return source, "", profile, load_profile(source, filepath=profile)
    if isinstance(profile, CausticConeProfile):
        profile.validate()
        return "EMBEDDED", "", "", _emits_light(profile, "the given profile")
    if not isinstance(profile, str) or not profile:
        raise InputError(f"profile must be a CausticConeProfile, a built-in name or a file path, got {profile!r}")
    lower = profile.lower()
    if lower.endswith(".json"):
        return "JSON", "", profile, load_profile("JSON", filepath=profile)
    if lower.endswith(".ies"):
        return "IES", "", profile, load_profile("IES", filepath=profile)
    return "BUILTIN", profile, "", load_profile("BUILTIN", builtin=profile)


# The flame of a new lamp in lumens (a small oil flame gives about 5 to 13 lm): the default of every Add and
# Place operator.
DEFAULT_LUMENS = 10.0

# W of flame flux. An oil lamp's flame radiates a few watts; a megawatt is already far past any lamp, and
# much more overflows the float32 energies of the lights (Blender clamps an operator's inf to 3.4e38,
# which rendered black).
MAX_POWER = 1e6


def check_power(value):
    """The flame power as a float, or InputError: it must be a finite number in (0, MAX_POWER] W."""
    power = checks.positive("flame power", value)
    if power > MAX_POWER:
        raise InputError(f"flame power must be at most {MAX_POWER:g} W, got {value!r}")
    return power


def apex_location(flame_centre, profile):
    """World position of the apex for a flame centre: ``apex_offset`` metres below it."""
    x, y, z = flame_centre
    return (x, y, z - profile.apex_offset)


def is_caustic_cone(obj):
    return obj is not None and obj.type == "LIGHT" and obj.data.caustic_cone.is_caustic_cone


def is_editable(obj):
    """True if ``obj`` and its light can be changed here (neither is linked from a library).

    A local object cannot sit in a linked collection, so the objects' collections need no check
    (``users_collection`` scans the whole file).
    """
    return obj.is_editable and obj.data.is_editable


def check_editable(light, objects):
    """Raise InputError if ``light`` or one of ``objects`` is linked from a library."""
    for owner in [light, *objects]:
        if not owner.is_editable:
            library = owner.library.filepath if owner.library is not None else "a library"
            raise InputError(f"{light.name!r} cannot be rebuilt: {owner.name!r} is linked from {library}; "
                             f"make it local (Object > Relations > Make Local) or rebuild it in that file")


def select_only(view_layer, obj):
    """Make ``obj`` the only selected object of ``view_layer`` and its active one (as clicking it in the Outliner)."""
    for other in view_layer.objects.selected:
        other.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj


def caustic_cone_lights(scene):
    """Every Caustic Cone light object in ``scene``, sorted by name."""
    return sorted((obj for obj in scene.objects if is_caustic_cone(obj)), key=lambda obj: obj.name)


def get_profile(light):
    """The CausticConeProfile stored on a light (bpy.types.Light)."""
    text = light.caustic_cone.profile_json
    if not text:
        raise InputError(f"light {light.name!r} has no Caustic Cone profile")
    import json
    try:
        return CausticConeProfile.from_dict(json.loads(text))
    except (ValueError, TypeError) as error:      # JSONDecodeError is a ValueError
        raise InputError(f"light {light.name!r}: its stored profile is unreadable ({error}); "
                         "choose its profile again") from None


def _store_profile(light, profile, source, builtin, filepath):
    import json
    settings = light.caustic_cone
    with _Quiet():
        settings.source = source
        if builtin:
            settings.builtin = builtin
        settings.filepath = filepath
        settings.profile_json = json.dumps(profile.to_dict())
        if source == "PREDICTED":      # the fixture, fill and height chose the profile: they stay as set
            return
        if profile.fixture:
            settings.fixture = profile.fixture
        if profile.fill is not None:
            settings.fill = profile.fill
        if profile.height is not None and profile.height > 0:
            settings.height = profile.height


def set_profile(light, profile):
    """Give ``light`` a new profile (CausticConeProfile, built-in name or path) and rebuild it."""
    source, builtin, filepath, resolved = resolve_profile(profile)
    _store_profile(light, resolved, source, builtin, filepath)
    sync(light)
    return resolved


def _objects_of(light):
    """Every object (not a bundle child) using ``light``: a scan of bpy.data.objects, O(objects)."""
    import bpy
    return [obj for obj in bpy.data.objects if obj.data == light and eevee.BUNDLE_KEY not in obj.keys()]


def sync(light, *, _profile=None, _new_object=None, _collection=None):
    """Rebuild the Cycles node tree and every object's EEVEE bundle from the light's settings.

    ``light`` is a Caustic Cone bpy.types.Light, or an object using one: then, if that
    object is the light's only user, only it is rebuilt, without scanning every object
    in the file (which made creating many lamps quadratic). Returns the SpotBundle.
    """
    objects = None
    if hasattr(light, "data") and hasattr(light, "type"):
        objects = [light]
        light = light.data
    if _new_object is not None:
        objects = [_new_object]
    if objects is None or light.users != len(objects):
        objects = _objects_of(light)
    check_editable(light, [obj for obj in objects if obj is not _new_object])
    settings = light.caustic_cone
    profile = _profile if _profile is not None else get_profile(light)
    with _Quiet():
        cycles.build(light, profile, near_source(light, profile) if settings.near_surfaces else None)
        bundle = _fitted_bundle(settings.profile_json, profile, settings.eevee_tolerance, settings.eevee_max_spots)
        for obj in objects:
            if obj is _new_object:     # just created: no children yet, and we know where it was linked
                eevee.build_bundle(obj, bundle, collections=[_collection], children=[])
            else:
                eevee.build_bundle(obj, bundle)
        settings.bundle_size = len(bundle.lights)
        settings.bundle_error = bundle.error
        settings.profile_flux = profile.total_flux()
        settings.status = ""
    return bundle


def rebuild_bundle(obj):
    """Build the EEVEE bundle of one object of a Caustic Cone light from the light's stored settings (the
    light itself and its other objects untouched: a linked duplicate shares them); returns the SpotBundle."""
    light = obj.data
    check_editable(light, [obj])
    settings = light.caustic_cone
    bundle = _fitted_bundle(settings.profile_json, get_profile(light), settings.eevee_tolerance,
                            settings.eevee_max_spots)
    with _Quiet():
        eevee.build_bundle(obj, bundle)
    return bundle


def near_source(light, profile):
    """(crossing-cone profile, the light origin below its flame in m) the near-surfaces table is made from.

    A lamp prediction's stored profile is the single-apex light at the flame for its hanging height
    (``lamp.predicted_profile``); its crossing cone is the fixture's and fill's predicted one, the light at
    the flame (offset 0). Any other profile is its own crossing cone, the light at its apex (``apex_offset``
    below the flame, :func:`apex_location`); without an apex depth every row of its table is its far field."""
    settings = light.caustic_cone
    if settings.source == "PREDICTED":
        from ...lamp_profiles.lamp import crossing_profile
        crossing = crossing_profile(settings.lamp_fixture, settings.fill)
        if crossing is not None:
            return crossing, 0.0
    return profile, profile.apex_offset


def _fitted_bundle(key_text, profile, tolerance, max_spots):
    key = (key_text, round(float(tolerance), 9), int(max_spots))
    if key not in _bundle_cache:
        if len(_bundle_cache) >= _BUNDLE_CACHE_SIZE:
            _bundle_cache.pop(next(iter(_bundle_cache)))
        _bundle_cache[key] = fit_spot_bundle(profile, tolerance, max_spots)
    return _bundle_cache[key]


def add_caustic_cone(scene, profile, power=1.0, location=(0.0, 0.0, 0.0), *, source=None, name="Caustic Cone",
                     height=None, fill=None, fixture=None, collection=None, eevee_tolerance=0.02,
                     eevee_max_spots=12, flame_temperature=None):
    """Create a Caustic Cone light object in ``scene`` (or a context: its scene) and return it.

    ``profile``: a CausticConeProfile, a built-in name (``caustic_cones.lamp_profiles.builtins.builtin_names()``)
    or a .json/.ies path (``source`` = 'BUILTIN'/'JSON'/'IES' forces the reading). ``power``: flame power in W (> 0). ``location``: the apex, world m.
    ``height``/``fill``/``fixture`` override the profile's metadata (height in m, > 0).
    ``collection``: where to link it (default the scene's master collection).
    ``flame_temperature``: the flame's colour temperature in K (default the property's, ``core.colour``).
    Raises InputError for bad input; nothing is left behind then.
    """
    import bpy
    scene = getattr(scene, "scene", scene)
    source, builtin, filepath, resolved = resolve_profile(profile, source)
    power = check_power(power)
    if height is not None:
        height = checks.positive("height", height)
    if fill is not None:
        checks.fill("fill", fill)
    checks.positive("EEVEE tolerance", eevee_tolerance)
    if int(eevee_max_spots) < 1:
        raise InputError(f"EEVEE max spots must be >= 1, got {eevee_max_spots!r}")
    checks.vector("location", location)
    if flame_temperature is not None:
        try:
            planckian_xy(flame_temperature)
        except (TypeError, ValueError) as error:
            raise InputError(str(error)) from None

    light = cycles.new_light(name)
    obj = None
    try:
        obj = bpy.data.objects.new(name, light)
        collection = collection or scene.collection
        collection.objects.link(obj)
        obj.location = location
        settings = light.caustic_cone
        with _Quiet():
            settings.is_caustic_cone = True
            settings.power = power
            settings.power_valid = power
            settings.eevee_tolerance = eevee_tolerance
            settings.eevee_max_spots = int(eevee_max_spots)
            if flame_temperature is not None:
                settings.flame_temperature = float(flame_temperature)
        _store_profile(light, resolved, source, builtin, filepath)
        with _Quiet():
            if height is not None:
                settings.height = height
            if fill is not None:
                settings.fill = float(fill)
            if fixture is not None:
                settings.fixture = str(fixture)
        sync(light, _profile=resolved, _new_object=obj, _collection=collection)
    except BaseException:
        remove_caustic_cone(obj, light)
        raise
    return obj


def remove_caustic_cone(obj, light=None):
    """Delete a Caustic Cone object, its bundle, and its light data if unused."""
    import bpy
    light = light if light is not None else (obj.data if obj is not None else None)
    if obj is not None:
        eevee.remove_bundle(obj)
        bpy.data.objects.remove(obj, do_unlink=True)
    if light is not None and light.users == 0:
        bpy.data.lights.remove(light)


def _lamp_of(settings):
    return settings.lamp_fixture, settings.fill, settings.height


# the settings an update callback checks (Blender's min/max let a NaN or an inf typed in through): a bad
# value is set back (fill and height to the stored profile's, the others to the property's default) and
# ``status`` says why
_CHECKED = {"fill": lambda value: checks.fill("fill", value),
            "height": lambda value: checks.height("hanging height", value),
            "flame_temperature": lambda value: checks.in_range("flame colour temperature", value, *KANG_RANGE_K,
                                                               unit=" K"),
            "eevee_cutoff_distance": lambda value: checks.positive("EEVEE light reach", value, high=MAX_LENGTH_M,
                                                                   unit=" m")}


def _refused_setting(settings, names):
    """True (and ``status`` saying why, the value back at its default) when one of ``names`` is not usable."""
    for name in names:
        try:
            _CHECKED[name](getattr(settings, name))
        except InputError as error:
            back = settings.bl_rna.properties[name].default
            if name in ("fill", "height") and settings.profile_json:
                stored = getattr(get_profile(settings.id_data), name)
                back = back if stored is None else stored
            with _Quiet():
                setattr(settings, name, back)
                settings.status = f"{error}; set back to {back:g}"
            return True
    return False


def reload(light):
    """Re-read the light's profile from its source (file, built-in, lamp prediction) and rebuild; raises InputError."""
    check_editable(light, _objects_of(light))
    settings = light.caustic_cone
    if settings.source == "EMBEDDED":
        return sync(light)
    profile = load_profile(settings.source, settings.builtin, settings.filepath, _lamp_of(settings))
    _store_profile(light, profile, settings.source, settings.builtin if settings.source == "BUILTIN" else "",
                   settings.filepath)
    return sync(light)


def on_source_changed(light):
    """Update callback of source/builtin/filepath: re-read the profile, rebuild; errors go to ``status``."""
    if _updating["depth"] or not light.caustic_cone.is_caustic_cone:
        return
    settings = light.caustic_cone
    if _refused_setting(settings, ("fill", "height")):
        return
    if settings.source == "EMBEDDED":
        return on_representation_changed(light)
    try:
        profile = load_profile(settings.source, settings.builtin, settings.filepath, _lamp_of(settings))
    except ValueError as error:
        with _Quiet():
            settings.status = str(error)
        return
    _store_profile(light, profile, settings.source, settings.builtin if settings.source == "BUILTIN" else "",
                   settings.filepath)
    on_representation_changed(light)


def on_power_changed(light):
    """Update callback of ``power``: a value that is not a usable flame power (NaN, inf, 0, negative, above
    MAX_POWER) is taken back to the last good one, and ``status`` says why; otherwise the drivers re-run."""
    settings = light.caustic_cone
    if not _updating["depth"] and settings.is_caustic_cone:
        try:
            check_power(settings.power)
        except InputError as error:
            with _Quiet():
                settings.status = f"{error}; kept {settings.power_valid:g} W"
                settings.power = settings.power_valid
        else:
            with _Quiet():
                settings.power_valid = settings.power
                if settings.status.startswith("flame power"):
                    settings.status = ""
    # The drivers read the power; tagging the light makes the depsgraph re-run them
    # (without it a reopened file kept the old energies until something else changed).
    light.update_tag()


def on_colour_changed(light):
    """Update callback of ``flame_temperature``: the new colour on the Cycles light, every EEVEE bundle light
    and the visible flame of a lamp model (plain values: no driver, so bake has nothing to do)."""
    if _updating["depth"] or not light.caustic_cone.is_caustic_cone:
        return
    if _refused_setting(light.caustic_cone, ("flame_temperature",)):
        return
    from . import flame
    colour = cycles.flame_rgb(light)
    light.color = colour
    for obj in _objects_of(light):
        for child in eevee.bundle_children(obj):
            child.data.color = colour
    flame.recolour_flame(light)


def on_representation_changed(light):
    """Update callback of the accuracy settings: rebuild both representations."""
    if _updating["depth"] or not light.caustic_cone.is_caustic_cone:
        return
    if _refused_setting(light.caustic_cone, ("eevee_cutoff_distance",)):
        return
    try:
        sync(light)
    except ValueError as error:
        with _Quiet():
            light.caustic_cone.status = str(error)
