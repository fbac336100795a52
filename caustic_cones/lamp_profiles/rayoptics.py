"""Meridional ray optics of the apparatus (bpy-free): far-field I(theta) and apex depth a(theta).

A point source on the axis of a rotationally symmetric system sends only
meridional rays, so the lamp can be traced in its (x, z) half-plane: every
interface of ``core.apparatus`` (a profile polyline (r, z) with normals, inside and
outside indices) becomes segments at x = +r and x = -r (normal mirrored). A ray from
the flame centre at polar angle theta (from straight down) carries the flux
(cos t0 - cos t1)/2 of its angle cell (a 1 W isotropic point). At each hit the
unpolarised Fresnel reflectance

    R = (R_s + R_p)/2,  R_s = ((n1 ci - n2 ct)/(n1 ci + n2 ct))^2,  R_p = ((n1 ct - n2 ci)/(n1 ct + n2 ci))^2

splits it into a transmitted ray (Snell, weight 1 - R) and a reflected one (weight R;
total internal reflection: R = 1); branches below ``MIN_WEIGHT`` are dropped. The
wick holder absorbs. A ray that leaves the lamp is recorded with its direction
theta_out and where its line crosses the axis, as a depth below the flame: the
crossing cone's a(theta) (:mod:`.cone`).

Limits: a point flame (the sphere's size is the fit's source radius), no
absorption in the liquids, rays that would graze a segment end may slip through.
It is used to *guide* predictions between captured fills (:mod:`.predict`), not
to replace the photographs.
"""
import math

import numpy as np

MIN_WEIGHT = 2e-3
MAX_BOUNCES = 24
EPS = 1e-9


def fresnel_split(d, normal, ior_in, ior_out):
    """(R, total, reflected, refracted) of unit rays ``d`` meeting a surface of unit ``normal`` (pointing to
    the ``ior_out`` side), per ray: the unpolarised Fresnel reflectance of the module docstring (1 at total
    internal reflection, where ``total``), the mirror direction and the Snell direction (meaningless where total).
    """
    cos_d = np.einsum("ij,ij->i", d, normal)
    facing = cos_d < 0                                   # arriving from the normal's (outside) side
    n1 = np.where(facing, ior_out, ior_in)
    n2 = np.where(facing, ior_in, ior_out)
    normal = np.where(facing[:, None], normal, -normal)  # now against the ray
    cos_i = np.abs(cos_d)
    eta = n1 / n2
    sin2_t = eta ** 2 * (1 - cos_i ** 2)
    total = sin2_t >= 1.0
    cos_t = np.sqrt(np.maximum(1 - sin2_t, 0.0))
    rs = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
    rp = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
    reflectance = np.where(total, 1.0, 0.5 * (rs + rp))
    reflected = d + 2 * cos_i[:, None] * normal
    refracted = eta[:, None] * d + (eta * cos_i - cos_t)[:, None] * normal
    return reflectance, total, reflected, refracted


