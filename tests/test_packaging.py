"""The user's walk: `make package` builds a valid zip; installed from it alone, every operator runs and every panel draws.

The install runs in a subprocess whose BLENDER_USER_* folders are temporary (so the user's
own Blender folders are left as found, checked), with the checkout off sys.path, the working
folder elsewhere, and the modules Blender's Python lacks (scipy, OpenCV, matplotlib, Mitsuba)
blocked. It adds a Caustic Cone from each source (built-in, JSON, IES), builds the hall's test
section, places jar lamps (at a fill between the captured ones) and polycandela, builds and
clears flicker, bakes, renders the lux map and one tiny Cycles and one EEVEE frame, then
disables and uninstalls the add-on and checks nothing of it is left. A new operator or panel
the walk does not reach fails it.
"""
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

WALK_SCRIPT = r"""
import importlib
import importlib.util
import os
import sys
import types

# Blender's own Python has none of these: the add-on must not need them
for missing in ("scipy", "cv2", "matplotlib", "mitsuba", "skimage"):
    sys.modules[missing] = None
zip_path, work, helpers = sys.argv[-3:]
sys.path.insert(0, helpers)                # the recording layout only: it imports nothing of the project
from recording_layout import WORKSPACE, RecordingLayout, draw_panel

import bpy

assert importlib.util.find_spec("caustic_cones") is None, "the checkout is on sys.path"
PACKAGE = "bl_ext.user_default.caustic_cones"
repos = bpy.context.preferences.extensions.repos
index = next(i for i, repo in enumerate(repos) if repo.module == "user_default")
assert not hasattr(bpy.types, "OBJECT_OT_caustic_cone_add")
assert bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
assert PACKAGE in bpy.context.preferences.addons
installed = os.path.join(repos[index].directory, "caustic_cones")
assert os.path.isfile(os.path.join(installed, "blender_manifest.toml"))


def ours(cls):
    return cls.__module__.startswith(PACKAGE + ".")


def subclasses(base):
    found, stack = [], list(base.__subclasses__())
    while stack:
        cls = stack.pop()
        found.append(cls)
        stack.extend(cls.__subclasses__())
    return [cls for cls in found if ours(cls)]


operators = {cls.bl_idname: cls for cls in subclasses(bpy.types.Operator)}
panels = subclasses(bpy.types.Panel)
# (the scan must find them: the walk then has to run every one it finds)
assert {"object.caustic_cone_add", "caustic_cones.place_jar_lamps"} <= set(operators) and len(panels) >= 3, \
    (sorted(operators), panels)
ran, drawn = set(), {}


def run(idname, **settings):
    category, name = idname.split(".")
    result = getattr(getattr(bpy.ops, category), name)(**settings)
    assert result == {"FINISHED"}, (idname, result)
    ran.add(idname)


def draw_all(context):
    for panel in panels:
        if hasattr(panel, "poll") and not panel.poll(context):
            continue
        layout = RecordingLayout()
        draw_panel(panel, layout, context)
        assert layout.calls, panel
        drawn[panel.__name__] = layout


# the add-on's own modules write the test's input files: the checkout is not importable
core_ies = importlib.import_module(PACKAGE + ".core.ies")
builtins = importlib.import_module(PACKAGE + ".lamp_profiles.builtins")
fitted = builtins.load_builtin("round-high")
json_path, ies_path = os.path.join(work, "lamp.json"), os.path.join(work, "lamp.ies")
fitted.save_json(json_path)
core_ies.write_ies(fitted, ies_path)

scene = bpy.context.scene
scene.frame_start, scene.frame_end = 1, 12
menu = bpy.types.VIEW3D_MT_light_add._dyn_ui_initialize()
assert any(f.__module__.startswith(PACKAGE) for f in menu)
# a Caustic Cone from each source
run("object.caustic_cone_add", source="BUILTIN", builtin="test_ring", location=(0.0, 0.0, 2.5))
run("object.caustic_cone_add", source="JSON", filepath=json_path, location=(1.0, 0.0, 2.5))
run("object.caustic_cone_add", source="IES", filepath=ies_path, location=(2.0, 0.0, 2.5))
cones = [obj for obj in scene.objects if obj.type == "LIGHT" and obj.data.caustic_cone.is_caustic_cone]
assert sorted(obj.data.caustic_cone.source for obj in cones) == ["BUILTIN", "IES", "JSON"]
run("light.caustic_cone_sync")
# the last cone (selected by Add) to a plain IES light, kept beside it, and that light back to a cone
run("object.caustic_cone_to_ies_light", keep=True)
run("object.ies_light_to_caustic_cone")
assert len([obj for obj in scene.objects if obj.type == "LIGHT" and obj.data.caustic_cone.is_caustic_cone]) == 4
# a vessel drawn as a half-profile curve (a 9 cm beaker, from the axis out and up) -> a Caustic Cone
curve = bpy.data.curves.new("profile", "CURVE")
spline = curve.splines.new("POLY")
beaker = [(0.0, 0.0), (0.042, 0.0), (0.045, 0.11), (0.047, 0.12)]
spline.points.add(len(beaker) - 1)
for point, (r, z) in zip(spline.points, beaker):
    point.co = (r, 0.0, z, 1.0)
profile_curve = bpy.data.objects.new("profile", curve)
scene.collection.objects.link(profile_curve)
bpy.context.view_layer.objects.active = profile_curve
run("object.caustic_cone_from_profile", wall=0.003, bottom=0.005, fill=0.5, height=2.0, power=0.5, rays=4000)
assert bpy.context.view_layer.objects.active.data.caustic_cone.fixture == "drawn"
draw_all(types.SimpleNamespace(scene=scene, light=cones[-1].data, workspace=WORKSPACE, mode="OBJECT"))
# the hall (its test section), lamps in it, flicker built and cleared
run("caustic_cones.build_mosque", section="test")
# (bundles without shadows: EEVEE renders the hall's lamps in seconds instead of minutes)
run("caustic_cones.place_jar_lamps", eevee_shadows=False)
run("caustic_cones.place_polycandela", eevee_shadows=False)
placed = [obj for obj in scene.objects if obj.get("cc_role") in ("jar_lamp", "polycandelon") and obj.type == "LIGHT"]
assert placed and all(obj.data.caustic_cone.is_caustic_cone for obj in placed)
run("object.caustic_cone_flicker_build", scope="ALL")
assert any(obj.data.animation_data for obj in placed)
draw_all(types.SimpleNamespace(scene=scene, light=placed[0].data, workspace=WORKSPACE, mode="OBJECT"))
run("object.caustic_cone_flicker_clear", scope="ALL")
# Night View: the eye's adaptation measured from the hall's camera view
scene.caustic_cones.night_view = True
run("scene.caustic_cones_measure_adaptation")
assert scene.caustic_cones.night_view_applied and scene.caustic_cones.adaptation_luminance > 0
scene.caustic_cones.night_view = False
run("object.caustic_cone_flicker_build", scope="ALL")
# bake, the lux map, one Cycles and one EEVEE frame
run("caustic_cones.bake_lights")
run("caustic_cones.lux_map", samples=1, pixel_size=1.0, plane_height=0.8, out=os.path.join(work, "lux"))
assert all(os.path.isfile(os.path.join(work, "lux" + end)) for end in (".exr", ".png", "_bays.csv"))
oiio = importlib.import_module("OpenImageIO")
for engine in ("CYCLES", "BLENDER_EEVEE"):
    scene.render.engine = engine
    scene.cycles.samples = 1
    scene.eevee.taa_render_samples = 1
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 32, 18, 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.filepath = os.path.join(work, engine.lower() + ".exr")
    assert bpy.ops.render.render(write_still=True) == {"FINISHED"}
    image = oiio.ImageBuf(scene.render.filepath)
    assert not image.has_error and oiio.ImageBufAlgo.computePixelStats(image).max[0] > 0, engine
# two lamp set-ups of the test hall compared (few jar lamps, no polycandela, a coarse map)
settings = scene.caustic_cones_lux
for prefix in ("a", "b"):
    setattr(settings, f"{prefix}_jar_spacing", 6.0)
    setattr(settings, f"{prefix}_poly", False)
settings.samples, settings.pixel_size, settings.out = 4, 0.5, os.path.join(work, "compare")
run("caustic_cones.compare_setups")
assert os.path.isfile(os.path.join(work, "compare", "summary.md"))
assert set(operators) <= ran, f"operators the walk does not run: {sorted(set(operators) - ran)}"
assert {panel.__name__ for panel in panels} <= set(drawn), f"panels not drawn: {panels}"

# disable, then uninstall: nothing of the add-on is left
assert bpy.ops.preferences.addon_disable(module=PACKAGE) == {"FINISHED"}
names = [cls.__name__ for cls in list(operators.values()) + panels] + ["CausticConeSettings"]
assert not [name for name in names if hasattr(bpy.types, name)]
assert not hasattr(bpy.types.Light, "caustic_cone")
assert not any(f.__module__.startswith(PACKAGE) for f in bpy.types.VIEW3D_MT_light_add._dyn_ui_initialize())
handlers = [f for kind in dir(bpy.app.handlers) if isinstance(getattr(bpy.app.handlers, kind), list)
            for f in getattr(bpy.app.handlers, kind) if getattr(f, "__module__", "").startswith(PACKAGE)]
assert not handlers, handlers
assert bpy.ops.extensions.package_uninstall(repo_index=index, pkg_id="caustic_cones") == {"FINISHED"}
assert not os.path.exists(installed) and PACKAGE not in bpy.context.preferences.addons
print("WALK-OK", repos[index].directory, len(ran), "operators", len(drawn), "panels", len(placed), "lamps", flush=True)
"""


