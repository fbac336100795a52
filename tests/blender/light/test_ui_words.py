"""The UI in a historian's words: every field a panel or operator draws has a label and a tooltip,
no label is programmer's jargon, flames are set in lumens, and Fixture/Fill/Height choose the profile."""
import types

import pytest
from numpy.testing import assert_allclose

from recording_layout import WORKSPACE, RecordingLayout

JARGON = ("threshold", "share light data", "rebuild", "bundle", "influence", "tolerance", "source", "json")


def _fields(layout):
    return [(c[1]["data"], c[1]["name"]) for c in layout.calls if c[0] in ("prop", "prop_enum") and "data" in c[1]]


def _check_words(data, name):
    rna = data.bl_rna.properties[name]
    assert rna.name.strip(), f"{name}: no label"
    assert rna.description.strip(), f"{name} ({rna.name}): no tooltip"
    assert not any(word in rna.name.lower() for word in JARGON), f"{name}: jargon label {rna.name!r}"
    return rna


def _operator_props(bpy, idname):
    """An operator's property group as Blender builds it (its RNA carries names and descriptions)."""
    category, name = idname.split(".")
    return getattr(getattr(bpy.ops, category), name).get_rna_type()


def _draw_operator(bpy, cls, **values):
    """Call an operator's draw() with a stand-in self holding its defaults (and ``values``)."""
    rna = _operator_props(bpy, cls.bl_idname)
    props = {p.identifier: getattr(p, "default", None) for p in rna.properties if p.identifier != "rna_type"}
    props.update(values)

    class Stand(types.SimpleNamespace):
        bl_rna = rna

    layout = RecordingLayout()
    stand = Stand(layout=layout, **props)
    stand.properties = stand
    if hasattr(cls, "_draw_role"):
        stand._draw_role = lambda layout: cls._draw_role(stand, layout)
    cls.draw(stand, types.SimpleNamespace(scene=bpy.context.scene, preferences=bpy.context.preferences))
    return layout, stand


def test_light_panel_fields_have_labels_and_tooltips(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels

    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01)
    context = types.SimpleNamespace(light=obj.data, scene=bpy.context.scene, workspace=WORKSPACE)
    drawn = set()
    for source in ("BUILTIN", "PREDICTED", "JSON"):
        obj.data.caustic_cone.source = source
        for preset in ("HALF", "CUSTOM"):
            obj.data.caustic_cone.fill_preset = preset
            layout = RecordingLayout()
            for panel in (panels.DATA_PT_caustic_cone, panels.DATA_PT_caustic_cone_details):
                panel.draw(types.SimpleNamespace(layout=layout), context)
            for data, name in _fields(layout):
                _check_words(data, name)
                drawn.add(name)
    assert {"source", "filepath", "lumens", "lamp_fixture", "fill_preset", "fill", "height", "eevee_tolerance",
            "eevee_max_spots", "eevee_cutoff_distance", "eevee_shadows", "flame_temperature"} <= drawn
    for text in (_operator_props(bpy, "light.caustic_cone_sync").name,):
        assert not any(word in text.lower() for word in JARGON)


def test_every_setting_of_the_addon_has_a_tooltip(addon):
    bpy = addon
    from caustic_cones.blender.light.properties import CausticConesPreferences, CausticConeSettings
    from caustic_cones.blender.night_view import CausticConesSceneSettings

    groups = [CausticConeSettings.bl_rna, CausticConesPreferences.bl_rna, CausticConesSceneSettings.bl_rna]
    for idname in ("object.caustic_cone_add", "light.caustic_cone_sync", "caustic_cones.place_jar_lamps",
                   "caustic_cones.place_polycandela", "caustic_cones.lux_map", "caustic_cones.build_mosque",
                   "caustic_cones.bake_lights", "scene.caustic_cones_measure_adaptation"):
        rna = _operator_props(bpy, idname)
        assert rna.description.strip(), f"{idname}: no tooltip"
        groups.append(rna)
    for rna in groups:
        for prop in rna.properties:
            if prop.identifier in ("rna_type", "name", "bl_idname"):
                continue
            assert prop.description.strip(), f"{rna.identifier}.{prop.identifier} ({prop.name}): no tooltip"


@pytest.mark.parametrize("idname", ["place_jar_lamps", "place_polycandela"])
def test_placement_operators_speak_lumens_and_fill_presets(addon, idname):
    bpy = addon
    from caustic_cones.blender.hall import operators

    cls = {"place_jar_lamps": operators.CAUSTIC_CONES_OT_place_jar_lamps,
           "place_polycandela": operators.CAUSTIC_CONES_OT_place_polycandela}[idname]
    layout, stand = _draw_operator(bpy, cls)
    names = [name for _, name in _fields(layout)]
    assert "lumens" in names and "fill_preset" in names and "fill" not in names and "power" not in names
    for _, name in _fields(layout):
        _check_words(stand, name)
    assert f"= {stand.lumens / 683 * 1000:.2f} mW" in layout.labels()
    layout, _ = _draw_operator(bpy, cls, fill_preset="CUSTOM")
    assert "fill" in [name for _, name in _fields(layout)]
    items = {i.identifier: i.name for i in stand.bl_rna.properties["fill_preset"].enum_items}
    assert items == {"EMPTY": "Empty (0.00)", "HALF": "Half (0.50)", "FULL": "Full (0.90)", "CUSTOM": "Other"}


