"""Blender's own movie reader gives Build Flicker the frames OpenCV gives the command line, and leaves nothing."""
import numpy as np
import pytest

from tests.conftest import datablock_counts


@pytest.fixture
def flame_video(tmp_path):
    from caustic_cones.rig.flame_video import write_flame_video

    path = tmp_path / "flame.mp4"
    write_flame_video(path, fps=120, seconds=1, size=[64, 64], seed=7)
    return path


def test_blender_reads_the_frames_opencv_reads(addon, flame_video):
    bpy = addon
    from caustic_cones.blender.flicker.movie import movie_frames
    from caustic_cones.flicker.analyze import analyze_frames, analyze_video
    from caustic_cones.flicker.video import open_video

    before = datablock_counts(bpy)
    fps, frames, count = movie_frames(str(flame_video))
    ours = list(frames)
    cv_fps, cv_frames, _ = open_video(str(flame_video))
    theirs = list(cv_frames)
    assert (fps, count, len(ours)) == (cv_fps, len(theirs), len(theirs)) and fps == pytest.approx(120.0)
    assert ours[0].dtype == np.uint8 and ours[0].shape == theirs[0].shape == (64, 64, 3)
    difference = np.abs(np.stack(ours).astype(int) - np.stack(theirs).astype(int))
    # the same FFmpeg underneath; the two convert YUV to RGB a level or two apart
    assert difference.max() <= 3 and difference.mean() < 2.0
    assert datablock_counts(bpy) == before and "Render Result" not in bpy.data.images
    a, b = analyze_frames(str(flame_video), fps, iter(ours)), analyze_video(str(flame_video))
    # within what the analysis recovers of the true series (0.018 Hz on the 27 flame videos)
    assert a.dominant_frequency_hz == pytest.approx(b.dominant_frequency_hz, abs=0.018)
    np.testing.assert_allclose(a.brightness, b.brightness, rtol=0.02)


def test_a_folder_or_a_missing_file_is_one_line(addon, tmp_path):
    from caustic_cones.blender.flicker.movie import movie_frames
    from caustic_cones.core.errors import InputError

    with pytest.raises(InputError, match="a folder; give a flame video file"):
        movie_frames(str(tmp_path))
    with pytest.raises(InputError, match="no such video file"):
        movie_frames(str(tmp_path / "none.mp4"))
