"""The plan of the prayer hall of the Great Mosque of Córdoba (bpy-free numbers).

Hall-local coordinates, metres: x across the naves (axial nave centred on x = 0),
y along the naves, +y away from the qibla wall (towards the courtyard, roughly
north-north-west), z up, floor z = 0. The inner face of the qibla wall is y = 0.
Bay ``b`` (0 = the bay against the qibla wall) spans y in [b*d, (b+1)*d], d the bay
depth; nave ``n`` (0 = westernmost when the hall is oriented) spans
x in [X[n], X[n+1]] with ``X = nave_bounds()``. The arcades stand on the interior
nave boundaries X[1..naves-1]; columns stand at y = k*d.

The scene root is rotated about z by ``180° - qibla_azimuth`` so that hall -y (the
direction one faces in prayer, through the mihrab) points to the qibla azimuth
measured clockwise from world +y = north.

Where each dimension comes from (E = estimate chosen for this model, within the
range the project brief gives; S = stated by a source):

- 11 naves, the axial one wider (S: the naves of the hall of Abd al-Rahman I kept
  by every later extension; al-Hakam II's extension 961–966 keeps them;
  arqueocordoba.com "Mezquita aljama"; artencordoba.com).
- axial nave 8.2 m, other naves 6.7 m between arcade axes (E, the brief; their
  sum plus two 1.2 m walls, 77.6 m, agrees with the ~79 m width quoted for the
  hall after Abd al-Rahman II, artencordoba.com "first extension").
- bay depth 3.1 m along the naves (E, brief); al-Hakam II's extension is twelve
  bays deep (S: American University "Infinite geometries", Polylobed arches of
  the maqsura area), the default full section; the whole 11-nave hall reaches
  ~32–36 bays (S: "up to 36 bays", wo-ist-panama.de), allowed with ``--bays``.
- columns 4.2 m to the top of the impost block, with base, shaft, capital (E,
  brief; shaft 3.35 m, capital 0.35 m, impost 0.25 m are estimates);
  upper piers 2.0 m (E, brief) on the imposts; lower horseshoe arches between
  the imposts, upper round arches between the piers (S: arqueocordoba.com:
  "upper ones semicircular, lower ones horseshoe, voussoirs of calcarenite stone
  and brick"); voussoirs alternate red brick / white stone (S, same).
- horseshoe excess 20° below the centre line (E, typical Umayyad proportion:
  the arc continues about a third of the radius below the springing line).
- flat wooden roof at 10 m (E, inside the 9–12 m of the brief; the real naves
  have timber ceilings under gabled roofs).
- qibla wall 1.2 m thick, azimuth ~150° (E/S: the brief; Córdoba's qibla is
  famously turned south-south-east rather than towards Mecca, spaininside.net).
- mihrab: octagonal chamber in the qibla wall, 3.6 m wide, 4.0 m deep from the
  wall face (2.8 m behind the 1.2 m wall), 6.4 m high (E, brief "~4.0 × 3.6 ×
  6.4 m", read as depth × width × height); horseshoe opening 2.0 m wide, springing
  at 3.2 m (E).
- maqsura: the three naves in front of the mihrab (axial and its two neighbours),
  three bays deep (E; S: "a new maqsura of three domed bays in front of the mihrab"
  with "screens of polylobed interlacing arches", American University), modelled
  with five-lobed lower arches and interlacing (two-bay) polylobed upper arches
  along the naves and across the front; the domes are not modelled (flat roof).
"""

from dataclasses import asdict, dataclass

from ..core import checks
from ..core.errors import InputError

SECTIONS = ("full", "maqsura", "test")
# The mosque at its largest (after al-Mansur's extension) had 19 naves and about 33 bays; a plan may go
# past that (a study of a larger hall) but not to a size whose hundreds of thousands of column, arch and
# lamp objects Blender would build for hours (200 000 bays did not finish in two minutes).
MAX_NAVES = 51
MAX_BAYS = 100
MAX_HALL_LENGTH_M = 100.0     # a nave's width, a bay's depth, a wall, the mihrab: metres to tens of metres


