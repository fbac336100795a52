"""A flame video read by Blender's own movie support, for Build Flicker inside Blender (which ships no OpenCV).

The video becomes a movie strip of a temporary scene's sequencer, rendered frame by frame at the video's own size
to PNG files in a private temporary folder, each read back as an image (``bpy.data.images.load``) and handed on as
the uint8 BGR array the flicker analysis measures (``flicker.analyze.analyze_frames``), as OpenCV would give it. The
render uses the "Standard" view transform with no look, no dither and no compositing, so a pixel comes back as the
video's value (Blender decodes to scene linear and encodes back to sRGB on save). The scene, the strip, the clip and
every image (the Render Result too, if it made it) are removed afterwards, and so is the folder, also when reading
fails.
"""
import os
import tempfile

import bpy
import numpy as np

from ...core.errors import InputError
from ...flicker.spectrum import check_fps


def _probe(path):
    """(fps, frame count, (width, height)) of ``path`` as Blender's movie reader sees it; InputError if it cannot."""
    try:
        clip = bpy.data.movieclips.load(path, check_existing=False)
    except RuntimeError as error:
        raise InputError(f"{path}: Blender cannot open it as a video ({' '.join(str(error).split())})") from None
    try:
        fps, count, size = float(clip.fps), int(clip.frame_duration), tuple(clip.size)
    finally:
        bpy.data.movieclips.remove(clip)
    if count < 1 or min(size) < 1:
        raise InputError(f"{path}: Blender cannot open it as a video (no frames)")
    return check_fps(fps, f"{path}: frame rate"), count, size


def _read_png(file, size):
    image = bpy.data.images.load(file, check_existing=False)
    try:
        rgba = np.empty(size[0] * size[1] * 4, dtype=np.float32)
        image.pixels.foreach_get(rgba)
    finally:
        bpy.data.images.remove(image)
    rgb = rgba.reshape(size[1], size[0], 4)[::-1, :, :3]            # Blender's rows go up; a frame's go down
    return np.ascontiguousarray((np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)[:, :, ::-1])


def movie_frames(path):
    """(fps, frame iterator of uint8 BGR arrays, frame count) of the video at ``path``, read by Blender."""
    path = os.path.abspath(path)
    if os.path.isdir(path):
        raise InputError(f"{path}: a folder; give a flame video file or a flicker JSON")
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such video file")
    fps, count, size = _probe(path)

    def frames():
        had_result = "Render Result" in bpy.data.images      # rendering makes it; what the reader made it removes
        scene = bpy.data.scenes.new("Caustic Cones movie reader")
        folder = tempfile.mkdtemp(prefix="caustic-cones-movie-")
        try:
            scene.sequence_editor_create()
            scene.sequence_editor.strips.new_movie("flame", path, 1, 1)
            render = scene.render
            render.resolution_x, render.resolution_y, render.resolution_percentage = size[0], size[1], 100
            render.use_sequencer, render.use_compositing, render.dither_intensity = True, False, 0.0
            render.image_settings.file_format, render.image_settings.color_mode = "PNG", "RGB"
            scene.view_settings.view_transform, scene.view_settings.look = "Standard", "None"
            scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
            for frame in range(1, count + 1):
                file = os.path.join(folder, "frame.png")
                scene.frame_set(frame)
                render.filepath = file
                with bpy.context.temp_override(scene=scene):
                    bpy.ops.render.render(write_still=True, scene=scene.name)
                yield _read_png(file, size)
        finally:
            bpy.data.scenes.remove(scene)
            if not had_result and "Render Result" in bpy.data.images:
                bpy.data.images.remove(bpy.data.images["Render Result"])
            for name in os.listdir(folder):
                os.remove(os.path.join(folder, name))
            os.rmdir(folder)

    return fps, frames(), count
