"""The period's lamps hung in the hall: cones from their own drawings, models from the same drawing, the jar lamp
on three handles, the polycandelon a pierced bronze disc; fixtures the hall cannot hang are refused."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from caustic_cones.core.errors import InputError
from caustic_cones.data import PERIOD_LAMPS

pytestmark = pytest.mark.slow    # (places lamps and traces each drawn vessel's rays)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
RAYS = 20000                     # enough for a cone of the right shape; the test checks where it comes from


@pytest.fixture
def few_rays(monkeypatch):
    from caustic_cones.lamp_profiles import description

    monkeypatch.setattr(description, "RAYS", RAYS)


def _role(bpy, role, kind=None):
    return [o for o in bpy.data.objects if o.get("cc_role") == role and (kind is None or o.type == kind)]


def _bounds(obj):
    v = np.array([tuple(p.co) for p in obj.data.vertices])
    return v.min(axis=0), v.max(axis=0)


def test_period_lamps_light_from_their_own_drawings_and_look_like_them(addon, few_rays):
    bpy = addon
    from caustic_cones.blender.lamps import models, place
    from caustic_cones.blender.light import lights
    from caustic_cones.core.apparatus import load_apparatus

    bpy.ops.caustic_cones.build_mosque(section="test")
    scene = bpy.context.scene
    jar = place.place_jar_lamps(scene, spacing=3.1, fixture="jar_lamp", apparatus=PERIOD_LAMPS)
    poly = place.place_polycandela(scene, large=0, fixture="polycandelon_cup", apparatus=PERIOD_LAMPS)
    assert jar["lamps"] > 0 and poly["cones"] > 0
    assert jar["profile"] == poly["profile"] == "description"
    assert "period_lamps.toml" in jar["fixture"] and "drawn" in jar["fixture"]
    period = load_apparatus(PERIOD_LAMPS)
    for role, fixture, count in (("jar_lamp", "jar_lamp", jar["lamps"]),
                                 ("polycandelon", "polycandelon_cup", poly["cones"])):
        cones = [o for o in _role(bpy, role, "LIGHT") if lights.is_caustic_cone(o)]
        assert len(cones) == count
        assert len({o.data.name for o in cones}) <= 3           # lamps of a kind share their light
        for cone in cones[:3]:
            profile = lights.get_profile(cone.data)
            assert profile.provenance["source"] == "description"
            assert profile.provenance["validated_by_photographs"] is False
            assert profile.fixture == fixture
        glasses = [o for o in _role(bpy, role, "MESH") if (models.recipe_of(o) or {}).get("kind") == "vessel"]
        assert len(glasses) == count
        recipe = models.recipe_of(glasses[0])
        assert recipe["fixture"] == fixture and recipe["apparatus"] == os.path.abspath(PERIOD_LAMPS)
        low, high = _bounds(glasses[0])
        fx = period.fixtures[fixture]
        assert high[0] == pytest.approx(fx.max_radius, rel=0.02)      # the drawing's own width and height
        assert high[2] == pytest.approx(fx.rim_z, abs=1e-4)
    chains = [o for o in _role(bpy, "jar_lamp", "MESH") if (models.recipe_of(o) or {}).get("kind") == "jar_suspension"]
    assert chains and chains[0].data.materials.find("Cordoba lamp glass|air") >= 0     # the glass handles


def test_the_polycandelon_tray_is_a_pierced_bronze_disc_with_a_hole_under_every_cup(addon):
    bpy = addon
    from caustic_cones.blender.lamps import place
    from caustic_cones.blender.light import lights

    bpy.ops.caustic_cones.build_mosque(section="test")
    scene = bpy.context.scene
    stats = place.place_polycandela(scene, large=0)
    trays = [o for o in _role(bpy, "polycandelon", "MESH") if o.name.startswith("Polycandelon tray")]
    assert len(trays) == stats["trays"]
    tray = trays[0]
    material = tray.data.materials[0]
    principled = material.node_tree.nodes["Principled BSDF"] if "Principled BSDF" in material.node_tree.nodes else \
        next(n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    assert principled.inputs["Metallic"].default_value == pytest.approx(1.0)
    colour = principled.inputs["Base Color"].default_value
    assert colour[0] > colour[1] > colour[2]                           # bronze, not a pale grey
    # the top face's area is the disc less one hole per cup, and the disc is closed (every edge in two faces)
    mesh = tray.data
    top = sum(p.area for p in mesh.polygons if p.normal.z > 0.99)
    radius = max(v.co.length for v in mesh.vertices if abs(v.co.z) < 1e-9)
    cups = [o for o in _role(bpy, "polycandelon", "LIGHT")
            if lights.is_caustic_cone(o) and abs(o.location.y - tray.location.y) < 1.0]
    hole = place.lamp_models._config({"fixture": "cone", "fill": 0.5}).fixture.outer_radius(0.08)
    holes = (np.pi * radius ** 2 - top) / (np.pi * hole ** 2)
    assert holes == pytest.approx(len(cups), rel=0.05)
    edges = {}
    for polygon in mesh.polygons:
        for key in polygon.edge_keys:
            edges[key] = edges.get(key, 0) + 1
    assert set(edges.values()) == {2}
    # under each cup's axis the tray has a hole: a ray straight up through a cup's centre meets no bronze
    depsgraph = bpy.context.evaluated_depsgraph_get()
    from mathutils import Vector
    cup = cups[0]
    origin = cup.matrix_world.translation.copy()
    origin.z = tray.matrix_world.translation.z - 0.05
    hit = scene.ray_cast(depsgraph, origin, Vector((0.0, 0.0, 1.0)), distance=0.1)
    assert not (hit[0] and hit[4] == tray)


def test_polycandela_cups_are_drawn_as_the_fixture_asked_for(addon):
    bpy = addon
    from caustic_cones.blender.lamps import models, place

    bpy.ops.caustic_cones.build_mosque(section="test")
    place.place_polycandela(bpy.context.scene, large=0, fixture="flat")
    glasses = [o for o in _role(bpy, "polycandelon", "MESH") if (models.recipe_of(o) or {}).get("kind") == "vessel"]
    assert glasses and {models.recipe_of(o)["fixture"] for o in glasses} == {"flat"}


def _wide_apparatus(tmp_path, radius=0.3, name="vat"):
    text = open(PERIOD_LAMPS, encoding="utf-8").read()
    text += (f'\n[fixtures.{name}]\nouter = [[0.0, 0.0], [{radius}, 0.0], [{radius}, 0.2]]\n'
             f'inner = [[0.0, 0.004], [{radius - 0.003}, 0.004], [{radius - 0.003}, 0.2]]\n')
    path = tmp_path / "wide.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("call, word", [
    (lambda place, scene, wide: place.place_jar_lamps(scene, spacing=0.5, fixture="vat", apparatus=wide),
     "too wide for a bay"),
    (lambda place, scene, wide: place.place_polycandela(scene, fixture="vat", apparatus=wide),
     "too wide for the tray's holes"),
    (lambda place, scene, wide: place.place_jar_lamps(scene, fixture="jar_lamp", fill=1.0, apparatus=wide),
     None),
    (lambda place, scene, wide: place.place_jar_lamps(scene, fixture="amphora", apparatus=wide), "unknown fixture"),
])
def test_a_fixture_the_hall_cannot_hang_is_refused_before_anything_changes(addon, tmp_path, call, word):
    bpy = addon
    from caustic_cones.blender.lamps import place

    wide = _wide_apparatus(tmp_path)
    if word is None:
        # a jar lamp whose flame rises out of its neck when full: no flame at that fill
        text = open(wide, encoding="utf-8").read().replace("headroom = 0.030", "headroom = 0.0")
        open(wide, "w", encoding="utf-8").write(text)
        word = "not inside the vessel|touches the inner wall"
    bpy.ops.caustic_cones.build_mosque(section="test")
    scene = bpy.context.scene
    place.place_jar_lamps(scene, spacing=6.0)
    before = sorted(o.name for o in bpy.data.objects)
    with pytest.raises(InputError, match=word):
        call(place, scene, wide)
    assert sorted(o.name for o in bpy.data.objects) == before


def test_place_operators_hang_the_period_lamps_and_report_a_bad_file(addon, few_rays, tmp_path):
    bpy = addon
    bpy.ops.caustic_cones.build_mosque(section="test")
    assert bpy.ops.caustic_cones.place_jar_lamps(vessels="PERIOD", spacing=6.0) == {"FINISHED"}
    collection = bpy.data.collections["Cordoba Jar Lamps"]
    assert collection["cc_fixture"].startswith("jar_lamp (period_lamps.toml")
    before = sorted(o.name for o in bpy.data.objects)
    wide = _wide_apparatus(tmp_path, radius=0.09)
    with pytest.raises(RuntimeError, match="too wide for the tray's holes"):
        bpy.ops.caustic_cones.place_polycandela(vessels="FILE", apparatus_path=wide, drawn_fixture="vat")
    with pytest.raises(RuntimeError, match="Drawn Fixture"):
        bpy.ops.caustic_cones.place_polycandela(vessels="FILE", apparatus_path=wide)
    assert sorted(o.name for o in bpy.data.objects) == before


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "caustic_cones", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("args, word", [
    (["--jar-lamps", "--jar-fixture", "jar_lamp"], "--apparatus"),
    (["--jar-lamps", "--apparatus", PERIOD_LAMPS, "--jar-fixture", "amphora"], "no fixture 'amphora'"),
    (["--polycandela", "--apparatus", "WIDE", "--poly-fixture", "vat"], "too wide for the tray's holes"),
])
def test_mosque_refuses_a_fixture_it_cannot_hang_in_one_line(tmp_path, args, word):
    out = tmp_path / "hall.blend"
    args = [str(_wide_apparatus(tmp_path, radius=0.09)) if a == "WIDE" else a for a in args]
    result = _cli("mosque", "--out", str(out), "--section", "test", *args)
    assert result.returncode == 2, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error:") and word in last and "Traceback" not in result.stderr
    assert not out.exists()


def test_mosque_hangs_the_period_lamps_from_the_apparatus_file(tmp_path):
    out = tmp_path / "hall.blend"
    result = _cli("mosque", "--out", str(out), "--section", "test", "--jar-lamps", "--lamp-spacing", "6",
                  "--polycandela", "--apparatus", PERIOD_LAMPS, "--jar-fixture", "jar_lamp",
                  "--poly-fixture", "polycandelon_cup")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["jar_lamps"] == 2 and report["polycandela_cones"] > 0
    assert report["jar_profile"] == report["poly_profile"] == "description"
    assert report["jar_fixture"].startswith("jar_lamp") and report["poly_fixture"].startswith("polycandelon_cup")
