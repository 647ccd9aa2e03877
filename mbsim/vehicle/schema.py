"""The vehicle file and the road file, each described once (types, bounds, units, defaults).

These :class:`msgspec.Struct` trees are the file vocabulary: :func:`bushride.schema.decode`
validates a parsed TOML document against them strictly (a number given as a string or a boolean
is an error, unknown keys are errors, every number is bounded so NaN and infinities are refused),
and ``python -m bushride.formats`` renders them as ``docs/keys/{vehicle,road}.md`` and
``docs/schemas/{vehicle,road}.schema.json``. :mod:`mbsim.vehicle.data` and
:mod:`mbsim.vehicle.road` turn a decoded file into the model's frozen dataclasses and make the
checks that need more than one table (layout against hardpoints, bumps against each other,
stiffness tables on disk).

Units SI. Positions in the vehicle frame (ISO 8855: x forward, y left, z up; origin on the ground
below the centre of the front axle at design ride height), left side; the right side is the
mirror image ``y → −y``. Bounds are physical: a passenger car's parts, not any finite number.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from msgspec import Meta, Struct, field

from bushride.schema import field_error
from bushride.table import ROTATION_CASES, TRANSLATION_CASES


class _Table(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A TOML table: unknown keys are errors, every key by name."""


def _num(lo: float | None, hi: float, text: str, *, gt: bool = True) -> object:
    bound = {"gt" if gt else "ge": lo} if lo is not None else {}
    return Annotated[float, Meta(**bound, le=hi, description=text)]


Coordinate = Annotated[float, Meta(ge=-10.0, le=10.0, description="m, vehicle frame")]
Point = tuple[Coordinate, Coordinate, Coordinate]
"""3 numbers, m, vehicle frame (x forward, y left, z up), left side, each within ±10 m."""
Moment = Annotated[float, Meta(gt=0.0, le=1.0e4, description="kg m²")]
Mass = _num(0.0, 5000.0, "kg")
Name = Annotated[str, Meta(min_length=1, max_length=100, description="label")]


# --- vehicle file --------------------------------------------------------------------------------

class VehicleTable(_Table):
    name: Name
    gravity: _num(0.0, 30.0, "m/s², acts along −z")
    driven_axle: Annotated[Literal["front", "rear"], Meta(description="axle carrying the drive torque")]


class Part(_Table):
    mass: Mass
    com: Annotated[Point, Meta(description="[x, y, z] of the centre of mass, m, vehicle frame, each within ±10")]
    inertia: Annotated[tuple[Moment, Moment, Moment],
                       Meta(description="[I_xx, I_yy, I_zz] principal moments about the CoM, kg m², axes of the vehicle frame, each in (0, 1e4]")]


class Layout(_Table):
    wheelbase: _num(0.5, 6.0, "m; = −rear.hardpoints.wheel_centre[0]")
    front_track: _num(0.5, 3.0, "m; = 2 × front.hardpoints.wheel_centre[1]")
    rear_track: _num(0.5, 3.0, "m; = 2 × rear.hardpoints.wheel_centre[1]")


class FrontHardpoints(_Table):
    wheel_centre: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), wheel centre at design ride height")]
    lca_front_pivot: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), lower-arm front pivot on the body (RB1)")]
    lca_rear_pivot: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), lower-arm rear pivot on the body (RB2)")]
    ball_joint: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), lower ball joint arm–knuckle (SB)")]
    strut_top: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), strut top mount on the body")]
    strut_lower: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), strut tube base on the knuckle")]
    tierod_inner: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), rack end (steering held fixed)")]
    tierod_outer: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), steering arm on the knuckle")]
    arb_link: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), anti-roll-bar drop link on the strut")]


class Wheel(_Table):
    mass: _num(0.0, 200.0, "kg, wheel + tyre + brake")
    spin_inertia: _num(0.0, 100.0, "kg m², about the spin axis")
    tilt_inertia: _num(0.0, 100.0, "kg m², about a diameter")


