"""Floor irradiance maps of the fitted cones: the `floor-map --engine model` answer, what validate and the bench compare.

A profile of :class:`caustic_cones.lamp_profiles.predict.ProfileSet` (any fixture, fill and
height) is placed with its apex at H = F - a above the floor (``ProfileSet.apex_height``) and

    E(P) = I(theta) cos(incidence) / d^2      (``core.planes``; cos^3/H^2 on level floors)

blurred by the source: a Gaussian of sigma = s/2 in the floor plane (computed on a grid padded
by 3 sigma so light from outside the map blurs in); a crossing cone (apex depth a(theta)) takes
its radial model (``lamp_profiles.cone_model``) on a level floor and, on a tilted one, its rays
from their own apexes splatted on the plane (``lamp_profiles.near_field.splat.plane_map``), not one
apex at the mean depth. W/m^2 per W, metres.
"""
import math

import numpy as np

from ..core import planes
from ..core.planes import Plane
from ..lamp_profiles.near_field import splat
from ..lamp_profiles.cone_model import predict_radial
from ..lamp_profiles.predict import DEFAULT_INTERPOLATION, profile_depth


def crossing_map(profile, flame_z, extent, res, supersample=2):
    """Level-floor map of a crossing cone: its radial model (fine bins) sampled at the pixels."""
    pixel = extent / res
    # the source blur (sigma = s/2) leaves no detail finer than sigma/16 to resolve: a map of pixels far
    # below the flame's size bins at that scale instead of the pixel's (whose blur band would be millions of bins)
    step = max(pixel / 4, profile.source_radius / 32)
    radius = (np.arange(int(math.ceil(0.75 * extent / step)) + 1) + 0.5) * step
    values = predict_radial(profile, radius, flame_z, profile_depth(profile))
    sub = (np.arange(supersample) + 0.5) / supersample
    centres = -extent / 2 + (np.arange(res)[:, None] + sub[None, :]) * pixel
    x = centres[None, :, None, :]
    y = centres[:, None, :, None]
    r = np.sqrt(x ** 2 + y ** 2)
    image = np.interp(r, radius, values, left=values[0], right=0.0)
    return image.mean(axis=(2, 3))


def near_field_map(profile, apex_height, extent, res, tilt=0.0, supersample=2, flame_z=None):
    """Near-field map: a crossing cone (a profile with an apex depth a(theta), ``flame_z`` given) by its
    radial model on level floors and by ``splat.plane_map`` on tilted ones; else the point apex at
    ``apex_height`` blurred by the source (Gaussian sigma = s/2 in the floor plane)."""
    if flame_z is not None and profile_depth(profile) is not None:
        if abs(tilt) < 1e-12:
            return crossing_map(profile, flame_z, extent, res, supersample)
        return splat.plane_map(profile, flame_z, Plane.tilted(tilt), extent, res, supersample)
    from scipy.ndimage import gaussian_filter     # (here: a level floor's map need not pay its import)

    pixel = extent / res
    sigma = profile.source_radius / 2
    if pixel < sigma / 2:
        return _blurred_at_source_scale(profile, apex_height, extent, res, tilt, supersample)
    sigma_px = sigma / pixel
    if sigma_px < 0.3:
        return planes.profile_floor_map(profile, apex_height, extent, res, tilt, supersample=supersample)
    pad = int(math.ceil(3 * sigma_px)) + 1
    padded = planes.profile_floor_map(profile, apex_height, extent + 2 * pad * pixel, res + 2 * pad, tilt,
                              supersample=supersample)
    blurred = gaussian_filter(padded, sigma_px, mode="constant", cval=0.0)
    return blurred[pad:pad + res, pad:pad + res]


def _blurred_at_source_scale(profile, apex_height, extent, res, tilt, supersample):
    """The blurred point-apex map for pixels finer than half the blur's sigma (s/2).

    The blur leaves nothing finer than sigma to show, so the map is computed on pixels of sigma/2
    (the work no longer grows as (3 sigma / pixel)^2: 38 TiB at a 1 um map) and read at the requested
    pixel centres by bilinear interpolation. The coarse pixels' box average adds sigma/sqrt(48) to
    the blur in quadrature (1 % of sigma)."""
    from scipy.ndimage import map_coordinates

    pitch = profile.source_radius / 4
    coarse_res = max(1, int(math.ceil(extent / pitch)))
    coarse = near_field_map(profile, apex_height, coarse_res * pitch, coarse_res, tilt, supersample)
    # pixel centres of the requested map, in the coarse map's index space (both centred, row 0 at +v)
    centres = -extent / 2 + (np.arange(res) + 0.5) * (extent / res)
    index = (centres + coarse_res * pitch / 2) / pitch - 0.5
    rows, columns = np.meshgrid(index[::-1], index, indexing="ij")
    return map_coordinates(coarse, [rows, columns], order=1, mode="nearest")


def profile_set_floor_map(profile_set, fixture, fill, height, tilt=0.0, extent=1.2, res=256, interpolation=DEFAULT_INTERPOLATION,
              supersample=2):
    """(irradiance (res, res), extrapolated, details) for one configuration; tilt in radians."""
    profile, fill_outside = profile_set.profile(fixture, fill, interpolation)
    apex, flame_z = profile_set.apex_height(profile, fixture, fill, height)
    low, high = profile_set.captured_heights(fixture)
    height_outside = not (low - 1e-9 <= height <= high + 1e-9)
    image = near_field_map(profile, apex, extent, res, tilt, supersample, flame_z=flame_z)
    details = {"apex_height": apex, "flame_z": flame_z, "fill_outside": fill_outside,
               "height_outside": height_outside, "tilted": abs(tilt) > 1e-12}
    return image, bool(fill_outside or height_outside or abs(tilt) > 1e-12), details
