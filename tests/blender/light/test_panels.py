"""Panel draw() code against a recording layout (there is no GUI here)."""
import types

import pytest


class RecordingLayout:
    """Stands in for bpy.types.UILayout: records prop/label/operator calls, nested boxes and columns.

    Other parts of the extension append their own draw functions to these panels
    (Blender's draw wrapper reads ``operator_context``); any other layout method is
    recorded by name and returns a nested layout.
    """

    operator_context = "INVOKE_DEFAULT"

    def __init__(self, calls=None):
        self.calls = [] if calls is None else calls

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args, **kwargs: self._child(name, args=args, **kwargs)

    def _child(self, kind, **kwargs):
        self.calls.append((kind, kwargs))
        return RecordingLayout(self.calls)

    def box(self):
        return self._child("box")

    def column(self, **kwargs):
        return self._child("column", **kwargs)

    def row(self, **kwargs):
        return self._child("row", **kwargs)

    def prop(self, data, name, **kwargs):
        assert hasattr(data, name), f"prop {name!r} does not exist on {data!r}"
        self.calls.append(("prop", {"data": data, "name": name, **kwargs}))

    def prop_enum(self, data, name, value, **kwargs):
        assert hasattr(data, name), f"prop_enum {name!r} does not exist on {data!r}"
        self.calls.append(("prop_enum", {"data": data, "name": name, "value": value, **kwargs}))

    def label(self, text="", **kwargs):
        self.calls.append(("label", {"text": text, **kwargs}))

    def operator(self, idname, **kwargs):
        self.calls.append(("operator", {"idname": idname, **kwargs}))
        return types.SimpleNamespace()          # Blender returns the operator's properties to fill in

    def props(self):
        return [c[1]["name"] for c in self.calls if c[0] == "prop"]

    def labels(self):
        return [c[1]["text"] for c in self.calls if c[0] == "label"]

    def operators(self):
        return [c[1]["idname"] for c in self.calls if c[0] == "operator"]


# What Blender's draw wrapper for appended draw functions reads from the context.
WORKSPACE = types.SimpleNamespace(use_filter_by_owner=False)


def _draw(cls, layout, context):
    """Call the panel's draw() with a stand-in ``self`` whose layout records."""
    cls.draw(types.SimpleNamespace(layout=layout), context)


def test_light_properties_section(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels
    obj = lights.add_caustic_cone(bpy.context.scene, "test_ring", power=0.7)
    context = types.SimpleNamespace(light=obj.data, scene=bpy.context.scene, workspace=WORKSPACE)
    assert panels.DATA_PT_caustic_cone.poll(context)
    assert not panels.DATA_PT_caustic_cone.poll(types.SimpleNamespace(light=None))
    layout = RecordingLayout()
    _draw(panels.DATA_PT_caustic_cone, layout, context)
    ours = ["source", "lumens", "eevee_tolerance", "eevee_max_spots", "eevee_cutoff_distance"]
    assert layout.props()[:len(ours)] == ours
    assert any(c[0] == "menu" for c in layout.calls)             # the built-in profile menu
    assert "Pattern curve: 257 points, 0.70\N{DEGREE SIGN} apart" in layout.labels()
    settings = obj.data.caustic_cone
    assert f"= {0.7 * 1000:.2f} mW" in layout.labels()
    assert f"{settings.bundle_size} spot lights, floor error {100 * settings.bundle_error:.2f} %" in layout.labels()
    assert layout.operators()[0] == "light.caustic_cone_sync"
    settings.source = "JSON"        # a file source without a path: the panel shows the problem
    layout = RecordingLayout()
    _draw(panels.DATA_PT_caustic_cone, layout, context)
    assert "filepath" in layout.props() and "builtin" not in layout.props()
    assert any("no file path" in text for text in layout.labels())


def test_sidebar_lists_every_caustic_cone(addon):
    bpy = addon
    from caustic_cones.blender.light import lights, panels
    scene = bpy.context.scene
    layout = RecordingLayout()
    _draw(panels.VIEW3D_PT_caustic_cones, layout, types.SimpleNamespace(scene=scene, workspace=WORKSPACE))
    assert layout.labels()[0] == "No Caustic Cone lights in this scene"
    assert layout.operators()[0] == "object.caustic_cone_add"
    lights.add_caustic_cone(scene, "test_ring", power=0.5, name="B lamp", height=0.1524, fill=0.9, fixture="round")
    lights.add_caustic_cone(scene, "test_flat", power=2.0, name="A lamp")
    plain = bpy.data.objects.new("plain", bpy.data.lights.new("plain", "POINT"))
    scene.collection.objects.link(plain)
    layout = RecordingLayout()
    _draw(panels.VIEW3D_PT_caustic_cones, layout, types.SimpleNamespace(scene=scene, workspace=WORKSPACE))
    labels = layout.labels()
    assert labels[0] == "A lamp" and labels[3] == "B lamp" and "plain" not in labels
    assert labels[4] == "round, fill 0.90, height 15.2 cm"          # in the scene's units
    scene.unit_settings.system = "IMPERIAL"
    layout = RecordingLayout()
    _draw(panels.VIEW3D_PT_caustic_cones, layout, types.SimpleNamespace(scene=scene, workspace=WORKSPACE))
    assert layout.labels()[4] == "round, fill 0.90, height 6\""
    lumens = [c[1]["data"].lumens for c in layout.calls if c[0] == "prop" and c[1]["name"] == "lumens"]
    assert lumens == pytest.approx([2.0 * 683, 0.5 * 683])
