"""Where the lamps of the Córdoba hall hang (bpy-free): jar lamps in the lateral bays, polycandela along the axial nave.

Hall-local metres (x across the naves, y from the qibla wall; ``scene.plan``). A
polycandelon tray holds rings of cone cups; the light each tray blocks is in its cups'
profiles (``scene.tray_occlusion``).
"""
import math

from ..core.errors import InputError
from .tray_occlusion import blocked_fraction, occluded_profile, ring_layout

CUP_IN_TRAY = 0.08     # the cup's local z at the tray plane: half of the 0.16 m cone cup hangs below (estimate)
RIM_ABOVE_TRAY = 0.02  # a shorter drawn cup hangs with its rim this far above the tray plane (estimate)
FIT_TOLERANCE = 1e-4   # m: vessels that just touch their neighbours still hang (the study's round globes)
CUP_SPACING = 0.16     # centre-to-centre spacing of cups on a ring (m; the cone cup's rim is 0.14 m wide)
TRAY_TYPES = {
    # ring radii (m) of the cups; al-Maqqari's "very large" chandeliers of the central nave vs the others
    "large": (0.25, 0.45, 0.65),
    "standard": (0.2, 0.35),
}


def cup_in_tray(fixture):
    """The cup-local z of the tray plane: ``CUP_IN_TRAY`` (the study's cone cup hangs half below), or
    ``RIM_ABOVE_TRAY`` under the rim of a cup too short for that."""
    return min(CUP_IN_TRAY, fixture.rim_z - RIM_ABOVE_TRAY)


def check_cup_fits(fixture, where):
    """(tray plane, hole radius): InputError unless ``fixture`` can hang through a tray's hole: it reaches through
    the tray plane, and neither its holes (its outer radius at the tray plane) nor its widest part overlap the
    neighbouring cups' (``CUP_SPACING`` apart on a ring; the study's round globe just touches)."""
    plane = cup_in_tray(fixture)
    if not plane > 0:
        raise InputError(f"{where}: the cup (rim at z = {fixture.rim_z:.3g} m) is too short to hang through the "
                         f"tray (its rim must rise {RIM_ABOVE_TRAY} m above the tray plane)")
    hole = fixture.outer_radius(plane)
    if 2 * hole > CUP_SPACING + FIT_TOLERANCE:
        raise InputError(f"{where}: too wide for the tray's holes: the cup is {2 * hole * 100:.1f} cm across at the "
                         f"tray plane, the holes are {CUP_SPACING * 100:.0f} cm apart")
    if 2 * fixture.max_radius > CUP_SPACING + FIT_TOLERANCE:
        raise InputError(f"{where}: too wide for the tray: the cup is {2 * fixture.max_radius * 100:.1f} cm across, "
                         f"its neighbours hang {CUP_SPACING * 100:.0f} cm apart")
    return plane, hole


def check_jar_fits(fixture, plan, spacing, where):
    """InputError unless a jar lamp of ``fixture`` fits its grid cell: narrower than the spacing of the lamps and
    than a bay."""
    width = 2 * fixture.max_radius
    room = min(spacing, plan.bay_depth, plan.nave_width)
    if not width < room:
        raise InputError(f"{where}: too wide for a bay: the lamp is {width:.3g} m across, its place in the grid "
                         f"{room:.3g} m (spacing, bay depth and nave width: the least)")


def jar_lamp_positions(plan, spacing, naves=None):
    """(x, y) hall-local of a grid in every lateral bay cell (not the axial nave): about ``spacing`` apart."""
    chosen = set(naves) if naves is not None else {n for n in range(plan.naves) if n != plan.axial_nave}
    positions = []
    for nave, bay, (x0, x1, y0, y1) in plan.bay_cells():
        if nave not in chosen:
            continue
        nx = max(1, int(round((x1 - x0) / spacing)))
        ny = max(1, int(round((y1 - y0) / spacing)))
        for i in range(nx):
            for j in range(ny):
                positions.append((nave, bay, x0 + (x1 - x0) * (i + 0.5) / nx, y0 + (y1 - y0) * (j + 0.5) / ny))
    return positions


def tray_profiles(base_profile, ring_radii, tray_radius, cup_apex_local_z, hole_radius):
    """One occluded profile per ring (cups of a ring are alike up to a rotation)."""
    cups = ring_layout(ring_radii, CUP_SPACING)
    centres = [c for ring in cups for c in ring]
    out = []
    for ring in cups:
        cup = ring[0]

        def fraction(theta, cup=cup):
            return blocked_fraction(theta, cup, cup_apex_local_z, 0.0, tray_radius, centres, hole_radius)
        note = (f"tray radius {tray_radius:.2f} m, hole {hole_radius * 1000:.0f} mm, cup at r = "
                f"{math.hypot(*cup):.2f} m, apex {cup_apex_local_z * 1000:+.0f} mm from the tray plane; azimuth-averaged")
        out.append((ring, occluded_profile(base_profile, fraction, note)))
    return out


def polycandelon_stations(plan, large=4):
    """(bay, type) of a tray at the centre of every axial-nave bay outside the maqsura; the ``large`` nearest the maqsura are large."""
    _, _, depth = plan.maqsura_range()
    if not plan.first_nave <= plan.axial_nave <= plan.last_nave:
        return []
    bays = [b for b in range(plan.first_bay, plan.first_bay + plan.bays) if b >= depth] or \
        list(range(plan.first_bay, plan.first_bay + plan.bays))
    return [(bay, "large" if i < large else "standard") for i, bay in enumerate(bays)]
