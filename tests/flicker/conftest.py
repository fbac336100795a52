"""Shared flame videos for the flicker tests (rendered once per session, in a tmp dir)."""
import pytest

from caustic_cones.rig import flame_video

VIDEO_SEED = 42
VIDEO_FPS = 120
VIDEO_SECONDS = 10
VIDEO_SIZE = [160, 160]


@pytest.fixture(scope="session")
def flame_clip(tmp_path_factory):
    """(path, truth) of a 10 s, 120 fps flame video like the rig's, at a smaller frame size."""
    path = tmp_path_factory.mktemp("flame") / "flame.mp4"
    truth = flame_video.write_flame_video(path, fps=VIDEO_FPS, seconds=VIDEO_SECONDS, size=VIDEO_SIZE,
                                          seed=VIDEO_SEED)
    return path, truth


@pytest.fixture(scope="session")
def flame_analysis(flame_clip):
    from caustic_cones.flicker.analyze import analyze_video

    return analyze_video(flame_clip[0])