class Spring(_Table):
    rate: _num(0.0, 1.0e7, "N/m")
    free_length: _num(0.0, 3.0, "m")


Velocity = Annotated[float, Meta(ge=-20.0, le=20.0, description="m/s")]
Force = Annotated[float, Meta(ge=-1.0e6, le=1.0e6, description="N")]


class Damper(_Table):
    velocity: Annotated[list[Velocity], Meta(min_length=2, max_length=1000, description=(
        "m/s, extension rate (+ = rebound), strictly increasing"))]
    force: Annotated[list[Force], Meta(min_length=2, max_length=1000, description=(
        "N, force at each velocity (piecewise linear), as many values as velocity"))]

    def __post_init__(self):
        if any(b <= a for a, b in zip(self.velocity, self.velocity[1:])):
            raise ValueError(field_error("velocity", "must be strictly increasing"))
        if len(self.force) != len(self.velocity):
            raise ValueError(field_error("force", f"needs as many values as velocity "
                                                  f"({len(self.velocity)})"))


class BumpStop(_Table):
    bump_clearance: _num(0.0, 0.5, "m of compression from the design length")
    rebound_clearance: _num(0.0, 0.5, "m of extension from the design length")
    stiffness: _num(0.0, 1.0e8, "N/m")


class AntiRollBar(_Table):
    diameter: _num(0.0, 0.1, "m")
    active_length: _num(0.0, 3.0, "m, length in torsion")
    shear_modulus: _num(0.0, 1.0e12, "Pa")
    arm_length: _num(0.0, 1.0, "m")
    damping: _num(0.0, 1.0e5, "N m s/rad", gt=False)


class Front(_Table):
    hardpoints: FrontHardpoints
    lower_arm: Part
    knuckle: Part
    strut_rod: Part
    wheel: Wheel
    spring: Spring
    damper: Damper
    bump_stop: BumpStop
    anti_roll_bar: AntiRollBar


class RearHardpoints(_Table):
    wheel_centre: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), wheel centre at design ride height")]
    pivot: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), trailing-arm pivot on the body (RB3)")]
    spring_lower: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), spring seat on the arm")]
    spring_upper: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), spring seat on the body")]
    damper_lower: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), damper mount on the arm")]
    damper_upper: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), damper mount on the body")]
    pivot_axis: Annotated[tuple[Coordinate, Coordinate, Coordinate],
                          Meta(description="[x, y, z] direction of the common pivot axis (non-zero, each within ±10; normalised)")]

    def __post_init__(self):
        if not any(self.pivot_axis):
            raise ValueError(field_error("pivot_axis", "must be a non-zero vector"))


class Beam(_Table):
    centre: Annotated[Point, Meta(description="[x, y, z], m (each within ±10), on the pivot axis")]
    torsional_stiffness: _num(0.0, 1.0e7, "N m/rad of relative arm rotation")
    torsional_damping: _num(0.0, 1.0e5, "N m s/rad", gt=False)
    translational_stiffness: _num(0.0, 1.0e10, "N/m")
    bending_stiffness: _num(0.0, 1.0e9, "N m/rad")
    stiffness_damping: _num(0.0, 1.0, "s, stiffness-proportional damping b", gt=False)


class Rear(_Table):
    hardpoints: RearHardpoints
    trailing_arm: Part
    wheel: Wheel
    spring: Spring
    damper: Damper
    bump_stop: BumpStop
    beam: Beam


MF_KEYS = ("radius", "vertical_stiffness", "vertical_damping", "friction", "rolling_resistance",
           "cornering_stiffness", "slip_stiffness", "shape_lateral", "shape_longitudinal")
"""The tyre keys a ``.tir`` file gives instead (:mod:`mbsim.vehicle.tirfile`)."""