def test_add_caustic_cone_asks_lumens_and_hides_test_profiles(addon):
    bpy = addon
    from caustic_cones.blender.light import operators, properties

    layout, stand = _draw_operator(bpy, operators.OBJECT_OT_caustic_cone_add)
    assert "lumens" in [name for _, name in _fields(layout)] and "power" not in [n for _, n in _fields(layout)]
    offered = [c[1]["value"] for c in layout.calls if c[0] == "prop_enum"]
    assert offered and not any(name.startswith("test_") for name in offered)
    assert "round-medium" in offered
    for _, name in _fields(layout):
        _check_words(stand, name)
    assert set(properties.visible_builtins()) == set(offered)
    # 25 lm from the dialog is 25/683 W on the light; a script's power in W still works
    assert bpy.ops.object.caustic_cone_add(builtin="round-medium", lumens=25.0) == {"FINISHED"}
    assert_allclose(bpy.context.object.data.caustic_cone.power, 25.0 / 683, rtol=1e-6)
    assert bpy.ops.object.caustic_cone_add(builtin="round-medium", power=0.5) == {"FINISHED"}
    assert_allclose(bpy.context.object.data.caustic_cone.lumens, 0.5 * 683, rtol=1e-6)


def test_fixture_fill_and_height_choose_the_profile(addon):
    bpy = addon
    from caustic_cones.blender.light import lights
    from caustic_cones.lamp_profiles.lamp import predicted_profile

    assert bpy.ops.object.caustic_cone_add(source="PREDICTED", lamp_fixture="round", fill_preset="HALF",
                                           height=3.0) == {"FINISHED"}
    light = bpy.context.object.data
    settings = light.caustic_cone
    assert settings.source == "PREDICTED" and settings.fill == pytest.approx(0.5)

    def matches(fixture, fill, height):
        expected = predicted_profile(fixture, fill, height)
        assert_allclose(lights.get_profile(light).intensity, expected.intensity, rtol=1e-9)

    matches("round", 0.5, 3.0)
    settings.fill_preset = "EMPTY"               # the fill changes the profile (issue 15: it did nothing)
    assert settings.fill == 0.0
    matches("round", 0.0, 3.0)
    settings.height = 2.0
    matches("round", 0.0, 2.0)
    settings.lamp_fixture = "cone"
    matches("cone", 0.0, 2.0)
    settings.fill_preset = "CUSTOM"
    settings.fill = 1.0                          # beyond the photographed fills: flagged
    matches("cone", 1.0, 2.0)
    from caustic_cones.blender.light import panels
    layout = RecordingLayout()
    panels.draw_settings(layout, light)
    assert any("extrapolated" in text for text in layout.labels())


def test_help_panel_names_the_sources_and_the_validation(addon):
    from caustic_cones.blender.light import panels

    layout = RecordingLayout()
    panels.draw_help(layout)
    text = " ".join(layout.labels())
    assert "scenes/README.md" in text and "reports/validation/README.md" in text
    assert "median error" in text                 # the numbers of reports/validation/results.json
    assert "wm.path_open" in layout.operators()
    # the photographs behind the built-ins are the rig's, not a real lamp's: the panel must not overstate them
    assert "SIMULATED photographs" in text and "real" not in text.lower()


def test_build_mosque_defaults_to_the_full_hall_like_the_cli(addon):
    bpy = addon
    from caustic_cones.blender.verbs import mosque
    import argparse

    parser = argparse.ArgumentParser()
    mosque.add_arguments(parser)
    cli = parser.parse_args(["--out", "x.blend"]).section
    assert _operator_props(bpy, "caustic_cones.build_mosque").properties["section"].default == cli == "full"


def test_night_view_panel_fields_have_labels_and_tooltips(addon):
    bpy = addon
    from caustic_cones.blender import night_view

    scene = bpy.context.scene
    drawn = set()
    for applied in (False, True):
        settings = scene.caustic_cones
        settings.night_view_applied = applied
        settings.adaptation_luminance, settings.scotopic_adaptation = (0.27, 0.39) if applied else (0.0, 0.0)
        layout = RecordingLayout()
        night_view.draw_night_view(layout, scene)
        for data, name in _fields(layout):
            _check_words(data, name)
            drawn.add(name)
        labels = [c[1].get("text", "") for c in layout.calls if c[0] == "label"]
        if applied:
            assert any("cones" in text and "rods" in text for text in labels)
    assert {"night_view", "rod_vision", "display_white"} <= drawn


def test_flame_colour_temperature_is_in_words_and_kelvin(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels

    obj = lights.add_caustic_cone(bpy.context.scene, "round-medium", power=0.01)
    layout = RecordingLayout()
    panels.draw_settings(layout, obj.data, types.SimpleNamespace(scene=bpy.context.scene))
    assert "flame_temperature" in layout.props()
    rna = _check_words(obj.data.caustic_cone, "flame_temperature")
    assert rna.name == "Flame Colour Temperature" and rna.unit == "COLOR_TEMPERATURE"
    assert "oil flame is about 1850 K" in rna.description and "never the amount of light" in rna.description
