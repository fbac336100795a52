"""Numerical stability on hard cases (issue 7): a finite, physically sensible answer or a clear error.

Never a NaN, an inf, a hang or a crash. The bpy-free cases run in this process; the
Blender cases run once in a child process (``blender_cases.py``) and each test reads
its case's numbers. ``reports/bench/hard_cases.md`` lists every case and what it gives.

The floor-map (model) cases use a synthetic set of "fitted" profiles written here
(``--profiles``), so they test the code paths (interpolation, extrapolation, heights,
tilt) whatever the state of ``captures/fits``.
"""
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.cli import main as cli_main
from caustic_cones.core import planes
from caustic_cones.core.apparatus import FIXTURE_NAMES, load_apparatus
from caustic_cones.core.errors import InputError
from caustic_cones.core.exr import read_exr
from caustic_cones.core.ies import parse_ies, read_ies, write_ies
from caustic_cones.core.profile import CausticConeProfile
from caustic_cones.core.spot_bundle import fit_spot_bundle

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CAPTURE = os.path.join(ROOT, "captures", "round-high-fifteen_inch")
sys.path.insert(0, HERE)
from blender_cases import fold_profile, ring_profile  # noqa: E402


def exact_square_flux(profile, depth, extent, samples=200001):
    """Flux (W per W) a profile at ``depth`` above a level floor sends into the centred square of side ``extent``.

    Independent of the floor-map code: Phi = 2 pi int I(theta) sin(theta) f(depth tan theta) dtheta, with
    f(r) the fraction of the circle of radius r inside the square (1 for r <= a, 1 - (4/pi) acos(a/r) up to
    a sqrt 2, then 0; a = extent/2), on a fine theta grid that includes every profile knot.
    """
    a = extent / 2
    theta = np.union1d(np.linspace(0, math.atan(a * math.sqrt(2) / depth), samples), profile.theta[profile.theta < 1.56])
    theta = theta[theta <= math.atan(a * math.sqrt(2) / depth)]
    r = depth * np.tan(theta)
    f = np.where(r <= a, 1.0, 1.0 - 4 / math.pi * np.arccos(np.minimum(a / np.maximum(r, 1e-300), 1.0)))
    return float(2 * math.pi * np.trapz(profile.evaluate(theta) * np.sin(theta) * np.clip(f, 0, 1), theta))


# --- the floor-map contract (model engine) on extreme arguments -------------------------------------------------

def synthetic_fits(folder, fills=(0.0, 0.5, 0.9)):
    """'Fitted' profiles for every fixture: a ring whose angle moves with fill, near-field apex and source."""
    for fixture in FIXTURE_NAMES:
        for fill in fills:
            ring = math.radians(20 + 15 * fill)
            profile = CausticConeProfile.from_function(
                lambda t, ring=ring: 1 / (4 * math.pi) * (0.6 + 3 * np.exp(-0.5 * ((t - ring) / math.radians(4)) ** 2)),
                samples=721, apex_offset=0.01, source_radius=0.004, fixture=fixture, fill=fill,
                provenance={"kind": "fitted", "heights_m": [0.0001, 0.1524, 0.381], "source": "hard-case synthetic"})
            profile.save_json(os.path.join(folder, f"{fixture}-{fill:g}.json"))
    return folder


@pytest.fixture(scope="module")
def fits(tmp_path_factory):
    return synthetic_fits(str(tmp_path_factory.mktemp("fits")))


def floor_map(fits, tmp_path, capsys, *args):
    """Run `floor-map --engine model` in-process; (exit status, map or None, JSON or None, stderr)."""
    out = os.path.join(str(tmp_path), "map.exr")
    if os.path.exists(out):
        os.remove(out)
    status = cli_main(["floor-map", "--engine", "model", "--profiles", fits, "--out", out, *map(str, args)])
    captured = capsys.readouterr()
    if status != 0:
        return status, None, None, captured.err
    return status, read_exr(out).astype(np.float64), json.loads(captured.out.strip().splitlines()[-1]), captured.err


def assert_sensible(image, extent, res):
    assert image.shape == (res, res)
    assert np.isfinite(image).all() and (image >= 0).all()
    flux = image.sum() * (extent / res) ** 2
    assert 0 <= flux <= 1.0 + 1e-6, flux
    return flux


