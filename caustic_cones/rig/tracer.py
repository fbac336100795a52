"""Light tracing of one apparatus configuration with Mitsuba 3 (``scalar_rgb``, ``ptracer``).

What is measured: irradiance E on the floor plane z = 0 from light arriving from
above, in W/m^2 per W of flame flux, on the floor-map grid of APPARATUS.md.

How: the floor is a thin Lambertian transmitter (``principledthin`` with
``diff_trans = 2``, ``spec_trans = 0``, ``roughness = 1``, base colour 1). In
Mitsuba's thin principled BSDF ``diff_trans`` in [0, 2] is the share of the diffuse
lobe that is transmitted; 2 sends all of it through (1 would reflect half and
transmit half, so a camera below would see E/(2 pi)). A camera below the sheet,
looking up, then sees radiance L = E / pi, so

    E(x, y) = pi * L_pixel.

The test ``tests/rig/test_physics.py`` pins the constant pi against the analytic
bare-flame irradiance E = Phi/(4 pi) * cos^3(theta) / h^2.

The flame is a sphere with a Lambertian area emitter of radiance Phi/(4 pi^2 r^2)
(total flux Phi = 1 W) and a black surface; the wick holder is a black disk (both
faces absorb); every interface of the configuration is a smooth ``dielectric``
with ``int_ior`` = inside medium, ``ext_ior`` = the medium the normals point to.
Nothing else is in the scene, so there is no floor inter-reflection.

Pixel mapping: the sensor sits at (0, 0, -d) looking up +z with up = +y. Mitsuba's
image left is the camera's left = cross(up, forward) = +x, row 0 is +y. The
floor-map layout (seen from above) has column 0 at -x, so the rendered image is
flipped left-right (``image[:, ::-1]``); tested with an off-axis source.

Any plane (``build_plane_scene``; a :class:`caustic_cones.core.planes.Plane`: origin O,
lit normal n, map axes u, v with u x v = n): the sheet is the square of side ``extent`` centred on O
spanned by u and v, the sensor sits at O - d n looking along +n with up = v. Its image left is
cross(v, n) = u, so the same flip puts column 0 at -u and row 0 at +v: the floor-map layout of
that plane (a level floor is the plane O = 0, n = z, u = x, v = y). Tilted floors, walls and the
pieces of a step are such planes; the lamp must lie wholly on the lit side (``lamp_clear_of``).
"""
from __future__ import annotations

import math
import time

import numpy as np

SENSOR_DISTANCE = 1.0   # m below the floor; any value works, the film covers the extent exactly


def _mi():
    import mitsuba as mi
    if mi.variant() != "scalar_rgb":
        mi.set_variant("scalar_rgb")
    logger = mi.Thread.thread().logger()
    if not any(isinstance(logger.appender(i), _QuietAppender.get(mi)) for i in range(logger.appender_count())):
        # Mitsuba's own per-render progress bar (on stdout) would garble the rig's output
        logger.clear_appenders()
        logger.add_appender(_QuietAppender.get(mi)())
    return mi


class _QuietAppender:
    """A Mitsuba log appender that passes on warnings and errors and drops progress bars."""
    cls = None

    @classmethod
    def get(cls, mi):
        if cls.cls is None:
            import sys

            class Quiet(mi.Appender):
                def append(self, level, text):
                    if level >= mi.LogLevel.Warn:
                        sys.stderr.write(text + "\n")

                def log_progress(self, progress, name, formatted, eta, ptr=None):
                    pass
            cls.cls = Quiet
        return cls.cls


