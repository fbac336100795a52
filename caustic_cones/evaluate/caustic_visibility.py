"""Can one see the pool of light under a lamp? The floor's local contrast in the hall, and where it becomes visible.

A lamp's caustic is a pool or a ring of light on the floor under it. Whether an eye in the hall sees it
depends on three numbers, computed here for the jar lamps of a lateral bay of the Córdoba hall
(``scene.layout.jar_lamp_positions``; all 240 jar lamps of the hall light it: the cones send enough light sideways
that lamps 15-40 m away still add 1-15 % to a bay's darkest floor):

* the direct irradiance on a level plane (the floor, or a reading plane) from every lamp's Caustic Cone,
  E_d(x) = sum_k P I_k(theta) cos^3(theta) / d^2 (``core.planes.level_floor_irradiance``; the predicted profile
  of the fixture, fill and height, ``lamp_profiles.lamp.predicted_profile``; no column or arch shadows), in lux
  for a flame of ``lumens`` (E_lux = E_W-per-W x lumens, since the flame's watts are lumens / 683);
* the light bounced off the hall's walls, columns and ceiling, E_b, which adds a nearly even floor of light and
  so lowers the contrast; it is not in the model: it is given as the bounce fraction b = E_b / mean(E_d), and
  the hall's own b comes from its lux maps with and without bounces (``lux-map --bounces 0`` and ``4``);
* the eye: the floor's luminance is L = rho E / pi (a diffuse floor of reflectance ``FLOOR_REFLECTANCE``, the
  luminance of the hall's floor colour), the eye adapts to the bay's mean L_a, and a luminance step is just
  visible when it reaches Blackwell's threshold t(L_a) (``core.night_view.contrast_threshold``, the model the
  Night View exposes with). The pool's visibility is

      V = (L_max - L_min) / t(L_a),    L = rho (E_d + b mean(E_d)) / pi,

  V >= 1: the brightest floor under a lamp stands out from the darkest between lamps by at least one
  just-visible step; Weber contrast C = (L_max - L_min) / L_min beside it.

Units: metres, lux (lm/m^2), cd/m^2. The bay's floor is sampled on a grid of ``PIXEL`` m.
"""
import math

import numpy as np

from ..core.apparatus import load_apparatus
from ..core.night_view import contrast_threshold
from ..core.planes import level_floor_irradiance
from ..data import APPARATUS
from ..lamp_profiles.lamp import predicted_profile
from ..scene.layout import jar_lamp_positions
from ..scene.plan import plan_for_section
from ..scene.surfaces import FLOOR_REFLECTANCE

PIXEL = 0.05                 # m, the bay's sample grid
FIXTURES = ("round", "cone", "flat")
FILLS = (0.0, 0.5, 0.9)
HEIGHTS = (2.0, 3.0, 4.0)            # m: the jar lamps' hanging heights the placement allows (default 3 m)
PLANES = (("floor", 0.0), ("reading plane", 0.8))
FLAME_LUMENS = 10.0                  # the hall's default flame (scenes/README.md: a small oil flame, about 5-13 lm)
DEFAULT_BAY = (2, 6)         # (nave, bay): a lateral bay in the middle of the hall, away from the walls


def bay_floor(plan, nave, bay, pixel=PIXEL):
    """(x, y) sample points (n, 2) covering the bay cell ``(nave, bay)``, at pixel centres."""
    cells = {(n, b): box for n, b, box in plan.bay_cells()}
    if (nave, bay) not in cells:
        raise ValueError(f"bay {(nave, bay)} is not in the hall plan")
    x0, x1, y0, y1 = cells[(nave, bay)]
    xs = np.arange(x0 + pixel / 2, x1, pixel)
    ys = np.arange(y0 + pixel / 2, y1, pixel)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1), (len(ys), len(xs))


def apex_height(fixture, fill, height, profile):
    """z of the light's apex for a lamp hung with its lowest point ``height`` m above the floor."""
    config = load_apparatus(APPARATUS).configuration(fixture, fill, 0.0)
    return height + config.flame_center[2] - profile.apex_offset


