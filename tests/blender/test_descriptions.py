"""Every property and operator the add-on registers has a tooltip (a non-empty description).

Walks the registered classes themselves (operators, their parameters, property groups, the add-on
preferences) and the properties the add-on adds to Blender's own types, so a new field without a
description fails here instead of showing an empty tooltip.
"""
import pytest

pytestmark = pytest.mark.usefixtures("addon")

# RNA's own members of every struct, not the add-on's fields
_STRUCT_MEMBERS = {"rna_type", "name", "bl_idname"}


def _ours(bpy, base):
    return [cls for cls in base.__subclasses__() if cls.__module__.startswith("caustic_cones") and cls.is_registered]


def _undescribed(properties, where):
    return [f"{where}.{prop.identifier}" for prop in properties
            if prop.identifier not in _STRUCT_MEMBERS and not prop.description.strip()]


def test_every_operator_and_its_parameters_have_descriptions(blender):
    bpy = blender
    operators = _ours(bpy, bpy.types.Operator)
    assert len(operators) >= 10                  # the walk sees the add-on's operators at all
    missing = []
    for cls in operators:
        module, name = cls.bl_idname.split(".")
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        if not rna.description.strip():
            missing.append(cls.bl_idname)
        missing += _undescribed(rna.properties, cls.bl_idname)
    assert missing == []


def test_every_property_group_field_and_preference_has_a_description(blender):
    bpy = blender
    groups = _ours(bpy, bpy.types.PropertyGroup) + _ours(bpy, bpy.types.AddonPreferences)
    assert len(groups) >= 4
    missing = []
    for cls in groups:
        missing += _undescribed(cls.bl_rna.properties, cls.__name__)
    assert missing == []


def test_the_fields_added_to_blenders_own_types_have_descriptions(blender):
    bpy = blender
    added = []
    for kind in ("Scene", "Object", "Light", "World", "WindowManager"):
        for prop in getattr(bpy.types, kind).bl_rna.properties:
            if prop.identifier.startswith("caustic_cone"):
                added.append(prop)
                if not prop.description.strip():
                    pytest.fail(f"{kind}.{prop.identifier} has no description")
    assert len(added) >= 2
