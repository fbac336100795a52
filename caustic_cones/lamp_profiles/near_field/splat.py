"""The crossing cone on any surface near a lamp: its rays splatted on planes (numpy only; it ships).

The crossing cone (``cone_model``): each direction (theta, phi), theta from straight down, leaves
from its own apexes on the lamp axis, a_m(theta) metres below the flame centre F = (0, 0, z_F)
(m = 1..M equal-flux quantiles of the apex spread, ``predict.profile_depth``), optionally on lines
that pass the axis at a distance b_m (skew rays of the finite flame), carrying the flux

    dPhi = I(theta) dOmega / M          (W per W of flame flux)

and the whole is blurred by the finite source: a 2-D Gaussian of sigma = s / 2 in the receiving
plane (``source_radius`` s; the same blur the level-floor model applies in the floor).

Irradiance on a plane (``plane_map``; origin O, unit normal n, map axes u, v with u x v = n, the
face n points to receives): deterministic splatting of ray bundles. The directions are those from
F to a fine grid of points X_ij of the plane (``supersample`` per map pixel and a margin wide
enough for the apexes' displacement and the blur), each bundle of solid angle

    dOmega_ij = A_cell cos(incidence_ij) / |X_ij - F|^2,

so the bundles tile the directions that reach the plane; a bundle carries the sin-weighted mean of
I over the polar angles its cell spans (from the cumulative flux, exact for the piecewise-linear
profile), so detail of I finer than a cell is integrated, not aliased. From each apex
A_m = F - a_m(theta) z (+ b_m times the horizontal unit vector perpendicular to the direction, the
sign alternating from cell to cell, as the skew goes either way) the bundle's line A_m + t d meets
the plane at t = (O - A_m).n / (d.n) (d.n < 0: it arrives at the lit face; t of either sign, as the
level-floor model's landing radius |F - a| tan(theta) has it: a ray converging on an apex beyond the
plane meets it first); its flux is deposited on the fine grid (quadratic B-spline, 3 x 3 cells),
E = flux / A_cell, blurred (Gaussian sigma s/2, numpy matrices normalised to their discrete sum),
cut to the map and averaged over each pixel's supersample x supersample cells. The apexes are
shared out over each 2 x 2 block of cells (every 4th one per cell, ``DITHER``), so a map pixel at
supersample 2 still sees all of them (+0.2 % relative L2 on level floors, a third of the work).
Why splatting and not a per-point integral: the crossing cone folds (its caustic rings are where
d(landing)/d(theta) = 0), where a point value is infinite; flux binning, as the level-floor model
does it, is exact for folds, and for a single apex at F every ray lands on its own grid point, so
the map is the point formula E = I(theta) cos(incidence) / d^2 averaged over the cells (tested).
Light that reaches the plane only from directions outside the sampled ones is missed: the margin
is 1.5 x the displacement |a tan theta| + b (the landing shift on a level floor) that all but 1 %
of the downward flux stays within (about 0.3 m for the fitted high fills: rays that leave the lower
glass at grazing angles), plus 3 sigma (a closed box around round-high receives all but 0.01 % of
its flux, tested). Supersample >= 2: at 1 the cells are as coarse as the pixels
and the apex spread aliases (20 % on a 32-pixel map). Pixels far finer than the blur (below
sigma/8) are computed at the blur's scale and interpolated (``_at_source_scale``).

The work, and what keeps it small without changing the map beyond rounding (tested against the direct
computation): the margin directions are most of the rays, so only the cells within 8 sigma of the map
(where the blur's weight is above exp(-32)) are deposited and blurred, and a direction none of whose
apexes can land there (its landings lie within |a| |P| + |b| |Q| cells of its own, P and Q the landing's
rates per metre of apex depth and skew, |a| and |b| bounded by the apex table) is not traced; the apexes
come from a table (``_ApexTable``) rather than an interpolation per quantile; rays are traced 32 k at a
time, so their temporaries stay in the CPU's cache (millions at a time spend as long in fresh memory as in
arithmetic), their apexes and landings in float32 (``RAY_DTYPE``: a landing moves by < 1e-4 cell, a
map by < 3e-7 relative L2); and a plane that is its own mirror image in a vertical plane through the lamp axis
(every ``Plane.tilted`` floor and wall) computes each direction once for its row and the image row. (What it costs: ``make bench``, the any-fill rows.)

Points (``irradiance_at``): the mean irradiance over a small square patch (side ``patch``, default
1 cm) of the point's tangent plane, by the same splatting (a 1-pixel map a point: its cost is the margin's).

Metres, radians, W/sr and W/m^2 per W of flame flux; the receiving planes are ``core.planes.Plane``.
"""
from __future__ import annotations

