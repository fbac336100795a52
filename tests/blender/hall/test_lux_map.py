"""The reading-light map: calibrated lux against the analytic direct light of the lamps, and the verb."""
import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.core.exr import read_exr

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def _analytic_lux(cones, xs, ys, plane_height):
    """683 * sum_k P_k I_k(theta) cos(theta) / d^2 at hall-local pixel centres (direct light only)."""
    from caustic_cones.blender.light import lights

    X, Y = np.meshgrid(xs, ys)
    total = np.zeros_like(X)
    for obj in cones:
        profile = lights.get_profile(obj.data)
        ax, ay, az = obj.location            # hall-local: the cones are children of the hall root
        dx, dy, dz = X - ax, Y - ay, az - plane_height
        d2 = dx ** 2 + dy ** 2 + dz ** 2
        cos_theta = dz / np.sqrt(d2)
        total += obj.data.caustic_cone.power * profile.evaluate(np.arccos(cos_theta)) * cos_theta / d2
    return 683.0 * total


def test_direct_lux_matches_the_lamps_profiles(addon):
    bpy = addon
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.blender.hall.build import build_mosque
    from caustic_cones.blender.hall.lux_map import lux_map
    from caustic_cones.scene.lux import pixel_centres
    from caustic_cones.scene.plan import plan_for_section

    scene = bpy.context.scene
    build_mosque(scene, plan_for_section("test"))
    lamps_place.place_jar_lamps(scene, spacing=6.0, height=3.0, lumens=10.0)
    render_settings = (scene.render.engine, scene.render.resolution_x, scene.cycles.samples)
    # 32 spp: the height-specific light profile keeps the fitted caustic ring sharp, and at 8 spp
    # its ring means carried ~3 % of sampling noise, as much as the tolerance below
    result = lux_map(scene, plane_height=0.8, samples=32, pixel_size=0.2, bounces=0)
    assert (scene.render.engine, scene.render.resolution_x, scene.cycles.samples) == render_settings
    assert not any(obj.name.startswith("Cordoba lux") for obj in bpy.data.objects)
    assert len(bpy.data.scenes) == 1
    cones = [obj for obj in scene.objects if obj.get("cc_role") == "jar_lamp" and obj.type == "LIGHT"]
    assert len(cones) == 2
    xs, ys = pixel_centres(result["lux"].shape, result["extent"])
    expected = _analytic_lux(cones, xs, ys, 0.8)
    X, Y = np.meshgrid(xs, ys)
    # compare 0.2 m wide rings around each lamp (within 1.6 m, no occluder there): the fitted profile's sharp
    # caustic ring is smoothed by the Cycles IES table (the extension's representation error, tested there);
    # ring means test this map's calibration, plane height and hall-to-pixel mapping
    for obj in cones:
        radius = np.hypot(X - obj.location.x, Y - obj.location.y)
        for r0 in np.arange(0.0, 1.6, 0.2):
            ring = (radius >= r0) & (radius < r0 + 0.2)
            assert ring.sum() >= 3
            if expected[ring].mean() > 0.1 * expected.max():
                assert_allclose(result["lux"][ring].mean(), expected[ring].mean(), rtol=0.03)
    # per-bay table: the lamps' bays of nave 6 are lit, the axial nave 5 (no lamps, direct only) is darker
    table = {(row["nave"], row["bay"]): row for row in result["bays"]}
    assert set(table) == {(5, 0), (5, 1), (6, 0), (6, 1)}
    assert table[(6, 0)]["mean_lx"] > 2 * table[(5, 0)]["mean_lx"]
    for row in table.values():
        assert row["min_lx"] <= row["mean_lx"] <= row["max_lx"]


@pytest.fixture(scope="module")
def hall_file(tmp_path_factory):
    import bpy

    import caustic_cones
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.blender.hall.build import build_mosque
    from caustic_cones.scene.plan import plan_for_section

    path = str(tmp_path_factory.mktemp("lux") / "hall.blend")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    caustic_cones.register()
    try:
        build_mosque(bpy.context.scene, plan_for_section("test"))
        lamps_place.place_jar_lamps(bpy.context.scene, spacing=6.0)
        bpy.ops.wm.save_as_mainfile(filepath=path)
    finally:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        caustic_cones.unregister()
    return path


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "caustic_cones", "lux-map", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


