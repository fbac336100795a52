"""A stand-in for Blender's UILayout, to test panels' draw() without a GUI (pytest and the install walk use it).

It imports nothing of the project, so the install walk can use it with the checkout off sys.path.
"""
import types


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


def draw_panel(cls, layout, context):
    """Call the panel's draw() with a stand-in ``self`` whose layout records."""
    cls.draw(types.SimpleNamespace(layout=layout), context)