@pytest.mark.parametrize("height", [0.0, 1e-4, 10.0])
def test_height_floor_touching_the_glass_and_ten_metres(fits, tmp_path, capsys, height):
    status, image, info, err = floor_map(fits, tmp_path, capsys, "--fixture", "round", "--fill", 0.9,
                                         "--height", height, "--res", 64)
    assert status == 0, err
    flux = assert_sensible(image, 1.2, 64)
    assert flux > 0
    assert info["extrapolated"] is not (0.0001 <= height <= 0.381)   # the synthetic fits' captured heights


def test_height_100x_the_captures_is_a_clear_error(fits, tmp_path, capsys):
    status, _, _, err = floor_map(fits, tmp_path, capsys, "--fixture", "round", "--fill", 0.9,
                                  "--height", 100 * 0.381, "--res", 16)
    assert status == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "height" in lines[0] and "Traceback" not in err
    assert not os.path.exists(os.path.join(str(tmp_path), "map.exr"))


def test_height_100x_the_ground_capture_answers(fits, tmp_path, capsys):
    status, image, info, err = floor_map(fits, tmp_path, capsys, "--fixture", "cone", "--fill", 0.5,
                                         "--height", 100 * 0.0001, "--res", 32)
    assert status == 0, err
    assert_sensible(image, 1.2, 32)


def test_grazing_floor_tilt_80(fits, tmp_path, capsys):
    status, image, info, err = floor_map(fits, tmp_path, capsys, "--fixture", "flat", "--fill", 0.5,
                                         "--height", 0.381, "--tilt", 80, "--res", 32)
    assert status == 0, err
    assert_sensible(image, 1.2, 32)
    assert image[:, :16].sum() > image[:, 16:].sum()      # the half nearer the lamp (-u) is brighter
    assert info["extrapolated"] is True


@pytest.mark.parametrize("fill, extrapolated", [(0.0, False), (1.0, True)])
def test_fill_exactly_0_and_1(fits, tmp_path, capsys, fill, extrapolated):
    status, image, info, err = floor_map(fits, tmp_path, capsys, "--fixture", "round", "--fill", fill,
                                         "--height", 0.1524, "--res", 32)
    assert status == 0, err
    assert_sensible(image, 1.2, 32)
    assert info["extrapolated"] is extrapolated


def test_fill_far_outside_the_captured_range_extrapolates_sensibly(tmp_path, capsys):
    """Profiles captured at fills 0 and 0.3 only; fill 1 is 3.3x the captured span beyond it."""
    folder = synthetic_fits(str(tmp_path / "narrow"), fills=(0.0, 0.3))
    status, image, info, err = floor_map(folder, tmp_path, capsys, "--fixture", "round", "--fill", 1.0,
                                         "--height", 3.0, "--extent", 8, "--res", 32)
    assert status == 0, err
    assert_sensible(image, 8.0, 32)
    assert info["extrapolated"] is True


@pytest.mark.parametrize("fill", ["-0.1", "1.0000001", "nan", "inf"])
def test_fill_outside_0_1_is_a_clear_error(fits, tmp_path, capsys, fill):
    status, _, _, err = floor_map(fits, tmp_path, capsys, "--fixture", "round", "--fill", fill, "--height", 0.3)
    assert status == 2 and "fill" in err and "Traceback" not in err


@pytest.mark.parametrize("fixture", FIXTURE_NAMES)
@pytest.mark.parametrize("fill", [0.0, 1.0])
def test_apparatus_fill_exactly_0_and_1_builds_a_closed_lamp(fixture, fill):
    app = load_apparatus()
    config = app.configuration(fixture, fill, 0.381)
    fx = config.fixture
    assert config.height + fx.inner_bottom_z <= config.water_z <= config.oil_z < config.height + fx.rim_z
    assert config.flame_center[2] + config.flame_radius < config.height + fx.rim_z
    assert config.has_water is (fill > 0)
    for interface in config.interfaces:
        v, f, n = interface.mesh(16)
        assert np.isfinite(v).all() and np.isfinite(n).all() and len(f) > 0
        assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)


