"""The bench's Blender render jobs (Cycles and EEVEE), run by :mod:`caustic_cones.evaluate.bench.jobs` in a child
process of their own.

Each job ``KINDS[kind](params, seed)`` builds its scene from a factory-fresh file (the physical lamp, a plain
spot, a spot projecting the photograph, or Caustic Cone lights over the floor), renders the floor and returns
(map, render seconds): the map in W/m^2 per W, floor-map layout; the render seconds those of ``render.render``
alone (its scene sync and BVH build included).
"""
import math
import time

import numpy as np


def _cycles_physical(params, seed):
    from ...core.apparatus import load_apparatus
    from ..headless import fresh_file
    from . import physical_lamp as pl
    variant = params["variant"]
    scene = fresh_file()
    mnee = variant == "mnee"
    flame = "light" if variant in ("mnee", "pt_light") else "mesh"
    configuration = load_apparatus(params.get("apparatus")).configuration(*params["config"])
    pl.build_physical_lamp(scene, configuration, flame=flame, caustics=mnee)
    pl.add_floor_receiver(scene, params["extent"], params["res"], caustics_receiver=mnee)
    pl.configure_cycles(scene, params["samples"], seed=seed, filter_glossy=1.0 if variant == "filter_glossy" else 0.0,
                        caustics=variant != "no_caustics")
    return pl.render_floor(scene)


def _grid(count, spacing):
    side = int(math.ceil(math.sqrt(count)))
    offsets = (np.arange(side) - (side - 1) / 2) * spacing
    points = [(x, y) for y in offsets for x in offsets][:count]
    return points, side * spacing


def _lamp_positions(params):
    """``lamps`` positions on a square grid, or one lamp at ``offset``."""
    count = int(params.get("lamps", 1))
    x0, y0 = params.get("offset", (0.0, 0.0))
    if count == 1:
        return [(x0, y0)]
    points, _ = _grid(count, params["spacing"])
    return [(x0 + x, y0 + y) for x, y in points]


def _cycles_spot(params, seed):
    from ..headless import fresh_file
    from . import baseline_lights as bl, physical_lamp as pl
    scene = fresh_file()
    for k, (x, y) in enumerate(_lamp_positions(params)):
        bl.add_plain_spot(scene, (x, y, params["apex_height"]), params["power"], params["half_angle"], name=f"spot{k}")
    _receiver(scene, params)
    pl.configure_cycles(scene, params["samples"], seed=seed)
    return pl.render_floor(scene)


def _receiver(scene, params):
    from . import physical_lamp as pl
    floor, camera = pl.add_floor_receiver(scene, params["extent"], params["res"], params.get("tilt", 0.0))
    x0, y0 = params.get("view_offset", (0.0, 0.0))
    floor.location.x += x0
    floor.location.y += y0
    camera.location.x += x0
    camera.location.y += y0


def _cycles_projector(params, seed):
    from ..headless import fresh_file
    from . import baseline_lights as bl, physical_lamp as pl
    scene = fresh_file()
    image = np.load(params["image"])
    bl.add_projector(scene, (0.0, 0.0, params["apex_height"]), image, params["image_extent"], params["image_depth"],
                     params["power"], params["strength"])
    _receiver(scene, params)
    pl.configure_cycles(scene, params["samples"], seed=seed)
    return pl.render_floor(scene)


def _profile(params):
    from ...core.profile import CausticConeProfile
    return CausticConeProfile.load_json(params["profile"])


def _cone(params, seed, engine):
    """``lamps`` Caustic Cone lights (:func:`caustic_cones.blender.light.lights.add_caustic_cone`) over the floor."""
    from ..headless import ensure_registered, fresh_file
    from . import physical_lamp as pl
    scene = fresh_file()
    ensure_registered()
    from ..lamps.cones import ConeFactory
    profile = _profile(params)
    # Lamps of one profile share one Light datablock (one node tree, one EEVEE bundle fit), as the
    # mosque's lamp placement does; the first is made by lights.add_caustic_cone.
    factory = ConeFactory(scene, scene.collection, None, "bench", eevee_tolerance=params.get("tolerance", 0.02),
                           eevee_max_spots=params.get("max_spots", 12))
    for k, (x, y) in enumerate(_lamp_positions(params)):
        factory.make("profile", profile, params.get("power", 1.0), (x, y, params["apex_height"]), f"cone{k}")
    _receiver(scene, params)
    if engine == "cycles":
        pl.configure_cycles(scene, params["samples"], seed=seed)
    else:
        pl.configure_eevee(scene, params["samples"])
    return pl.render_floor(scene)


KINDS = {
    "cycles_physical": _cycles_physical,
    "cycles_spot": _cycles_spot,
    "cycles_projector": _cycles_projector,
    "cycles_cone": lambda p, s: _cone(p, s, "cycles"),
    "eevee_cone": lambda p, s: _cone(p, s, "eevee"),
}


def warm_up(kinds):
    """One tiny render per Blender engine among ``kinds`` so kernel loading / shader compilation is not billed to
    the first job: {engine: seconds}."""
    seconds = {}
    if kinds & {"cycles_physical", "cycles_spot", "cycles_projector", "cycles_cone"}:
        start = time.perf_counter()
        _cycles_spot({"apex_height": 0.5, "power": 1.0, "half_angle": 0.5, "extent": 1.2, "res": 8, "samples": 1}, 0)
        seconds["cycles"] = time.perf_counter() - start
    if "eevee_cone" in kinds:
        from ..headless import fresh_file
        from . import physical_lamp as pl
        start = time.perf_counter()
        scene = fresh_file()
        _receiver(scene, {"extent": 1.2, "res": 8})
        pl.configure_eevee(scene, 1)
        pl.render_floor(scene)
        seconds["eevee"] = time.perf_counter() - start
    return seconds
