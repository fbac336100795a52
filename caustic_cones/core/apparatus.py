"""The capture apparatus of ``captures/apparatus.toml`` as explicit geometry (bpy-free).

Units: metres, watts, radians. World z is up, the floor is z = 0, every fixture's
axis is the world z axis and its lowest outer point sits at z = height.

Liquids (the ``[liquid]`` formulas, fixture-local z)::

    inner_depth = rim_z - inner_bottom_z
    water_z     = inner_bottom_z + fill * (inner_depth - headroom)
    oil_z       = water_z + oil_layer          # fill 0: the oil lies on the bottom
    flame_z     = oil_z + flame.center_above_oil
    holder_z    = oil_z + wick_holder.above_oil

Optical interfaces are surfaces of revolution about the z axis, each one smooth
piece described by a profile polyline (r_i, z_i) with unit profile normals
(n_r, n_z) per point. The normal points to the *outside* medium (``ior_outside``);
the other side is the *inside* medium (``ior_inside``) — the convention of Mitsuba's
``dielectric`` (``ext_ior`` on the normal's side). Profiles are ordered so that the
revolved triangle winding agrees with the normal: for a profile step (dr, dz) the
normal is (dz, -dr)/|.|, i.e. n = t_phi x t_profile.

Vessels (``[fixtures.NAME]``, any name): an outer and an inner glass half-profile of
revolution (:mod:`.vessel`: drawn as ``outer``/``inner`` point lists, or the capture
study's shorthand keys for a sphere, a truncated cone or a cylinder, which build exactly
the polylines those fixtures always had), optionally the vessel's own ``glass_ior``.
Every height between ``inner_bottom_z`` (the inner profile's first point) and ``rim_z``
(its last) has one inner radius, so the liquid formulas above hold for any cavity.

A flame of total flux Phi on a Lambertian sphere of radius r has radiance
L = Phi / (4 pi^2 r^2) (Phi = pi L * 4 pi r^2).
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from . import checks, vessel
from .checks import FILL_RANGE, IOR_RANGE
from .errors import InputError

DEFAULT_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                            "captures", "apparatus.toml")
# the capture study's fixtures (the 27 captures, the fits, the built-in profiles); an apparatus file may
# define any other vessel as well (``Apparatus.fixtures``)
FIXTURE_NAMES = ("round", "cone", "flat")
FILL_NAMES = ("none", "medium", "high")
HEIGHT_NAMES = ("ground", "six_inch", "fifteen_inch")
MEDIA = ("glass", "water", "oil", "air")
# The largest number a description may hold: lengths are metres (a lamp is decimetres), but the file also
# holds pixel counts, a focal length in pixels and irradiances; 1e6 is past all of them and its squares
# and products stay far inside float64, where 1e300 overflowed the optics.
MAX_MAGNITUDE = 1e6
MAX_LIST = 1000      # exposures, marker ids: a handful each
# Pixels per side of the captures' maps, photographs and flame video: 8192^2 RGB float32 frames are 800 MB,
# the most a rig run on this 24 GB machine can hold a few of at once.
MAX_IMAGE_SIDE = 8192


class _Reader:
    """Typed access to nested TOML tables; errors name the dotted key."""

    def __init__(self, data, name):
        self.data = data
        self.name = name

    def _get(self, key):
        node = self.data
        parts = key.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                raise InputError(f"{self.name}: missing key {'.'.join(parts[:i + 1])}")
            node = node[part]
        return node

    def table(self, key):
        value = self._get(key)
        if not isinstance(value, dict):
            raise InputError(f"{self.name}: {key} must be a table")
        return value

    def number(self, key, *, positive=False, nonnegative=False, low=None, high=None):
        """A finite number at ``key`` (> 0, >= 0 or in [low, high] as asked), each of magnitude at most
        MAX_MAGNITUDE unless ``high`` says otherwise (a 1e300 overflows the optics' squares)."""
        value = self._get(key)
        if low is not None:
            return checks.in_range(key, value, low, high, self.name)
        high = MAX_MAGNITUDE if high is None else high
        if positive:
            return checks.positive(key, value, self.name, high=high)
        if nonnegative:
            return checks.non_negative(key, value, self.name, high=high)
        return checks.in_range(key, value, -high, high, self.name)

    def count(self, key, high):
        """An integer in [1, high] at ``key`` (a size; TOML writes it without a decimal point)."""
        return checks.count(key, self._get(key), high=high, source=self.name)

    def counts(self, key, length, high):
        value = self._get(key)
        if not isinstance(value, list) or len(value) != length:
            raise InputError(f"{self.name}: {key} must be a list of {length} integers")
        return [checks.count(f"{key}[{i}]", item, high=high, source=self.name) for i, item in enumerate(value)]

    def string(self, key):
        value = self._get(key)
        if not isinstance(value, str):
            raise InputError(f"{self.name}: {key} must be a string, got {value!r}")
        return value

    def numbers(self, key, length=None, positive=False):
        value = self._get(key)
        if not isinstance(value, list) or (length is not None and len(value) != length) or len(value) > MAX_LIST:
            raise InputError(f"{self.name}: {key} must be a list of {length or f'at most {MAX_LIST}'} numbers")
        if positive:
            return [checks.positive(f"{key}[{i}]", item, self.name, high=MAX_MAGNITUDE) for i, item in enumerate(value)]
        return [checks.in_range(f"{key}[{i}]", item, -MAX_MAGNITUDE, MAX_MAGNITUDE, self.name)
                for i, item in enumerate(value)]


@dataclass(frozen=True)
class Materials:
    glass_ior: float
    water_ior: float
    oil_ior: float

    def ior(self, medium):
        return {"glass": self.glass_ior, "water": self.water_ior, "oil": self.oil_ior, "air": 1.0}[medium]

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        return cls(**d)


@dataclass(frozen=True)
class Flame:
    radius: float
    center_above_oil: float
    radiant_flux_w: float

    @property
    def radiance(self):
        """Uniform Lambertian radiance of the sphere, W/(m^2 sr): Phi / (4 pi^2 r^2)."""
        return self.radiant_flux_w / (4.0 * math.pi ** 2 * self.radius ** 2)

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        return cls(**d)


@dataclass(frozen=True)
class WickHolder:
    radius: float
    above_oil: float

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        return cls(**d)


@dataclass(frozen=True)
class Liquid:
    oil_layer: float
    headroom: float
    levels: dict

    def fill(self, level):
        """A fill level by name (none/medium/high) or number in [0, 1]."""
        if isinstance(level, str):
            if level not in self.levels:
                raise InputError(f"unknown fill level {level!r}; choose from {', '.join(self.levels)}")
            return self.levels[level]
        value = float(level)
        if not 0.0 <= value <= 1.0:
            raise InputError(f"fill must be in [0, 1], got {value}")
        return value

    def to_dict(self):
        return {"oil_layer": self.oil_layer, "headroom": self.headroom, "levels": dict(self.levels)}

    @classmethod
    def from_dict(cls, d):
        return cls(d["oil_layer"], d["headroom"], dict(d["levels"]))


@dataclass(frozen=True)
class Interface:
    """One smooth optical surface of revolution (see module docstring for orientation)."""
    name: str
    r: np.ndarray          # profile radii, m
    z: np.ndarray          # profile heights, m (world z once placed by a Configuration)
    normal_r: np.ndarray   # unit profile normal, radial component
    normal_z: np.ndarray   # unit profile normal, axial component
    inside: str            # medium on the side opposite to the normal
    outside: str           # medium on the normal's side
    ior_inside: float
    ior_outside: float

    def shifted(self, dz):
        return Interface(self.name, self.r, self.z + dz, self.normal_r, self.normal_z,
                         self.inside, self.outside, self.ior_inside, self.ior_outside)

    def mesh(self, azimuth_segments=256):
        return revolve(self.r, self.z, self.normal_r, self.normal_z, azimuth_segments)

    def to_dict(self):
        return {"name": self.name, "r": self.r.tolist(), "z": self.z.tolist(),
                "normal_r": self.normal_r.tolist(), "normal_z": self.normal_z.tolist(),
                "inside": self.inside, "outside": self.outside,
                "ior_inside": self.ior_inside, "ior_outside": self.ior_outside}

    @classmethod
    def from_dict(cls, d):
        return cls(d["name"], np.asarray(d["r"], float), np.asarray(d["z"], float),
                   np.asarray(d["normal_r"], float), np.asarray(d["normal_z"], float),
                   d["inside"], d["outside"], float(d["ior_inside"]), float(d["ior_outside"]))


@dataclass(frozen=True)
class Fixture:
    """One glass vessel, fixture-local z (0 = lowest outer point): outer and inner half-profiles
    (:mod:`.vessel`), its glass index (None: ``materials.glass_ior``) and the TOML table it came from."""
    name: str
    description: str
    params: dict
    outer: vessel.Meridian = field(compare=False, repr=False, default=None)
    inner: vessel.Meridian = field(compare=False, repr=False, default=None)
    glass_ior: float = None

    @property
    def rim_z(self):
        return self.params["rim_z"] if "rim_z" in self.params else self.inner.z_high

    @property
    def inner_bottom_z(self):
        return self.params["inner_bottom_z"] if "inner_bottom_z" in self.params else self.inner.z_low

    @property
    def inner_depth(self):
        return self.rim_z - self.inner_bottom_z

    @property
    def max_radius(self):
        """The widest outer radius of the vessel (m), over its outer profile."""
        return max(float(np.max(profile[0])) for _, profile in self.outer_pieces())

    def outer_radius(self, z):
        return self.outer.radius_at(z)

    def inner_radius(self, z):
        return self.inner.radius_at(z)

    def outer_pieces(self):
        """Smooth pieces of the outer glass|air surface, bottom to top: (name, profile)."""
        return [(piece.name, piece.sample()) for piece in self.outer.pieces]

    def inner_pieces(self, z_cuts):
        """Smooth pieces of the inner surface, the sloping ones split at the heights ``z_cuts``.

        Returns (name, profile, z_low, z_high) with normals pointing into the glass.
        """
        pieces = []
        for piece in self.inner.pieces:
            lo, hi = piece.z_range
            if piece.horizontal:
                pieces.append((piece.name, piece.sample(), lo, hi))
                continue
            bounds = [lo] + sorted(z for z in z_cuts if lo < z < hi) + [hi]
            for a, b in zip(bounds[:-1], bounds[1:]):
                pieces.append((piece.name, piece.between(a, b), a, b))
        return pieces

    def to_dict(self):
        return {"name": self.name, "description": self.description, "params": dict(self.params)}

    @classmethod
    def from_dict(cls, d):
        return build_fixture(d["name"], {**d["params"], "description": d["description"]}, "fixture")


@dataclass(frozen=True)
class Configuration:
    """One capture configuration: fixture, fill, mounting height and floor tilt (world coordinates)."""
    fixture: Fixture
    fill: float
    height: float
    tilt: float                  # radians, floor rotated about world y
    water_z: float               # world z of the water surface (== bottom when fill is 0)
    oil_z: float                 # world z of the oil surface
    flame_center: tuple
    flame_radius: float
    flame_radiance: float
    flame_flux: float
    holder_center: tuple
    holder_radius: float
    interfaces: list = field(default_factory=list)

    @property
    def has_water(self):
        return self.water_z > self.height + self.fixture.inner_bottom_z + 1e-12

    @property
    def floor_normal(self):
        return (math.sin(self.tilt), 0.0, math.cos(self.tilt))

    @property
    def floor_u(self):
        return (math.cos(self.tilt), 0.0, -math.sin(self.tilt))

    def to_dict(self):
        return {"fixture": self.fixture.to_dict(), "fill": self.fill, "height": self.height, "tilt": self.tilt,
                "water_z": self.water_z, "oil_z": self.oil_z, "flame_center": list(self.flame_center),
                "flame_radius": self.flame_radius, "flame_radiance": self.flame_radiance,
                "flame_flux": self.flame_flux, "holder_center": list(self.holder_center),
                "holder_radius": self.holder_radius, "interfaces": [i.to_dict() for i in self.interfaces]}

    @classmethod
    def from_dict(cls, d):
        return cls(Fixture.from_dict(d["fixture"]), d["fill"], d["height"], d["tilt"], d["water_z"], d["oil_z"],
                   tuple(d["flame_center"]), d["flame_radius"], d["flame_radiance"], d["flame_flux"],
                   tuple(d["holder_center"]), d["holder_radius"],
                   [Interface.from_dict(i) for i in d["interfaces"]])


@dataclass(frozen=True)
class Apparatus:
    materials: Materials
    flame: Flame
    wick_holder: WickHolder
    liquid: Liquid
    fixtures: dict
    heights: dict
    floor_map: dict
    photo_rig: dict
    flame_video: dict
    source: str = ""

    def fixture(self, name):
        if name not in self.fixtures:
            raise InputError(f"{self.label}: unknown fixture {name!r}; choose from {', '.join(self.fixtures)}")
        return self.fixtures[name]

    def height(self, level):
        """A mounting height by name (ground/six_inch/fifteen_inch) or number in metres."""
        if isinstance(level, str):
            if level not in self.heights:
                raise InputError(f"unknown height {level!r}; choose from {', '.join(self.heights)}")
            return self.heights[level]
        value = float(level)
        if not 0.0 <= value <= 10.0:
            raise InputError(f"height must be in [0, 10] m, got {value}")
        return value

    def with_fixture(self, name, table):
        """A copy that also describes the vessel ``table`` (a ``[fixtures.NAME]`` table) as ``name``, checked
        as a file's vessel is (InputError naming this apparatus' file)."""
        fixture = build_fixture(name, table, self.label)
        _check_holds(fixture, self.liquid, self.flame, self.wick_holder, self.label)
        return dataclasses.replace(self, fixtures={**self.fixtures, name: fixture})

    @property
    def label(self):
        """The file name that error messages give."""
        return os.path.basename(self.source) if self.source else "apparatus.toml"

    def configuration(self, fixture, fill, height, tilt=0.0):
        """Geometry of one configuration; ``tilt`` in radians; fill/height by name or number.

        InputError (naming the file and the fixture) when the flame or the wick holder does not
        fit inside the vessel at this fill."""
        fx = self.fixture(fixture)
        w = self.liquid.fill(fill)
        h = self.height(height)
        water_local = fx.inner_bottom_z + w * (fx.inner_depth - self.liquid.headroom)
        oil_local = water_local + self.liquid.oil_layer
        has_water = w > 0 and water_local > fx.inner_bottom_z
        flame_local = oil_local + self.flame.center_above_oil
        holder_local = oil_local + self.wick_holder.above_oil
        check_flame_fits(fx, w, flame_local, self.flame.radius, (oil_local, holder_local), self.wick_holder.radius,
                         f"{self.label}: fixtures.{fx.name}")
        m = self.materials

        def ior(medium):
            return fx.glass_ior if medium == "glass" and fx.glass_ior is not None else m.ior(medium)

        def medium_at(z):
            return "water" if has_water and z < water_local else ("oil" if z < oil_local else "air")

        interfaces = []

        def add(name, profile, inside, outside):
            r, z, nr, nz = profile
            interfaces.append(Interface(name, np.asarray(r, float), np.asarray(z, float) + h,
                                        np.asarray(nr, float), np.asarray(nz, float),
                                        inside, outside, ior(inside), ior(outside)))

        for name, profile in fx.outer_pieces():
            add(name, profile, "glass", "air")
        cuts = [oil_local] + ([water_local] if has_water else [])
        for name, profile, lo, hi in fx.inner_pieces(cuts):
            if lo == hi:
                # a flat step of the cavity: its medium is on the side its normal (into the glass) leaves
                medium = medium_at(lo + 1e-9 if profile[3][0] < 0 else lo - 1e-9)
            else:
                medium = medium_at(0.5 * (lo + hi))
                name = f"inner_wall_{medium}"
            add(name, profile, medium, "glass")
        add("rim", vessel.segment(fx.outer.top_radius, fx.outer.z_high, fx.inner.top_radius, fx.inner.z_high),
            "glass", "air")
        if has_water:
            add("water_surface", vessel.disk(water_local, fx.inner_radius(water_local), up=True), "water", "oil")
        add("oil_surface", vessel.disk(oil_local, fx.inner_radius(oil_local), up=True), "oil", "air")
        flame_z = h + oil_local + self.flame.center_above_oil
        holder_z = h + oil_local + self.wick_holder.above_oil
        return Configuration(fx, w, h, float(tilt), h + water_local, h + oil_local, (0.0, 0.0, flame_z),
                             self.flame.radius, self.flame.radiance, self.flame.radiant_flux_w,
                             (0.0, 0.0, holder_z), self.wick_holder.radius, interfaces)

    def to_dict(self):
        return {"materials": self.materials.to_dict(), "flame": self.flame.to_dict(),
                "wick_holder": self.wick_holder.to_dict(), "liquid": self.liquid.to_dict(),
                "fixtures": {k: v.to_dict() for k, v in self.fixtures.items()}, "heights": dict(self.heights),
                "floor_map": dict(self.floor_map), "photo_rig": dict(self.photo_rig),
                "flame_video": dict(self.flame_video), "source": self.source}

    @classmethod
    def from_dict(cls, d):
        return cls(Materials.from_dict(d["materials"]), Flame.from_dict(d["flame"]),
                   WickHolder.from_dict(d["wick_holder"]), Liquid.from_dict(d["liquid"]),
                   {k: Fixture.from_dict(v) for k, v in d["fixtures"].items()}, dict(d["heights"]),
                   dict(d["floor_map"]), dict(d["photo_rig"]), dict(d["flame_video"]), d.get("source", ""))


# the study's fixtures keep their shorthand shape by name when a table gives no shape key
_STUDY_SHAPES = {"round": "sphere", "cone": "cone", "flat": "cylinder"}
_OPTIONAL_KEYS = ("description", "glass_ior", "corner_angle_deg")


def _parse_fixture(rd, name):
    """One ``[fixtures.NAME]`` table: drawn ``outer``/``inner`` profiles or a study shape's shorthand keys."""
    key = f"fixtures.{name}"
    table = rd.table(key)
    desc = table.get("description", "")
    if not isinstance(desc, str):
        raise InputError(f"{rd.name}: {key}.description must be a string")
    where = f"{rd.name}: {key}"
    glass_ior = None
    if "glass_ior" in table:
        glass_ior = rd.number(f"{key}.glass_ior", low=IOR_RANGE[0], high=IOR_RANGE[1])
    drawn = sorted({"outer", "inner"} & set(table))
    shape = vessel.shorthand_shape(table) or (None if drawn else _STUDY_SHAPES.get(name))
    if shape is not None:
        if drawn:
            raise InputError(f"{where}: gives both a drawing ({' and '.join(drawn)}) and the {shape} shorthand "
                             f"keys; give one (remove {', '.join(vessel.SHORTHAND_KEYS[shape])} to use the drawing)")
        unknown = sorted(set(table) - {*vessel.SHORTHAND_KEYS[shape], *_OPTIONAL_KEYS} - {"corner_angle_deg"})
        if unknown:
            raise InputError(f"{where}: unknown key {', '.join(map(repr, unknown))} (a {shape} has "
                             f"{', '.join(vessel.SHORTHAND_KEYS[shape])} and optionally description, glass_ior)")
        params = {k: rd.number(f"{key}.{k}", positive=True, high=checks.MAX_LENGTH_M)
                  for k in vessel.SHORTHAND_KEYS[shape]}
        vessel.check_shorthand(shape, params, where)
        outer, inner = vessel.shorthand_profiles(shape, params)
    else:
        if "outer" not in table or "inner" not in table:
            raise InputError(f"{where}: a vessel needs an outer and an inner profile (outer = [[r, z], ...], "
                             "inner = [[r, z], ...], metres) or a study shape's keys (outer_sphere_radius, "
                             "outer_bottom_radius or outer_radius)")
        unknown = sorted(set(table) - {"outer", "inner", *_OPTIONAL_KEYS})
        if unknown:
            raise InputError(f"{where}: unknown key {', '.join(map(repr, unknown))} (a drawn vessel has outer, inner "
                             f"and optionally {', '.join(_OPTIONAL_KEYS)})")
        corner = vessel.DEFAULT_CORNER_ANGLE_DEG
        if "corner_angle_deg" in table:
            corner = rd.number(f"{key}.corner_angle_deg", low=1.0, high=179.0)
        profiles = []
        for side in ("outer", "inner"):
            points = vessel.read_points(table[side], where, side)
            vessel.check_points(points, where, side)
            profiles.append(vessel.drawn_profile(points, side, corner))
        outer, inner = profiles
        vessel.check_vessel(outer, inner, where)
        params = {"outer": [list(map(float, p)) for p in table["outer"]],
                  "inner": [list(map(float, p)) for p in table["inner"]]}
        if "corner_angle_deg" in table:
            params["corner_angle_deg"] = corner
    if glass_ior is not None:
        params["glass_ior"] = glass_ior
    return Fixture(name, desc, params, outer, inner, glass_ior)


def build_fixture(name, table, label="apparatus.toml"):
    """A :class:`Fixture` from one fixture table (as ``[fixtures.NAME]`` holds it); ``label`` names it in errors."""
    return _parse_fixture(_Reader({"fixtures": {name: dict(table)}}, label), name)


def _check_holds(fx, liquid, flame, holder, label):
    """The vessel holds the oil and the liquid column above its bottom, and the flame and the holder fit empty."""
    if fx.inner_depth - liquid.headroom - liquid.oil_layer <= 0:
        raise InputError(f"{label}: fixtures.{fx.name} cannot hold the liquid: its inner depth {fx.inner_depth:.4g} m "
                         f"must exceed liquid.headroom + liquid.oil_layer ({liquid.headroom + liquid.oil_layer:.4g} m)")
    oil = fx.inner_bottom_z + liquid.oil_layer
    check_flame_fits(fx, 0.0, oil + flame.center_above_oil, flame.radius, (oil, oil + holder.above_oil),
                     holder.radius, f"{label}: fixtures.{fx.name}")


def check_flame_fits(fixture, fill, flame_z, flame_radius, holder_heights, holder_radius, where):
    """InputError unless the flame sphere (centre on the axis at ``flame_z``, fixture-local) is inside the cavity,
    clear of the inner wall and below the rim, and the wick holder fits at the oil surface and at its own height."""
    if flame_z + flame_radius >= fixture.rim_z:
        raise InputError(f"{where}: at fill {fill:g} the flame (top at z = {flame_z + flame_radius:.4g} m) is not "
                         f"inside the vessel (rim at z = {fixture.rim_z:.4g} m)")
    r, z = fixture.inner.polyline()
    p0, p1 = np.c_[r[:-1], z[:-1]], np.c_[r[1:], z[1:]]
    step = p1 - p0
    t = np.clip(np.einsum("ij,ij->i", np.array([0.0, flame_z]) - p0, step)
                / np.maximum(np.einsum("ij,ij->i", step, step), 1e-300), 0.0, 1.0)
    gap = np.hypot(*(p0 + t[:, None] * step - np.array([0.0, flame_z])).T).min()
    if gap <= flame_radius:
        raise InputError(f"{where}: at fill {fill:g} the flame (radius {flame_radius:g} m at z = {flame_z:.4g} m) "
                         f"touches the inner wall (nearest {gap:.4g} m)")
    for height in holder_heights:
        if not fixture.inner_radius(height) > holder_radius:
            raise InputError(f"{where}: at fill {fill:g} the wick holder (radius {holder_radius:g} m) does not fit "
                             f"inside the vessel at z = {height:.4g} m (inner radius {fixture.inner_radius(height):.4g} m)")


def parse_apparatus(data, name="apparatus.toml"):
    """Validate a parsed apparatus TOML dict; raise InputError naming the bad key."""
    rd = _Reader(data, name)
    materials = Materials(*(rd.number(f"materials.{k}", low=IOR_RANGE[0], high=IOR_RANGE[1])
                            for k in ("glass_ior", "water_ior", "oil_ior")))
    flame = Flame(rd.number("flame.radius", positive=True), rd.number("flame.center_above_oil", positive=True),
                  rd.number("flame.radiant_flux_w", positive=True))
    if flame.center_above_oil <= flame.radius:
        raise InputError(f"{name}: flame.center_above_oil must be > flame.radius")
    holder = WickHolder(rd.number("wick_holder.radius", positive=True),
                        rd.number("wick_holder.above_oil", nonnegative=True))
    if holder.above_oil >= flame.center_above_oil - flame.radius:
        raise InputError(f"{name}: wick_holder.above_oil must be below the flame's lowest point")
    levels = rd.table("liquid.levels")
    liquid = Liquid(rd.number("liquid.oil_layer", positive=True), rd.number("liquid.headroom", nonnegative=True),
                    {k: rd.number(f"liquid.levels.{k}", low=FILL_RANGE[0], high=FILL_RANGE[1]) for k in levels})
    for level in FILL_NAMES:
        rd.number(f"liquid.levels.{level}", low=FILL_RANGE[0], high=FILL_RANGE[1])
    fixtures = {n: _parse_fixture(rd, n) for n in rd.table("fixtures")}
    if not fixtures:
        raise InputError(f"{name}: [fixtures] defines no vessel")
    for fx in fixtures.values():
        _check_holds(fx, liquid, flame, holder, name)
    rd.table("heights")
    heights = {k: rd.number(f"heights.{k}", nonnegative=True) for k in rd.table("heights")}
    for level in HEIGHT_NAMES:
        rd.number(f"heights.{level}", nonnegative=True)
    floor_map = {"extent": rd.number("floor_map.extent", positive=True, high=checks.MAX_LENGTH_M),
                 "resolution": rd.count("floor_map.resolution", MAX_IMAGE_SIDE)}
    pr = "photo_rig"
    photo_rig = {
        "sheet_transmittance": rd.number(f"{pr}.sheet_transmittance", low=0.0, high=1.0),
        "room_irradiance": rd.number(f"{pr}.room_irradiance", nonnegative=True),
        "camera_distance": rd.number(f"{pr}.camera_distance", positive=True),
        "image_size": rd.counts(f"{pr}.image_size", 2, MAX_IMAGE_SIDE),
        "focal_px": rd.number(f"{pr}.focal_px", positive=True),
        "yaw_deg": rd.number(f"{pr}.pose_jitter.yaw_deg", nonnegative=True),
        "tilt_deg": rd.number(f"{pr}.pose_jitter.tilt_deg", nonnegative=True),
        "exposures_s": rd.numbers(f"{pr}.exposures_s", positive=True),
        "gain": rd.number(f"{pr}.gain", positive=True),
        "shot": rd.number(f"{pr}.noise.shot", nonnegative=True),
        "read": rd.number(f"{pr}.noise.read", nonnegative=True),
        "marker_dictionary": rd.string(f"{pr}.markers.dictionary"),
        "marker_side": rd.number(f"{pr}.markers.side", positive=True),
    }
    dictionary = photo_rig["marker_dictionary"]
    if dictionary not in ("DICT_4X4_50", "DICT_4X4_100", "DICT_4X4_250", "DICT_4X4_1000"):
        raise InputError(f"{name}: {pr}.markers.dictionary must be a DICT_4X4_* ArUco dictionary")
    ids = rd._get(f"{pr}.markers.ids")
    if not isinstance(ids, list) or not 1 <= len(ids) <= MAX_LIST:
        raise InputError(f"{name}: {pr}.markers.ids must be a list of non-negative integers")
    markers = int(dictionary.rsplit("_", 1)[1])       # the dictionary's markers are ids 0 .. markers - 1
    ids = [checks.count(f"{pr}.markers.ids[{i}]", v, 0, markers - 1, name) for i, v in enumerate(ids)]
    centers = rd._get(f"{pr}.markers.centers")
    if not isinstance(centers, list) or len(centers) != len(ids):
        raise InputError(f"{name}: {pr}.markers.centers must list one [x, y] per id")
    half = floor_map["extent"] / 2          # the markers are printed on the sheet: inside the floor map
    for i, c in enumerate(centers):
        if not isinstance(c, list) or len(c) != 2:
            raise InputError(f"{name}: {pr}.markers.centers[{i}] must be [x, y] numbers")
        for j, v in enumerate(c):
            checks.in_range(f"{pr}.markers.centers[{i}][{j}]", v, -half, half, name, unit=" m")
    photo_rig["marker_ids"] = ids
    photo_rig["marker_centers"] = [[float(v) for v in c] for c in centers]
    flame_video = {"fps": rd.number("flame_video.fps", positive=True, high=1000.0),
                   "seconds": rd.number("flame_video.seconds", positive=True, high=600.0),
                   "image_size": rd.counts("flame_video.image_size", 2, MAX_IMAGE_SIDE)}
    return Apparatus(materials, flame, holder, liquid, fixtures, heights, floor_map, photo_rig, flame_video, name)


def load_apparatus(path=None):
    """Read and validate ``captures/apparatus.toml`` (or ``path``)."""
    path = DEFAULT_PATH if path is None else os.fspath(path)
    data = checks.load_toml(path, "apparatus description")
    apparatus = parse_apparatus(data, path)
    return Apparatus(**{**apparatus.__dict__, "source": os.path.abspath(path)})


def revolve(r, z, normal_r, normal_z, azimuth_segments=256):
    """Triangle mesh of a profile revolved about the z axis.

    Returns (vertices (V,3), faces (F,3) int32, normals (V,3)); face winding
    (counter-clockwise seen from the normal's side) agrees with the vertex normals.
    Profile points on the axis (r = 0) become a single vertex.
    """
    r = np.asarray(r, float)
    z = np.asarray(z, float)
    nr = np.asarray(normal_r, float)
    nz = np.asarray(normal_z, float)
    n = int(azimuth_segments)
    if n < 3:
        raise ValueError("revolve: azimuth_segments must be >= 3")
    phi = 2 * math.pi * np.arange(n) / n
    cos, sin = np.cos(phi), np.sin(phi)
    vertices, normals, ring = [], [], []
    count = 0
    for i in range(len(r)):
        if r[i] == 0.0:
            vertices.append([[0.0, 0.0, z[i]]])
            normals.append([[0.0, 0.0, np.sign(nz[i]) if nz[i] != 0 else 1.0]])
            ring.append(np.full(n, count))
            count += 1
        else:
            vertices.append(np.stack([r[i] * cos, r[i] * sin, np.full(n, z[i])], axis=1))
            normals.append(np.stack([nr[i] * cos, nr[i] * sin, np.full(n, nz[i])], axis=1))
            ring.append(count + np.arange(n))
            count += n
    faces = []
    j = np.arange(n)
    k = (j + 1) % n
    for i in range(len(r) - 1):
        a, b = ring[i], ring[i + 1]
        if r[i] != 0.0:   # triangle (v(i,j), v(i,j+1), v(i+1,j))
            faces.append(np.stack([a[j], a[k], b[j]], axis=1))
        if r[i + 1] != 0.0:   # triangle (v(i,j+1), v(i+1,j+1), v(i+1,j))
            faces.append(np.stack([a[k], b[k], b[j]], axis=1))
    vertices = np.concatenate(vertices).astype(np.float64)
    normals = np.concatenate(normals).astype(np.float64)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return vertices, np.concatenate(faces).astype(np.int32), normals


def disk_mesh(center, radius, segments=64):
    """Flat horizontal disk at ``center`` with normal +z: (vertices, faces, normals)."""
    r = np.array([0.0, radius])
    z = np.array([center[2], center[2]])
    # profile from the axis outwards gives normal (dz, -dr) = (0, -1); reverse it for +z
    v, f, nrm = revolve(r[::-1], z, np.zeros(2), np.ones(2), segments)
    v[:, 0] += center[0]
    v[:, 1] += center[1]
    return v, f, nrm
