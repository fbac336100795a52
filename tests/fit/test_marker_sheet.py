"""The printable marker sheet: true scale (a page rendered at a known dpi measures the marker's side), the
markers' ids readable, and a folder for --out refused in one line, nothing written."""
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones import cli
from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.fit import marker_sheet

DPI = 300


def _render(figure):
    import io

    import cv2

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI)
    return cv2.imdecode(np.frombuffer(buffer.getvalue(), np.uint8), cv2.IMREAD_GRAYSCALE)


def test_each_marker_page_holds_its_marker_at_true_scale():
    import cv2

    rig = load_apparatus().photo_rig
    pages = marker_sheet.sheet_pages(rig, 1.2)
    assert len(pages) == 1 + len(rig["marker_ids"])
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, rig["marker_dictionary"])))
    for marker_id, page in zip(rig["marker_ids"], pages[1:]):
        image = _render(page)
        assert_allclose(image.shape, np.array([297, 210]) / 25.4 * DPI, atol=1)    # A4 portrait
        corners, ids, _ = detector.detectMarkers(image)
        assert ids is not None and ids.ravel().tolist() == [marker_id]
        quad = corners[0].reshape(4, 2)
        side_mm = np.linalg.norm(np.roll(quad, -1, axis=0) - quad, axis=1) / DPI * 25.4
        assert_allclose(side_mm, 1000 * rig["marker_side"], rtol=0.01)
        # printed as it is (read from below, the camera's side): the detector reads it unmirrored, top-left first
        assert quad[0][1] < quad[3][1] and quad[0][0] < quad[1][0]


def test_markers_verb_writes_a_pdf(tmp_path, capsys):
    out = tmp_path / "sheet.pdf"
    assert cli.main(["markers", "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(b"%PDF") and data.count(b"/Type /Page\n") + data.count(b"/Type /Page ") >= 1
    assert os.listdir(tmp_path) == ["sheet.pdf"]


@pytest.mark.parametrize("name, fragment", [("folder", "is a folder"), ("sheet.png", "ending in .pdf"),
                                            ("missing/sheet.pdf", "does not exist")])
def test_markers_verb_refuses_a_bad_out(tmp_path, capsys, name, fragment):
    target = tmp_path / name
    if name == "folder":
        target.mkdir()
    before = sorted(os.listdir(tmp_path))
    assert cli.main(["markers", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out") and fragment in err[0], err
    assert sorted(os.listdir(tmp_path)) == before
