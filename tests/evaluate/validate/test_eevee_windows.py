"""The EEVEE-windows measurement: a reference that one window makes exactly scores 0 for it and for the near light it
came from, two other windows do not, the window's smooth bump takes a few spots, the rendered EEVEE column comes from
near_field.json's rows, and no references is one line."""
import math

import numpy as np
import pytest

from caustic_cones.core.apparatus import load_apparatus
from caustic_cones.core.planes import Plane
from caustic_cones.core.spot_bundle import influence_window
from caustic_cones.evaluate.validate import eevee_windows
from caustic_cones.lamp_profiles import light_table
from caustic_cones.lamp_profiles.predict import ProfileSet


def test_a_one_window_truth_scores_zero_for_one_window(tmp_path):
    from caustic_cones.rig.plane_references import write_reference

    app, profiles = load_apparatus(), ProfileSet.load()
    configuration = app.configuration("round", 0.9, 0.2)
    flame_z = float(configuration.flame_center[2])
    profile, _ = profiles.profile("round", 0.9)
    # the table: the round globe's far field and one window's worth of near field at the one window's reach
    theta = np.linspace(0.0, math.pi, light_table.TABLE_NODES)
    _, relative, peak = light_table.table(profile)
    layout = light_table.NearTable(np.zeros((24, theta.size)), 1.0)
    window = influence_window(layout.distance / light_table.window_reaches(1)[0])
    values = relative * peak + window[:, None] * (0.5 * peak * np.exp(-((theta - 0.3) / 0.1) ** 2))[None, :]
    table = light_table.NearTable(values / values.max(), float(values.max()))
    plane = Plane.tilted(math.radians(30.0))
    res = 8
    points = plane.grid(0.6, 2 * res)
    truth = table.irradiance_at((0.0, 0.0, flame_z), points, np.array(plane.normal))
    truth = truth.reshape(res, 2, res, 2).mean(axis=(1, 3))
    ident = "round-0.9-0.2-tilt30"
    write_reference(str(tmp_path), ident, "round", 0.9, 0.2, "tilt", plane, 0.6, truth, 0.01, 2, 1.0, 1, 1.0,
                    configuration)
    rows = eevee_windows.score([str(tmp_path / ident)], profiles, app, {ident: {"eevee": 0.25}},
                               near_cache={("round", 0.9): (profile, table, 0.0)})
    row = rows[0]
    assert row["near_light"] < 1e-6 and row["windows_1"] < 1e-6
    assert row["windows_2"] > 1e-3          # two other reaches cannot make that window exactly
    assert row["eevee"] == 0.25 and row["tilt_deg"] == pytest.approx(30.0)
    # the one window's bump as spots: a few, within 2 % of the far field's norm
    ((spots, error),) = eevee_windows.window_spot_fits(table, 1)
    assert spots < eevee_windows.MAX_SPOTS and error <= eevee_windows.SPOT_TOLERANCE
    out = tmp_path / "eevee_windows.md"
    eevee_windows.write_report(rows, str(out), str(tmp_path), {"round": (12, [(spots, error)])})
    text = out.read_text()
    assert f"| round | {spots} | {100 * error:.1f} % | {12 + spots} |" in text
    assert "Tilted floors 0-60° at 10-40 cm, 1 surfaces" in text
    assert "| M = 1 | 0.0 % | 0.0 % | 1 of 1 |" in text and "| EEVEE today (rendered) | 25.0 % |" in text


def test_no_references_is_one_line(tmp_path, capsys):
    assert eevee_windows.main(["--references", str(tmp_path / "none"), "--out", str(tmp_path / "out.md")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no plane references" in err[0]
    assert not (tmp_path / "out.md").exists()