def test_lux_map_verb_writes_exr_png_and_table(hall_file, tmp_path):
    prefix = str(tmp_path / "lux")
    result = _cli(hall_file, "--plane-height", "0.45", "--samples", "4", "--pixel-size", "0.3", "--out", prefix)
    assert result.returncode == 0, result.stderr
    lux = read_exr(prefix + ".exr")
    assert lux.ndim == 2 and lux.shape == (math.ceil(6.2 / 0.3), math.ceil(14.9 / 0.3))
    assert np.isfinite(lux).all() and lux.max() > 0
    from caustic_cones.core.exr import _oiio
    png = _oiio().ImageInput.open(prefix + ".png")
    assert png is not None and png.spec().nchannels == 3
    png.close()
    assert os.path.isfile(prefix + "_annotated.png")
    with open(prefix + "_bays.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["nave"], r["bay"]) for r in rows] == [("5", "0"), ("5", "1"), ("6", "0"), ("6", "1")]
    assert "mean lx" in result.stdout


def test_lux_map_verb_into_a_folder_writes_its_files_there_and_says_so(hall_file, tmp_path):
    """`--out sub/` once wrote sub.exr beside the folder while the JSON named sub/sub.exr."""
    sub = tmp_path / "sub"
    result = _cli(hall_file, "--plane-height", "0.45", "--samples", "2", "--pixel-size", "0.5", "--out", f"{sub}/")
    assert result.returncode == 0, result.stderr
    paths = json.loads(result.stdout.strip().splitlines()[-1])["paths"]
    stem = os.path.basename(hall_file)[:-len(".blend")] + "_lux_0.45m"
    assert paths == {kind: str(sub / (stem + suffix)) for kind, suffix in
                     (("exr", ".exr"), ("png", ".png"), ("csv", "_bays.csv"), ("annotated", "_annotated.png"))}
    assert sorted(os.listdir(sub)) == sorted(os.path.basename(path) for path in paths.values())
    assert os.listdir(tmp_path) == ["sub"]


def test_two_lux_map_runs_into_one_folder_never_leave_it_incomplete(hall_file, tmp_path):
    """Each exits 0 with its four files in place, or 2 saying the folder is being written by the other."""
    args = [sys.executable, "-m", "caustic_cones", "lux-map", hall_file, "--plane-height", "0.45", "--samples", "2",
            "--pixel-size", "0.5", "--out", str(tmp_path / "lux" / "reading")]
    runs = [subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for _ in range(2)]
    printed = [run.communicate(timeout=600) for run in runs]
    results = [(run.returncode, stderr) for run, (_, stderr) in zip(runs, printed)]
    for code, stderr in results:
        assert code == 0 or (code == 2 and "is being written by another run" in stderr.strip().splitlines()[-1]), \
            stderr[-800:]
    assert 0 in [code for code, _ in results]
    assert sorted(os.listdir(tmp_path / "lux")) == ["reading.exr", "reading.png", "reading_annotated.png",
                                                    "reading_bays.csv"]
    assert os.listdir(tmp_path) == ["lux"]


@pytest.mark.parametrize("args, word", [(["--plane-height", "5"], "plane height"),
                                        (["--pixel-size", "0"], "--pixel-size must be a finite number")])
def test_lux_map_verb_exits_2_on_bad_arguments(hall_file, tmp_path, args, word):
    result = _cli(hall_file, *args, "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert word in result.stderr
    assert not os.listdir(tmp_path)


def test_lux_map_verb_exits_2_without_a_scene(tmp_path):
    result = _cli(str(tmp_path / "missing.blend"))
    assert result.returncode == 2 and "no such .blend" in result.stderr


def test_false_colour_marks_isolux_lines():
    from caustic_cones.scene.lux import BAND_COLOURS, false_colour

    ramp = np.tile(np.linspace(0.0, 150.0, 151), (10, 1))        # 1 lx per column
    image = false_colour(ramp)[:, :151]
    black = np.where((image[5] == 0).all(axis=1))[0]
    assert_allclose(black, [0, 4, 9, 19, 49, 99])                # the pixel before each level's crossing
    assert (image[5, 30] == BAND_COLOURS[4]).all()               # 30 lx: the 20-50 band
