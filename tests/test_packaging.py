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
import bpy
zip_path = sys.argv[-1]
repos = bpy.context.preferences.extensions.repos
index = next(i for i, repo in enumerate(repos) if repo.module == "user_default")
assert not hasattr(bpy.types, "OBJECT_OT_caustic_cone_add")
assert bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
assert "bl_ext.user_default.caustic_cones" in bpy.context.preferences.addons
assert hasattr(bpy.types.Light, "caustic_cone")
draw_functions = bpy.types.VIEW3D_MT_light_add._dyn_ui_initialize()
assert any(f.__module__.endswith("caustic_cones.blender.operators") for f in draw_functions)
assert bpy.ops.object.caustic_cone_add(builtin="test_ring") == {"FINISHED"}
cone = bpy.context.view_layer.objects.active
assert cone.data.caustic_cone.is_caustic_cone and cone.data.node_tree.nodes["Caustic Cone Profile"]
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
    # The reason must name every kind of file the add-on reads (profiles, the flicker operators' inputs)
    # and writes (the lux map's EXR, PNG and CSV), in Blender's 64 characters.
    files_reason = manifest["permissions"]["files"].lower()
    assert all(word in files_reason for word in ("read", "json", "ies", "flicker", "video", "write", "exr", "png",
                                                 "csv")), files_reason
    assert len(manifest["permissions"]["files"]) <= 64
    user_folders = _user_folders()
    before = {folder: _listing(folder) for folder in user_folders}

    built = subprocess.run(["make", "package"], cwd=ROOT, capture_output=True, text=True)
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    zip_path = ROOT / "dist" / f"caustic_cones-{manifest['version']}.zip"
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names and "blender/lights.py" in names
    assert "profiles/test_ring.json" in names
    assert not any(n.startswith(("tests/", "captures/", ".venv/")) or "__pycache__" in n for n in names)

    env = dict(os.environ)
    for key in ("CONFIG", "SCRIPTS", "EXTENSIONS", "DATAFILES"):
        env[f"BLENDER_USER_{key}"] = str(tmp_path / key.lower())
    installed = subprocess.run([sys.executable, "-c", INSTALL_SCRIPT, str(zip_path)], capture_output=True,
                               text=True, env=env, cwd=tmp_path, timeout=300)
    assert "INSTALL-CHECK-OK" in installed.stdout, installed.stdout[-2000:] + installed.stderr[-3000:]
    repo_folder = Path(installed.stdout.split("INSTALL-CHECK-OK", 1)[1].split()[0])
    assert str(repo_folder).startswith(str(tmp_path)) and not (repo_folder / "caustic_cones").exists()
    assert {folder: _listing(folder) for folder in user_folders} == before
