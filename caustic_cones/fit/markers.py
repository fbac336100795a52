"""ArUco markers -> homography floor (metres) -> photo (pixels) -> rectified floor grid.

The four markers (ids, centres, side from ``[photo_rig].markers``) are printed on
the sheet with their outline along world x/y. The camera looks at the sheet from
below, so it may see them mirrored; detection runs on the photo and, if needed,
on its left-right mirror (corners mapped back). No pose is assumed: each
detected corner is matched to the nearest world corner of its marker through a
first homography from the four marker centres (diagonal intersections, exact
under perspective), then the homography is re-estimated by least squares on
all 16 corners (``cv2.findHomography`` with method 0). Its residual in pixels is
reported.

Floor grid convention (APPARATUS.md): square of side ``extent`` centred on the
axis, row 0 at +y, column 0 at -x, pixel centres. ``rectify`` samples the photo
(bilinear) on a grid ``oversample`` times finer and box-averages it down, so the
result is a pixel average like the ground-truth map.
"""
import numpy as np

from ..core.errors import InputError

MAX_CORNER_SNAP = 0.25   # a detected corner must land within side/4 of its world corner
EDGE_SPAN = 0.75         # the part of each sheet edge searched, clear of the markers near the corners
EDGE_POINTS = 48
EDGE_SEARCH_PX = 12.0


def _dictionary(name):
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def detect(gray, dictionary="DICT_4X4_50"):
    """{id: (4, 2) corner pixels} found in an 8-bit grey image, trying its mirror too."""
    import cv2

    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(_dictionary(dictionary), parameters)
    found = {}
    width = gray.shape[1]
    for mirrored in (False, True):
        image = gray[:, ::-1] if mirrored else gray
        corners, ids, _ = detector.detectMarkers(np.ascontiguousarray(image))
        if ids is None:
            continue
        for marker_id, quad in zip(ids.ravel(), corners):
            quad = quad.reshape(4, 2).astype(np.float64)
            if mirrored:
                quad[:, 0] = width - 1 - quad[:, 0]
            found.setdefault(int(marker_id), quad)
    return found


def _diagonal_centre(quad):
    p0, p1, p2, p3 = quad
    # intersection of p0-p2 and p1-p3
    a = np.array([p2 - p0, p1 - p3]).T
    s = np.linalg.solve(a, p1 - p0)[0]
    return p0 + s * (p2 - p0)


def _apply(h, points):
    points = np.asarray(points, dtype=np.float64)
    homogeneous = np.c_[points, np.ones(len(points))] @ h.T
    return homogeneous[:, :2] / homogeneous[:, 2:3]


def distort(points, k1, size):
    """Pixels through the radial distortion p_d = c + (p - c)(1 + k1 rho^2), rho = |p - c| / (W / 2), c the
    image centre: the one-term model the 16 marker corners can fix (they all sit near one radius, so a
    second term would trade against the homography's scale)."""
    width, height = size
    centre = np.array([(width - 1) / 2, (height - 1) / 2])
    offset = np.asarray(points, dtype=np.float64) - centre
    rho2 = np.sum(offset ** 2, axis=-1, keepdims=True) / (width / 2) ** 2
    return centre + offset * (1 + k1 * rho2)


def undistort(points, k1, size, iterations=8):
    """Inverse of :func:`distort` (fixed point; |k1| rho^2 is a few per cent)."""
    width, height = size
    centre = np.array([(width - 1) / 2, (height - 1) / 2])
    offset = np.asarray(points, dtype=np.float64) - centre
    undistorted = offset.copy()
    for _ in range(iterations):
        rho2 = np.sum(undistorted ** 2, axis=-1, keepdims=True) / (width / 2) ** 2
        undistorted = offset / (1 + k1 * rho2)
    return centre + undistorted