def _mesh(mi, name, vertices, faces, normals, bsdf):
    props = mi.Properties()
    props["bsdf"] = bsdf
    mesh = mi.Mesh(name, len(vertices), len(faces), props=props, has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.ascontiguousarray(vertices, dtype=np.float32).ravel()
    params["faces"] = np.ascontiguousarray(faces, dtype=np.uint32).ravel()
    params["vertex_normals"] = np.ascontiguousarray(normals, dtype=np.float32).ravel()
    params.update()
    return mesh


def _black(mi):
    return mi.load_dict({"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}}})


def sensor_dict(mi, extent, resolution, seed, spp):
    half = 0.5 * extent
    return {
        "type": "perspective",
        "fov_axis": "x",
        "fov": 2.0 * math.degrees(math.atan(half / SENSOR_DISTANCE)),
        "near_clip": 0.01,
        "far_clip": 100.0,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, -SENSOR_DISTANCE], target=[0, 0, 0], up=[0, 1, 0]),
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
        "film": {"type": "hdrfilm", "width": int(resolution), "height": int(resolution),
                 "rfilter": {"type": "box"}, "pixel_format": "rgb", "component_format": "float32"},
    }


def sheet_dict(mi, extent):
    half = 0.5 * extent
    return {
        "type": "rectangle",
        "to_world": mi.ScalarTransform4f().scale([half, half, 1.0]),
        "bsdf": {"type": "principledthin", "base_color": {"type": "rgb", "value": 1.0},
                 "diff_trans": 2.0, "spec_trans": 0.0, "roughness": 1.0},
    }


def flame_dict(mi, center, radius, radiance):
    return {
        "type": "sphere", "center": [float(c) for c in center], "radius": float(radius),
        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": float(radiance)}},
        "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
    }


def plane_sensor_dict(mi, plane, extent, resolution, seed, spp):
    """The perspective sensor ``SENSOR_DISTANCE`` behind ``plane`` looking along its normal, up = v, its film
    covering the square of side ``extent`` centred on the plane's origin."""
    sensor = sensor_dict(mi, extent, resolution, seed, spp)
    origin, normal = np.array(plane.origin), np.array(plane.normal)
    sensor["to_world"] = mi.ScalarTransform4f().look_at(origin=(origin - SENSOR_DISTANCE * normal).tolist(),
                                                        target=origin.tolist(), up=list(plane.v))
    return sensor


def plane_sheet_dict(mi, plane, extent):
    """The receiving sheet (as ``sheet_dict``) on the square of side ``extent`` of ``plane`` about its origin."""
    half = 0.5 * extent
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = half * np.array(plane.u), half * np.array(plane.v), plane.normal
    matrix[:3, 3] = plane.origin
    sheet = sheet_dict(mi, extent)
    sheet["to_world"] = mi.ScalarTransform4f(matrix.tolist())
    return sheet


def lamp_clear_of(configuration, plane, azimuth_segments=64):
    """The smallest distance (m, negative when it cuts through) of the lamp's surfaces and flame from ``plane``
    on its lit side."""
    normal, origin = np.array(plane.normal), np.array(plane.origin)
    angle = np.linspace(0.0, 2 * math.pi, azimuth_segments, endpoint=False)
    nearest = float((np.asarray(configuration.flame_center) - origin) @ normal - configuration.flame_radius)
    for interface in configuration.interfaces:
        r, z = np.asarray(interface.r, float), np.asarray(interface.z, float)
        points = np.stack([r[:, None] * np.cos(angle), r[:, None] * np.sin(angle),
                           np.broadcast_to(z[:, None], (r.size, angle.size))], axis=-1)
        nearest = min(nearest, float(np.min((points - origin) @ normal)))
    return nearest


def _lamp_objects(mi, configuration, azimuth_segments, with_holder):
    """The flame, the wick holder and every interface of a configuration, as scene entries."""
    objects = {"flame": flame_dict(mi, configuration.flame_center, configuration.flame_radius,
                                   configuration.flame_radiance)}
    if with_holder:
        from ..core.apparatus import disk_mesh
        v, f, n = disk_mesh(configuration.holder_center, configuration.holder_radius, 64)
        objects["wick_holder"] = _mesh(mi, "wick_holder", v, f, n, _black(mi))
    for k, interface in enumerate(configuration.interfaces):
        v, f, n = interface.mesh(azimuth_segments)
        bsdf = mi.load_dict({"type": "dielectric", "int_ior": float(interface.ior_inside),
                             "ext_ior": float(interface.ior_outside)})
        objects[f"if{k:02d}_{interface.name}"] = _mesh(mi, interface.name, v, f, n, bsdf)
    return objects


def build_scene(configuration, extent, resolution, spp, seed, *, azimuth_segments=512, max_depth=32,
                with_holder=True, extra=None):
    """Mitsuba scene for a :class:`~caustic_cones.core.apparatus.Configuration` (tilt must be 0)."""
    mi = _mi()
    if configuration.tilt != 0.0:
        raise ValueError("the rig renders level floors only (tilt = 0); tilted planes: build_plane_scene")
    scene = {
        "type": "scene",
        "integrator": {"type": "ptracer", "max_depth": int(max_depth), "hide_emitters": True},
        "sensor": sensor_dict(mi, extent, resolution, seed, spp),
        "sheet": sheet_dict(mi, extent),
        **_lamp_objects(mi, configuration, azimuth_segments, with_holder),
    }
    if extra:
        scene.update(extra)
    return mi.load_dict(scene)


def build_plane_scene(configuration, plane, extent, resolution, spp, seed, *, azimuth_segments=512, max_depth=32,
                      with_holder=True):
    """Mitsuba scene of a configuration (tilt 0: its axis is z) lighting the square of side ``extent`` of any
    ``plane`` (module docstring); ValueError when the lamp is not wholly on the plane's lit side."""
    mi = _mi()
    if configuration.tilt != 0.0:
        raise ValueError("the lamp's axis must be z (tilt = 0); tilt the plane instead")
    clearance = lamp_clear_of(configuration, plane)
    if clearance <= 0:
        raise ValueError(f"the lamp reaches {-clearance:.3f} m through the plane (it must lie on the lit side)")
    scene = {
        "type": "scene",
        "integrator": {"type": "ptracer", "max_depth": int(max_depth), "hide_emitters": True},
        "sensor": plane_sensor_dict(mi, plane, extent, resolution, seed, spp),
        "sheet": plane_sheet_dict(mi, plane, extent),
        **_lamp_objects(mi, configuration, azimuth_segments, with_holder),
    }
    return mi.load_dict(scene)


class RenderInterrupted(KeyboardInterrupt):
    """A light-tracing pass was cancelled before it finished; its image is partial and was discarded."""


def render_irradiance(scene, seed):
    """Render ``scene`` and return the floor irradiance map (floor-map layout), W/m^2 per W.

    Mitsuba catches SIGINT itself while it renders: it cancels the integrator and returns
    the image of the samples traced so far, and Python's own handler never sees the signal.
    A cancelled pass is therefore recognised here by the integrator's stop flag (set by the
    cancel, cleared when the next render starts) and raised as :class:`RenderInterrupted`
    rather than returned as if it were a full pass.
    """
    mi = _mi()
    image = np.asarray(mi.render(scene, seed=int(seed)), dtype=np.float64)
    if scene.integrator().should_stop():
        raise RenderInterrupted("light tracing interrupted")
    return math.pi * image[:, :, 0][:, ::-1]


def render_configuration(configuration, extent, resolution, spp, seed, **kwargs):
    """Two independent halves (seeds ``2*seed`` and ``2*seed+1``, ``spp`` each).

    Returns (mean map, per-pixel standard error of the mean, seconds). For two
    independent estimates a, b of the same pixel the mean's standard error is
    estimated by |a - b| / 2.
    """
    start = time.perf_counter()
    scene = build_scene(configuration, extent, resolution, spp, seed, **kwargs)
    a = render_irradiance(scene, 2 * seed)
    b = render_irradiance(scene, 2 * seed + 1)
    return 0.5 * (a + b), 0.5 * np.abs(a - b), time.perf_counter() - start


def relative_noise(a, b, threshold=0.05):
    """Relative RMS noise of the mean of two halves on pixels above ``threshold`` of the peak.

    sqrt(mean(((a - b)/2)^2 / m^2)) over pixels with m >= threshold * max(m), m = (a + b)/2.
    """
    m = 0.5 * (a + b)
    mask = m >= threshold * m.max()
    return float(np.sqrt(np.mean(((a - b)[mask] / 2) ** 2 / m[mask] ** 2)))


def radial_profile(image, extent):
    """Azimuthal average of a floor-layout map about the axis.

    Bins of one pixel width in r; returns (mean radius of the pixels in each
    non-empty bin, mean value) — the abscissa is the pixels' own mean radius, so the
    profile is unbiased for a linear variation across the bin.
    """
    n = image.shape[0]
    pixel = extent / n
    centres = (np.arange(n) + 0.5) * pixel - extent / 2
    x, y = np.meshgrid(centres, -centres)
    r = np.hypot(x, y).ravel()
    index = (r / pixel).astype(int)
    counts = np.bincount(index)
    keep = counts > 0
    radius = np.bincount(index, r)[keep] / counts[keep]
    value = np.bincount(index, np.asarray(image, float).ravel())[keep] / counts[keep]
    return radius, value


def symmetric_map(radius, value, extent, resolution, subsamples=1):
    """Map (floor layout) of the radial profile, each pixel the mean of subsamples^2 point values."""
    pixel = extent / resolution
    offsets = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    centres = (np.arange(resolution) + 0.5) * pixel - extent / 2
    out = np.zeros((resolution, resolution))
    for dy in offsets:
        for dx in offsets:
            x, y = np.meshgrid(centres + dx * pixel, -(centres + dy * pixel))
            out += np.interp(np.hypot(x, y), radius, value)
    return out / subsamples ** 2


def symmetrize(image, extent, resolution, subsamples=1):
    """Azimuthally averaged version of ``image`` on a ``resolution`` grid (see :func:`radial_profile`)."""
    radius, value = radial_profile(image, extent)
    return symmetric_map(radius, value, extent, resolution, subsamples)
