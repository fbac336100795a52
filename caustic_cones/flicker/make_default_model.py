"""Regenerate the built-in flicker model, ``caustic_cones/data/flicker/candle.json`` (not shipped: it needs OpenCV and scipy).

    python -m caustic_cones.flicker.make_default_model

The FlickerModel of a 10 s, 120 fps, 256 x 256 flame video rendered by
``caustic_cones.rig.flame_video.write_flame_video`` with seed DEFAULT_SEED, analysed by
``caustic_cones.flicker.analyze.analyze_video``: the same path a user's own flame video takes.
"""
import os
import sys
import tempfile

from .default_model import DEFAULT_SEED, MODEL_PATH


def make_default_model(path=MODEL_PATH):
    from ..rig.flame_video import write_flame_video
    from .analyze import analyze_video, write_json_atomic
    from .model import FlickerModel

    with tempfile.TemporaryDirectory() as folder:
        video = os.path.join(folder, "flame.mp4")
        truth = write_flame_video(video, fps=120, seconds=10, size=[256, 256], seed=DEFAULT_SEED)
        analysis = analyze_video(video)
    model = FlickerModel.from_analysis(analysis)
    model.provenance.update({"source": f"caustic_cones.rig.flame_video seed {DEFAULT_SEED}, 120 fps, 10 s, 256x256",
                             "truth_dominant_frequency_hz": truth["dominant_frequency_hz"],
                             "regenerate": "python -m caustic_cones.flicker.make_default_model"})
    write_json_atomic(path, model.to_dict())
    return model


if __name__ == "__main__":
    made = make_default_model()
    print(f"{MODEL_PATH}: dominant {made.dominant_peak()[0]:.3f} Hz, VAR order {len(made.coefficients)}")
    sys.exit(0)