class Tire(_Table, kw_only=True):
    file: Annotated[str | None, Meta(description=(
        "tyre property file (.tir, MF 5.2; path relative to the vehicle file): gives radius, "
        "the vertical stiffness and damping, friction, rolling resistance, the slip and "
        "cornering stiffnesses and the shape factors, which are then not keys here"))] = None
    radius: _num(0.1, 1.0, "m, unloaded (required unless file)") | None = None
    vertical_stiffness: _num(0.0, 1.0e7, "N/m (required unless file)") | None = None
    vertical_damping: _num(0.0, 1.0e5, "N s/m (required unless file)", gt=False) | None = None
    damping_ramp: _num(0.0, 0.05, "m: damping fades in over this deflection")
    envelope_half_length: _num(0.0, 1.0, "m, half length of the enveloping window")
    samples: Annotated[int, Meta(ge=3, le=201, description="road samples across the window")]
    friction: _num(0.0, 3.0, "peak friction coefficient (required unless file)") | None = None
    rolling_resistance: _num(0.0, 0.1, "rolling-resistance coefficient (required unless file)",
                             gt=False) | None = None
    cornering_stiffness: _num(0.0, 100.0, "1/rad, C_alpha / F_z (required unless file)") | None = None
    slip_stiffness: _num(0.0, 200.0, "C_kappa / F_z (required unless file)") | None = None
    shape_lateral: _num(0.0, 3.0, "Magic Formula C_y (required unless file)") | None = None
    shape_longitudinal: _num(0.0, 3.0, "Magic Formula C_x (required unless file)") | None = None
    low_speed: _num(0.0, 10.0, "m/s: slip denominators never below this")

    def __post_init__(self):
        given = [k for k in MF_KEYS if getattr(self, k) is not None]
        if self.file is not None and given:
            raise ValueError(field_error(given[0], "is given by the tyre property file 'file'; "
                                                   "give one or the other"))
        if self.file is None and len(given) < len(MF_KEYS):
            missing = next(k for k in MF_KEYS if getattr(self, k) is None)
            raise ValueError(field_error(missing, "is required (or give a tyre property file "
                                                  "'file')"))


class Tires(_Table):
    front: Tire
    rear: Tire


class Drive(_Table):
    time_constant: _num(0.0, 100.0, "s, speed-error decay time of the drive loop")


Case = Literal[TRANSLATION_CASES + ROTATION_CASES]
TABLE = "stiffness table file (path relative to the vehicle file)"


class _Law(_Table):
    """A bushing law: ``{ table = "path" [, case = "..."] }`` or ``{ stiffness = k }``; a table
    case must move as the component does (``MOTION``: its cases, their unit)."""

    MOTION: ClassVar[tuple[str, tuple[str, ...], str]]

    def __post_init__(self):
        if (self.stiffness is None) == (self.table is None):
            raise ValueError(field_error("stiffness" if self.stiffness is not None else "table",
                                         "give exactly one of 'stiffness' (linear) or 'table'"))
        if self.case is not None and self.table is None:
            raise ValueError(field_error("case", "needs a 'table'"))
        motion, cases, unit = self.MOTION
        if self.case is not None and self.case not in cases:
            raise ValueError(field_error("case", f"moves the other way: this component is a "
                                                 f"{motion} ({unit}); valid: {', '.join(cases)}"))


class TranslationLaw(_Law):
    """A law of a translation component (radial, axial): deformation in m, force in N."""

    MOTION: ClassVar = ("translation", TRANSLATION_CASES, "m")
    table: Annotated[str, Meta(min_length=1, description=TABLE)] | None = None
    case: Annotated[Case, Meta(description=(
        f"load case of the table, a translation (m): {', '.join(TRANSLATION_CASES)}; default: "
        f"the component's name, spherical for SB"))] | None = None
    stiffness: _num(0.0, 1.0e10, "N/m, linear law") | None = None


class RotationLaw(_Law):
    """A law of a rotation component (angular): deformation in rad, moment in N m."""

    MOTION: ClassVar = ("rotation", ROTATION_CASES, "rad")
    table: Annotated[str, Meta(min_length=1, description=TABLE)] | None = None
    case: Annotated[Case, Meta(description=(
        f"load case of the table, a rotation (rad): {', '.join(ROTATION_CASES)}; default: "
        f"conical"))] | None = None
    stiffness: _num(0.0, 1.0e8, "N m/rad, linear law") | None = None


