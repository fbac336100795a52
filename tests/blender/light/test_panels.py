"""Panel draw() code against a recording layout (there is no GUI here)."""
import types

import pytest

from recording_layout import WORKSPACE, RecordingLayout, draw_panel


def test_light_properties_section(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=0.7)
    context = types.SimpleNamespace(light=obj.data, scene=bpy.context.scene, workspace=WORKSPACE)
    assert panels.DATA_PT_caustic_cone.poll(context)
    assert not panels.DATA_PT_caustic_cone.poll(types.SimpleNamespace(light=None))
    layout = RecordingLayout()
    draw_panel(panels.DATA_PT_caustic_cone, layout, context)
    assert layout.props()[:3] == ["source", "lumens", "flame_temperature"]
    assert any(c[0] == "menu" for c in layout.calls)             # the built-in profile menu
    settings = obj.data.caustic_cone
    assert f"= {0.7 * 1000:.2f} mW" in layout.labels()
    assert layout.operators()[0] == "light.caustic_cone_sync"
    # the engines' settings and the node tree's scale are behind Details, closed by default
    engine_words = ("eevee_tolerance", "eevee_max_spots", "eevee_cutoff_distance", "eevee_shadows", "near_surfaces")
    assert not set(engine_words) & set(layout.props())
    assert not any(text.startswith("Light Power") for text in layout.labels())
    assert panels.DATA_PT_caustic_cone_details.bl_parent_id == "DATA_PT_caustic_cone"
    assert "DEFAULT_CLOSED" in panels.DATA_PT_caustic_cone_details.bl_options
    assert panels.DATA_PT_caustic_cone_details.poll(context)
    details = RecordingLayout()
    draw_panel(panels.DATA_PT_caustic_cone_details, details, context)
    assert details.props() == list(engine_words)
    assert "Pattern curve: 257 points, 0.70\N{DEGREE SIGN} apart" in details.labels()
    assert f"{settings.bundle_size} spot lights, floor error {100 * settings.bundle_error:.2f} %" in details.labels()
    assert any(text.startswith("Light Power") for text in details.labels())
    settings.source = "JSON"        # a file source without a path: the panel shows the problem
    layout = RecordingLayout()
    draw_panel(panels.DATA_PT_caustic_cone, layout, context)
    assert "filepath" in layout.props() and "builtin" not in layout.props()
    assert any("no file path" in text for text in layout.labels())


def _sidebar(bpy, scene):
    layout = RecordingLayout()
    context = types.SimpleNamespace(scene=scene, workspace=WORKSPACE, window_manager=bpy.context.window_manager)
    from caustic_cones.blender.light import panels
    draw_panel(panels.VIEW3D_PT_caustic_cones, layout, context)
    return layout


def _list_filter(bpy, scene, name="", group="ALL", alpha=False):
    """The lamp list's filter as Blender calls it: the names of the objects it shows, in its order."""
    from caustic_cones.blender.light import panels
    lamp_list = panels.CAUSTIC_CONES_UL_lamps
    shown = 1 << 30                       # UIList.bitflag_filter_item
    stand_in = types.SimpleNamespace(filter_name=name, filter_group=group, bitflag_filter_item=shown,
                                     use_filter_sort_alpha=alpha)
    flags, order = lamp_list.filter_items(stand_in, bpy.context, scene, "objects")
    kept = [i for i, flag in enumerate(flags) if flag == shown]
    if order:
        kept.sort(key=lambda i: order[i])
    return [scene.objects[i].name for i in kept]


def test_sidebar_lists_every_caustic_cone(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    scene = bpy.context.scene
    layout = _sidebar(bpy, scene)
    assert layout.labels()[0] == "No Caustic Cone lights in this scene"
    assert layout.operators()[0] == "object.caustic_cone_add"
    lights.add_caustic_cone(scene, "test_ring", power=0.5, name="B lamp", height=0.1524, fill=0.9, fixture="round")
    lights.add_caustic_cone(scene, "test_flat", power=2.0, name="A lamp")
    plain = bpy.data.objects.new("plain", bpy.data.lights.new("plain", "POINT"))
    scene.collection.objects.link(plain)
    layout = _sidebar(bpy, scene)
    labels = layout.labels()
    assert labels[0] == "Other: 2"                                   # counted per group
    lists = [c[1] for c in layout.calls if c[0] == "template_list"]
    assert lists and lists[0]["args"][:4] == ("CAUSTIC_CONES_UL_lamps", "", scene, "objects")
    # nothing picked yet: the first lamp by name is shown below the list
    assert labels[1] == "A lamp"
    assert _list_filter(bpy, scene, alpha=True) == ["A lamp", "B lamp"]          # no bundle spots, no plain light
    assert _list_filter(bpy, scene, name="B*") == ["B lamp"]
    bpy.context.view_layer.update()
    window_manager = bpy.context.window_manager
    window_manager.caustic_cones.lamp_index = list(scene.objects).index(scene.objects["B lamp"])
    assert bpy.context.view_layer.objects.active.name == "B lamp"           # picking a row selects the lamp
    assert [obj.name for obj in bpy.context.selected_objects] == ["B lamp"]
    layout = _sidebar(bpy, scene)
    assert layout.labels()[1:3] == ["B lamp", "round, fill 0.90, height 0.152 m"]   # the scene's length unit
    scene.unit_settings.system = "IMPERIAL"
    layout = _sidebar(bpy, scene)
    assert layout.labels()[2] == "round, fill 0.90, height 0.500'"     # Imperial: Blender switches to feet
    lumens = [c[1]["data"].lumens for c in layout.calls if c[0] == "prop" and c[1]["name"] == "lumens"]
    assert lumens == pytest.approx([0.5 * 683])


def test_lamp_list_counts_and_filters_the_placed_groups(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    from caustic_cones.blender.tags import JAR_ROLE, POLY_ROLE, ROLE_KEY
    scene = bpy.context.scene
    for name, role in (("jar 1", JAR_ROLE), ("jar 2", JAR_ROLE), ("cup 1", POLY_ROLE), ("mine", None)):
        obj = lights.add_caustic_cone(scene, "test_ring", power=0.5, name=name)
        if role:
            obj[ROLE_KEY] = role
    assert _sidebar(bpy, scene).labels()[0] == "Jar Lamps: 2, Polycandela Cups: 1, Other: 1"
    assert sorted(_list_filter(bpy, scene, group=JAR_ROLE)) == ["jar 1", "jar 2"]
    assert _list_filter(bpy, scene, group=POLY_ROLE) == ["cup 1"]
    assert _list_filter(bpy, scene, group="OTHER") == ["mine"]
    assert _list_filter(bpy, scene, name="*1", group=JAR_ROLE) == ["jar 1"]
