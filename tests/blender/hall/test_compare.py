"""Comparing two lamp set-ups: coverage of the noise intervals against a render of many samples, the verb, the
operator with its images, floor overlay and per-bay rows, and the mosque verb's fixture and fill options."""
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from caustic_cones.core.atomic import MANIFEST

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "caustic_cones", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.slow    # (renders or runs a verb)
def test_noise_intervals_cover_a_reference_render_at_their_claimed_rate(addon):
    """Two 400 lm jar lamps in the test section (bright enough to cross 5-20 lx): the 95 % intervals of 2 x 2 pixel
    block means and readable shares claimed from an 8-sample map (two renders of 4) hold the 256-sample
    reference (whose own noise variance is 1/32 of the claim's) at about the claimed rate."""
    bpy = addon
    from caustic_cones.blender.hall.build import build_mosque
    from caustic_cones.blender.hall.lux_map import lux_map
    from caustic_cones.blender.lamps import place as lamps_place
    from caustic_cones.scene.plan import plan_for_section
    from caustic_cones.scene.uncertainty import LuxEnsemble, figures

    scene = bpy.context.scene
    build_mosque(scene, plan_for_section("test"))
    lamps_place.place_jar_lamps(scene, spacing=6.0, models=False, eevee_max_spots=1, lumens=400.0)
    low = lux_map(scene, samples=8, pixel_size=0.25, bounces=1)
    reference = lux_map(scene, samples=256, pixel_size=0.25, bounces=1)
    shape = low["lux"].shape
    cells = {}
    for i in range(0, shape[0] - 1, 2):
        for j in range(0, shape[1] - 1, 2):
            mask = np.zeros(shape, dtype=bool)
            mask[i:i + 2, j:j + 2] = True
            cells[f"{i},{j}"] = mask
    groups = [dict(group, sigma=None) for group in low["groups"]]     # the reference has the same profiles
    claimed = figures([LuxEnsemble(low["halves"], groups, cells, smooth_px=1.0)], np.random.default_rng(5),
                      count=400, flame_range=(1.0, 1.0))["a"]
    truth, true_shares = LuxEnsemble(reference["halves"], groups, cells, smooth_px=1.0).nominal()
    mean = claimed["mean"]
    covered = (mean["low"] <= truth) & (truth <= mean["high"])
    assert len(truth) > 300
    assert 0.90 <= covered.mean() <= 0.99, covered.mean()
    assert mean["dominant"] == "noise"
    share = claimed["share"]
    moving = (true_shares > 0) & (true_shares < 1)          # blocks (and levels) the thresholds cross
    inside = (share["low"] <= true_shares + 1e-12) & (true_shares - 1e-12 <= share["high"])
    assert moving.sum() >= 20
    assert inside[moving].mean() >= 0.85, (inside[moving].mean(), moving.sum())