def _listing(folder):
    folder = Path(folder)
    if not folder.exists():
        return None
    return sorted((str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in folder.rglob("*"))


def _user_folders():
    script = ("import bpy; print(bpy.utils.user_resource('EXTENSIONS')); "
              "print(bpy.utils.user_resource('CONFIG')); print(bpy.utils.user_resource('SCRIPTS'))")
    clean = {k: v for k, v in os.environ.items() if not k.startswith("BLENDER_USER_")}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=clean, check=True)
    return out.stdout.strip().splitlines()[-3:]


def test_the_manifest_claims_what_the_code_needs_and_names_what_it_writes():
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert manifest["id"] == "caustic_cones" and manifest["type"] == "add-on"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    # Scene.compositing_node_group and the engine name 'BLENDER_EEVEE' are Blender 5.0's
    assert manifest["blender_version_min"] == "5.0.0"
    sources = "\n".join(path.read_text() for path in (ROOT / "caustic_cones" / "blender").rglob("*.py"))
    assert "compositing_node_group" in sources and '"BLENDER_EEVEE"' in sources
    # The reason must name every kind of file the add-on reads (profiles, the flicker operators' inputs)
    # and writes (the lux map's EXR, PNG and CSV; Compare Set-ups' JSON and Markdown summaries), in Blender's
    # 64 characters.
    files_reason = manifest["permissions"]["files"].lower()
    assert all(word in files_reason for word in ("read", "json", "ies", "flicker", "video", "write", "exr", "png",
                                                 "csv", "markdown")), files_reason
    assert files_reason.index("write") < files_reason.rindex("json")        # JSON among the writes too
    assert len(manifest["permissions"]["files"]) <= 64