def direct_lux(points, lamps, fixture, fill, height, plane_height, lumens):
    """Direct illuminance (lx) on the level plane ``plane_height`` m up at ``points`` (n, 2) from jar lamps at
    ``lamps`` (m, 2), each a ``fixture`` at ``fill`` hung at ``height`` with a ``lumens`` flame."""
    profile = predicted_profile(fixture, fill, height)
    depth = apex_height(fixture, fill, height, profile) - plane_height
    if not depth > 0:
        raise ValueError(f"the plane at {plane_height} m is not below the lamps' light (apex {depth + plane_height:.3f} m)")
    radius = np.linalg.norm(points[:, None, :] - lamps[None, :, :], axis=-1)
    per_watt = level_floor_irradiance(profile, radius, depth).sum(axis=1)
    return per_watt * lumens             # W/m^2 per W of flame x (lumens / 683) W x 683 lm/W


def visibility(lux, bounce_fraction=0.0, reflectance=FLOOR_REFLECTANCE):
    """The pool's numbers for a bay's direct illuminance ``lux`` plus an even bounce of ``bounce_fraction`` of its
    mean: min/mean/max lux, Weber contrast C, adaptation luminance L_a (cd/m^2), Blackwell's step t(L_a) and
    V = (L_max - L_min) / t(L_a)."""
    lux = np.asarray(lux, dtype=np.float64)
    total = lux + bounce_fraction * lux.mean()
    luminance = reflectance * total / math.pi
    adaptation = float(luminance.mean())
    step = contrast_threshold(adaptation)
    low, high = float(luminance.min()), float(luminance.max())
    return {"min_lx": float(total.min()), "mean_lx": float(total.mean()), "max_lx": float(total.max()),
            "weber_contrast": (high - low) / low if low > 0 else math.inf,
            "adaptation_cd_m2": adaptation, "threshold_cd_m2": step, "visibility": (high - low) / step}


def bay_study(fixture="round", fill=0.5, height=3.0, plane_height=0.0, lumens=10.0, spacing=3.1, bay=DEFAULT_BAY,
              plan=None):
    """The direct lux on one lateral bay's plane from every jar lamp of the hall: (lux (rows, cols), the lamps in
    the bay, all lamps)."""
    plan = plan or plan_for_section("full")
    points, shape = bay_floor(plan, *bay)
    positions = jar_lamp_positions(plan, spacing)
    every = np.array([(x, y) for _, _, x, y in positions])
    inside = [(x, y) for n, b, x, y in positions if (n, b) == tuple(bay)]
    lux = direct_lux(points, every, fixture, fill, height, plane_height, lumens).reshape(shape)
    return lux, inside, every


def lumens_to_see(per_lumen, bounce_fraction=0.0, highest=1e4):
    """The smallest flame (lm) at which the pool in the direct map ``per_lumen`` (lx per lumen of each flame) is just
    visible (V = 1), with an even bounce of ``bounce_fraction``; inf past ``highest`` lm.

    Lux is linear in the flame; V grows with it (the step linearly, Blackwell's threshold more slowly), so V = 1 is
    found by bisection in log(lumens)."""
    def seen(lumens):
        return visibility(per_lumen * lumens, bounce_fraction)["visibility"] >= 1.0

    low, high = 1e-3, highest
    if not seen(high):
        return math.inf
    if seen(low):
        return low
    for _ in range(50):
        middle = math.sqrt(low * high)
        low, high = (low, middle) if seen(middle) else (middle, high)
    return high


# ---- the study: fixtures x fills x hanging heights -------------------------------------------------------------

def _bay_row(path, bay):
    import csv

    with open(path, encoding="utf-8", newline="") as stream:
        for row in csv.DictReader(stream):
            if (int(row["nave"]), int(row["bay"])) == tuple(bay):
                return {key: float(row[key]) for key in ("min_lx", "mean_lx", "max_lx")}
    raise ValueError(f"{path}: no row for bay {bay}")


