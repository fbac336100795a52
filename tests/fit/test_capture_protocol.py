"""docs/capture.md followed end to end: the marker sheet, a user's folder of photographs from a camera of unknown
response, vignetting, distortion and gain (the rig's real-camera model: `rig --camera real --retake` of two
committed captures), `fit --captures` -> a cone, whose measured floors and predictions are checked against the
light-traced truth (floor.exr)."""
import os
import tomllib

import numpy as np
import pytest

from caustic_cones import cli
from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.exr import read_exr
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.fit import exif

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIGS = ("round-none-six_inch", "round-none-fifteen_inch")


def _rel_l2(image, truth):
    ok = np.isfinite(image) & (image > -0.5)       # the fit's measured maps hold -1 where unknown (markers)
    return float(np.linalg.norm(image[ok] - truth[ok]) / np.linalg.norm(truth[ok]))


@pytest.mark.skipif(not all(os.path.isfile(os.path.join(ROOT, "captures", c, "floor.exr")) for c in CONFIGS),
                    reason="needs the committed captures")
def test_the_capture_protocol_gives_a_cone(tmp_path, capsys):
    # 1. the markers, printed at true scale
    assert cli.main(["markers", "--out", str(tmp_path / "sheet.pdf")]) == 0
    # 2. the photographs: what a user's camera writes (the rig's model of one) in the folder layout of the page
    user = tmp_path / "my_captures"
    argv = ["rig", "--camera", "real", "--retake", os.path.join(ROOT, "captures"), "--out", str(user)]
    assert cli.main(argv + [a for c in CONFIGS for a in ("--config", c)]) == 0
    for config in CONFIGS:
        with open(user / config / "meta.toml", "rb") as handle:
            meta = tomllib.load(handle)
        assert "gain" not in meta and "exposures_s" not in meta and "lux_meter" in meta
        photos = sorted((user / config / "photos").glob("*.jpg"))
        assert len(photos) == 8 and all(exif.exposure_time(p) for p in photos)
        assert not (user / config / "photos" / "exposures.toml").exists()
        os.remove(user / config / "truth.toml")        # nothing the fit does may read the truth
    truths = {c: read_exr(os.path.join(ROOT, "captures", c, "floor.exr")).astype(float) for c in CONFIGS}
    # 3. the command
    fits = user / "fits"
    assert cli.main(["fit", "--captures", str(user), "--out", str(fits)]) == 0
    profile = CausticConeProfile.load_json(str(fits / "round-none.json"))
    assert profile.provenance["hdr"] == "recovered"
    calibration = profile.provenance["calibration"]
    # the measured floors: the camera's flaws taken out (measured 5.9 % and 4.2 %; the ideal camera's chain on
    # these photographs was 79 % and 56 % off)
    for config in CONFIGS:
        measured = read_exr(str(fits / "measured" / f"{config}.exr")).astype(float)
        truth = truths[config]
        if measured.shape != truth.shape:
            factor = truth.shape[0] // measured.shape[0]
            truth = truth.reshape(measured.shape[0], factor, measured.shape[1], factor).mean(axis=(1, 3))
        assert _rel_l2(measured, truth) < 0.10, (config, _rel_l2(measured, truth))
    assert calibration["camera"] == "recovered" and calibration["distortion_k1"] < -0.02
    # the cone predicts the photographed floors
    heights = load_apparatus().heights
    for config, height in zip(CONFIGS, ("six_inch", "fifteen_inch")):
        out = tmp_path / f"{config}.exr"
        assert cli.main(["floor-map", "--fixture", "round", "--fill", "0", "--height", str(heights[height]), "--profiles",
                         str(fits), "--out", str(out)]) == 0
        predicted = read_exr(str(out)).astype(float)
        assert _rel_l2(predicted, truths[config]) < 0.12, (config, _rel_l2(predicted, truths[config]))