@pytest.mark.slow
def test_the_installed_zip_runs_every_operator_and_draws_every_panel(tmp_path):
    pytest.importorskip("bpy")
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    user_folders = _user_folders()
    before = {folder: _listing(folder) for folder in user_folders}

    built = subprocess.run(["make", "package"], cwd=ROOT, capture_output=True, text=True)
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    zip_path = ROOT / "dist" / f"caustic_cones-{manifest['version']}.zip"
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names and "blender/light/lights.py" in names
    assert {"data/profiles/test_ring.json", "data/profiles/round-high.json", "data/apparatus.toml",
            "data/flicker/candle.json", "data/ray_optics_fills.npz", "lamp_profiles/raytrace.py",
            "lamp_profiles/fill_grid.py"} <= set(names)
    assert not any(n.startswith(("tests/", "captures/", ".venv/", "rig/", "fit/", "evaluate/", "blender/bench/",
                                 "blender/verbs/")) or "__pycache__" in n for n in names)
    assert not {"cli.py", "__main__.py", "flicker/truth_table.py", "flicker/make_default_model.py"} & set(names)

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for key in ("CONFIG", "SCRIPTS", "EXTENSIONS", "DATAFILES"):
        env[f"BLENDER_USER_{key}"] = str(tmp_path / key.lower())
    work = tmp_path / "work"
    work.mkdir()
    walked = subprocess.run([sys.executable, "-c", WALK_SCRIPT, str(zip_path), str(work), str(ROOT / "tests")],
                            capture_output=True, text=True, env=env, cwd=work, timeout=1200)
    assert "WALK-OK" in walked.stdout, walked.stdout[-3000:] + walked.stderr[-3000:]
    repo_folder = Path(walked.stdout.split("WALK-OK", 1)[1].split()[0])
    assert str(repo_folder).startswith(str(tmp_path)) and not (repo_folder / "caustic_cones").exists()
    assert {folder: _listing(folder) for folder in user_folders} == before


def test_pyproject_declares_the_package_the_manifests_version_and_the_test_markers():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert project["project"]["version"] == manifest["version"]
    assert project["tool"]["setuptools"]["packages"]["find"]["include"] == ["caustic_cones*"]
    data = project["tool"]["setuptools"]["package-data"]["caustic_cones.data"]
    shipped = {path.relative_to(ROOT / "caustic_cones" / "data").as_posix()
               for path in (ROOT / "caustic_cones" / "data").rglob("*") if path.is_file() and path.suffix != ".py"
               and "__pycache__" not in path.parts}
    assert shipped and all(any(Path(name).match(pattern) for pattern in data) for name in shipped), shipped
    assert any(marker.startswith("slow:") for marker in project["tool"]["pytest"]["ini_options"]["markers"])


def test_the_manifest_ships_the_fill_grid_and_its_reader():
    """What any fill is predicted from at run time (data/ray_optics_fills.npz, read by lamp_profiles.fill_grid) passes
    the manifest's exclusion patterns (Blender's own matcher), and is small."""
    from tests.extension_tool import manifest_exclusions

    excluded = manifest_exclusions()
    for relative in ("data/ray_optics_fills.npz", "lamp_profiles/fill_grid.py"):
        assert (ROOT / "caustic_cones" / relative).is_file(), relative
        assert not any(excluded.test_path(p) for p in ("data/", "lamp_profiles/", relative)), relative
    assert (ROOT / "caustic_cones" / "data" / "ray_optics_fills.npz").stat().st_size < 2 * 2 ** 20
