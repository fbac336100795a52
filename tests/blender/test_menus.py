"""Every operator the add-on registers is in a menu (so F3's menu search finds it), and each menu entry exists."""
import types

from recording_layout import RecordingLayout


def _registered_operators(bpy):
    return {cls.bl_idname for cls in bpy.types.Operator.__subclasses__()
            if cls.__module__.startswith("caustic_cones") and cls.is_registered}


def test_every_operator_is_in_the_caustic_cones_menu(addon):
    bpy = addon
    from caustic_cones.blender import menus

    layout = RecordingLayout()
    menus.VIEW3D_MT_caustic_cones.draw(types.SimpleNamespace(layout=layout), bpy.context)
    listed = layout.operators()
    registered = _registered_operators(bpy)
    assert len(registered) >= 14
    assert set(listed) == registered and len(listed) == len(set(listed))
    for idname in listed:                            # each entry names a real operator
        module, name = idname.split(".")
        assert getattr(getattr(bpy.ops, module), name).get_rna_type() is not None


def test_the_menu_hangs_in_the_object_menu_and_leaves_with_the_add_on(addon):
    bpy = addon
    import caustic_cones
    from caustic_cones.blender import menus

    assert menus.menu_func in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    caustic_cones.unregister()
    try:
        assert menus.menu_func not in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
        assert not hasattr(bpy.types, "VIEW3D_MT_caustic_cones")
    finally:
        caustic_cones.register()
