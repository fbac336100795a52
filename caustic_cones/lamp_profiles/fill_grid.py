"""The apparatus's ray optics at any fill, from priors traced at fit time on a grid of fills (numpy only; it ships).

A prediction at an uncaptured fill needs the 3-D ray optics of the apparatus at that fill
(:func:`.raytrace.prior`, ``predict.PREDICT_RAYS`` rays: seconds of CPU a fill). For the fixtures
of the shipped apparatus (``data/apparatus.toml``) those priors are traced once, at fit time,
on the fills f_i = 0, 0.0125, .., 1 (``fit.fill_grid_export.grid_fills``; at step 0.025 a lamp on the
ground was up to 10 % from a direct trace, reports/validation/fill_grid.md), and
stored in ``data/ray_optics_fills.npz`` (:mod:`caustic_cones.fit.fill_grid_export`, ``make fill-grid``).
A fill f between two nodes, w = (f - f_i) / (f_(i+1) - f_i), takes

    x0_q(theta; f) = (1 - w) x0_q(theta; f_i) + w x0_q(theta; f_(i+1))     (apex offsets, m; every quantile q)
    b_q(theta; f)  = likewise                                             (skew distances, m)
    I(theta; f)    = (1 - w) I(theta; f_i) + w I(theta; f_(i+1))           (W/sr per W, every 0.5 deg cell)

and the lost flux likewise. A linear blend of I cross-fades a caustic that moves between the nodes
instead of moving it; the grid is fine enough that the two nodes' caustics overlap, and
``python -m caustic_cones.evaluate.validate.fill_grid_check`` measures what is left (reports/validation/fill_grid.md:
interpolated against directly traced priors at mid-grid fills, rel. L2 of the floor maps, next to the traces'
own Monte Carlo noise and the model's error). The alternative it is measured against ("displacement" of
``INTENSITY_INTERPOLATIONS``) moves the angular flux distribution instead: with C_i(theta) the cumulative
flux fraction of node i over the prior's cells (edges t_0..t_N) and Q_i = C_i^-1,

    Q(u) = (1 - w) Q_i(u) + w Q_(i+1)(u),    I(cell) = Phi (C(t_1) - C(t_0)) / (2 pi (cos t_0 - cos t_1)),

C = Q^-1 at the cell edges, Phi the blended flux; over the whole sphere it also moves light between
the lobes (down through the bottom, up through the mouth) and did worse at every step measured.

Which apparatus: the grid holds, per fixture, the SHA-256 of the description it was traced
from (the fixture's table and the materials, flame, wick holder and liquid tables,
:func:`description_key`). :func:`grid_for` gives the grid only to a fixture described exactly
as the shipped apparatus describes it; any other description (a user's ``--apparatus``, a
described vessel) gets None and is traced. A shipped fixture whose grid file is missing,
unreadable, lacks it or was traced from another description is an error naming the file.
Storage: I(theta) float32, the offsets and skews float16 (m; 2^-11 relative, 25 um at 5 cm).
"""
import hashlib
import json
import math
import os

import numpy as np

from ..core.errors import InputError
from ..data import APPARATUS, FILL_GRID

FORMAT = "caustic_cones.ray_optics_fills/1"
INTENSITY_INTERPOLATIONS = ("displacement", "linear")
DEFAULT_INTENSITY_INTERPOLATION = "linear"
_QUANTILE_LEVELS = 4001
_LOADED = {}


def description_key(apparatus, fixture):
    """SHA-256 (hex) of what the ray optics of ``fixture`` depends on in ``apparatus``'s description."""
    d = apparatus.to_dict()
    if fixture not in d["fixtures"]:
        raise InputError(f"{apparatus.source}: no fixture {fixture!r}")
    relevant = {"fixture": d["fixtures"][fixture], **{k: d[k] for k in ("materials", "flame", "wick_holder", "liquid")}}
    return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=float).encode()).hexdigest()


