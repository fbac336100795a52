"""The `fit` verb end to end on synthetic captures, and every bad-input path (exit 2, one line, no files)."""
import glob
import os
import shutil

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose

import synthetic
from caustic_cones import cli
from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.exr import read_exr
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.evaluate import model_maps
from caustic_cones.fit import cone, pipeline, transport
from caustic_cones.lamp_profiles import predict, raytrace

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

APEX_OFFSET = -0.0275   # the synthetic apex sits 27.5 mm above the flame at both heights


@pytest.fixture(scope="module")
def captures(tmp_path_factory):
    root = tmp_path_factory.mktemp("captures")
    apparatus = load_apparatus()
    for height in ("six_inch", "fifteen_inch"):
        flame_z = apparatus.configuration("round", "none", height).flame_center[2]
        synthetic.write_capture(str(root / f"round-none-{height}"), synthetic.ring_intensity,
                                flame_z - APEX_OFFSET, height=height, seed=len(height))
    return str(root)


def test_fit_writes_profiles_that_predict_the_floor(captures, tmp_path, monkeypatch):
    monkeypatch.setattr(cone, "CROSSING_ITERATIONS", 60)   # test budget; the synthetic apex is constant anyway
    monkeypatch.setattr(raytrace, "FIT_RAYS", 20000)
    # the synthetic ring is far from the description: the cones free of its shape run too, on a small budget
    monkeypatch.setattr(transport, "ITERATIONS", 2)
    out = str(tmp_path / "fits")
    log = []
    results = pipeline.run_fit(captures, out, progress=log.append)
    assert any("fitting the cone the floors themselves give too" in line for line in log), log
    # no ground capture: fitted with the two heights there are, and said so
    assert any("fitting 2 of 3 heights (no capture folder for ground)" in line for line in log), log
    # every model is scored on the height it was not fitted to; the best one is kept
    choice = results["round-none"]["profile"].provenance["model_choice"]
    # (matched flux quantiles need two heights: the fit to the one lower height here has none to score)
    assert set(choice["held_out_rel_l2"]) == set(pipeline.MODELS) - {"quantile"}
    assert choice["chosen"] == min(choice["held_out_rel_l2"], key=choice["held_out_rel_l2"].get)
    assert choice["held_out_capture"] == "round-none-fifteen_inch"
    # the synthetic ring is not what the description's round lamp without water sends: the fit says so
    disagreement = results["round-none"]["profile"].provenance["description"]["disagreement"]
    assert all(row["warning"] for row in disagreement.values()), disagreement
    assert any(line.startswith("warning: round-none-six_inch: the description") for line in log), log
    assert os.path.exists(os.path.join(out, "crossing", "round-none.json"))
    assert os.path.exists(os.path.join(out, "description", "round-none.json"))
    profile = CausticConeProfile.load_json(os.path.join(out, "round-none.json"))
    assert os.path.exists(os.path.join(out, "round-none.ies"))
    assert len(profile.provenance["photographs"]) == 16
    assert (profile.intensity_low <= profile.intensity).all() and (profile.intensity <= profile.intensity_high).all()
    for height in ("six_inch", "fifteen_inch"):
        assert os.path.exists(os.path.join(out, "measured", f"round-none-{height}.exr"))
        assert os.path.exists(os.path.join(out, "ideal", f"round-none-{height}.json"))
    profiles = predict.ProfileSet.load(out)
    image, extrapolated, _ = model_maps.profile_set_floor_map(profiles, "round", 0.0, load_apparatus().height("six_inch"), res=128)
    truth = read_exr(os.path.join(captures, "round-none-six_inch", "floor.exr"))
    assert not extrapolated
    assert np.linalg.norm(image - truth) / np.linalg.norm(truth) < 0.06
    # (the synthetic ring is not the described lamp: past the photographed angles its light follows the description)
    assert_allclose(image.sum(), truth.sum(), rtol=0.05)


def _broken(captures, tmp_path, damage):
    root = tmp_path / "broken"
    shutil.copytree(os.path.join(captures, "round-none-six_inch"), root / "round-none-six_inch")
    damage(str(root / "round-none-six_inch" / "photos"))
    return str(root)


def _rewrite(photos, frame, transform):
    for path in glob.glob(os.path.join(photos, f"{frame}_*.jpg")):
        image = cv2.imread(path)
        cv2.imwrite(path, transform(image, path))


