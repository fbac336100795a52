"""The built-in flicker model (``caustic_cones/data/flicker/candle.json``): loading it needs only numpy.

It is the FlickerModel of a 10 s, 120 fps, 256 x 256 flame video rendered by
``caustic_cones.rig.flame_video.write_flame_video`` with seed DEFAULT_SEED, analysed
by ``caustic_cones.flicker.analyze.analyze_video``: the same path a user's own flame
video takes. ``python -m caustic_cones.flicker.make_default_model`` regenerates it
(that needs OpenCV and scipy, which Blender does not ship).
"""
from ..data import FLICKER_MODEL as MODEL_PATH

DEFAULT_SEED = 2009


def load_default_model():
    from .analyze import read_json
    from .model import FlickerModel

    return FlickerModel.from_dict(read_json(MODEL_PATH))