@pytest.mark.parametrize("fill", [0.0, 1.0])
def test_mitsuba_light_tracing_at_fill_0_and_1_and_one_sample(fill):
    from caustic_cones.rig import tracer
    config = load_apparatus().configuration("round", fill, 0.1524)
    scene = tracer.build_scene(config, 1.2, 8, 1, 0, azimuth_segments=32)
    image = tracer.render_irradiance(scene, 0)
    assert_sensible(image, 1.2, 8)


# --- profiles: folds, powers, float precision, samples -----------------------------------------------------------

def test_fold_caustic_profile_stays_finite_and_conserves_flux():
    profile = fold_profile()
    background = CausticConeProfile(theta=[0, math.pi], intensity=[1 / (4 * math.pi)] * 2)
    peak_flux = profile.total_flux() - background.total_flux()
    # the fold's flux, integrated by hand: a triangle of height (1000 - 1)/(4 pi), half-width w at 20 deg
    w = math.radians(0.05)
    assert_allclose(peak_flux, 2 * math.pi * 999 / (4 * math.pi) * w * math.sin(math.radians(20)), rtol=1e-3)
    image = planes.profile_floor_map(profile, 0.5, 1.2, 64, supersample=4)
    assert np.isfinite(image).all() and (image >= 0).all()
    bundle = fit_spot_bundle(profile, tolerance=0.02, max_spots=8)
    assert math.isfinite(bundle.error) and all(math.isfinite(light.intensity) for light in bundle.lights)
    assert np.isfinite(bundle.evaluate(profile.theta)).all()


def test_fold_caustic_survives_an_ies_round_trip(tmp_path):
    profile = fold_profile()
    path = str(tmp_path / "fold.ies")
    write_ies(profile, path)
    back = read_ies(path)
    assert np.isfinite(back.intensity).all()
    assert_allclose(back.total_flux(), profile.total_flux(), rtol=1e-5)


def test_analytic_power_extremes_are_linear():
    profile = ring_profile()
    points = planes.floor_points(1.2, 16, 0.0, 1)
    normal = planes.floor_frame(0.0)[0]
    base = planes.irradiance_at(profile, (0, 0, 0.5), points, normal, power=1.0)
    for power in (1e-6, 1e6):
        scaled = planes.irradiance_at(profile, (0, 0, 0.5), points, normal, power=power)
        assert np.isfinite(scaled).all()
        assert_allclose(scaled, power * base, rtol=1e-12)


def test_analytic_lamps_100_m_from_the_origin_match_the_origin():
    profile = ring_profile()
    normal = planes.floor_frame(0.0)[0]
    points = planes.floor_points(1.2, 32, 0.0, 2)
    here = planes.irradiance_at(profile, (0, 0, 0.5), points, normal)
    offset = np.array([100.0, -100.0, 0.0])
    far = planes.irradiance_at(profile, offset + (0, 0, 0.5), points + offset, normal)
    assert_allclose(far, here, rtol=1e-9, atol=1e-12)


def test_analytic_thousand_lamps_sum_is_finite_and_additive():
    profile = ring_profile()
    normal = planes.floor_frame(0.0)[0]
    points = planes.floor_points(4.0, 32, 0.0, 1)
    apexes = [(x, y, 2.0) for x in np.linspace(-1, 1, 25) for y in np.linspace(-1, 1, 40)]
    total = sum(planes.irradiance_at(profile, apex, points, normal) for apex in apexes)
    assert len(apexes) == 1000 and np.isfinite(total).all()
    one = planes.irradiance_at(profile, (0.0, 0.0, 2.0), points, normal)
    assert total.sum() < 1000 * one.max() * total.size


def test_analytic_one_and_ten_thousand_samples_per_pixel():
    """supersample k gives k^2 samples per pixel: 1 and 10 000 (k = 100) both finite; 10 000 is converged."""
    profile = ring_profile()
    one = planes.profile_floor_map(profile, 0.5, 1.2, 4, supersample=1)
    many = planes.profile_floor_map(profile, 0.5, 1.2, 4, supersample=100)
    finer = planes.profile_floor_map(profile, 0.5, 1.2, 4, supersample=200)
    assert np.isfinite(one).all() and np.isfinite(many).all()
    assert_allclose(many, finer, rtol=2e-3)
    # the flux of the pixel-averaged map equals the exact flux into the square
    assert_allclose(many.sum() * 0.3 ** 2, exact_square_flux(profile, 0.5, 1.2), rtol=1e-3)


