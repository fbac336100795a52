"""`make package` builds a valid extension zip that installs into Blender, works, and uninstalls.

The install runs in a subprocess whose BLENDER_USER_* folders are temporary, so the
user's own Blender folders are left as found (checked).
"""
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

INSTALL_SCRIPT = r"""
import sys
for missing in ("scipy", "cv2", "matplotlib", "mitsuba", "skimage"):   # Blender's own Python has none of them
    sys.modules[missing] = None
import bpy
try:
    import caustic_cones
except ImportError:
    pass
else:
    raise AssertionError(f"the checkout is on sys.path: {caustic_cones.__file__}")
zip_path = sys.argv[-1]
repos = bpy.context.preferences.extensions.repos
index = next(i for i, repo in enumerate(repos) if repo.module == "user_default")
assert not hasattr(bpy.types, "OBJECT_OT_caustic_cone_add")
assert bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
assert "bl_ext.user_default.caustic_cones" in bpy.context.preferences.addons
assert hasattr(bpy.types.Light, "caustic_cone")
draw_functions = bpy.types.VIEW3D_MT_light_add._dyn_ui_initialize()
assert any(f.__module__.endswith("caustic_cones.blender.light.operators") for f in draw_functions)
assert bpy.ops.object.caustic_cone_add(builtin="test_ring") == {"FINISHED"}
cone = bpy.context.view_layer.objects.active
assert cone.data.caustic_cone.is_caustic_cone and cone.data.node_tree.nodes["Caustic Cone Profile"]
assert bpy.ops.caustic_cones.build_mosque(section="test") == {"FINISHED"}
assert bpy.ops.caustic_cones.place_jar_lamps(fill=0.7) == {"FINISHED"}     # between captured fills: ray optics
assert bpy.ops.caustic_cones.place_polycandela() == {"FINISHED"}
placed = [o for o in bpy.data.objects if o.get("cc_role") in ("jar_lamp", "polycandelon") and o.type == "LIGHT"]
assert placed and all(o.data.caustic_cone.is_caustic_cone for o in placed)
modules = [m for m in sys.modules if "caustic_cones" in m]
assert all(m.startswith("bl_ext.user_default.caustic_cones") for m in modules), modules
assert bpy.ops.extensions.package_uninstall(repo_index=index, pkg_id="caustic_cones") == {"FINISHED"}
assert not hasattr(bpy.types, "OBJECT_OT_caustic_cone_add")
assert not hasattr(bpy.types.Light, "caustic_cone")
print("INSTALL-CHECK-OK", repos[index].directory)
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


def test_make_package_builds_validates_installs_and_uninstalls(tmp_path):
    pytest.importorskip("bpy")
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert manifest["id"] == "caustic_cones" and manifest["type"] == "add-on"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"] and manifest["blender_version_min"] == "4.2.0"
    # The reason must name every kind of file the add-on reads: profiles and the flicker operators' inputs.
    files_reason = manifest["permissions"]["files"].lower()
    assert all(word in files_reason for word in ("json", "ies", "flicker", "video")), files_reason
    user_folders = _user_folders()
    before = {folder: _listing(folder) for folder in user_folders}

    built = subprocess.run(["make", "package"], cwd=ROOT, capture_output=True, text=True)
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    zip_path = ROOT / "dist" / f"caustic_cones-{manifest['version']}.zip"
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names and "blender/light/lights.py" in names
    assert {"data/profiles/test_ring.json", "data/profiles/round-high.json", "data/apparatus.toml",
            "data/flicker/candle.json", "lamp_profiles/raytrace.py"} <= set(names)
    assert not any(n.startswith(("tests/", "captures/", ".venv/", "rig/", "fit/", "evaluate/", "blender/bench/",
                                 "blender/verbs/")) or "__pycache__" in n for n in names)
    assert not {"cli.py", "__main__.py", "flicker/truth_table.py", "flicker/make_default_model.py"} & set(names)

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for key in ("CONFIG", "SCRIPTS", "EXTENSIONS", "DATAFILES"):
        env[f"BLENDER_USER_{key}"] = str(tmp_path / key.lower())
    installed = subprocess.run([sys.executable, "-c", INSTALL_SCRIPT, str(zip_path)], capture_output=True,
                               text=True, env=env, cwd=tmp_path, timeout=300)
    assert "INSTALL-CHECK-OK" in installed.stdout, installed.stdout[-2000:] + installed.stderr[-3000:]
    repo_folder = Path(installed.stdout.split("INSTALL-CHECK-OK", 1)[1].split()[0])
    assert str(repo_folder).startswith(str(tmp_path)) and not (repo_folder / "caustic_cones").exists()
    assert {folder: _listing(folder) for folder in user_folders} == before
