"""Photos -> calibrated, rectified floor irradiance, on a synthetic capture with a known camera and
(when present) on a committed rig capture against its truth.toml pose and floor.exr."""
import math
import os
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

import synthetic
from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.exr import read_exr
from caustic_cones.fit import calibrate, markers, photos, radial

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def capture_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("captures") / "round-none-six_inch"
    h = synthetic.write_capture(str(folder), synthetic.ring_intensity, 0.2)
    return str(folder), h


def _project(h, points):
    p = np.c_[points, np.ones(len(points))] @ h.T
    return p[:, :2] / p[:, 2:]


def test_homography_from_markers_is_subpixel(capture_folder):
    folder, true_h = capture_folder
    capture = photos.load_capture(folder)
    rig = load_apparatus().photo_rig
    found = [markers.detect(np.round(img.mean(axis=-1)).astype(np.uint8)) for img in capture.frames["lamp_on"]]
    h, residual = markers.homography(found, rig["marker_ids"], rig["marker_centers"], rig["marker_side"])
    grid = np.array([[x, y] for x in np.linspace(-0.6, 0.6, 7) for y in np.linspace(-0.6, 0.6, 7)])
    error = np.linalg.norm(_project(h, grid) - _project(true_h, grid), axis=1)
    assert error.max() < 0.5, error.max()
    assert residual < 1.5


def test_measured_floor_matches_the_analytic_irradiance(capture_folder):
    folder, _ = capture_folder
    capture = photos.load_capture(folder)
    m = calibrate.measure_floor(capture, load_apparatus().photo_rig, 1.2, 128)
    truth = read_exr(os.path.join(folder, "floor.exr"))
    ok = np.isfinite(m.irradiance)
    assert ok.mean() > 0.9          # only markers (and nothing else) are masked
    rel = np.linalg.norm(m.irradiance[ok] - truth[ok]) / np.linalg.norm(truth[ok])
    assert rel < 0.03, rel
    # absolute calibration E = pi v / (gain t T): the flux through the map within 1 %
    assert_allclose(m.irradiance[ok].sum() / truth[ok].sum(), 1.0, atol=0.01)
    x, y = radial.find_axis(m.irradiance, 1.2)
    assert math.hypot(x, y) < 0.001


def test_axis_is_subpixel_and_outliers_are_rejected():
    x, y = markers.grid_points(1.2, 128)
    true_centre = (0.0123, -0.0071)
    image = synthetic.floor_irradiance(x - true_centre[0], y - true_centre[1], synthetic.ring_intensity, 0.2)
    image[:10, :10] = np.nan
    centre = radial.find_axis(image, 1.2)
    assert_allclose(centre, true_centre, atol=0.2 * 1.2 / 128)
    clean = radial.radial_profile(image, 1.2, centre)
    hot = image.copy()
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(20, 108, 40), rng.integers(20, 108, 40)
    hot[rows, cols] *= 50
    dirty = radial.radial_profile(hot, 1.2, centre)
    assert dirty.rejected.sum() >= 35
    good = clean.valid() & dirty.valid()
    assert_allclose(dirty.mean[good], clean.mean[good], rtol=0.02)


@pytest.mark.skipif(not os.path.exists(os.path.join(ROOT, "captures", "round-high-fifteen_inch", "truth.toml")),
                    reason="rig capture not present")
def test_rig_capture_measurement_against_truth():
    folder = os.path.join(ROOT, "captures", "round-high-fifteen_inch")
    with open(os.path.join(folder, "truth.toml"), "rb") as handle:
        true_h = np.array(tomllib.load(handle)["camera"]["homography_sheet_to_pixel"])
    capture = photos.load_capture(folder)
    m = calibrate.measure_floor(capture, load_apparatus().photo_rig, 1.2, 256)
    grid = np.array([[x, y] for x in np.linspace(-0.55, 0.55, 5) for y in np.linspace(-0.55, 0.55, 5)])
    assert np.linalg.norm(_project(m.homography, grid) - _project(true_h, grid), axis=1).max() < 0.5
    truth = read_exr(os.path.join(folder, "floor.exr"))
    ok = np.isfinite(m.irradiance)
    assert np.linalg.norm(m.irradiance[ok] - truth[ok]) / np.linalg.norm(truth[ok]) < 0.05
