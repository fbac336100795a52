"""Everything outside caustic_cones/blender/ imports in a plain interpreter with bpy blocked."""
import pkgutil
import subprocess
import sys
from pathlib import Path

import caustic_cones

BPY_FREE_PACKAGES = ("core", "data", "lamp_profiles", "scene", "rig", "fit", "flicker", "evaluate")


def bpy_free_modules():
    root = Path(caustic_cones.__file__).parent
    names = ["caustic_cones", "caustic_cones.cli"]
    for package in BPY_FREE_PACKAGES:
        if (root / package / "__init__.py").exists():
            names.append(f"caustic_cones.{package}")
            names += [f"caustic_cones.{package}.{m.name}" for m in pkgutil.iter_modules([str(root / package)])]
    return names


def test_core_and_pipeline_import_without_bpy():
    modules = bpy_free_modules()
    assert "caustic_cones.core.profile" in modules and "caustic_cones.core.ies" in modules
    script = ("import sys\n"
              "sys.modules['bpy'] = None  # any 'import bpy' now raises ImportError\n"
              f"for name in {modules!r}:\n"
              "    __import__(name)\n"
              "assert 'bpy' not in [m for m, v in sys.modules.items() if v is not None]\n"
              "print('imported', len(%r))\n" % (modules,))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            cwd=Path(caustic_cones.__file__).parent.parent)
    assert result.returncode == 0, result.stderr[-2000:]
