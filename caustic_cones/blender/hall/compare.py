"""Two lamp set-ups in the built hall, one after the other: place each, render its lux map, compare.

Shared by the `compare` verb and the *Compare Set-ups* operator (``hall.lux_view``). A set-up
is a ``scene.setup.LampSetup``; placing one replaces the hall's jar lamps and polycandela
(``lamps.place``); "lean" placement (no glass models, one-spot EEVEE bundles) is enough for a
lux map, which only Cycles renders and which hides every object from the camera.
"""


def place_setup(scene, setup, lean=True, progress=None):
    """Replace the hall's lamps by ``setup``'s; ``lean``: no glass models, one-spot EEVEE bundles (lux maps only)."""
    from ..lamps import place as lamps_place
    from ..tags import JAR_ROLE, POLY_ROLE

    lean_kwargs = {"models": False, "eevee_max_spots": 1} if lean else {}
    placed = {}
    if setup.jar:
        placed["jar_lamps"] = lamps_place.place_jar_lamps(scene, progress=progress, **setup.jar_kwargs(),
                                                          **lean_kwargs)["lamps"]
    else:
        lamps_place.remove_lamps(scene, JAR_ROLE)
    if setup.poly:
        placed["polycandela_cones"] = lamps_place.place_polycandela(scene, progress=progress, **setup.poly_kwargs(),
                                                                    **lean_kwargs)["cones"]
    else:
        lamps_place.remove_lamps(scene, POLY_ROLE)
    return placed


def compare_scene(scene, setups, *, plane_height, samples, pixel_size, bounces, draws=400, flame_range=None,
                  lean=True, progress=None):
    """Place each set-up in turn, render its lux map; returns (result A, result B, comparison, placed counts).

    ``comparison['stage_seconds']``: wall seconds of placing, rendering (both half-sample renders of
    both set-ups, Cycles' own time) and the uncertainty draws."""
    import time

    from ...scene.compare import compare
    from .lux_map import lux_map

    results, placed, placing = [], [], 0.0
    for setup in setups:
        started = time.perf_counter()
        placed.append(place_setup(scene, setup, lean=lean, progress=progress))
        placing += time.perf_counter() - started
        results.append(lux_map(scene, plane_height=plane_height, samples=samples, pixel_size=pixel_size,
                               bounces=bounces))
    comparison = compare(results[0], results[1], draws=draws, flame_range=flame_range)
    comparison["stage_seconds"] = {"placing": placing, "rendering": results[0]["seconds"] + results[1]["seconds"],
                                   "uncertainty": comparison["seconds"]}
    return results[0], results[1], comparison, placed