def as_lux_map(fixture="round", fill=0.5, height=3.0, plane_height=0.0, lumens=FLAME_LUMENS, pixel=0.25, smooth=0.25,
               bay=DEFAULT_BAY, supersample=5):
    """The bay's direct lux as `lux-map` reports it: ``pixel`` m pixels (each the mean of ``supersample``^2 points),
    min and max of the map blurred by a Gaussian of ``smooth`` m, the mean of the unblurred one."""
    from ..scene.lux import gaussian_blur

    plan = plan_for_section("full")
    cells = {(n, b): box for n, b, box in plan.bay_cells()}
    x0, x1, y0, y1 = cells[tuple(bay)]
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    xs, ys = np.arange(x0 + pixel / 2, x1, pixel), np.arange(y0 + pixel / 2, y1, pixel)
    px = xs[None, :, None, None] + pixel * offsets[None, None, None, :]     # (1, cols, 1, sub)
    py = ys[:, None, None, None] + pixel * offsets[None, None, :, None]     # (rows, 1, sub, 1)
    points = np.stack(np.broadcast_arrays(px, py), axis=-1).reshape(-1, 2)
    every = np.array([(x, y) for _, _, x, y in jar_lamp_positions(plan, 3.1)])
    lux = direct_lux(points, every, fixture, fill, height, plane_height, lumens)
    lux = lux.reshape(len(ys), len(xs), supersample * supersample).mean(axis=-1)
    smoothed = gaussian_blur(lux, smooth / pixel)
    return {"min_lx": float(smoothed.min()), "mean_lx": float(lux.mean()), "max_lx": float(smoothed.max())}


def bay_bounce_fraction(direct_csv, bounced_csv, bay=DEFAULT_BAY):
    """b = (mean with bounces - mean direct) / mean direct of ``bay`` from two per-bay tables of `lux-map`
    (``--bounces 0`` and ``--bounces 4``, the same plane): the light the hall's surfaces bounce onto the bay.
    Returns (b, the direct row, the bounced row)."""
    direct, bounced = _bay_row(direct_csv, bay), _bay_row(bounced_csv, bay)
    if not direct["mean_lx"] > 0:
        raise ValueError(f"{direct_csv}: bay {bay} has no direct light")
    return (bounced["mean_lx"] - direct["mean_lx"]) / direct["mean_lx"], direct, bounced


def study(bounce_fraction=None, lumens=FLAME_LUMENS):
    """One row per fixture, fill, hanging height and plane: the direct pool's numbers, with the hall's bounce too
    (``bounce_fraction``, None: direct only), and the flame that makes the pool just visible."""
    rows = []
    for fixture in FIXTURES:
        for fill in FILLS:
            for height in HEIGHTS:
                for plane, plane_height in PLANES:
                    per_lumen, _, _ = bay_study(fixture, fill, height, plane_height, 1.0)
                    row = {"fixture": fixture, "fill": fill, "height_m": height, "plane": plane,
                           "direct": visibility(per_lumen * lumens),
                           "lumens_to_see_direct": lumens_to_see(per_lumen)}
                    if bounce_fraction is not None:
                        row["with_bounce"] = visibility(per_lumen * lumens, bounce_fraction)
                        row["lumens_to_see_with_bounce"] = lumens_to_see(per_lumen, bounce_fraction)
                    rows.append(row)
    return rows