import math

import numpy as np

from ...core import checks
from ...core.errors import InputError
from ...core.planes import Plane
from ..predict import profile_depth

MAX_CELLS = 1 << 22           # fine-grid cells of one plane map (directions sampled)
RAYS_AT_ONCE = 1 << 15        # ray segments traced at once: their temporaries stay in the CPU's cache
DIRECTIONS_AT_ONCE = 1 << 14  # directions whose own arithmetic is done at once (their rays then in RAYS_AT_ONCE)
RAY_DTYPE = np.float32        # the ray segments' apexes, landings and weights (``_splat_directions``, ``_ApexTable``)
MARGIN_FACTOR = 1.5           # the margin of sampled directions around a map: this times the apexes' displacement
DISPLACED_FLUX = 0.99         # ... of all but this share of the downward flux
POINT_PATCH = 0.01
DITHER = 4                    # apexes shared out over each 2 x 2 block of direction cells
SOURCE_SCALE_CELLS = 512        # pixels a side of the margin of a map at source scale (x 2 supersamples)


def _apexes(profile):
    """theta -> (depth a (n, M), skew b (n, M)) of the profile's apexes (one apex at ``apex_offset`` without an
    apex depth)."""
    depth = profile_depth(profile)

    def apexes(theta):
        theta = np.asarray(theta, dtype=np.float64)
        if depth is None:
            return np.full(theta.shape + (1,), profile.apex_offset), np.zeros(theta.shape + (1,))
        values = depth(theta)
        if isinstance(values, tuple):
            a, b = (np.asarray(x, dtype=np.float64) for x in values)
        else:
            a = np.asarray(values, dtype=np.float64)
            a = a[..., None] if a.ndim == theta.ndim else a
            b = np.zeros_like(a)
        return a, b
    return apexes


def _displacement_bound(profile, apexes, kept=DISPLACED_FLUX):
    """How far (m) an apex moves a ray's landing off its flame line: |a tan theta| + b (the landing shift on a level
    floor), the flux-weighted ``kept`` quantile over the downward directions (a few quantiles of the
    fitted spread at grazing angles carry almost no flux and would set the bound alone)."""
    edges = np.linspace(0.0, math.radians(89.0), 357)
    theta = 0.5 * (edges[:-1] + edges[1:])
    a, b = apexes(theta)
    shift = (np.abs(a) * np.tan(theta)[:, None] + np.abs(b)).ravel()
    weight = np.broadcast_to((profile.evaluate(theta) * (np.cos(edges[:-1]) - np.cos(edges[1:])))[:, None],
                             a.shape).ravel()
    order = np.argsort(shift)
    cumulative = np.cumsum(weight[order])
    if not cumulative[-1] > 0:
        return float(shift.max())
    return float(shift[order][min(np.searchsorted(cumulative, kept * cumulative[-1]), order.size - 1)])


def _gaussian_matrix(cells, sigma_cells):
    """Dense (cells, cells) Gaussian blur matrix (zero outside, as light beyond the grid is none)."""
    index = np.arange(cells)
    kernel = np.exp(-0.5 * ((index[:, None] - index[None, :]) / sigma_cells) ** 2)
    # normalised by the kernel's discrete sum on the whole line, so that it keeps the flux of every cell whose
    # light stays on the grid (sigma / (sqrt(2 pi)) is only its limit for sigma >> 1 cell)
    reach = np.arange(-int(math.ceil(8 * sigma_cells)) - 1, int(math.ceil(8 * sigma_cells)) + 2)
    return kernel / np.exp(-0.5 * (reach / sigma_cells) ** 2).sum()