# --- malformed files ---------------------------------------------------------------------------------------------

GOOD_IES = ("IESNA:LM-63-2002\n[TEST] t\nTILT=NONE\n1 -1 1 3 1 1 2 0 0 0\n1 1 0\n0 90 180\n0\n10 5 0\n")


@pytest.mark.parametrize("text, fragment", [
    ("", "empty"),
    ("IESNA:LM-63-2002\n[TEST] t\n1 -1 1 3 1 1 2 0 0 0\n", "TILT"),
    ("IESNA:LM-63-2002\nTILT=INCLUDE\n1 -1 1 3 1 1 2 0 0 0\n", "TILT"),
    (GOOD_IES.replace("10 5 0", "10 5"), ""),
    (GOOD_IES.replace("10 5 0", "10 five 0"), "number"),
    (GOOD_IES.replace("10 5 0", "10 -5 0"), ""),
    (GOOD_IES.replace("0 90 180", "0 180 90"), ""),
    (GOOD_IES.replace("10 5 0", "10 nan 0"), ""),
    (GOOD_IES.replace("10 5 0", "10 inf 0"), ""),
    (GOOD_IES.replace("1 -1 1 3 1 1 2", "1 -1 1 -3 1 1 2"), ""),
    (GOOD_IES.replace("1 -1 1 3 1 1 2", "1 -1 1 3 1 3 2"), ""),
    ("\x00\x01\x02\xff garbage", ""),
])
def test_malformed_ies_is_a_clear_input_error(text, fragment):
    parse_ies(GOOD_IES)   # the unbroken file parses
    with pytest.raises(InputError) as error:
        parse_ies(text)
    message = str(error.value)
    assert message and "\n" not in message and fragment.lower() in message.lower()


def test_missing_and_binary_ies_files(tmp_path):
    with pytest.raises(InputError):
        read_ies(str(tmp_path / "nope.ies"))
    path = tmp_path / "binary.ies"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(InputError):
        read_ies(str(path))


PROFILE_CASES = [
    ("truncated", '{"theta_deg": [0, 90, 180], "intensity": [1, 2'),
    ("not an object", '[0, 90, 180]'),
    ("missing intensity", '{"theta_deg": [0, 90, 180]}'),
    ("strings", '{"theta_deg": [0, 90, 180], "intensity": ["a", "b", "c"]}'),
    ("ragged", '{"theta_deg": [0, 90, 180], "intensity": [[1, 2], [3]]}'),
    ("null value", '{"theta_deg": [0, 90, 180], "intensity": [0.1, null, 0.1]}'),
    ("lengths differ", '{"theta_deg": [0, 90, 180], "intensity": [0.1, 0.1]}'),
    ("one sample", '{"theta_deg": [0], "intensity": [0.1]}'),
    ("theta decreasing", '{"theta_deg": [0, 120, 90, 180], "intensity": [0.1, 0.1, 0.1, 0.1]}'),
    ("theta short of 180", '{"theta_deg": [0, 90, 170], "intensity": [0.1, 0.1, 0.1]}'),
    ("negative intensity", '{"theta_deg": [0, 90, 180], "intensity": [0.1, -0.1, 0.1]}'),
    ("negative source", '{"theta_deg": [0, 90, 180], "intensity": [0.1, 0.1, 0.1], "source_radius": -1}'),
    ("fill > 1", '{"theta_deg": [0, 90, 180], "intensity": [0.1, 0.1, 0.1], "fill": 2}'),
    ("empty file", ''),
]
NAN_CASES = [
    ("NaN intensity", '{"theta_deg": [0, 90, 180], "intensity": [0.1, NaN, 0.1]}'),
    ("Infinity intensity", '{"theta_deg": [0, 90, 180], "intensity": [0.1, Infinity, 0.1]}'),
    ("-Infinity intensity", '{"theta_deg": [0, 90, 180], "intensity": [0.1, -Infinity, 0.1]}'),
    ("NaN theta", '{"theta_deg": [0, NaN, 180], "intensity": [0.1, 0.1, 0.1]}'),
    ("NaN apex offset", '{"theta_deg": [0, 90, 180], "intensity": [0.1, 0.1, 0.1], "apex_offset": NaN}'),
    ("NaN band", '{"theta_deg": [0, 90, 180], "intensity": [0.1, 0.1, 0.1], "intensity_low": [0, NaN, 0]}'),
]


