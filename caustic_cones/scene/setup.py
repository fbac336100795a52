"""A lamp set-up of the Córdoba hall (bpy-free): which lamps hang where, with which glass, water and flame.

One set-up is what the two placement functions (``blender.lamps.place``) take: jar lamps in
the lateral bays (fixture, fill, flame lumens, grid spacing or a lamp count, hanging height)
and polycandela along the axial nave (cup fixture, fill, flame lumens, tray height, how many
large trays). Units as at the CLI: lumens, metres, fill as a fraction of the vessel.

Text form (the `compare` verb, ``--a``/``--b``): comma-separated ``key=value`` over the
defaults, e.g. ``jar_fill=0,poly_fill=0``; ``jar=off`` / ``poly=off`` leave a kind of lamp out.
``to_dict``/``from_dict`` round-trip; an unknown key or a bad value is a ValueError naming it.
"""
from dataclasses import asdict, dataclass, fields

from ..core import checks
from ..core.checks import FILL_RANGE

FIXTURES = ("round", "cone", "flat")
# (low, high) of every number, as the placement functions check them
LIMITS = {"jar_fill": FILL_RANGE, "jar_lumens": (0.1, 1000.0), "jar_spacing": (0.5, 50.0), "jar_height": (2.0, 4.0),
          "poly_fill": FILL_RANGE, "poly_lumens": (0.1, 1000.0), "poly_height": (2.0, 6.0)}


@dataclass
class LampSetup:
    jar: bool = True
    jar_fixture: str = "round"
    jar_fill: float = 0.5
    jar_lumens: float = 10.0
    jar_spacing: float = 3.1
    jar_count: int | None = None       # None: every grid position at jar_spacing
    jar_height: float = 3.0
    poly: bool = True
    poly_fixture: str = "cone"
    poly_fill: float = 0.5
    poly_lumens: float = 10.0
    poly_height: float = 3.5
    poly_large: int = 4

    def __post_init__(self):
        self.validate()

    def validate(self):
        for name in ("jar_fixture", "poly_fixture"):
            if getattr(self, name) not in FIXTURES:
                raise ValueError(f"lamp set-up: {name} must be one of {', '.join(FIXTURES)}, got {getattr(self, name)!r}")
        for name, (low, high) in LIMITS.items():
            setattr(self, name, checks.in_range(f"lamp set-up: {name}", getattr(self, name), low, high))
        if self.jar_count is not None and not (isinstance(self.jar_count, int) and self.jar_count >= 1):
            raise ValueError(f"lamp set-up: jar_count must be a whole number >= 1, got {self.jar_count!r}")
        if not (isinstance(self.poly_large, int) and self.poly_large >= 0):
            raise ValueError(f"lamp set-up: poly_large must be a whole number >= 0, got {self.poly_large!r}")
        if not (self.jar or self.poly):
            raise ValueError("lamp set-up: jar=off and poly=off leave no lamp")
        return self

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"lamp set-up: unknown keys {unknown} (known: {', '.join(sorted(known))})")
        return cls(**data)

    @classmethod
    def parse(cls, text, base=None):
        """``key=value,key=value`` over ``base`` (default: the placement defaults)."""
        data = (base or cls()).to_dict()
        types = {f.name: f.type for f in fields(cls)}
        for item in filter(None, (part.strip() for part in str(text or "").split(","))):
            key, sep, value = item.partition("=")
            key, value = key.strip(), value.strip()
            if not sep or key not in types:
                raise ValueError(f"lamp set-up: expected key=value with a key among {', '.join(types)}, got {item!r}")
            data[key] = _convert(key, value, types[key])
        return cls.from_dict(data)

    def jar_kwargs(self):
        """Keyword arguments of ``place_jar_lamps``."""
        return {"fixture": self.jar_fixture, "fill": self.jar_fill, "lumens": self.jar_lumens,
                "spacing": self.jar_spacing, "count": self.jar_count, "height": self.jar_height}

    def poly_kwargs(self):
        """Keyword arguments of ``place_polycandela``."""
        return {"fixture": self.poly_fixture, "fill": self.poly_fill, "lumens": self.poly_lumens,
                "height": self.poly_height, "large": self.poly_large}

    def describe(self):
        """One line a historian reads: what hangs, with which glass, water and flame."""
        parts = []
        if self.jar:
            count = f"{self.jar_count} " if self.jar_count else ""
            parts.append(f"{count}jar lamps ({self.jar_fixture}, fill {self.jar_fill:g}, {self.jar_lumens:g} lm, "
                         f"every {self.jar_spacing:g} m, {self.jar_height:g} m up)")
        if self.poly:
            parts.append(f"polycandela ({self.poly_fixture} cups, fill {self.poly_fill:g}, {self.poly_lumens:g} lm, "
                         f"trays {self.poly_height:g} m up, {self.poly_large} large)")
        return "; ".join(parts)

    def differences(self, other):
        """{key: (self's value, other's value)} where the two set-ups differ."""
        mine, theirs = self.to_dict(), other.to_dict()
        return {key: (mine[key], theirs[key]) for key in mine if mine[key] != theirs[key]}


def _convert(key, value, kind):
    lowered = value.lower()
    if key in ("jar", "poly"):
        if lowered in ("on", "yes", "true", "1"):
            return True
        if lowered in ("off", "no", "false", "0"):
            return False
        raise ValueError(f"lamp set-up: {key} must be on or off, got {value!r}")
    if key.endswith("_fixture"):
        return value
    if key in ("jar_count", "poly_large"):
        if key == "jar_count" and lowered in ("", "none", "all"):
            return None
        try:
            return int(value)
        except ValueError:
            raise ValueError(f"lamp set-up: {key} must be a whole number, got {value!r}") from None
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"lamp set-up: {key} must be a number, got {value!r}") from None