def sheet_edge_points(grey, h, half_width, size, along=EDGE_SPAN, count=EDGE_POINTS, search_px=EDGE_SEARCH_PX):
    """Sub-pixel points of the sheet's four straight edges in a photograph of the evenly lit sheet (``grey``).

    Each edge x = +-half_width, y = +-half_width is predicted through ``h`` at ``count`` points of
    |s| <= along * half_width (clear of the markers at the corners); along the normal at each, the edge is
    where the smoothed profile crosses half-way between the sheet's level and the surround's. Returns a list
    of four (n, 2) pixel arrays (points with no clear edge left out)."""
    import cv2

    smooth = cv2.GaussianBlur(np.asarray(grey, dtype=np.float32), (0, 0), 1.0)
    s = np.linspace(-along * half_width, along * half_width, count)
    edges = []
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        world = np.zeros((count, 2))
        world[:, axis] = sign * half_width
        world[:, 1 - axis] = s
        inward = world.copy()
        inward[:, axis] -= sign * 0.02
        p = _apply(h, world)
        normal = p - _apply(h, inward)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)       # pointing out of the sheet
        steps = np.arange(-search_px, search_px + 0.25, 0.25)
        samples = p[:, None, :] + steps[None, :, None] * normal[:, None, :]
        profile = cv2.remap(smooth, samples[..., 0].astype(np.float32), samples[..., 1].astype(np.float32),
                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
        found = []
        for k in range(count):
            line = profile[k]
            if not np.all(np.isfinite(line)):
                continue
            inside, outside = np.median(line[:len(line) // 4]), np.median(line[-len(line) // 4:])
            if inside < 4 * max(outside, 1e-12) or inside <= 0:
                continue
            level = 0.5 * (inside + outside)
            below = np.flatnonzero((line[:-1] >= level) & (line[1:] < level))
            if below.size != 1:
                continue
            i = below[0]
            fraction = (line[i] - level) / (line[i] - line[i + 1])
            found.append(samples[k, i] + fraction * (samples[k, i + 1] - samples[k, i]))
        edges.append(np.array(found).reshape(-1, 2))
    return edges


def distorted_homography(detections, ids, centres, side, size, edges=()):
    """(H, k1, rms residual px): the floor -> undistorted-pixel homography and the radial term k1 of
    :func:`distort` fitted together (least squares from k1 = 0 and the plain homography) to every detected
    marker corner and, when given, to the sheet's straight edges (``edges``: pixel points of each edge, from
    :func:`sheet_edge_points`; residual: their undistorted distance to their own best line).

    The corners alone hardly fix k1: all sixteen lie within 15 % of one radius, where distortion looks like
    the homography's scale (on a rig photograph of k1 = 0 they gave k1 = -0.013, 2 points of floor error);
    the edges run from 0.65 to 0.9 of the corners' radius and bend with k1."""
    from scipy.optimize import least_squares

    h0, _ = homography(detections, ids, centres, side)
    world, image = matched_corners(detections, ids, centres, side, h0)
    edges = [e for e in edges if len(e) >= 5]

    def residual(params):
        h = np.append(params[:8], 1.0).reshape(3, 3)
        k1 = params[8]
        parts = [(distort(_apply(h, world), k1, size) - image).ravel()]
        for points in edges:
            straight = undistort(points, k1, size)
            centred = straight - straight.mean(axis=0)
            direction = np.linalg.svd(centred, full_matrices=False)[2][0]
            parts.append(centred @ np.array([-direction[1], direction[0]]))
        return np.concatenate(parts)

    start = np.append((h0 / h0[2, 2]).ravel()[:8], 0.0)
    fit = least_squares(residual, start, x_scale="jac")
    h = np.append(fit.x[:8], 1.0).reshape(3, 3)
    corner_residual = fit.fun[:world.size].reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(corner_residual ** 2, axis=1))))
    return h, float(fit.x[8]), rms


def matched_corners(detections, ids, centres, side, coarse):
    """(world (N, 2), image (N, 2)) corners of every detection matched through the homography ``coarse``."""
    half = side / 2
    offsets = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    inverse = np.linalg.inv(coarse)
    world_points, image_points = [], []
    for i in ids:
        world_corners = np.asarray(centres[ids.index(i)], dtype=np.float64) + offsets
        for quad in (d[i] for d in detections if i in d):
            on_floor = _apply(inverse, quad)
            for k in range(4):
                nearest = int(np.argmin(np.linalg.norm(world_corners - on_floor[k], axis=1)))
                world_points.append(world_corners[nearest])
                image_points.append(quad[k])
    return np.array(world_points), np.array(image_points)


def _turns(points):
    """Signs of the turns at each vertex of the polygon ``points`` (cross products of consecutive edges)."""
    edges = np.roll(points, -1, axis=0) - points
    following = np.roll(edges, -1, axis=0)
    return np.sign(edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0])