@pytest.mark.parametrize("name, text", PROFILE_CASES + NAN_CASES, ids=[c[0] for c in PROFILE_CASES + NAN_CASES])
def test_malformed_or_nan_profile_json_is_a_clear_input_error(tmp_path, name, text):
    path = tmp_path / "profile.json"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        CausticConeProfile.load_json(str(path))
    message = str(error.value)
    assert str(path) in message and "\n" not in message


def test_nan_profile_among_the_fits_makes_floor_map_exit_2(tmp_path, capsys):
    folder = synthetic_fits(str(tmp_path / "fits"))
    with open(os.path.join(folder, "round-0.9.json"), encoding="utf-8") as stream:
        data = json.load(stream)
    data["intensity"][100] = float("nan")
    with open(os.path.join(folder, "round-0.9.json"), "w", encoding="utf-8") as stream:
        json.dump(data, stream)          # json writes a bare NaN, as a careless tool would
    status, _, _, err = floor_map(folder, tmp_path, capsys, "--fixture", "round", "--fill", 0.9, "--height", 0.3)
    assert status == 2 and "Traceback" not in err and "nan" in err.lower()
    assert len([line for line in err.splitlines() if line.strip()]) == 1


# --- photographs: saturated, black, a marker missing, camera rotated 180 degrees -------------------------------

needs_capture = pytest.mark.skipif(not os.path.isdir(os.path.join(CAPTURE, "photos")),
                                   reason=f"{CAPTURE} not rendered")


def copy_capture(tmp_path, transform):
    """A copy of the capture whose every photo is ``transform(image, name)`` (8-bit, as written by cv2)."""
    import cv2
    folder = tmp_path / "capture"
    shutil.copytree(CAPTURE, folder, ignore=shutil.ignore_patterns("*.mp4", "*.exr"))
    for name in os.listdir(folder / "photos"):
        path = str(folder / "photos" / name)
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        cv2.imwrite(path, transform(image, name), [cv2.IMWRITE_JPEG_QUALITY, 95])
    return str(folder)


def measure(folder):
    from caustic_cones.fit.calibrate import measure_floor
    from caustic_cones.fit.photos import load_capture
    return measure_floor(load_capture(folder), load_apparatus().photo_rig, extent=1.2, res=64)


@needs_capture
@pytest.mark.parametrize("value, fragment", [(255, "saturated"), (0, "black")])
def test_saturated_and_black_photographs_are_clear_errors(tmp_path, value, fragment):
    folder = copy_capture(tmp_path, lambda image, name: np.full_like(image, value))
    with pytest.raises(InputError) as error:
        measure(folder)
    assert fragment in str(error.value) and "\n" not in str(error.value)


@needs_capture
def test_one_marker_missing_is_a_clear_error(tmp_path):
    from caustic_cones.fit import markers
    import cv2

    def erase_marker_2(image, name):
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        found = markers.detect(grey)
        if 2 in found:
            quad = found[2].astype(np.int32)
            centre = quad.mean(axis=0)
            grown = (centre + 1.4 * (quad - centre)).astype(np.int32)
            cv2.fillConvexPoly(image, grown, [int(np.median(grey))] * 3)
        return image

    folder = copy_capture(tmp_path, erase_marker_2)
    with pytest.raises(InputError) as error:
        measure(folder)
    assert "[2]" in str(error.value) and "marker" in str(error.value)


@needs_capture
def test_camera_rotated_180_degrees_measures_the_same_floor(tmp_path):
    reference = measure(copy_capture(tmp_path / "a", lambda image, name: image))
    rotated = measure(copy_capture(tmp_path / "b", lambda image, name: np.ascontiguousarray(image[::-1, ::-1])))
    both = np.isfinite(reference.irradiance) & np.isfinite(rotated.irradiance)
    assert both.mean() > 0.9
    a, b = reference.irradiance[both], rotated.irradiance[both]
    assert np.linalg.norm(a - b) / np.linalg.norm(a) < 0.02


