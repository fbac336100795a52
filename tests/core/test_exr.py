import subprocess
import sys

import struct

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from caustic_cones.core.exr import read_exr, write_exr


def test_round_trip_float32(tmp_path):
    image = np.linspace(0.0, 1.0, 12, dtype=np.float32).reshape(3, 4)
    write_exr(tmp_path / "map.exr", image)
    assert_array_equal(read_exr(tmp_path / "map.exr"), image)


@pytest.mark.parametrize("shape", [(1, 1), (16, 5), (37, 19), (256, 256), (17, 9, 2), (20, 33, 3), (5, 7, 4)])
@pytest.mark.parametrize("half", [False, True])
def test_openimageio_reads_what_write_exr_writes(tmp_path, shape, half):
    """Our writer, OpenImageIO's reader: chunks of 16 lines and a last short one, 1-4 channels, float and half,
    incompressible noise (chunks stored raw) and runs of zeros (deflated)."""
    image = np.random.default_rng(sum(shape)).uniform(-3.0, 70000.0 if not half else 60000.0, shape).astype(np.float32)
    image[: shape[0] // 2] = 0.0
    write_exr(tmp_path / "map.exr", image, half=half)
    expected = image.astype(np.float16).astype(np.float32) if half else image
    assert_array_equal(read_exr(tmp_path / "map.exr"), expected)


def test_the_file_is_a_zip_scanline_exr_with_named_channels(tmp_path):
    import OpenImageIO

    write_exr(tmp_path / "y.exr", np.zeros((40, 3)))
    write_exr(tmp_path / "rgb.exr", np.zeros((2, 3, 3)), half=True)
    data = (tmp_path / "y.exr").read_bytes()
    assert struct.unpack("<ii", data[:8]) == (20000630, 2)
    for name, channels, kind in (("y.exr", ("Y",), OpenImageIO.FLOAT), ("rgb.exr", ("R", "G", "B"), OpenImageIO.HALF)):
        found = OpenImageIO.ImageInput.open(str(tmp_path / name))
        spec = found.spec()
        found.close()
        assert spec.channelnames == channels and spec.format == kind
        assert spec.get_string_attribute("compression") == "zip"


def test_write_exr_refuses_other_shapes(tmp_path):
    for shape in ((3,), (2, 2, 5)):
        with pytest.raises(ValueError, match="expected a 2-D array"):
            write_exr(tmp_path / "x.exr", np.zeros(shape))
    assert not list(tmp_path.iterdir())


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
