"""Blender's conventions for the add-on's classes and properties (what Blender's own scripts follow)."""
import importlib
import pathlib
import re

import pytest

PACKAGE = pathlib.Path(__file__).parents[2] / "caustic_cones"
ANGLE_WORDS = ("angle", "azimuth", "tilt", "rotation")


def _registered_classes():
    import caustic_cones.blender as blender
    found = []
    for name in blender.modules:
        module = importlib.import_module(f"caustic_cones.blender.{name}")
        found += list(getattr(module, "classes", ()))
    return found


def test_operator_class_names_match_their_idnames(addon):
    bpy = addon
    operators = [cls for cls in _registered_classes() if issubclass(cls, bpy.types.Operator)]
    assert operators
    for cls in operators:
        category, separator, name = cls.__name__.partition("_OT_")
        assert separator and cls.bl_idname == f"{category.lower()}.{name}", cls.__name__


def test_angle_properties_are_angles_in_radians(addon):
    bpy = addon
    checked = 0
    for cls in _registered_classes():
        for name, annotation in getattr(cls, "__annotations__", {}).items():
            if getattr(annotation, "function", None) is bpy.props.FloatProperty \
                    and any(word in name.lower() for word in ANGLE_WORDS):
                assert annotation.keywords.get("subtype") == "ANGLE", f"{cls.__name__}.{name}"
                checked += 1
    assert checked >= 1


def test_labels_are_not_built_with_f_strings():
    # text=f"..." cannot be translated: Blender's scripts use iface_("... {}").format(...) with translate=False
    offenders = []
    for path in (PACKAGE / "blender").rglob("*.py"):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"\btext=f[\"']", line):
                offenders.append(f"{path.relative_to(PACKAGE)}:{number}")
    assert not offenders


def test_modules_inside_the_package_import_it_relatively():
    import ast
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [alias.name for alias in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            if any(name == "caustic_cones" or name.startswith("caustic_cones.") for name in names):
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert not offenders