@pytest.mark.slow    # (renders or runs a verb)
def test_compare_verb_writes_maps_table_and_summary(tmp_path):
    out = tmp_path / "water"
    result = _cli("compare", "--section", "test", "--a", "jar_spacing=6,poly=off", "--b",
                  "jar_spacing=6,jar_fill=0,poly=off", "--label-a", "water", "--label-b", "dry", "--samples", "4",
                  "--pixel-size", "0.5", "--draws", "50", "--bounces", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    names = sorted(os.listdir(out))
    assert names == sorted([MANIFEST, "a_lux.exr", "b_lux.exr", "difference.exr", "a_lux.png", "b_lux.png", "difference.png",
                            "bays.csv", "summary.json", "summary.md",
                            # the command line's figures: plan, axes, colour bar in lx, uncertainty in the title
                            "a_annotated.png", "b_annotated.png", "difference_annotated.png"])
    written = json.loads(result.stdout.strip().splitlines()[-1])["paths"]
    assert sorted(os.path.basename(path) for path in written.values()) == [n for n in names if n != MANIFEST]
    from caustic_cones.core.exr import read_exr

    a, b, difference = (read_exr(str(out / name)) for name in ("a_lux.exr", "b_lux.exr", "difference.exr"))
    np.testing.assert_allclose(difference, b - a, rtol=1e-5, atol=1e-6)
    with open(out / "bays.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["region"] for r in rows] == ["5.0", "5.1", "6.0", "6.1", "floor"]
    for row in rows:
        for label in ("a", "b", "difference"):
            assert float(row[f"{label}_mean_low"]) <= float(row[f"{label}_mean_value"]) <= float(
                row[f"{label}_mean_high"])
            assert float(row[f"{label}_mean_u"]) > 0
    floor = rows[-1]
    np.testing.assert_allclose(float(floor["difference_mean_value"]),
                               float(floor["b_mean_value"]) - float(floor["a_mean_value"]), rtol=1e-4)
    summary = (out / "summary.md").read_text()
    assert "# water against dry" in summary and "jar_fill 0.5 → 0.0" in summary and "| 6.1 |" in summary
    data = json.loads((out / "summary.json").read_text())
    assert data["dominant"]["a"]["mean"] in ("flame", "profile", "noise")


@pytest.mark.slow    # (renders or runs a verb)
@pytest.mark.parametrize("args, word", [(["--a", "jar_fill=3"], "jar_fill"), (["--b", "colour=red"], "key=value"),
                                        (["--flame-range", "13,5"], "flame-range"),
                                        (["--samples", "1"], "samples")])
def test_compare_verb_exits_2_on_bad_input_and_writes_nothing(tmp_path, args, word):
    out = tmp_path / "out"
    result = _cli("compare", "--section", "test", "--a", "poly=off", "--b", "poly=off", "--pixel-size", "1",
                  "--out", str(out), *args)
    assert result.returncode == 2, result.stderr
    assert word in result.stderr.strip().splitlines()[-1]
    assert not out.exists() and not any(p.name.startswith(".tmp") for p in tmp_path.iterdir())


@pytest.mark.slow    # (renders or runs a verb)
def test_compare_operator_shows_images_overlay_and_bays(addon, tmp_path):
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test")
    settings = bpy.context.scene.caustic_cones_lux
    for prefix in ("a", "b"):
        setattr(settings, f"{prefix}_jar_spacing", 6.0)
        setattr(settings, f"{prefix}_poly", False)
    settings.samples, settings.pixel_size, settings.out = 4, 0.5, str(tmp_path / "cmp")
    assert bpy.ops.caustic_cones.compare_setups() == {"FINISHED"}
    assert os.path.isfile(tmp_path / "cmp" / "summary.md")
    for name in ("Cordoba Lux A", "Cordoba Lux B", "Cordoba Lux Difference"):
        assert name in bpy.data.images
    overlay = next(obj for obj in bpy.data.objects if obj.get("cc_role") == "lux_overlay")
    assert overlay.hide_render and not overlay.visible_camera and not overlay.visible_shadow
    assert not overlay.hide_viewport
    settings.show_overlay = False
    assert overlay.hide_viewport
    assert [item.name for item in settings.bays] == ["5.0", "5.1", "6.0", "6.1", "floor"]
    assert settings.compared and settings.bays[2].a_mean > settings.bays[0].a_mean > 0
    assert settings.bays[2].difference_low <= settings.bays[2].difference <= settings.bays[2].difference_high
    # the scene keeps set-up A in full detail: its jar lamps at fill 0.5, with glass models and a full bundle
    cones = [obj for obj in bpy.context.scene.objects if obj.get("cc_role") == "jar_lamp" and obj.type == "LIGHT"
             and obj.data.caustic_cone.is_caustic_cone]
    assert len(cones) == 2 and all(abs(obj.data.caustic_cone.fill - 0.5) < 1e-6 for obj in cones)
    assert cones[0].data.caustic_cone.bundle_size > 1
    assert any(obj.name.startswith("Jar lamp glass") for obj in bpy.context.scene.objects)
    # the panel draws the set-ups, the button and the bay list
    from caustic_cones.blender.hall.lux_view import VIEW3D_PT_caustic_cones_cordoba_lux

    calls = []

    class Recorder:
        def __getattr__(self, name):
            def record(*args, **kwargs):
                calls.append((name, args, kwargs))
                return self
            return record

    import types

    VIEW3D_PT_caustic_cones_cordoba_lux.draw(types.SimpleNamespace(layout=Recorder()),
                                            types.SimpleNamespace(scene=bpy.context.scene))
    assert ("operator", ("caustic_cones.compare_setups",), {"icon": "SPLIT_HORIZONTAL"}) in calls
    assert any(name == "template_list" and args[0] == "CAUSTIC_CONES_UL_cordoba_bays" for name, args, _ in calls)


def test_compare_operator_refuses_a_bad_output_folder(addon, tmp_path):
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test")
    settings = bpy.context.scene.caustic_cones_lux
    blocker = tmp_path / "file"
    blocker.write_text("x")
    settings.out = str(blocker)
    lights_before = len(bpy.data.lights)
    with pytest.raises(RuntimeError, match="not a folder"):
        bpy.ops.caustic_cones.compare_setups()
    assert len(bpy.data.lights) == lights_before


@pytest.mark.slow    # (renders or runs a verb)
def test_mosque_verb_takes_fixture_and_fill_of_both_kinds_of_lamp(tmp_path):
    out = tmp_path / "hall.blend"
    result = _cli("mosque", "--out", str(out), "--section", "test", "--jar-lamps", "--lamp-spacing", "6",
                  "--jar-fixture", "flat", "--jar-fill", "0", "--jar-lumens", "12", "--polycandela",
                  "--poly-fixture", "round", "--poly-fill", "0.9", "--poly-height", "3")
    assert result.returncode == 0, result.stderr
    check = ("import bpy, json, caustic_cones; caustic_cones.register(); "
             f"bpy.ops.wm.open_mainfile(filepath={str(out)!r}); "
             "print(json.dumps(sorted({(o.get('cc_role'), o.data.caustic_cone.fixture, round(o.data.caustic_cone.fill, 3),"
             " round(683 * o.data.caustic_cone.power, 2)) for o in bpy.data.objects if o.type == 'LIGHT' "
             "and o.data.caustic_cone.is_caustic_cone})))")
    probe = subprocess.run([sys.executable, "-c", check], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0, probe.stderr
    kinds = json.loads(probe.stdout.strip().splitlines()[-1])
    assert ["jar_lamp", "flat", 0.0, 12.0] in kinds
    assert {tuple(k[:3]) for k in kinds if k[0] == "polycandelon"} == {("polycandelon", "round", 0.9)}
    bad = _cli("mosque", "--out", str(tmp_path / "x.blend"), "--section", "test", "--polycandela",
               "--poly-fill", "2")
    assert bad.returncode == 2 and "fill" in bad.stderr and not (tmp_path / "x.blend").exists()
