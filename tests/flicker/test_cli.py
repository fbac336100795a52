"""`python -m caustic_cones flicker ...`: outputs, and bad input (exit 2, one line, nothing written)."""
import json

import numpy as np
import pytest

from caustic_cones.cli import main
from caustic_cones.flicker.analyze import FlickerAnalysis


@pytest.mark.slow
def test_analyze_then_synthesize(flame_clip, tmp_path, capsys):
    video, truth = flame_clip
    assert main(["flicker", "analyze", str(video), "--out", str(tmp_path / "series.json")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert abs(summary["dominant_frequency_hz"] - truth["dominant_frequency_hz"]) < 0.5
    analysis = FlickerAnalysis.load_json(tmp_path / "series.json")
    assert len(analysis) == truth["frames"]
    args = ["flicker", "synthesize", str(tmp_path / "series.json"), "--frames", "300", "--count", "4",
            "--seed", "10", "--fps", "30", "--out", str(tmp_path / "s.npz"), "--model-out", str(tmp_path / "m.json")]
    assert main(args) == 0
    capsys.readouterr()
    arrays = np.load(tmp_path / "s.npz")
    assert arrays["brightness"].shape == (4, 300) and list(arrays["seeds"]) == [10, 11, 12, 13]
    # the saved model gives the same series
    assert main(["flicker", "synthesize", str(tmp_path / "m.json"), "--frames", "300", "--seed", "11",
                 "--fps", "30", "--out", str(tmp_path / "one.json")]) == 0
    one = json.loads((tmp_path / "one.json").read_text())
    assert np.array_equal(np.array(one["series"]["brightness"][0]), arrays["brightness"][1])


def _no_flame_video(path, frames=80):
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 60.0, (64, 64))
    rng = np.random.default_rng(1)
    for _ in range(frames):
        writer.write(np.clip(rng.normal(15, 3, (64, 64, 3)), 0, 255).astype(np.uint8))
    writer.release()


@pytest.mark.parametrize("case, message", [
    ("missing", "no such video"),
    ("junk", "cannot open"),
    ("empty_folder", "no image frames"),
    ("folder_without_fps", "--fps"),
    ("no_flame", "no flame"),
    ("too_short", "need at least"),
])
def test_bad_videos(case, message, tmp_path, capsys):
    source = tmp_path / "in"
    if case == "junk":
        source = tmp_path / "junk.mp4"
        source.write_bytes(b"not a video at all")
    elif case in ("empty_folder", "folder_without_fps"):
        source.mkdir()
        if case == "folder_without_fps":
            import cv2

            cv2.imwrite(str(source / "00000.png"), np.zeros((8, 8, 3), np.uint8))
    elif case == "no_flame":
        source = tmp_path / "dark.mp4"
        _no_flame_video(source)
    elif case == "too_short":
        from caustic_cones.rig.flame_video import write_flame_video

        source = tmp_path / "short.mp4"
        write_flame_video(source, fps=60, seconds=0.5, size=[64, 64], seed=1)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "series.json"
    assert main(["flicker", "analyze", str(source), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_bad_synthesis_input(tmp_path, capsys):
    (tmp_path / "x.json").write_text("{\"kind\": \"something\"}")
    (tmp_path / "y.json").write_text("not json")
    for name, message in (("x.json", "kind"), ("y.json", "not valid JSON"), ("z.json", "no such file")):
        assert main(["flicker", "synthesize", str(tmp_path / name), "--out", str(tmp_path / "o.json")]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1
    assert main(["flicker", "synthesize", str(tmp_path / "x.json"), "--count", "0"]) == 2
    assert not (tmp_path / "o.json").exists()