def _blur(image, sigma_cells):
    if sigma_cells < 0.3:
        return image
    g = _gaussian_matrix(image.shape[0], sigma_cells)
    return g @ image @ g.T


def _check_map(extent, res, supersample):
    return (checks.positive("map: extent", extent), checks.count("map: res", res),
            checks.count("map: supersample", supersample))


def _check_flame(flame_z):
    return checks.finite("flame_z", flame_z)


def plane_map(profile, flame_z, plane, extent=1.2, res=256, supersample=2, kept=DISPLACED_FLUX):
    """Irradiance (res, res), W/m^2 per W, of the crossing cone (flame centre at (0, 0, flame_z)) on ``plane``,
    a map of side ``extent`` centred on its origin (pixel averages; see the module docstring); the margin of
    sampled directions holds all but 1 - ``kept`` of the displaced flux."""
    extent, res, supersample = _check_map(extent, res, supersample)
    flame_z = _check_flame(flame_z)
    apexes = _apexes(profile)
    fine = res * supersample
    step = extent / fine
    sigma = profile.source_radius / 2
    if step < sigma / 8:
        return _at_source_scale(profile, flame_z, plane, extent, res, sigma, kept)
    margin = MARGIN_FACTOR * _displacement_bound(profile, apexes, kept) + 3 * sigma
    pad = int(math.ceil(margin / step)) + 1
    cells = fine + 2 * pad
    if cells * cells > MAX_CELLS:
        raise InputError(f"map: {res} pixels x {supersample} supersamples with a {margin:.3f} m margin is "
                         f"{cells * cells} direction cells (at most {MAX_CELLS})")
    # the blur carries nothing measurable farther than 8 sigma (a weight of exp(-32)): only the cells within that
    # reach of the map are deposited and blurred; the margin's other cells only send their directions' light in
    sigma_cells = sigma / step
    blurred_in = min(pad, int(math.ceil(8 * sigma_cells)) + 1) if sigma_cells >= 0.3 else 0
    flux = _splat(profile, apexes, flame_z, plane, extent + 2 * pad * step, cells,
                  (pad - blurred_in, pad + fine + blurred_in))
    image = _blur(flux / step ** 2, sigma_cells)[blurred_in:blurred_in + fine, blurred_in:blurred_in + fine]
    return image.reshape(res, supersample, res, supersample).mean(axis=(1, 3))


def _at_source_scale(profile, flame_z, plane, extent, res, sigma, kept):
    """The map for pixels far finer than the blur (sigma = s/2) leaves detail: computed on cells of sigma/4 (or
    coarser, so that the margin takes at most ``SOURCE_SCALE_CELLS`` cells a side) over the requested square and
    read at the requested pixel centres bilinearly: the work stays bounded however small the map."""
    margin = MARGIN_FACTOR * _displacement_bound(profile, _apexes(profile), kept) + 3 * sigma
    pitch = max(sigma / 4, 2 * margin / SOURCE_SCALE_CELLS)
    coarse_res = int(math.ceil(extent / pitch)) + 2
    coarse = plane_map(profile, flame_z, plane, coarse_res * pitch, coarse_res, 2, kept)
    centres = -extent / 2 + (np.arange(res) + 0.5) * (extent / res)
    index = (centres + coarse_res * pitch / 2) / pitch - 0.5        # columns from -u; rows from +v, hence -centres
    columns = np.clip(index, 0.0, coarse_res - 1.0)
    rows = np.clip((coarse_res * pitch / 2 - centres) / pitch - 0.5, 0.0, coarse_res - 1.0)
    r0, c0 = np.minimum(np.floor(rows), coarse_res - 2).astype(int), np.minimum(np.floor(columns), coarse_res - 2).astype(int)
    fr, fc = (rows - r0)[:, None], (columns - c0)[None, :]
    r0, c0 = r0[:, None], c0[None, :]
    return ((1 - fr) * (1 - fc) * coarse[r0, c0] + (1 - fr) * fc * coarse[r0, c0 + 1]
            + fr * (1 - fc) * coarse[r0 + 1, c0] + fr * fc * coarse[r0 + 1, c0 + 1])