@dataclass
class HallPlan:
    naves: int = 11
    axial_width: float = 8.2
    nave_width: float = 6.7
    bay_depth: float = 3.1
    total_bays: int = 12
    column_height: float = 4.2
    pier_height: float = 2.0
    roof_height: float = 10.0
    wall_thickness: float = 1.2
    qibla_azimuth_deg: float = 150.0
    mihrab_width: float = 3.6
    mihrab_depth: float = 4.0
    mihrab_height: float = 6.4
    maqsura_naves: int = 3
    maqsura_bays: int = 3
    # the section of the hall that is built: naves [first_nave, last_nave], bays
    # [first_bay, first_bay + bays)
    first_nave: int = 0
    last_nave: int = 10
    first_bay: int = 0
    bays: int = 12

    @property
    def axial_nave(self):
        return self.naves // 2

    @property
    def arcade_top(self):
        """Height of the upper piers' top, where the upper arches spring (m)."""
        return self.column_height + self.pier_height

    def nave_bounds(self):
        """X[0..naves]: x of every nave boundary (arcade axis or wall face), axial nave centred."""
        widths = [self.axial_width if n == self.axial_nave else self.nave_width for n in range(self.naves)]
        left = -sum(widths[:self.axial_nave]) - self.axial_width / 2.0
        bounds = [left]
        for w in widths:
            bounds.append(bounds[-1] + w)
        return bounds

    def maqsura_range(self):
        """(first nave, last nave, bays deep) of the maqsura."""
        half = self.maqsura_naves // 2
        return self.axial_nave - half, self.axial_nave + half, self.maqsura_bays

    def section_extent(self):
        """(x0, x1, y0, y1) of the built section's floor, inside its walls."""
        bounds = self.nave_bounds()
        return (bounds[self.first_nave], bounds[self.last_nave + 1],
                self.first_bay * self.bay_depth, (self.first_bay + self.bays) * self.bay_depth)

    def bay_cells(self):
        """Every (nave, bay, (x0, x1, y0, y1)) of the section, for lamp grids and lux tables."""
        bounds = self.nave_bounds()
        cells = []
        for nave in range(self.first_nave, self.last_nave + 1):
            for bay in range(self.first_bay, self.first_bay + self.bays):
                cells.append((nave, bay, (bounds[nave], bounds[nave + 1],
                                          bay * self.bay_depth, (bay + 1) * self.bay_depth)))
        return cells

    def validate(self):
        for name, spec in self.__dataclass_fields__.items():
            value = getattr(self, name)
            if spec.type in (int, "int"):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise InputError(f"mosque plan: {name} must be an integer, got {value!r}")
            else:
                # a NaN azimuth rotated the hall's root by NaN; a NaN height passed every comparison
                checks.finite(f"mosque plan: {name}", value)

        def positive(name):
            checks.positive(f"mosque plan: {name}", getattr(self, name), high=MAX_HALL_LENGTH_M, unit=" m")
        checks.count("mosque plan: naves", self.naves, high=MAX_NAVES)
        checks.count("mosque plan: total_bays", self.total_bays, high=MAX_BAYS)
        checks.in_range("mosque plan: qibla_azimuth_deg", self.qibla_azimuth_deg, -360.0, 360.0)
        for name in ("axial_width", "nave_width", "bay_depth", "column_height", "pier_height",
                     "roof_height", "wall_thickness", "mihrab_width", "mihrab_depth", "mihrab_height"):
            positive(name)
        if self.naves < 3 or self.naves % 2 == 0:
            raise InputError(f"mosque plan: naves must be odd and >= 3 (an axial nave in the middle), got {self.naves}")
        if not (9.0 <= self.roof_height <= 12.0):
            raise InputError(f"mosque plan: roof_height must be in [9, 12] m, got {self.roof_height}")
        if self.arcade_top + 0.5 * self.bay_depth + 0.3 > self.roof_height:
            raise InputError(f"mosque plan: column_height + pier_height + upper arch ({self.arcade_top + 0.5 * self.bay_depth + 0.3:.2f} m) must stay below roof_height ({self.roof_height} m)")
        if self.bay_depth < 2.0:
            raise InputError(f"mosque plan: bay_depth must be >= 2 m for the arches to fit, got {self.bay_depth}")
        if self.total_bays < 1:
            raise InputError(f"mosque plan: total_bays must be >= 1, got {self.total_bays}")
        if not (0 <= self.first_nave <= self.last_nave < self.naves):
            raise InputError(f"mosque plan: naves section {self.first_nave}-{self.last_nave} must lie in 0-{self.naves - 1}")
        if self.bays < 1 or self.first_bay < 0 or self.first_bay + self.bays > self.total_bays:
            raise InputError(f"mosque plan: bays section {self.first_bay}..{self.first_bay + self.bays - 1} must lie in 0..{self.total_bays - 1}")
        if self.mihrab_depth <= self.wall_thickness:
            raise InputError(f"mosque plan: mihrab_depth ({self.mihrab_depth}) must exceed wall_thickness ({self.wall_thickness})")
        if not (1 <= self.maqsura_naves <= self.naves and self.maqsura_naves % 2 == 1):
            raise InputError(f"mosque plan: maqsura_naves must be odd and <= naves, got {self.maqsura_naves}")
        if not (1 <= self.maqsura_bays <= self.total_bays):
            raise InputError(f"mosque plan: maqsura_bays must be in 1..total_bays, got {self.maqsura_bays}")
        return self

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        if not isinstance(data, dict):
            raise InputError(f"mosque plan: expected a JSON object, got {type(data).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise InputError(f"mosque plan: unknown keys {sorted(unknown)}")
        return cls(**data).validate()


def parse_range(text, name):
    """'4-6' or '5' → (4, 6) / (5, 5); a clear InputError otherwise."""
    try:
        parts = [int(p) for p in str(text).split("-")]
    except ValueError:
        raise InputError(f"{name}: expected N or A-B (integers), got {text!r}") from None
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2 or parts[0] > parts[1]:
        raise InputError(f"{name}: expected N or A-B with A <= B, got {text!r}")
    return parts[0], parts[1]


def plan_for_section(section="full", naves=None, bays=None, first_bay=None, total_bays=None, **overrides):
    """A validated plan for a named section, optionally narrowed.

    ``full``: every nave, every bay (default 11 naves × 12 bays);
    ``maqsura``: the 3 naves of the maqsura, 4 bays from the qibla wall;
    ``test``: the axial nave and its eastern neighbour, 2 bays from the qibla wall
    (a few seconds to build and render, for tests).
    ``naves`` is "A-B" (0-based, inclusive), ``bays`` a count, ``first_bay`` the
    first bay (0 = at the qibla wall).
    """
    if section not in SECTIONS:
        raise InputError(f"section: expected one of {', '.join(SECTIONS)}, got {section!r}")
    plan = HallPlan(**overrides)
    if total_bays is not None:
        plan.total_bays = int(total_bays)
    axial = plan.axial_nave
    if section == "full":
        plan.first_nave, plan.last_nave, plan.first_bay, plan.bays = 0, plan.naves - 1, 0, plan.total_bays
    elif section == "maqsura":
        first, last, _ = plan.maqsura_range()
        plan.first_nave, plan.last_nave, plan.first_bay, plan.bays = first, last, 0, min(plan.maqsura_bays + 1, plan.total_bays)
    else:
        plan.first_nave, plan.last_nave, plan.first_bay, plan.bays = axial, axial + 1, 0, 2
    if naves is not None:
        plan.first_nave, plan.last_nave = parse_range(naves, "naves")
    if first_bay is not None:
        plan.first_bay = int(first_bay)
    if bays is not None:
        plan.bays = int(bays)
    elif section == "full":
        plan.bays = plan.total_bays - plan.first_bay
    return plan.validate()
