"""Fixtures the lamp tests share."""
import pytest


@pytest.fixture
def lit_hall(addon):
    """The hall's test section with jar lamps (3.1 m apart) and polycandela without large trays."""
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place

    bpy.ops.caustic_cones.build_mosque(section="test")
    scene = bpy.context.scene
    lamps_place.place_jar_lamps(scene, spacing=3.1)
    lamps_place.place_polycandela(scene, large=0)
    return bpy