def _splat(profile, apexes, flame_z, plane, side, cells, window):
    """Flux (n, n) landing on the cells lo..hi - 1 (rows and columns; ``window`` = (lo, hi), n = hi - lo) of a
    square grid of ``cells`` cells a side and side ``side`` centred on the plane's origin; the light landing
    elsewhere is dropped, as it would be beyond the grid."""
    step = side / cells
    lo, hi = window
    size = hi - lo
    flame = np.array([0.0, 0.0, flame_z])
    normal, u, v, origin = (np.array(getattr(plane, k)) for k in ("normal", "u", "v", "origin"))
    centres = (np.arange(cells) + 0.5) * step - side / 2

    def to_points(rows, columns):
        """F -> the cells' centres (plane.grid's points), rows (n,) and columns (n,)."""
        return origin + centres[columns][:, None] * u + (-centres[rows])[:, None] * v - flame

    # A plane whose v axis is horizontal and whose origin lies in the vertical plane through the lamp axis and u
    # (every tilted floor and wall of Plane.tilted) is its own mirror image in that plane, and the cell (i, j) is
    # the image of (cells - 1 - i, j): same polar angle, incidence, distance and cell angle span, the direction's
    # v and side components reversed, the skew sign (i + j parity) opposite. So what a direction costs is computed
    # once for the rows at v > 0 and serves their images too; only the apexes differ (the image row has the other
    # i % 2), and its rays' landings are those of the same formula with its apexes, reflected in v (the rows of
    # a second grid, flipped at the end). The map is that of the whole grid, to rounding.
    mirrored = abs(v[2]) < 1e-12 and abs(origin @ v) < 1e-12 and cells % 2 == 0 and lo + hi == cells
    traced_rows = cells // 2 if mirrored else cells
    # each cell's directions span theta +- half_range (the L1 bound from the neighbouring cells' theta); its
    # intensity is the mean of I over that span, so profile detail finer than a cell is integrated, not aliased
    polar_rows = min(cells, traced_rows + 1)          # (the last traced row's span needs the next row)
    polar = np.empty((polar_rows, cells))
    block = max(1, RAYS_AT_ONCE // cells)
    for first in range(0, polar_rows, block):
        rows, columns = np.divmod(np.arange(first * cells, min(first + block, polar_rows) * cells), cells)
        to_point = to_points(rows, columns)
        polar.flat[first * cells:first * cells + rows.size] = np.arccos(np.clip(
            -to_point[:, 2] / np.maximum(np.linalg.norm(to_point, axis=-1), 1e-300), -1.0, 1.0))
    rate_rows, rate_columns = np.gradient(polar) if cells > 1 else (np.zeros_like(polar),) * 2
    half_range = 0.5 * (np.abs(rate_rows) + np.abs(rate_columns))
    mean_intensity = _cell_mean_intensity(profile)
    # a 2 x 2 block of cells shares the apexes out: cell (i, j) takes every DITHER-th one from 2 (i % 2) + j % 2 on,
    # so each block (a map pixel at supersample 2) still sees every apex, at a quarter of the work; the cells are
    # taken one class (i % 2, j % 2) at a time, whose apexes are then one slice of the apex table
    total = apexes(np.zeros(1))[0].shape[-1]
    dither = DITHER if total % DITHER == 0 and total >= DITHER else 1
    stride = 2 if dither > 1 else 1
    count = total // dither
    table = _ApexTable(apexes, dither)
    # the B-spline deposit reaches one cell beyond the nearest centre: landings up to 2 cells outside the window
    # still touch it; they go to a frame of 3 cells that is cut off at the end
    frame = 3
    width = size + 2 * frame
    grids = [np.zeros(width * width) for _ in range(2 if mirrored else 1)]
    taps = (np.arange(-1, 2)[:, None] * width + np.arange(-1, 2)[None, :]).ravel()
    landings = max(RAYS_AT_ONCE, count)                # at most this many ray segments a chunk
    scratch = (np.empty(9 * landings, dtype=np.int64), np.empty(9 * landings))
    # the positions that round to those nearest cells, 0.5 - frame .. size + frame - 1.5 in window cells
    centre, half_width = (size - 1) / 2, (size - 1) / 2 + frame - 0.5
    for row_start in range(stride):
        for column_start in range(stride):
            share = (2 * row_start + column_start) % dither
            image_share = (2 * (1 - row_start) + column_start) % dither
            passes = list(zip((share, image_share), grids))
            class_rows = np.arange(row_start, traced_rows, stride)
            class_columns = np.arange(column_start, cells, stride)
            block = max(1, DIRECTIONS_AT_ONCE // class_columns.size)
            for first in range(0, class_rows.size, block):
                rows = np.repeat(class_rows[first:first + block], class_columns.size)
                columns = np.tile(class_columns, rows.size // class_columns.size)
                _splat_directions(rows, columns, to_points(rows, columns), passes, table, count, mean_intensity,
                                  half_range, normal, u, v, step, lo, size, frame, width, centre, half_width, taps,
                                  scratch)
    flux = [grid.reshape(width, width)[frame:frame + size, frame:frame + size] for grid in grids]
    return flux[0] + flux[1][::-1] if mirrored else flux[0]


def _splat_directions(rows, columns, to_point, passes, table, count, mean_intensity, half_range, normal, u, v, step,
                      lo, size, frame, width, centre, half_width, taps, scratch):
    """Trace the directions of the cells (``rows``, ``columns``; ``to_point`` from the flame to their centres): for
    each (share, grid) of ``passes``, their rays from that share of the apexes, deposited on the grid."""
    distance = np.linalg.norm(to_point, axis=1)
    direction = to_point / np.maximum(distance, 1e-300)[:, None]
    facing = -(direction @ normal)
    keep = (facing > 1e-9) & (distance > 1e-9)
    if not keep.any():
        return
    kept = np.flatnonzero(keep)       # (one index array taken from each: cheaper than a boolean mask each)
    rows, columns, direction, facing, distance = (x.take(kept, axis=0) for x in (rows, columns, direction, facing,
                                                                                 distance))
    theta = np.arccos(np.clip(-direction[:, 2], -1.0, 1.0))
    horizontal = np.hypot(direction[:, 0], direction[:, 1])
    side_x = np.where(horizontal > 1e-12, -direction[:, 1] / np.maximum(horizontal, 1e-300), 0.0)
    side_y = np.where(horizontal > 1e-12, direction[:, 0] / np.maximum(horizontal, 1e-300), 0.0)
    sign = ((rows + columns) % 2) * 2.0 - 1.0
    # apex A = F - a z + b s (s = (side_x, side_y, 0), the sign alternating from cell to cell) and the line A + t d
    # meets the plane at X = X0 + D + (D.n / facing) d (D = A - F, X0 = the cell's centre, where the line from F
    # lands; t of either sign: a ray converging on an apex beyond the plane meets it before the apex, as
    # |F - a| tan(theta) has it on a level floor in the radial model); in cells along u and -v that is
    # a (P_u, -P_v) + b (Q_u, -Q_v)
    along_u, along_v = direction @ u, direction @ v
    side_n = side_x * normal[0] + side_y * normal[1]
    p_u = (-u[2] - normal[2] * along_u / facing) / step
    p_v = (-v[2] - normal[2] * along_v / facing) / step
    q_u = sign * (side_x * u[0] + side_y * u[1] + side_n * along_u / facing) / step
    q_v = sign * (side_x * v[0] + side_y * v[1] + side_n * along_v / facing) / step
    # a direction none of whose apexes can land on the window (its landings are within |a| |P| + |b| |Q| cells of
    # its cell; the window is symmetric, so this holds for the mirror image too) is dropped before its apexes are
    # looked up
    reach_a, reach_b = table.reach(theta)
    reach = reach_a * np.hypot(p_u, p_v) + reach_b * np.hypot(q_u, q_v) + 1e-6
    near = (np.abs(rows - lo - centre) - half_width <= reach) & (np.abs(columns - lo - centre) - half_width <= reach)
    if not near.any():
        return
    near = np.flatnonzero(near)
    rows, columns, theta, facing, distance, p_u, p_v, q_u, q_v = (
        x.take(near) for x in (rows, columns, theta, facing, distance, p_u, p_v, q_u, q_v))
    weight = mean_intensity(theta, half_range[rows, columns]) * (step * step * facing / distance ** 2 / count)
    # the ray segments' positions in float32 (RAY_DTYPE): a landing is a few hundred cells from the window's
    # corner, so float32's 6e-8 relative rounding moves it by < 1e-4 cell and the map by ~1e-6 relative L2, while
    # the element-wise arithmetic on them, most of the splat's work, runs twice as many lanes
    p_u, p_v, q_u, q_v, weight = (x.astype(RAY_DTYPE)[:, None] for x in (p_u, p_v, q_u, q_v, weight))
    column_at, row_at = ((x - lo).astype(RAY_DTYPE)[:, None] for x in (columns, rows))
    # the landings whose nearest cell is 1 - frame .. size + frame - 2 (its 3 x 3 taps in the framed grid)
    middle, half_span = (size - 1) / 2, (size - 1) / 2 + frame - 1
    # the directions' arithmetic on many at once (fewer numpy calls), their rays RAYS_AT_ONCE at a time
    per_chunk = max(1, RAYS_AT_ONCE // count)
    for first in range(0, theta.size, per_chunk):
        chunk = slice(first, first + per_chunk)
        for share, grid in passes:
            a, b = table.at(theta[chunk], share)
            column = a * p_u[chunk]
            column += b * q_u[chunk]
            column += column_at[chunk]
            row = a * p_v[chunk]
            row += b * q_v[chunk]
            np.subtract(row_at[chunk], row, out=row)
            nearest_row, nearest_column = np.rint(row), np.rint(column)
            inside = np.abs(nearest_row - middle) <= half_span
            inside &= np.abs(nearest_column - middle) <= half_span
            landed = np.flatnonzero(inside)
            if landed.size:
                _deposit(grid, width, frame, row.take(landed), column.take(landed), nearest_row.take(landed),
                         nearest_column.take(landed), weight[chunk].take(landed // count), taps, scratch)

CUMULATIVE_STEP = math.radians(0.01)


def _cell_mean_intensity(profile):
    """(theta, half range) -> the sin-weighted mean of I over [theta - h, theta + h] (I itself where h ~ 0), from
    the exact cumulative G(theta) = int_0^theta I sin on a 0.01-degree table."""
    from ..predict import cdf

    table = np.arange(0.0, math.pi + CUMULATIVE_STEP / 2, CUMULATIVE_STEP)
    table[-1] = math.pi
    fraction, total = cdf(profile, table) if profile.total_flux() > 0 else (np.zeros_like(table), 0.0)
    cumulative = fraction * total / (2 * math.pi)
    slope, last = np.diff(cumulative) / np.diff(table), table.size - 2

    def cumulative_at(x):
        # np.interp(x, table, cumulative), its formula, with the node found by division (the table is uniform)
        # instead of a binary search
        node = np.minimum((x / CUMULATIVE_STEP).astype(np.int64), last)
        return slope[node] * (x - table[node]) + cumulative[node]

    def mean(theta, half):
        low, high = np.maximum(theta - half, 0.0), np.minimum(theta + half, math.pi)
        span = np.cos(low) - np.cos(high)
        wide = span > 1e-9
        if wide.all():
            return (cumulative_at(high) - cumulative_at(low)) / span
        out = profile.evaluate(theta)
        out[wide] = (cumulative_at(high[wide]) - cumulative_at(low[wide])) / span[wide]
        return out
    return mean


APEX_TABLE_STEP = math.radians(1.0) / 8      # the apex table's nodes: 8 between the fits' 1-degree knots
APEX_TABLE_TOLERANCE = 1e-9                  # (relative, and metres near a = 0) where a tabulated interval meets a
UNBOUNDED = 1e30                             # |a|, |b| of an interval the table leaves to the function: any


class _ApexTable:
    """The apexes (a, b) of ``apexes`` (theta -> (n, M) each) from a table over 0..pi, linear between nodes
    ``APEX_TABLE_STEP`` apart: ``at(theta, share)``, each (n, M / dither), the apexes from ``share`` on in steps of
    ``dither``; ``reach(theta)``, bounds on |a| and |b| over all M.

    Evaluating the fitted function costs an interpolation per quantile for all M apexes of every direction; the
    table, two rows of the apexes a direction takes. Each node interval holds a linear function of either a
    max(tan theta, 1e-6) or a itself, through the function's values just inside its ends (so that a jump at a
    node, as the depth 0 past the fits' last knot at 90 degrees, falls between intervals; exactly at such a node
    the table takes the value past it): the fitted cones have the first (``raytrace.offset_depth_function``:
    a = -x0 / max(tan theta, 1e-6), x0 and b linear between 1-degree knots, which are nodes), a single apex or
    depths linear between nodes the second, and then the table is the function itself to rounding (float32,
    ``RAY_DTYPE``: 1.5e-7 relative, 0.1 um near a = 0). Which form an
    interval takes is the one that meets the function at the interval's midpoint within ``APEX_TABLE_TOLERANCE``;
    an interval where neither does (a knot inside it) is not tabulated: its directions take the function itself."""

    def __init__(self, apexes, dither):
        self._apexes, self._dither = apexes, dither
        nodes = np.arange(int(math.ceil(math.pi / APEX_TABLE_STEP)) + 1) * APEX_TABLE_STEP
        # each interval from the function just inside its ends, extended linearly to them: a jump at a node (the
        # depth 0 past the fits' last knot) then belongs to neither interval
        inset = APEX_TABLE_STEP * 1e-4
        low, high, middle = nodes[:-1] + inset, nodes[1:] - inset, 0.5 * (nodes[:-1] + nodes[1:])
        (a_low, b_low), (a_high, b_high), (a_middle, b_middle) = apexes(low), apexes(high), apexes(middle)

        def ends(at_low, at_high):
            """(value at the interval's start, change across it) of the line through the two inner values."""
            change = (at_high - at_low) * (APEX_TABLE_STEP / (APEX_TABLE_STEP - 2 * inset))
            return at_low - change * (inset / APEX_TABLE_STEP), change

        def meets(values, wanted):
            return np.all(np.abs(values - wanted) <= APEX_TABLE_TOLERANCE * (1.0 + np.abs(wanted)), axis=1)

        scaled = ends(a_low * self.scale(low)[:, None], a_high * self.scale(high)[:, None])
        plain = ends(a_low, a_high)
        b_start, b_change = ends(b_low, b_high)
        scaled_form = meets((scaled[0] + 0.5 * scaled[1]) / self.scale(middle)[:, None], a_middle)
        self._plain = meets(plain[0] + 0.5 * plain[1], a_middle) & ~scaled_form
        self._tabulated = (scaled_form | self._plain) & meets(b_start + 0.5 * b_change, b_middle)
        # per interval: the value at its start and the change across it, in its form
        start = np.where(self._plain[:, None], plain[0], scaled[0])
        change = np.where(self._plain[:, None], plain[1], scaled[1])
        self._tables = [tuple(np.ascontiguousarray(x[:, share::dither], dtype=RAY_DTYPE)
                              for x in (start, change, b_start, b_change))
                        for share in range(dither)]
        # between its ends every tabulated column lies between its two end values; untabulated intervals: none (a
        # bound far beyond any map, finite so that a zero displacement rate still gives 0)
        self._a_bound = np.where(self._tabulated, np.maximum(np.abs(start), np.abs(start + change)).max(axis=1),
                                 UNBOUNDED)
        self._b_bound = np.where(self._tabulated, np.maximum(np.abs(b_start), np.abs(b_start + b_change)).max(axis=1),
                                 UNBOUNDED)
        self._last = nodes.size - 2

    @staticmethod
    def scale(theta):
        return np.maximum(np.tan(theta), 1e-6)

    def _interval(self, theta):
        position = theta / APEX_TABLE_STEP
        interval = np.minimum(position.astype(np.int64), self._last)
        return interval, position - interval

    def _divisor(self, theta, interval):
        """What an interval's tabulated form is divided by to give a: max(tan theta, 1e-6) or 1."""
        return np.where(self._plain[interval], 1.0, self.scale(theta))

    def at(self, theta, share):
        start, change, b_start, b_change = self._tables[share]
        interval, fraction = self._interval(theta)
        fraction = fraction.astype(RAY_DTYPE)[:, None]
        a = change.take(interval, axis=0)          # (np.take: cheaper than fancy indexing)
        a *= fraction
        a += start.take(interval, axis=0)
        a /= self._divisor(theta, interval).astype(RAY_DTYPE)[:, None]
        b = b_change.take(interval, axis=0)
        b *= fraction
        b += b_start.take(interval, axis=0)
        untabulated = ~self._tabulated[interval]
        if untabulated.any():
            exact_a, exact_b = self._apexes(theta[untabulated])
            a[untabulated] = exact_a[:, share::self._dither]
            b[untabulated] = exact_b[:, share::self._dither]
        return a, b

    def reach(self, theta):
        interval, _ = self._interval(theta)
        return self._a_bound[interval] / self._divisor(theta, interval), self._b_bound[interval]


def _deposit(flux, width, frame, row, column, nearest_row, nearest_column, weight, taps, scratch):
    """Deposit ``weight`` at fractional cell positions (``row``, ``column``; ``nearest_*`` their rounded values,
    1 - ``frame`` .. width - frame - 2) into ``flux`` (width^2,), a grid with a frame of ``frame`` cells, with the quadratic B-spline (3 x 3 cells, weights 1/2 (1/2 - d)^2, 3/4 - d^2, 1/2 (1/2 + d)^2 of the
    offset d from the nearest centre): bilinear (cloud-in-cell) deposits of a lattice of landing points whose
    spacing drifts against the cells' beat into a +-2.5 % moire (a smooth single-apex field 3 cm off the flame),
    the B-spline's into < 0.5 %. The nine taps go through one bincount over the span of flat cells they touch, its
    indices and values written into ``scratch`` (int64 and float64 arrays of at least 9 n; reused from chunk to
    chunk, fresh 2 MB temporaries each time cost page faults)."""
    along_rows = _spline_weights((row - nearest_row).astype(np.float64))     # (positions may be float32)
    along_rows *= weight
    along_columns = _spline_weights((column - nearest_column).astype(np.float64))
    centre = (nearest_row.astype(np.int64) + frame) * width + (nearest_column.astype(np.int64) + frame)
    first, last = int(centre.min() + taps[0]), int(centre.max() + taps[-1])
    n = row.size
    touched = np.add((centre - first)[None, :], taps[:, None], out=scratch[0][:9 * n].reshape(9, n))
    values = np.multiply(along_rows[:, None, :], along_columns[None, :, :],
                         out=scratch[1][:9 * n].reshape(3, 3, n))
    flux[first:last + 1] += np.bincount(touched.ravel(), values.ravel(), minlength=last - first + 1)


def _spline_weights(offset):
    """(3, n) quadratic B-spline weights of the offsets d from the nearest centre: w_-1 = (1/2 - d)^2 / 2, then
    w_+1 = w_-1 + d and w_0 = 1 - w_-1 - w_+1 (= 1/2 (1/2 + d)^2 and 3/4 - d^2), in place."""
    weights = np.empty((3,) + offset.shape)
    np.subtract(0.5, offset, out=weights[0])
    weights[0] *= weights[0]
    weights[0] *= 0.5
    np.add(weights[0], offset, out=weights[2])
    np.subtract(1.0, weights[0], out=weights[1])
    weights[1] -= weights[2]
    return weights


def _tangent_plane(point, normal):
    normal = checks.vector("normal", normal)
    if not abs(np.linalg.norm(normal) - 1.0) < 1e-6:
        checks.fail("normal", "a unit vector", normal.tolist())
    helper = np.array([0.0, 1.0, 0.0]) if abs(normal[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u)
    return Plane(point, normal, u, np.cross(normal, u))


def irradiance_at(profile, flame_z, points, normals, patch=POINT_PATCH, supersample=4):
    """Irradiance (n,), W/m^2 per W, at ``points`` (n, 3) on faces with unit ``normals`` (n, 3) (or one (3,)):
    the mean over a square patch of side ``patch`` m of each point's tangent plane (module docstring)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    normals = np.broadcast_to(np.asarray(normals, dtype=np.float64), points.shape)
    patch = checks.positive("patch", patch)
    return np.array([plane_map(profile, flame_z, _tangent_plane(p, n), patch, 1, supersample)[0, 0]
                     for p, n in zip(points, normals)])