def segments(configuration):
    """(a (S,2), b (S,2), normal (S,2), ior_inside (S,), ior_outside (S,), absorbing (S,)) in the (x, z) plane."""
    a, b, n, ior_in, ior_out, absorb = [], [], [], [], [], []
    for interface in configuration.interfaces:
        r, z = np.asarray(interface.r), np.asarray(interface.z)
        nr, nz = np.asarray(interface.normal_r), np.asarray(interface.normal_z)
        for sign in (1.0, -1.0):
            p = np.c_[sign * r, z]
            normal = np.c_[sign * 0.5 * (nr[:-1] + nr[1:]), 0.5 * (nz[:-1] + nz[1:])]
            normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
            a.append(p[:-1])
            b.append(p[1:])
            n.append(normal)
            count = len(r) - 1
            ior_in.append(np.full(count, interface.ior_inside))
            ior_out.append(np.full(count, interface.ior_outside))
            absorb.append(np.zeros(count, dtype=bool))
    holder_z = configuration.holder_center[2]
    radius = configuration.holder_radius
    a.append(np.array([[-radius, holder_z]]))
    b.append(np.array([[radius, holder_z]]))
    n.append(np.array([[0.0, 1.0]]))
    ior_in.append(np.ones(1))
    ior_out.append(np.ones(1))
    absorb.append(np.ones(1, dtype=bool))
    return (np.concatenate(a), np.concatenate(b), np.concatenate(n), np.concatenate(ior_in),
            np.concatenate(ior_out), np.concatenate(absorb))


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def trace(configuration, rays=6000):
    """Escaped rays of a point flame: (theta_out (N,), weight (N,), depth (N,)), depth in m below the flame."""
    seg_a, seg_b, seg_n, ior_in, ior_out, absorbing = segments(configuration)
    edge = seg_b - seg_a
    flame = np.array([0.0, configuration.flame_center[2]])
    edges = np.linspace(0.0, math.pi, rays + 1)
    theta = 0.5 * (edges[:-1] + edges[1:])
    pos = np.tile(flame, (rays, 1))
    direction = np.c_[np.sin(theta), -np.cos(theta)]
    weight = 0.5 * (np.cos(edges[:-1]) - np.cos(edges[1:])) * configuration.flame_flux
    out_theta, out_weight, out_depth = [], [], []
    for _ in range(MAX_BOUNCES):
        if pos.shape[0] == 0:
            break
        offset = seg_a[None, :, :] - pos[:, None, :]
        denominator = _cross(direction[:, None, :], edge[None, :, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross(offset, edge[None, :, :]) / denominator
            s = _cross(offset, direction[:, None, :]) / denominator
        hit = (np.abs(denominator) > 1e-15) & (t > EPS) & (s >= 0) & (s <= 1)
        t = np.where(hit, t, np.inf)
        nearest = np.argmin(t, axis=1)
        distance = t[np.arange(t.shape[0]), nearest]
        escaped = ~np.isfinite(distance)
        if escaped.any():
            d = direction[escaped]
            p = pos[escaped]
            out_theta.append(np.arccos(np.clip(-d[:, 1], -1.0, 1.0)))
            out_weight.append(weight[escaped])
            with np.errstate(divide="ignore", invalid="ignore"):
                crossing = np.where(np.abs(d[:, 0]) > 1e-12, p[:, 1] - p[:, 0] * d[:, 1] / d[:, 0], p[:, 1])
            out_depth.append(flame[1] - crossing)
        keep = ~escaped & ~absorbing[nearest]
        if not keep.any():
            break
        index = nearest[keep]
        d = direction[keep]
        p = pos[keep] + distance[keep, None] * d
        w = weight[keep]
        reflectance, total, reflected, refracted = fresnel_split(d, seg_n[index], ior_in[index], ior_out[index])
        refracted /= np.maximum(np.linalg.norm(refracted, axis=1, keepdims=True), 1e-300)
        w_reflect, w_transmit = w * reflectance, w * (1 - reflectance)
        keep_r, keep_t = w_reflect > MIN_WEIGHT * weight.max(), (w_transmit > 0) & ~total
        keep_t &= w_transmit > MIN_WEIGHT * weight.max()
        # nudge off the surface along the new direction
        pos = np.r_[p[keep_r] + 1e-9 * reflected[keep_r], p[keep_t] + 1e-9 * refracted[keep_t]]
        direction = np.r_[reflected[keep_r], refracted[keep_t]]
        weight = np.r_[w_reflect[keep_r], w_transmit[keep_t]]
    if not out_theta:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return np.concatenate(out_theta), np.concatenate(out_weight), np.concatenate(out_depth)


def quantiles(theta, weight, u):
    """Quantile function of the escaped flux over theta at levels ``u`` in [0, 1]; and the total flux."""
    order = np.argsort(theta)
    cumulative = np.cumsum(weight[order])
    total = float(cumulative[-1])
    levels = (cumulative - 0.5 * weight[order]) / total
    return np.interp(u, levels, theta[order]), total


def depth_profile(theta, weight, depth, knots):
    """Flux-weighted median apex depth a(theta) at ``knots`` (radians), from rays within +-half a knot step."""
    half = 0.5 * (knots[1] - knots[0])
    out = np.full(knots.size, np.nan)
    for k, centre in enumerate(knots):
        near = np.abs(theta - centre) <= half
        if near.sum() >= 3:
            order = np.argsort(depth[near])
            cw = np.cumsum(weight[near][order])
            out[k] = depth[near][order][np.searchsorted(cw, 0.5 * cw[-1])]
    valid = np.isfinite(out)
    return np.interp(knots, knots[valid], out[valid]) if valid.any() else np.zeros(knots.size)