def figure(path, lumens=FLAME_LUMENS, fill=0.5):
    """The bay's floor under each fixture at each hanging height (direct lux, one colour scale), plan and lamps drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.atomic import replacing_file

    plan = plan_for_section("full")
    cells = {(n, b): box for n, b, box in plan.bay_cells()}
    x0, x1, y0, y1 = cells[DEFAULT_BAY]
    maps = {(fixture, height): bay_study(fixture, fill, height, 0.0, lumens, plan=plan)
            for fixture in FIXTURES for height in HEIGHTS}
    top = max(float(lux.max()) for lux, _, _ in maps.values())
    fig, axes = plt.subplots(len(FIXTURES), len(HEIGHTS), figsize=(11, 6.2), constrained_layout=True)
    for (fixture, height), (lux, inside, _) in maps.items():
        ax = axes[FIXTURES.index(fixture), HEIGHTS.index(height)]
        image = ax.imshow(lux, origin="lower", extent=(x0, x1, y0, y1), cmap="inferno", vmin=0.0, vmax=top)
        ax.plot(*np.array(inside).T, "c+", markersize=9, label="lamp (above)")
        ax.set_title(f"{fixture}, fill {fill:g}, hung at {height:g} m: {lux.min():.2f}–{lux.max():.2f} lx", fontsize=9)
        ax.set_xlabel("x (m, across the naves)", fontsize=8)
        ax.set_ylabel("y (m, from the qibla wall)", fontsize=8)
        ax.tick_params(labelsize=7)
    colourbar = fig.colorbar(image, ax=axes, shrink=0.8)
    colourbar.set_label(f"direct illuminance on the floor (lx), {lumens:g} lm flames")
    fig.suptitle(f"The floor of lateral bay {DEFAULT_BAY} (nave {DEFAULT_BAY[0]}, bay {DEFAULT_BAY[1]}; 6.7 × 3.1 m) "
                 "under its jar lamps and their neighbours: direct light only, no shadows", fontsize=10)
    with replacing_file(path) as temporary:
        fig.savefig(temporary, dpi=110, format="png")
    plt.close(fig)


def _cell(value, digits=2):
    return "∞" if value == math.inf else f"{value:.{digits}f}"


def report(rows, bounce=None, figure_name="caustics.png", command=""):
    """The Markdown page: what the floor under a lamp looks like, with numbers, and where the pool becomes visible."""
    lines = ["# Can one see the caustic? The floor under the hall's jar lamps", "",
             f"*Made by* `{command}` (`caustic_cones/evaluate/caustic_visibility.py`; the module docstring has the "
             "formulas).", "",
             f"The floor of lateral bay {DEFAULT_BAY} of the full hall lit by all its 240 jar lamps (2 in the bay, a "
             "3.1 m grid), each the predicted Caustic Cone of the fixture, fill and "
             "hanging height, on the floor (0 m) and on a reading plane (0.8 m), sampled every "
             f"{100 * PIXEL:.0f} cm. Direct light from the cones alone: no column or arch shadows, no bounce. "
             f"The floor's reflectance is {FLOOR_REFLECTANCE:.3f} (the luminance of the hall's floor colour).", "",
             f"![the bay's floor]({figure_name})", ""]
    if bounce is not None:
        fraction, direct, bounced = bounce
        model = as_lux_map()

        def contrast(row):
            return (row["max_lx"] - row["min_lx"]) / row["min_lx"]

        gap = 100 * (model["mean_lx"] / direct["mean_lx"] - 1)

        lines += ["## The hall's lux maps and the bounce light", "",
                  f"`lux-map` of the full hall as `make mosque` builds it (round jar lamps, fill 0.5, 3 m; 10 lm) on "
                  "the floor plane (0.01 m), rendered as `make caustics` asks (0.25 m pixels, 128 spp), min and max "
                  f"of the map blurred over 0.25 m, as its per-bay table gives them; bay {DEFAULT_BAY}:", "",
                  "| | min / mean / max lx | C = (max − min) / min |", "|---|---|---|",
                  f"| this model, jar lamps' direct light, same pixels and blur | {model['min_lx']:.3f} / "
                  f"{model['mean_lx']:.3f} / {model['max_lx']:.3f} | {contrast(model):.1f} |",
                  f"| Cycles, direct light (`--bounces 0`: every lamp, column shadows) | {direct['min_lx']:.3f} / "
                  f"{direct['mean_lx']:.3f} / {direct['max_lx']:.3f} | {contrast(direct):.1f} |",
                  f"| Cycles, 4 bounces (`--bounces 4`) | {bounced['min_lx']:.3f} / {bounced['mean_lx']:.3f} / "
                  f"{bounced['max_lx']:.3f} | {contrast(bounced):.1f} |", "",
                  f"The model's direct light is {abs(gap):.0f} % {'below' if gap < 0 else 'above'} Cycles' in the "
                  "bay's mean (Cycles also has the polycandela's light and the columns' shadows). The walls, "
                  f"columns and ceiling bounce b = {fraction:.2f} of the direct light onto the bay, a nearly even "
                  f"floor of light that takes the pool's contrast from {contrast(direct):.1f} to "
                  f"{contrast(bounced):.1f}; the tables below add it evenly (b × the bay's mean) to the model's "
                  "5 cm map.", ""]
    lines += [f"## At the hall's {FLAME_LUMENS:g} lm flames", "",
              "min / mean / max: the bay's illuminance; C: Weber contrast of its brightest to its darkest floor, "
              "(L_max − L_min) / L_min; V: that step in units of Blackwell's just-visible step at the bay's mean "
              "luminance (V ≥ 1: visible by that model); lm to see: the flame at which V = 1.", ""]
    header = "| fixture | fill | hung at | plane | min / mean / max lx | C direct | V direct | lm to see (direct) |"
    rule = "|---|---|---|---|---|---|---|---|"
    if bounce is not None:
        header += " C with bounce | V with bounce | lm to see (with bounce) |"
        rule += "---|---|---|"
    lines += [header, rule]
    for row in rows:
        d = row["direct"]
        line = (f"| {row['fixture']} | {row['fill']:g} | {row['height_m']:g} m | {row['plane']} | "
                f"{d['min_lx']:.3f} / {d['mean_lx']:.3f} / {d['max_lx']:.3f} | {_cell(d['weber_contrast'], 1)} | "
                f"{d['visibility']:.2f} | {_cell(row['lumens_to_see_direct'], 0)} |")
        if bounce is not None:
            b = row["with_bounce"]
            line += (f" {_cell(b['weber_contrast'], 1)} | {b['visibility']:.2f} | "
                     f"{_cell(row['lumens_to_see_with_bounce'], 0)} |")
        lines.append(line)
    lines += ["", "## What it says", ""] + _findings(rows, bounce) + [
        "", "## What the model leaves out", "",
        "- Blackwell's threshold (CIE 19/2.1, as Ward 1994 uses it for the Night View) is for small targets; a pool "
        "a metre across is larger, and the eye sees a smaller step on it, so V understates how visible a large, soft "
        "pool is. C is the physical contrast, independent of that choice.",
        "- Column and arch shadows (the lux map has them; here the bay is open) and the polycandela of the axial "
        "nave (their light reaches the lateral bays as bounce, counted in b).",
        "- The photographs behind the cones are simulated (the study's modern vessels, README › What the data is)."]
    return "\n".join(lines) + "\n"


def _findings(rows, bounce):
    """Plain-words lines from the rows: where the pool is seen at the hall's flames, and what it takes elsewhere."""
    def pick(plane, key):
        return [r for r in rows if r["plane"] == plane and key in r]

    out = []
    for plane, _ in PLANES:
        for key, label in (("direct", "direct light alone"), ("with_bounce", "with the hall's bounce light")):
            chosen = pick(plane, key)
            if not chosen:
                continue
            seen = [r for r in chosen if r[key]["visibility"] >= 1.0]
            best = max(chosen, key=lambda r: r[key]["visibility"])
            out.append(f"- On the {plane}, {label}: the pool is visible (V ≥ 1) in {len(seen)} of {len(chosen)} "
                       f"set-ups at {FLAME_LUMENS:g} lm; the most visible is the {best['fixture']} lamp at fill "
                       f"{best['fill']:g} hung at {best['height_m']:g} m (V = {best[key]['visibility']:.2f}, "
                       f"C = {_cell(best[key]['weber_contrast'], 1)}).")
    hall = [r for r in rows if r["fixture"] == "round" and r["fill"] == 0.5 and r["height_m"] == 3.0]
    for r in hall:
        need = r.get("lumens_to_see_with_bounce", r["lumens_to_see_direct"])
        out.append(f"- The hall as built (round lamps, fill 0.5, 3 m) on the {r['plane']}: V = "
                   f"{r['direct']['visibility']:.2f} direct; the pool would be just visible with flames of "
                   f"{_cell(need, 0)} lm" + (" with the bounce light." if "with_bounce" in r else "."))
    return out


def main(argv=None):
    import argparse
    import json
    import os
    import sys

    from ..core.atomic import write_text

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lux-maps", nargs=2, metavar=("DIRECT_CSV", "BOUNCED_CSV"),
                        help="the per-bay tables of `lux-map --bounces 0` and `--bounces 4` of the full hall on the "
                             "floor plane: the hall's bounce fraction (default: direct light only)")
    parser.add_argument("--out", default="reports/mosque/caustics.md", help="the Markdown page (default %(default)s)")
    args = parser.parse_args(argv)
    bounce = bay_bounce_fraction(*args.lux_maps) if args.lux_maps else None
    rows = study(None if bounce is None else bounce[0])
    base = os.path.splitext(args.out)[0]
    figure(base + ".png")
    command = "python -m caustic_cones.evaluate.caustic_visibility" + \
        (f" --lux-maps {' '.join(args.lux_maps)}" if args.lux_maps else "") + f" --out {args.out}"
    write_text(base + ".json", json.dumps({"bounce": bounce, "rows": rows}, indent=1, default=float) + "\n")
    write_text(args.out, report(rows, bounce, os.path.basename(base) + ".png", command))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