def _hide_marker(image, _):
    h = synthetic.camera_homography()
    p = h @ np.array([-0.55, 0.55, 1.0])
    u, v = int(p[0] / p[2]), int(p[1] / p[2])
    image[max(v - 45, 0):v + 45, max(u - 45, 0):u + 45] = 0
    return image


def _swap(photos):
    for path in glob.glob(os.path.join(photos, "lamp_on_*.jpg")):
        other = path.replace("lamp_on_", "lamp_off_")
        os.replace(path, path + ".tmp")
        os.replace(other, path)
        os.replace(path + ".tmp", other)


BAD = {
    "missing photo": (lambda p: os.remove(os.path.join(p, "lamp_on_1.jpg")), "lamp_on at exposure 1 s is missing"),
    "unreadable photo": (lambda p: open(os.path.join(p, "lamp_on_1.jpg"), "wb").write(b"not a jpeg"),
                         "not a JPEG file"),
    "marker hidden": (lambda p: [_rewrite(p, f, _hide_marker) for f in ("lamp_on", "lamp_off")],
                      "marker(s) [0] not found"),
    "saturated bracket": (lambda p: _rewrite(p, "lamp_on", lambda im, _: np.full_like(im, 255)), "saturated"),
    "black bracket": (lambda p: _rewrite(p, "lamp_on", lambda im, _: np.zeros_like(im)), "black"),
    "lamp_off brighter": (_swap, "lamp_off is brighter than lamp_on"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_capture_exits_2_with_one_line_and_writes_nothing(case, captures, tmp_path, capsys):
    damage, message = BAD[case]
    root = _broken(captures, tmp_path, damage)
    out = str(tmp_path / "fits")
    status = cli.main(["fit", "--captures", root, "--out", out])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "round-none-six_inch" in err[0] and message in err[0], err
    assert not os.path.exists(out)


def test_missing_meta_toml_exits_2_naming_the_file(captures, tmp_path, capsys):
    root = tmp_path / "partial"
    shutil.copytree(captures, root)
    os.remove(root / "round-none-six_inch" / "meta.toml")
    out = str(tmp_path / "fits")
    status = cli.main(["fit", "--captures", str(root), "--out", out])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1, err
    assert os.path.join("round-none-six_inch", "meta.toml") in err[0] and "missing" in err[0]
    assert not os.path.exists(out)


@pytest.mark.parametrize("edit, message", [
    (None, "no such file"),
    (lambda text: text.replace("radius = 0.005\n", ""), "missing key flame.radius"),
    (lambda text: text.replace("glass_ior = 1.52", "glass_ior = 0.7"), "materials.glass_ior must be a finite number in [1, 4]"),
])
def test_bad_apparatus_exits_2_naming_the_file_and_writes_nothing(edit, message, captures, tmp_path, capsys):
    path = tmp_path / "lamp.toml"
    if edit is not None:
        path.write_text(edit(open(load_apparatus().source, encoding="utf-8").read()), encoding="utf-8")
    out = str(tmp_path / "fits")
    status = cli.main(["fit", "--captures", captures, "--out", out, "--apparatus", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "lamp.toml" in err[0] and message in err[0], err
    assert not os.path.exists(out)


def test_photographs_that_cannot_be_one_lamp_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(raytrace, "FIT_RAYS", 20000)
    monkeypatch.setattr(cone, "CROSSING_ITERATIONS", 40)
    apparatus = load_apparatus()
    root = tmp_path / "mixed"
    # the ring lies farther out at 6 in (40 deg, r = 0.23 m) than at 15 in (15 deg, r = 0.13 m): no lamp does that
    for height, ring in (("six_inch", lambda t: synthetic.ring_intensity(t, 40.0, 2.0, base=0.0)),
                         ("fifteen_inch", lambda t: synthetic.ring_intensity(t, 15.0, 2.0, base=0.0))):
        flame_z = apparatus.configuration("round", "none", height).flame_center[2]
        synthetic.write_capture(str(root / f"round-none-{height}"), ring, flame_z, height=height, seed=3)
    out = str(tmp_path / "fits")
    status = cli.main(["fit", "--captures", str(root), "--out", out])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "cannot be one lamp" in err[0], err
    assert not os.path.exists(out)


def test_non_converging_profile_exits_2_naming_the_group(captures, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cone, "MAX_RELATIVE_RESIDUAL", -1.0)
    out = str(tmp_path / "fits")
    status = cli.main(["fit", "--captures", captures, "--out", out, "--config", "round-none-six"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "round-none" in err[0] and "did not converge" in err[0], err
    assert not os.path.exists(out)