Damping = _num(0.0, 1.0, "s, stiffness-proportional damping factor b", gt=False)


SIX_TABLE = ("six-component stiffness table (x, y, z, rx, ry, rz; docs/stiffness-table.md), "
             "path relative to the vehicle file: the bushing becomes a general bushing with these "
             "six laws; instead of the component keys")
ORIENTATION = ("rad, with table: angle about the bushing axis from the reference direction to "
               "the bushing's x axis (the part's x, e.g. its void direction), left side; "
               "docs/vehicle.md#six-component-bushings")
Orientation = _num(-6.3, 6.3, ORIENTATION, gt=False)


class _Bushing(_Table):
    """A bushing given by the paper's component laws (``PAPER``) or by a six-component table
    and its ``orientation`` (and, for a part without a hardpoint axis, ``axis``)."""

    PAPER: ClassVar[tuple[str, ...]]
    SIX: ClassVar[tuple[str, ...]] = ("table", "orientation")

    def __post_init__(self):
        paper = [k for k in self.PAPER if getattr(self, k) is not None]
        six = [k for k in self.SIX if getattr(self, k) is not None]
        if self.table is None:
            if six:
                raise ValueError(field_error(six[0], "needs 'table' (a six-component table)"))
            missing = [k for k in self.PAPER if getattr(self, k) is None]
            if missing:
                raise ValueError(field_error(missing[0], (
                    f"is missing: give {', '.join(self.PAPER)}, or a six-component 'table' with "
                    f"{', '.join(self.SIX[1:])}")))
            return
        if paper:
            raise ValueError(field_error(paper[0], (
                "give the components or a six-component 'table', not both")))
        missing = [k for k in self.SIX if getattr(self, k) is None]
        if missing:
            raise ValueError(field_error(missing[0], "is missing (a six-component 'table' needs "
                                         f"{', '.join(self.SIX[1:])})"))


PAPER_LAW = "the paper's {} law; required unless 'table' is given"


class RevoluteBushing(_Bushing, kw_only=True):
    PAPER: ClassVar = ("radial", "axial", "angular")
    radial: Annotated[TranslationLaw, Meta(description=PAPER_LAW.format("radial"))] | None = None
    axial: Annotated[TranslationLaw, Meta(description=PAPER_LAW.format("axial"))] | None = None
    angular: Annotated[RotationLaw, Meta(description=PAPER_LAW.format("angular (tilt)"))] \
        | None = None
    table: Annotated[str, Meta(min_length=1, description=SIX_TABLE)] | None = None
    orientation: Orientation | None = None
    damping: Damping


class SphericalBushing(_Bushing, kw_only=True):
    PAPER: ClassVar = ("radial",)
    SIX: ClassVar = ("table", "orientation", "axis")
    radial: Annotated[TranslationLaw, Meta(description=PAPER_LAW.format("radial"))] | None = None
    table: Annotated[str, Meta(min_length=1, description=SIX_TABLE)] | None = None
    orientation: Orientation | None = None
    axis: Annotated[tuple[Coordinate, Coordinate, Coordinate], Meta(description=(
        "with table (required there): the bushing axis (any length > 0), vehicle frame, left "
        "side"))] | None = None
    damping: Damping

    def __post_init__(self):
        super().__post_init__()
        if self.axis is not None and not any(self.axis):
            raise ValueError(field_error("axis", "must be a non-zero vector"))


class Bushings(_Table):
    RB1: Annotated[RevoluteBushing, Meta(description="front lower-arm front pivot")]
    RB2: Annotated[RevoluteBushing, Meta(description="front lower-arm rear pivot")]
    RB3: Annotated[RevoluteBushing, Meta(description="torsion-beam trailing-arm pivots")]
    SB: Annotated[SphericalBushing, Meta(description="front lower ball joint")]