class FillGrid:
    """Traced priors of several fixtures on one grid of fills (see the module docstring)."""

    def __init__(self, fills, theta, depth_theta, fixtures, settings):
        """``fixtures``: {name: {"key", "intensity" (F, T), "offsets" (F, K, Q), "skew" (F, K, B), "lost" (F,)}};
        ``settings``: the tracer's settings ({"rays", "seed", "quantiles", ...})."""
        self.fills = np.asarray(fills, dtype=np.float64)
        self.theta = np.asarray(theta, dtype=np.float64)
        self.depth_theta = np.asarray(depth_theta, dtype=np.float64)
        self.fixtures = fixtures
        self.settings = dict(settings)
        if self.fills.ndim != 1 or self.fills.size < 2 or np.any(np.diff(self.fills) <= 0):
            raise ValueError("fill grid: fills must be at least two increasing numbers")
        for name, table in fixtures.items():
            for field, shape in (("intensity", (self.fills.size, self.theta.size)),
                                 ("offsets", (self.fills.size, self.depth_theta.size)),
                                 ("skew", (self.fills.size, self.depth_theta.size)), ("lost", (self.fills.size,))):
                if field not in table:
                    raise ValueError(f"fill grid: fixture {name!r} has no {field!r}")
                if np.shape(table[field])[:len(shape)] != shape:
                    raise ValueError(f"fill grid: {name}.{field} has shape {np.shape(table[field])}, "
                                     f"expected one starting {shape}")
            if "key" not in table:
                raise ValueError(f"fill grid: fixture {name!r} has no description key")

    def prior(self, fixture, fill, intensity_interpolation=DEFAULT_INTENSITY_INTERPOLATION):
        """The :class:`.raytrace.Prior` of ``fixture`` at ``fill`` (within the grid's fills) interpolated between
        the two nodes around it (a node itself at a node)."""
        from .raytrace import Prior

        table = self.fixtures[fixture]
        fill = float(fill)
        if not self.fills[0] - 1e-9 <= fill <= self.fills[-1] + 1e-9:
            raise InputError(f"fill {fill} is outside the fill grid ({self.fills[0]:g}..{self.fills[-1]:g})")
        upper = int(np.clip(np.searchsorted(self.fills, fill), 1, self.fills.size - 1))
        lo, hi = upper - 1, upper
        w = float(np.clip((fill - self.fills[lo]) / (self.fills[hi] - self.fills[lo]), 0.0, 1.0))

        def blend(field):
            a, b = (np.asarray(table[field][i], dtype=np.float64) for i in (lo, hi))
            return (1 - w) * a + w * b

        a, b = (np.asarray(table["intensity"][i], dtype=np.float64) for i in (lo, hi))
        if intensity_interpolation == "linear" or w in (0.0, 1.0):
            intensity = (1 - w) * a + w * b
        elif intensity_interpolation == "displacement":
            intensity = displace_cells(self.theta, a, b, w)
        else:
            raise ValueError(f"intensity interpolation {intensity_interpolation!r} is not one of "
                             f"{', '.join(INTENSITY_INTERPOLATIONS)}")
        return Prior(self.theta.copy(), intensity, self.depth_theta.copy(), blend("offsets"), blend("skew"),
                     int(self.settings["rays"]), float(blend("lost")))

    def to_arrays(self):
        """{name: array} for ``numpy.savez`` (no pickled objects: the settings and keys go in a JSON string)."""
        header = {"format": FORMAT, "settings": self.settings,
                  "keys": {name: table["key"] for name, table in self.fixtures.items()}}
        arrays = {"header": np.array(json.dumps(header, sort_keys=True)), "fills": self.fills,
                  "theta": self.theta, "depth_theta": self.depth_theta}
        for name, table in self.fixtures.items():
            arrays[f"{name}.intensity"] = np.asarray(table["intensity"], dtype=np.float32)
            arrays[f"{name}.offsets"] = np.asarray(table["offsets"], dtype=np.float16)
            arrays[f"{name}.skew"] = np.asarray(table["skew"], dtype=np.float16)
            arrays[f"{name}.lost"] = np.asarray(table["lost"], dtype=np.float32)
        return arrays

    @classmethod
    def from_arrays(cls, arrays):
        """The inverse of :meth:`to_arrays`; ValueError naming what is missing or wrong."""
        for name in ("header", "fills", "theta", "depth_theta"):
            if name not in arrays:
                raise ValueError(f"no {name!r} array")
        header = json.loads(str(arrays["header"][()]))
        if header.get("format") != FORMAT:
            raise ValueError(f"format {header.get('format')!r}, expected {FORMAT!r}")
        for name in ("settings", "keys"):
            if name not in header:
                raise ValueError(f"the header has no {name!r}")
        fixtures = {}
        for name, key in header["keys"].items():
            table = {"key": key}
            for field in ("intensity", "offsets", "skew", "lost"):
                if f"{name}.{field}" not in arrays:
                    raise ValueError(f"no {name}.{field!s} array")
                table[field] = np.asarray(arrays[f"{name}.{field}"])
                if not np.isfinite(table[field]).all():
                    raise ValueError(f"{name}.{field} holds non-finite values")
            fixtures[name] = table
        return cls(arrays["fills"], arrays["theta"], arrays["depth_theta"], fixtures, header["settings"])

    def save(self, path):
        """Write the grid to ``path`` (.npz, compressed) all at once."""
        from ..core.atomic import replacing_file

        with replacing_file(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez_compressed(stream, **self.to_arrays())

    @classmethod
    def load(cls, path):
        """The grid in ``path``; a missing or bad file is an InputError of one line naming it."""
        if not os.path.isfile(path):
            raise InputError(f"{path}: missing (the ray optics of the shipped fixtures on a grid of fills; "
                             "regenerate it with `make fill-grid`)")
        try:
            with np.load(path, allow_pickle=False) as data:
                return cls.from_arrays({name: data[name] for name in data.files})
        except (OSError, ValueError, KeyError, EOFError, json.JSONDecodeError) as error:
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise InputError(f"{path}: not a fill grid of ray optics ({message}); regenerate it with "
                             "`make fill-grid`") from None


def displace_cells(theta, intensity_a, intensity_b, w):
    """I(theta) cell values (cells centred on ``theta``, edges halfway, 0 and pi at the ends) at weight ``w``
    between two priors by displacement interpolation of their angular flux distributions (module docstring)."""
    edges = np.r_[0.0, 0.5 * (theta[:-1] + theta[1:]), math.pi]
    solid = 2 * math.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    u = np.linspace(0.0, 1.0, _QUANTILE_LEVELS)
    quantiles, fluxes = [], []
    for intensity in (intensity_a, intensity_b):
        flux = np.maximum(intensity, 0.0) * solid
        total = float(flux.sum())
        if total <= 0:
            return (1 - w) * intensity_a + w * intensity_b
        quantiles.append(_quantiles(np.r_[0.0, np.cumsum(flux)] / total, edges, u))
        fluxes.append(total)
    q = (1 - w) * quantiles[0] + w * quantiles[1]
    keep = np.r_[True, np.diff(q) > 1e-15]
    cumulative = np.interp(edges, q[keep], u[keep])
    return ((1 - w) * fluxes[0] + w * fluxes[1]) * np.diff(cumulative) / solid


def _quantiles(cumulative, edges, u):
    """Q(u) = inf {theta: C(theta) >= u} of the piecewise-linear C on ``edges`` (cells without flux are skipped:
    Q(0) is the last edge before the first flux, not 0)."""
    first = np.where(u > 0, np.searchsorted(cumulative, u, side="left"), np.searchsorted(cumulative, 0.0, side="right"))
    i = np.clip(first, 1, edges.size - 1)
    lo, hi = cumulative[i - 1], cumulative[i]
    fraction = np.where(hi > lo, (u - lo) / np.where(hi > lo, hi - lo, 1.0), 1.0)
    return edges[i - 1] + np.clip(fraction, 0.0, 1.0) * (edges[i] - edges[i - 1])


def grid_for(apparatus, fixture, path=None):
    """The shipped :class:`FillGrid` when ``apparatus`` describes ``fixture`` as the shipped apparatus does, else
    None (trace it). InputError naming the file when such a fixture's grid is missing, bad or stale."""
    from ..core.apparatus import load_apparatus

    path = FILL_GRID if path is None else path
    if "shipped" not in _LOADED:
        _LOADED["shipped"] = load_apparatus(APPARATUS)
    shipped = _LOADED["shipped"]
    if fixture not in shipped.fixtures or fixture not in apparatus.fixtures:
        return None
    key = description_key(apparatus, fixture)
    if key != description_key(shipped, fixture):
        return None
    if path not in _LOADED:
        _LOADED[path] = FillGrid.load(path)
    grid = _LOADED[path]
    if fixture not in grid.fixtures:
        raise InputError(f"{path}: has no ray optics of the shipped fixture {fixture!r}; regenerate it with "
                         "`make fill-grid`")
    if grid.fixtures[fixture]["key"] != key:
        raise InputError(f"{path}: traced from another description of {fixture!r} than {APPARATUS}; "
                         "regenerate it with `make fill-grid`")
    return grid