def check_layout(ids, world, image):
    """Refuse markers found in a layout no camera can see: a perspective view (or its mirror) keeps the
    markers' polygon convex and every turn of the same sense as the sheet's (or every one reversed)."""
    if len(ids) < 4:
        return
    expected, seen = _turns(world), _turns(image)
    if not (np.all(seen == expected) or np.all(seen == -expected)):
        raise InputError(f"markers {ids} are found in an impossible layout (their polygon in the photograph is not "
                         "the sheet's seen from any side: markers swapped or misplaced)")


def homography(detections, ids, centres, side):
    """Floor->photo homography (3x3) from detected marker corners; (H, rms residual px).

    ``detections`` is a list of {id: quad} (several frames of the same pose are
    averaged). Raises InputError naming the missing marker ids.
    """
    import cv2

    quads = {}
    for marker_id in ids:
        seen = [d[marker_id] for d in detections if marker_id in d]
        if seen:
            quads[marker_id] = seen
    missing = [i for i in ids if i not in quads]
    if missing:
        raise InputError(f"marker(s) {missing} not found in any photograph")
    world_centres = np.array([centres[ids.index(i)] for i in ids], dtype=np.float64)
    image_centres = np.array([np.mean([_diagonal_centre(q) for q in quads[i]], axis=0) for i in ids])
    check_layout(ids, world_centres, image_centres)
    coarse, _ = cv2.findHomography(world_centres, image_centres, 0)
    if coarse is None:
        raise InputError("markers are degenerate (no homography from their centres)")
    half = side / 2
    offsets = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    inverse = np.linalg.inv(coarse)
    world_points, image_points = [], []
    for i, centre in zip(ids, world_centres):
        world_corners = centre + offsets
        for quad in quads[i]:
            on_floor = _apply(inverse, quad)
            for k in range(4):
                distance = np.linalg.norm(world_corners - on_floor[k], axis=1)
                nearest = int(np.argmin(distance))
                if distance[nearest] > MAX_CORNER_SNAP * side:
                    raise InputError(f"marker {i}: corner {k} does not match the marker's square "
                                     f"({distance[nearest] * 1000:.1f} mm off)")
                world_points.append(world_corners[nearest])
                image_points.append(quad[k])
    world_points = np.array(world_points)
    image_points = np.array(image_points)
    h, _ = cv2.findHomography(world_points, image_points, 0)
    residual = float(np.sqrt(np.mean(np.sum((_apply(h, world_points) - image_points) ** 2, axis=1))))
    return h, residual


def grid_points(extent, res):
    """(x, y) floor coordinates (res, res) of the floor-map pixel centres."""
    centres = -extent / 2 + (np.arange(res) + 0.5) * extent / res
    x = np.broadcast_to(centres[None, :], (res, res))
    y = np.broadcast_to(-centres[:, None], (res, res))
    return x, y


def rectify(image, h, extent, res, oversample=4, k1=0.0):
    """Resample a float photo (H, W) onto the floor grid (res, res) through floor->photo ``h`` (and the radial
    distortion ``k1`` of :func:`distort`)."""
    import cv2

    fine = res * oversample
    x, y = grid_points(extent, fine)
    mapped = _apply(h, np.c_[x.ravel(), y.ravel()])
    if k1:
        mapped = distort(mapped, k1, (image.shape[1], image.shape[0]))
    map_x = mapped[:, 0].reshape(fine, fine).astype(np.float32)
    map_y = mapped[:, 1].reshape(fine, fine).astype(np.float32)
    sampled = cv2.remap(np.asarray(image, dtype=np.float32), map_x, map_y, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
    inside = ((map_x >= 0) & (map_x <= image.shape[1] - 1) & (map_y >= 0) & (map_y <= image.shape[0] - 1))
    sampled = np.where(inside, sampled, np.nan)
    return sampled.reshape(res, oversample, res, oversample).mean(axis=(1, 3))


def marker_mask(extent, res, centres, side, margin=0.01):
    """True on floor-grid pixels covered by a marker (plus ``margin`` metres)."""
    x, y = grid_points(extent, res)
    mask = np.zeros((res, res), dtype=bool)
    half = side / 2 + margin + extent / res
    for cx, cy in centres:
        mask |= (np.abs(x - cx) <= half) & (np.abs(y - cy) <= half)
    return mask
