import subprocess
import sys

import numpy as np
from numpy.testing import assert_array_equal

from caustic_cones.core.exr import read_exr, write_exr


def test_round_trip_float32(tmp_path):
    image = np.linspace(0.0, 1.0, 12, dtype=np.float32).reshape(3, 4)
    write_exr(tmp_path / "map.exr", image)
    assert_array_equal(read_exr(tmp_path / "map.exr"), image)


def test_the_plain_interpreter_uses_the_pinned_wheel_and_leaves_sys_path_alone(tmp_path):
    # In a fresh process (no bpy imported): EXR I/O must not edit sys.path, and the binding
    # must be the OpenImageIO wheel of requirements.txt, not the copy inside the bpy wheel.
    code = (
        "import sys\n"
        "before = list(sys.path)\n"
        "import numpy as np\n"
        "from caustic_cones.core.exr import read_exr, write_exr\n"
        f"write_exr({str(tmp_path / 'x.exr')!r}, np.ones((2, 2)))\n"
        f"assert read_exr({str(tmp_path / 'x.exr')!r}).sum() == 4\n"
        "assert sys.path == before, 'sys.path changed'\n"
        "import OpenImageIO\n"
        "print(OpenImageIO.__file__, OpenImageIO.VERSION_STRING)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    location, version = result.stdout.split()
    assert "/bpy/" not in location and version.startswith("3.0.")
