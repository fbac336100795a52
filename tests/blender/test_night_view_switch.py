"""Night View: measured adaptation, the exposure it sets, the metadata it writes, switching back."""
import math

import pytest
from numpy.testing import assert_allclose


def _glowing_wall(bpy, strength):
    """A camera looking at an emission plane that fills its view: every pixel has radiance ``strength``."""
    from caustic_cones.blender.materials import shader_material

    scene = bpy.context.scene
    mesh = bpy.data.meshes.new("wall")
    mesh.from_pydata([(-50, -50, 0), (50, -50, 0), (50, 50, 0), (-50, 50, 0)], [], [(0, 1, 2, 3)])
    mesh.materials.append(shader_material("glow", "ShaderNodeEmission",
                                          {"Color": (1, 1, 1, 1), "Strength": strength})[0])
    scene.collection.objects.link(bpy.data.objects.new("wall", mesh))
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.location = (0, 0, 5)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = 64, 36
    scene.view_settings.exposure = 9.0
    scene.view_settings.view_transform = "AgX"
    return scene


def test_night_view_measures_sets_and_restores(addon, tmp_path):
    bpy = addon
    from caustic_cones.core import night_view

    strength = 0.0005                               # radiance W/m^2/sr -> 683 * 0.0005 = 0.34 cd/m^2
    scene = _glowing_wall(bpy, strength)
    settings = scene.caustic_cones
    settings.night_view = True
    assert settings.status == ""
    assert_allclose(settings.adaptation_luminance, 683 * strength + 1e-4, rtol=1e-3)
    assert_allclose(scene.view_settings.exposure, night_view.exposure_ev(settings.adaptation_luminance), rtol=1e-5)
    assert scene.view_settings.view_transform == "Standard"
    assert scene.render.use_stamp_note and f"{scene.view_settings.exposure:+.2f} EV" in scene.render.stamp_note_text
    assert not scene.render.use_stamp                 # metadata only, nothing burnt into the picture
    scene.render.engine, scene.cycles.samples = "CYCLES", 1
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "night.png")
    bpy.ops.render.render(write_still=True)
    import OpenImageIO as oiio
    image = oiio.ImageInput.open(scene.render.filepath)
    assert image.spec().getattribute("Note") == scene.render.stamp_note_text
    image.close()
    settings.night_view = False
    assert scene.view_settings.exposure == 9.0 and scene.view_settings.view_transform == "AgX"
    assert not scene.render.use_stamp_note


def test_night_view_without_a_camera_says_so(addon):
    bpy = addon
    scene = bpy.context.scene
    scene.caustic_cones.night_view = True
    assert "camera" in scene.caustic_cones.status
    with pytest.raises(RuntimeError, match="camera"):
        bpy.ops.scene.caustic_cones_measure_adaptation()
