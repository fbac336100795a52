"""Registering and unregistering 100 times leaves nothing behind."""
import caustic_cones

CLASS_NAMES = ("OBJECT_OT_caustic_cone_add", "LIGHT_OT_caustic_cone_sync", "OBJECT_OT_caustic_cone_from_profile",
               "DATA_PT_caustic_cone", "DATA_PT_caustic_cone_details", "VIEW3D_PT_caustic_cones")
# Add > Light: Caustic Cone, Caustic Cone from Profile
MENU_ENTRIES = 2


def _menu_draw_functions(bpy):
    return list(bpy.types.VIEW3D_MT_light_add._dyn_ui_initialize())


def _handlers(bpy):
    return {name: len(getattr(bpy.app.handlers, name)) for name in dir(bpy.app.handlers)
            if not name.startswith("_") and isinstance(getattr(bpy.app.handlers, name), list)}


def _registered(bpy):
    from caustic_cones.blender.light.properties import CausticConeSettings
    names = [name for name in CLASS_NAMES if hasattr(bpy.types, name)]
    return names + (["CausticConeSettings"] if CausticConeSettings.is_registered else [])


def test_hundred_register_cycles_leave_nothing_behind(blender):
    bpy = blender
    menu, handlers, classes = _menu_draw_functions(bpy), _handlers(bpy), _registered(bpy)
    assert classes == [] and not hasattr(bpy.types.Light, "caustic_cone")
    for _ in range(100):
        caustic_cones.register()
        assert _registered(bpy) == list(CLASS_NAMES) + ["CausticConeSettings"]
        assert hasattr(bpy.types.Light, "caustic_cone")
        assert len(_menu_draw_functions(bpy)) == len(menu) + MENU_ENTRIES
        caustic_cones.unregister()
    assert _registered(bpy) == []
    assert not hasattr(bpy.types.Light, "caustic_cone")
    assert _menu_draw_functions(bpy) == menu
    assert _handlers(bpy) == handlers
    assert "caustic_cone" not in bpy.types.Light.bl_rna.properties


def test_failed_register_unwinds(blender, monkeypatch):
    bpy = blender
    from caustic_cones import blender as adapter
    # a module that imports but whose register() fails, after the others registered
    import sys
    import types
    broken = types.ModuleType("caustic_cones.blender.broken_for_the_test")
    broken.register = lambda: (_ for _ in ()).throw(RuntimeError("broken on purpose"))
    broken.unregister = lambda: None
    monkeypatch.setitem(sys.modules, broken.__name__, broken)
    monkeypatch.setattr(adapter, "modules", adapter.modules + ["broken_for_the_test"])
    try:
        caustic_cones.register()
    except RuntimeError:
        pass
    else:
        raise AssertionError("register() should fail on a missing module")
    assert _registered(bpy) == [] and not hasattr(bpy.types.Light, "caustic_cone")


def test_a_second_unregister_does_nothing(blender):
    bpy = blender
    menu, handlers = _menu_draw_functions(bpy), _handlers(bpy)
    caustic_cones.register()
    caustic_cones.unregister()
    caustic_cones.unregister()          # e.g. a script and the Preferences both disabling it
    assert _registered(bpy) == [] and _menu_draw_functions(bpy) == menu and _handlers(bpy) == handlers
    caustic_cones.register()            # and it registers again as usual
    assert _registered(bpy) == list(CLASS_NAMES) + ["CausticConeSettings"]
    caustic_cones.unregister()


def test_every_operator_can_be_undone(addon):
    bpy = addon

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    ours = {cls.bl_idname: cls for cls in subclasses(bpy.types.Operator)
            if cls.__module__.startswith("caustic_cones.") and cls.is_registered}
    assert len(ours) >= 14
    assert {name for name, cls in ours.items() if "UNDO" not in getattr(cls, "bl_options", set())} == set()