class VehicleFile(_Table):
    """A vehicle file: every key is required (no silent physical defaults)."""

    vehicle: Annotated[VehicleTable, Meta(description="name, gravity, driven axle")]
    chassis: Annotated[Part, Meta(description="sprung body")]
    layout: Annotated[Layout, Meta(description="wheelbase and tracks (checked against the wheel centres)")]
    front: Annotated[Front, Meta(description="McPherson front axle, left side")]
    rear: Annotated[Rear, Meta(description="torsion-beam rear axle, left side")]
    tire: Annotated[Tires, Meta(description="tyre parameters per axle")]
    drive: Annotated[Drive, Meta(description="drive-torque speed loop")]
    bushing: Annotated[Bushings, Meta(description="bushings of the bushing variant")]


# --- road file -----------------------------------------------------------------------------------

MIN_APPROACH = 1.0
"""m: the first bump starts at least this far ahead of the front axle's start (flat approach)."""
MAX_ROAD_LENGTH = 5000.0
"""m: longest road (with the slowest speed, 1 km/h, a ride of at most 5 h of simulated time)."""


class Settling(_Table):
    """When a ride may end before its distance limit: once the rear axle has left the last bump,
    at the first time the chassis rates have stayed below these thresholds for ``hold`` s."""

    vertical_velocity: _num(0.0, 1.0, "m/s, bound on the chassis vertical velocity (absolute value, global z)")
    pitch_rate: _num(0.0, 1.0, "rad/s, bound on the chassis pitch rate (absolute value, body y axis)")
    roll_rate: _num(0.0, 1.0, "rad/s, bound on the chassis roll rate (absolute value, body x axis)")
    hold: _num(0.0, 10.0, "s the bounds must hold without a break")


class RoadTable(_Table):
    name: Name
    length: _num(0.0, MAX_ROAD_LENGTH, "m, last x of the road")
    settling_distance: _num(0.0, MAX_ROAD_LENGTH, (
        "m the rear axle travels past the last bump before the ride ends (with [road.settling]: "
        "at the latest)"), gt=False)
    lateral_ramp: _num(0.0, 1.0, (
        "m, lateral fade-out width of every bump, and of a profile's lateral slope beyond its "
        "outer tracks"))
    settling: Annotated[Settling, Meta(description=(
        "settling criterion that may end the ride earlier; none: run the whole settling "
        "distance"))] | None = None


class BumpTable(_Table):
    x_start: Annotated[float, Meta(ge=MIN_APPROACH, le=MAX_ROAD_LENGTH, description=(
        "m, start of the bump (the front axle starts at x = 0; flat approach ≥ 1 m)"))]
    length: _num(0.0, 100.0, "m, along x")
    height: Annotated[float, Meta(ge=-0.3, le=0.3, description="m, peak height (negative: a dip)")]
    y_min: Annotated[float, Meta(ge=-20.0, le=20.0, description="m, full-height band from")]
    y_max: Annotated[float, Meta(ge=-20.0, le=20.0, description="m, full-height band to")]

    def __post_init__(self):
        if not self.y_max > self.y_min:
            raise ValueError(field_error("y_max", f"must exceed y_min = {self.y_min!r}"))


MAX_PROFILE_SAMPLES = 10_000_000
"""Most samples of a random profile per track (length/resolution)."""


def _whole_steps(value: float, step: float) -> bool:
    """True if ``value`` (m) is a whole number of ``step`` (m), to 1e-9 of a step."""
    return abs(value / step - round(value / step)) <= 1e-9 * max(1.0, value / step)


