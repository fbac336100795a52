"""A Caustic Cone read from an IES file against Cycles' own IES Texture node, on a floor.

    python -m caustic_cones.blender.measure.ies_check FILE_OR_FOLDER [...] [--res 128]

prints one row per file: the flux ratio and the shape error below (exit 2 with
``error: ...`` for a path that is neither an IES file nor a folder of them).

Each file is rendered four times in the calibrated floor scene of
:mod:`.floor_render` (Cycles, radius-0 lights, so one sample per pixel is exact):

* a Caustic Cone read from the file (``read_ies``, flame power 1 W), and
* a plain Blender point light of power ``CYCLES_IES_WATTS_PER_FLAME_WATT`` W
  (0.2604 W, :mod:`caustic_cones.core.ies`) whose Emission strength is an IES
  Texture node reading the same file,

each once as it hangs (the floor, ``HEIGHT`` below, sees theta <= ``THETA_MAX``)
and once turned upside down (the floor sees theta >= 180 deg - ``THETA_MAX``), so
light sent up is compared too. Over the pixels inside the floor disc of radius
``HEIGHT * tan(THETA_MAX)``:

    flux ratio   F = sum E_cone / sum E_cycles          (both orientations together)
    shape error  S = || R_cone / F - R_cycles || / || R_cycles ||

where R are ring means (the mean irradiance of the pixels whose centres lie in each
one-pixel-wide ring about the lamp's foot, both orientations) weighted by the number
of pixels in each ring: a Caustic Cone is radially symmetric (the file's planes
averaged over azimuth), so it is compared with Cycles' light averaged the same way.
A Cycles light from an LM-63-2019 file is brighter by the file generation type,
which Cycles multiplies in and the reader does not (:mod:`caustic_cones.core.ies`);
``expected_ratio`` gives that factor.
"""
import argparse
import math
import os
import sys

import numpy as np

from ...core.errors import InputError
from ...core.ies import CYCLES_IES_WATTS_PER_FLAME_WATT, read_ies

HEIGHT = 1.0
THETA_MAX = math.radians(70.0)


def expected_ratio(profile):
    """F for a perfect match: 1, or 1 / file generation type for an LM-63-2019 file (Cycles applies it)."""
    return 1.0 / profile.provenance.get("ies_factors", {}).get("file_generation_type", 1.0)


def _ies_light(bpy, path):
    data = bpy.data.lights.new("Cycles IES light", "POINT")
    data.energy = CYCLES_IES_WATTS_PER_FLAME_WATT
    data.shadow_soft_size = 0.0
    data.use_nodes = True
    tree = data.node_tree
    node = tree.nodes.new("ShaderNodeTexIES")
    node.mode = "EXTERNAL"
    node.filepath = os.path.abspath(path)
    tree.links.new(node.outputs["Fac"], tree.nodes["Emission"].inputs["Strength"])
    return bpy.data.objects.new("Cycles IES light", data)


def render_pair(path, res=128):
    """{'cone': [down, up], 'cycles': [down, up]} irradiance maps (W/m^2) of the two lights from ``path``.

    Needs the add-on registered; replaces the current file with factory-fresh ones.
    """
    import bpy
    from ..light import lights
    from .floor_render import render_to_array, setup_floor_scene
    extent = 2.0 * HEIGHT * math.tan(THETA_MAX)
    maps = {"cone": [], "cycles": []}
    for kind in maps:
        for turned in (False, True):
            bpy.ops.wm.read_factory_settings(use_empty=True)
            scene = bpy.context.scene
            setup_floor_scene(scene, extent=extent, res=res, tilt_rad=0.0, engine="cycles", samples=1)
            if kind == "cone":
                obj = lights.add_caustic_cone(scene, os.path.abspath(path), power=1.0, source="IES")
            else:
                obj = _ies_light(bpy, path)
                scene.collection.objects.link(obj)
            obj.location = (0.0, 0.0, HEIGHT)
            obj.rotation_euler = (math.pi if turned else 0.0, 0.0, 0.0)
            maps[kind].append(math.pi * render_to_array(scene)[0])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return maps


def _rings(maps):
    """(ring means, pixels per ring) over both orientations, inside the disc."""
    res = maps[0].shape[0]
    centre = (np.arange(res) + 0.5) - res / 2
    radius = np.hypot(*np.meshgrid(centre, centre))
    inside = radius <= res / 2
    ring = np.floor(radius[inside]).astype(int)
    counts = np.bincount(ring)
    sums = sum(np.bincount(ring, weights=image[inside]) for image in maps)
    return sums / np.maximum(counts, 1) / len(maps), counts, sum(image[inside].sum() for image in maps)


def compare(maps):
    """(flux ratio F, shape error S) of :func:`render_pair`'s maps (see the module docstring)."""
    cone_rings, counts, cone_sum = _rings(maps["cone"])
    cycles_rings, _, cycles_sum = _rings(maps["cycles"])
    if not cycles_sum > 0:
        raise InputError("Cycles' IES node rendered no light on the floor (a file it cannot read?)")
    ratio = cone_sum / cycles_sum
    weights = np.sqrt(counts)
    shape = np.linalg.norm(weights * (cone_rings / ratio - cycles_rings)) / np.linalg.norm(weights * cycles_rings)
    return float(ratio), float(shape)


class _QuietRenders:
    """Blender's renders print a line each to the process's stdout (file descriptor 1): keep the table readable."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 1)

    def __exit__(self, *exc):
        os.dup2(self.saved, 1)
        os.close(self.saved)
        os.close(self.null)


def check_file(path, res=128, quiet=False):
    """(profile, flux ratio, shape error) for one IES file."""
    profile = read_ies(path)
    if quiet:
        with _QuietRenders():
            maps = render_pair(path, res)
    else:
        maps = render_pair(path, res)
    ratio, shape = compare(maps)
    return profile, ratio, shape


def _files(paths):
    files = []
    for path in paths:
        if os.path.isdir(path):
            files += sorted(os.path.join(path, name) for name in os.listdir(path) if name.lower().endswith(".ies"))
        elif os.path.isfile(path):
            files.append(path)
        else:
            raise InputError(f"{path}: no such IES file or folder")
    return files


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.blender.measure.ies_check", description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="IES files or folders of them")
    parser.add_argument("--res", type=int, default=128, help="floor render resolution (pixels a side)")
    args = parser.parse_args(argv)
    from ..headless import ensure_registered
    try:
        files = _files(args.paths)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{'file':42} {'edition':12} {'flux ratio':>10} {'expected':>9} {'shape error':>11}")
    ensure_registered()
    for path in files:
        try:
            profile, ratio, shape = check_file(path, args.res, quiet=True)
        except InputError as error:
            print(f"{os.path.basename(path):42} refused: {error}")
            continue
        print(f"{os.path.basename(path):42} {profile.provenance['ies_standard']:12} {ratio:10.4f} "
              f"{expected_ratio(profile):9.4f} {100 * shape:10.2f}%", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