# --- Blender: every case in one child process --------------------------------------------------------------------

@pytest.fixture(scope="module")
def blender(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("blender") / "cases.json")
    result = subprocess.run([sys.executable, os.path.join(HERE, "blender_cases.py"), out], capture_output=True,
                            text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0 and os.path.isfile(out), result.stderr[-3000:]
    with open(out, encoding="utf-8") as stream:
        return json.load(stream)


def case(blender, name):
    data = blender[name]
    assert data["ok"], f"{name}: {data.get('error')} at {data.get('where')}"
    return data


@pytest.mark.parametrize("engine", ["cycles", "eevee"])
def test_blender_flame_power_1e_minus_6_is_linear(blender, engine):
    data = case(blender, f"power_extremes_{engine}")
    assert data["stats_1e-06"]["finite"]
    # EEVEE's film is half float: ~1e-6 W/m^2 lies among its subnormals (spacing 2^-24 = 6e-8),
    # so it quantizes to a few per cent; Cycles' float film keeps 1e-3.
    assert_allclose(data["ratio_small"], 1e-6, rtol=1e-3 if engine == "cycles" else 0.1)


def test_cycles_flame_power_1e6_is_linear(blender):
    data = case(blender, "power_extremes_cycles")
    assert data["stats_1e+06"]["finite"]
    assert_allclose(data["ratio_large"], 1e6, rtol=1e-3)


@pytest.mark.xfail(strict=True, reason="Blender limitation: EEVEE's film is half float, so radiance above 65504 "
                   "W/(m^2 sr) clips (a 1e6 W cone at 0.5 m tops out at pi*65504 W/m^2); the extension could warn")
def test_eevee_flame_power_1e6_is_linear(blender):
    data = case(blender, "power_extremes_eevee")
    assert data["stats_1e+06"]["finite"]
    assert_allclose(data["stats_1e+06"]["max"], 1e6 * data["stats_1"]["max"], rtol=1e-2)


def test_blender_apex_just_above_the_floor_and_ten_metres_up(blender):
    data = case(blender, "apex_heights")
    assert data["tiny"]["finite"] and data["tiny"]["min"] >= 0
    assert data["tiny_flux"] <= data["down_flux"] * 1.01
    assert data["far"]["finite"]
    assert_allclose(data["far_centre"], data["far_centre_expected"], rtol=0.01)   # I(0) / h^2


def test_blender_grazing_floor_tilt_80(blender):
    data = case(blender, "tilt80")
    assert data["stats"]["finite"] and data["stats"]["min"] >= 0
    assert data["left"] > data["right"]


def test_cycles_fold_caustic_conserves_the_fold_flux(blender):
    data = case(blender, "fold")
    assert_allclose(data["table_flux"], data["profile_flux"], rtol=0.02)


def test_cycles_fold_caustic_renders_finite(blender):
    data = case(blender, "fold")
    assert data["stats"]["finite"] and data["stats"]["min"] >= 0 and data["stats"]["sum"] > 0


def test_cycles_one_and_ten_thousand_samples(blender):
    data = case(blender, "samples")
    assert data["one"]["finite"] and data["many"]["finite"]
    assert data["many_rel_l2"] < 0.01 and data["one_rel_l2"] < 0.05


def test_cycles_lamp_100_m_from_the_origin(blender):
    data = case(blender, "far_from_origin")
    assert data["far"]["finite"]
    assert data["rel_diff"] < 1e-3


def test_cycles_thousand_cones_in_one_scene(blender):
    data = case(blender, "thousand_cones")
    assert data["stats"]["finite"] and data["stats"]["min"] >= 0
    assert 1 < data["ratio_to_one"] <= 1000


@pytest.mark.parametrize("name", ["truncated", "nan", "negative", "bad_ies"])
def test_blender_refuses_bad_profile_files_and_leaves_nothing_behind(blender, name):
    data = case(blender, "bad_profiles")[name]
    assert data["input_error"], data
    assert data["left_behind"] == [0, 0, 0, 0]
    assert "\n" not in data["message"]