class ProfileTable(_Table, kw_only=True):
    """An ISO 8608 random profile on two wheel tracks (``mbsim.vehicle.iso8608``)."""

    kind: Annotated[Literal["iso8608"], Meta(description="profile model")]
    class_: Annotated[Literal["A", "B", "C", "D", "E", "F", "G", "H"], Meta(description=(
        "ISO 8608 class: G_d(n0) = the geometric mean of its band, 16e-6 m³ x 4^k for the "
        "k-th letter (A = 16e-6, C = 256e-6); give class or gd0"))] | None = field(
        default=None, name="class")
    gd0: _num(0.0, 1.0, "m³, G_d(n0) at n0 = 0.1 cycles/m; give class or gd0") | None = None
    waviness: Annotated[float, Meta(ge=1.0, le=4.0, description=(
        "w in G_d(n) = G_d(n0) (n/n0)^(-w)"))] = 2.0
    start: Annotated[float, Meta(ge=MIN_APPROACH, le=MAX_ROAD_LENGTH, description=(
        "m, x where the class section begins (the fade-in ends); start − taper ≥ 1"))]
    length: _num(0.0, MAX_ROAD_LENGTH, "m, length of the class section (the period of the profile)")
    resolution: _num(0.0, 1.0, (
        "m, sample spacing; length and taper whole multiples of it, length ≥ 8 resolutions"))
    taper: Annotated[float, Meta(ge=0.0, le=100.0, description=(
        "m, half-cosine fade-in before start and fade-out after start + length (the periodic "
        "profile continued); 0: none"))] = 5.0
    seed: Annotated[int, Meta(ge=0, le=2**63 - 1, description=(
        "seed (< 2^63) of numpy's PCG64 generator of the phases (same seed, same profile)"))]
    tracks: Annotated[tuple[Coordinate, Coordinate], Meta(description=(
        "[y_left, y_right], m, lateral positions of the two wheel tracks, y_left > y_right, "
        "each within ±10"))] = (0.74, -0.74)
    coherence: Annotated[Literal["independent", "identical", "correlated", "isotropic"], Meta(
        description=(
            "independent: the tracks' phases are independent draws; identical: one profile on "
            "both tracks; correlated: the right track's phases are the left's turned at random, "
            "so that the tracks' expected coherence is 'correlation' at every spatial frequency; "
            "isotropic: the same with the coherence of an isotropic surface, falling with "
            "spatial frequency and the tracks' spacing (docs/vehicle.md#random-profiles-iso-8608)"))] \
        = "independent"
    correlation: Annotated[float, Meta(ge=0.0, le=1.0, description=(
        "–, coherence of the two tracks with coherence = 'correlated' (only then)"))] | None = None

    def __post_init__(self):
        if (self.class_ is None) == (self.gd0 is None):
            raise ValueError(field_error("class" if self.class_ is not None else "gd0",
                                         "give exactly one of 'class' (A-H) or 'gd0' (m³)"))
        if not self.tracks[0] > self.tracks[1]:
            raise ValueError(field_error("tracks", "y_left (first) must exceed y_right (second)"))
        if (self.coherence == "correlated") != (self.correlation is not None):
            raise ValueError(field_error("correlation", "give it with coherence = 'correlated', "
                                                        "and only then"))
        if self.resolution * 8 > self.length:
            raise ValueError(field_error("resolution", f"must be at most length/8 = "
                                                       f"{self.length / 8:g} m"))
        if self.length / self.resolution > MAX_PROFILE_SAMPLES:
            raise ValueError(field_error("resolution", f"gives more than {MAX_PROFILE_SAMPLES} "
                                                       f"samples over length = {self.length:g} m"))
        if not _whole_steps(self.length, self.resolution):
            raise ValueError(field_error("length", f"must be a whole multiple of resolution = "
                                                   f"{self.resolution:g} m"))
        if not _whole_steps(self.taper, self.resolution):
            raise ValueError(field_error("taper", f"must be a whole multiple of resolution = "
                                                  f"{self.resolution:g} m"))
        if self.start - self.taper < MIN_APPROACH:
            raise ValueError(field_error("start", f"start − taper must be ≥ {MIN_APPROACH:g} m "
                                                  f"(flat approach; taper = {self.taper:g} m)"))


class RoadFile(_Table):
    road: RoadTable
    bump: Annotated[list[BumpTable], Meta(max_length=10000, description=(
        "half-cosine bumps z = h/2 (1 − cos 2π(x − x_start)/length)"))] = []
    profile: Annotated[ProfileTable, Meta(description=(
        "random profile whose height adds to the bumps' (docs/vehicle.md)"))] | None = None
