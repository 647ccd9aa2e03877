"""Vehicle data file (TOML) → frozen dataclasses, validated at load time.

Units SI; positions in the vehicle frame (ISO 8855: x forward, y left, z up; origin on the ground
below the centre of the front axle at design ride height); hardpoints of the left side (the
right side is the mirror image ``y → −y``). The schema is :data:`SCHEMA` (documented in
``docs/vehicle.md``); every key is required, unknown keys are errors, and every error names the
file and the key. Bushing laws are ``{ table = "path" [, case = "..."] }`` (path relative to the
vehicle file; default case from :data:`mbsim.bushings.DEFAULT_TABLE_CASE`) or
``{ stiffness = k }`` (linear).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushride.table import StiffnessLaw, TableError, read_table
from mbsim.bushings import COMPONENTS, DEFAULT_TABLE_CASE, BushingType
from mbsim.vehicle.tire import TireParams


class VehicleDataError(ValueError):
    """A vehicle file that cannot be used; the message names the file and the key."""


# kinds: "pos" > 0, "nonneg" >= 0, "num" any finite, "vec3" 3 finite numbers, "vec3pos" 3 positive,
# "str", "int" integer >= 3, "curve" list of finite numbers, "axle" front|rear
TIRE_SCHEMA = {"radius": "pos", "vertical_stiffness": "pos", "vertical_damping": "nonneg",
               "damping_ramp": "pos", "envelope_half_length": "pos", "samples": "int",
               "friction": "pos", "rolling_resistance": "nonneg", "cornering_stiffness": "pos",
               "slip_stiffness": "pos", "shape_lateral": "pos", "shape_longitudinal": "pos",
               "low_speed": "pos"}
PART = {"mass": "pos", "com": "vec3", "inertia": "vec3pos"}
WHEEL = {"mass": "pos", "spin_inertia": "pos", "tilt_inertia": "pos"}
SPRING = {"rate": "pos", "free_length": "pos"}
DAMPER = {"velocity": "curve", "force": "curve"}
STOP = {"bump_clearance": "pos", "rebound_clearance": "pos", "stiffness": "pos"}
FRONT_POINTS = ("wheel_centre", "lca_front_pivot", "lca_rear_pivot", "ball_joint", "strut_top",
                "strut_lower", "tierod_inner", "tierod_outer", "arb_link")
REAR_POINTS = ("wheel_centre", "pivot", "spring_lower", "spring_upper", "damper_lower",
               "damper_upper", "pivot_axis")
SCHEMA = {
    "vehicle": {"name": "str", "gravity": "pos", "driven_axle": "axle"},
    "chassis": PART,
    "layout": {"wheelbase": "pos", "front_track": "pos", "rear_track": "pos"},
    "front.hardpoints": {k: "vec3" for k in FRONT_POINTS},
    "front.lower_arm": PART, "front.knuckle": PART, "front.strut_rod": PART,
    "front.wheel": WHEEL, "front.spring": SPRING, "front.damper": DAMPER, "front.bump_stop": STOP,
    "front.anti_roll_bar": {"diameter": "pos", "active_length": "pos", "shear_modulus": "pos",
                            "arm_length": "pos", "damping": "nonneg"},
    "rear.hardpoints": {k: "vec3" for k in REAR_POINTS},
    "rear.trailing_arm": PART, "rear.wheel": WHEEL, "rear.spring": SPRING, "rear.damper": DAMPER,
    "rear.bump_stop": STOP,
    "rear.beam": {"centre": "vec3", "torsional_stiffness": "pos", "torsional_damping": "nonneg",
                  "translational_stiffness": "pos", "bending_stiffness": "pos",
                  "stiffness_damping": "nonneg"},
    "tire.front": TIRE_SCHEMA, "tire.rear": TIRE_SCHEMA,
    "drive": {"time_constant": "pos"},
}
BUSHING_TYPES = {"RB1": BushingType.REVOLUTE, "RB2": BushingType.REVOLUTE,
                 "RB3": BushingType.REVOLUTE, "SB": BushingType.SPHERICAL}
"""The bushings of the bushing variant (issue §2) and their types; ``<name>_left/_right`` in the model."""


@dataclass(frozen=True)
class Part:
    """A rigid part: mass (kg), CoM (m, vehicle frame), principal inertia about the CoM (kg m²,
    axes parallel to the vehicle frame)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Wheel:
    """Wheel + tyre assembly: mass (kg), inertia about the spin axis and about a diameter (kg m²)."""

    mass: float
    spin_inertia: float
    tilt_inertia: float


@dataclass(frozen=True)
class Spring:
    """Linear coil spring: rate (N/m), free length (m)."""

    rate: float
    free_length: float


@dataclass(frozen=True)
class Damper:
    """Damper law: force (N) at extension rates ``velocity`` (m/s, + = rebound); piecewise linear."""

    velocity: np.ndarray
    force: np.ndarray


@dataclass(frozen=True)
class BumpStop:
    """Bump (compression) and rebound stops: clearances from the design length (m), stiffness (N/m)."""

    bump_clearance: float
    rebound_clearance: float
    stiffness: float


@dataclass(frozen=True)
class AntiRollBar:
    """Torsion bar: ``k_bar = G π d⁴ / (32 L)`` (N m/rad of twist), arms of length ``arm_length``."""

    diameter: float
    active_length: float
    shear_modulus: float
    arm_length: float
    damping: float

    @property
    def bar_rate(self) -> float:
        """Torsional rate of the bar, ``G J / L`` with ``J = π d⁴/32`` (N m/rad)."""
        return self.shear_modulus * math.pi * self.diameter**4 / (32.0 * self.active_length)


@dataclass(frozen=True)
class McPherson:
    """Front McPherson axle (left-side data; right mirrored)."""

    hardpoints: dict[str, np.ndarray]
    lower_arm: Part
    knuckle: Part
    strut_rod: Part
    wheel: Wheel
    spring: Spring
    damper: Damper
    bump_stop: BumpStop
    anti_roll_bar: AntiRollBar


@dataclass(frozen=True)
class Beam:
    """Cross beam of the torsion-beam axle, an elastic element between the arms at ``centre`` (m):
    twist (N m/rad) about the lateral axis, translational (N/m) and bending (N m/rad) stiffness,
    twist damping (N m s/rad) and stiffness-proportional damping b (s) of the stiff components."""

    centre: np.ndarray
    torsional_stiffness: float
    torsional_damping: float
    translational_stiffness: float
    bending_stiffness: float
    stiffness_damping: float


@dataclass(frozen=True)
class TorsionBeam:
    """Rear torsion-beam axle (left-side data; right mirrored)."""

    hardpoints: dict[str, np.ndarray]
    trailing_arm: Part
    wheel: Wheel
    spring: Spring
    damper: Damper
    bump_stop: BumpStop
    beam: Beam


@dataclass(frozen=True)
class BushingSpec:
    """One bushing of the bushing variant: type, a law per component, damping factor b (s)."""

    name: str
    kind: BushingType
    laws: dict[str, StiffnessLaw]
    damping: float
    sources: dict[str, str]


@dataclass(frozen=True)
class Vehicle:
    """A complete vehicle data set."""

    name: str
    source: str
    gravity: float
    driven_axle: str
    chassis: Part
    wheelbase: float
    front_track: float
    rear_track: float
    front: McPherson
    rear: TorsionBeam
    tires: dict[str, TireParams]
    drive_time_constant: float
    bushings: dict[str, BushingSpec]

    @property
    def total_mass(self) -> float:
        """Mass of the whole car (kg): chassis + 2 × every corner part."""
        f, r = self.front, self.rear
        corner = (f.lower_arm.mass + f.knuckle.mass + f.strut_rod.mass + f.wheel.mass
                  + r.trailing_arm.mass + r.wheel.mass)
        return self.chassis.mass + 2.0 * corner


def _value(src, key, value, kind):
    bad = lambda what: VehicleDataError(f"{src}: key '{key}' must be {what}, got {value!r}")
    finite = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if kind == "str":
        if not isinstance(value, str) or not value:
            raise bad("a non-empty string")
        return value
    if kind == "axle":
        if value not in ("front", "rear"):
            raise bad("'front' or 'rear'")
        return value
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool) or value < 3:
            raise bad("an integer >= 3")
        return value
    if kind in ("vec3", "vec3pos"):
        if not isinstance(value, list) or len(value) != 3 or not all(finite(v) for v in value):
            raise bad("a list of 3 finite numbers (m or SI)")
        if kind == "vec3pos" and min(value) <= 0:
            raise bad("3 positive numbers")
        return np.array(value, dtype=float)
    if kind == "curve":
        if not isinstance(value, list) or len(value) < 2 or not all(finite(v) for v in value):
            raise bad("a list of at least 2 finite numbers")
        return np.array(value, dtype=float)
    if not finite(value):
        raise bad("a finite number (SI units)")
    if kind == "pos" and not value > 0:
        raise bad("> 0")
    if kind == "nonneg" and value < 0:
        raise bad(">= 0")
    return float(value)


def _section(doc, src, dotted):
    node = doc
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise VehicleDataError(f"{src}: missing table '[{dotted}]'")
        node = node[part]
    if not isinstance(node, dict):
        raise VehicleDataError(f"{src}: key '{dotted}' must be a table")
    schema = SCHEMA[dotted]
    extra = sorted(set(node) - set(schema))
    if extra:
        raise VehicleDataError(f"{src}: unknown key '{dotted}.{extra[0]}'; valid keys: "
                               f"{', '.join(schema)}")
    out = {}
    for key, kind in schema.items():
        if key not in node:
            raise VehicleDataError(f"{src}: missing key '{dotted}.{key}'")
        out[key] = _value(src, f"{dotted}.{key}", node[key], kind)
    return out


def _check_tables(doc, src):
    """Unknown top-level or nested tables are errors, listing the valid ones."""
    nested = {"front", "rear", "tire"}
    valid_top = sorted({s.split(".")[0] for s in SCHEMA} | {"bushing"})
    for key in doc:
        if key not in valid_top:
            raise VehicleDataError(f"{src}: unknown key '{key}'; valid keys: {', '.join(valid_top)}")
    for group in nested:
        valid = sorted(s.split(".", 1)[1] for s in SCHEMA if s.startswith(group + "."))
        for key in doc.get(group, {}):
            if key not in valid:
                raise VehicleDataError(f"{src}: unknown key '{group}.{key}'; valid keys: "
                                       f"{', '.join(valid)}")


def _damper(src, key, d):
    if d["velocity"].shape != d["force"].shape:
        raise VehicleDataError(f"{src}: key '{key}.force' must have as many values as '{key}.velocity'")
    if np.any(np.diff(d["velocity"]) <= 0):
        raise VehicleDataError(f"{src}: key '{key}.velocity' must be strictly increasing")
    return Damper(d["velocity"], d["force"])


def _law(src, base, key, kind, component, entry):
    where = f"bushing.{key}.{component}"
    if not isinstance(entry, dict):
        raise VehicleDataError(f"{src}: key '{where}' must be {{ stiffness = k }} or {{ table = \"path\" }}")
    extra = sorted(set(entry) - {"stiffness", "table", "case"})
    if extra:
        raise VehicleDataError(f"{src}: unknown key '{where}.{extra[0]}'; valid keys: stiffness, table, case")
    if ("stiffness" in entry) == ("table" in entry):
        raise VehicleDataError(f"{src}: key '{where}' needs exactly one of 'stiffness' or 'table'")
    if "stiffness" in entry:
        k = _value(src, where + ".stiffness", entry["stiffness"], "pos")
        return StiffnessLaw.linear(k), f"linear {k:g}"
    path = base / str(entry["table"])
    case = entry.get("case", DEFAULT_TABLE_CASE[(kind, component)])
    try:
        return read_table(path).law(case), f"{path}:{case}"
    except TableError as exc:
        raise VehicleDataError(f"{src}: key '{where}.table': {exc}") from None
    except KeyError as exc:
        raise VehicleDataError(f"{src}: key '{where}.case': {exc.args[0]}") from None


def _bushings(doc, src, base):
    table = doc.get("bushing")
    if not isinstance(table, dict):
        raise VehicleDataError(f"{src}: missing table '[bushing]' (RB1, RB2, RB3, SB)")
    out = {}
    for name, kind in BUSHING_TYPES.items():
        if name not in table:
            raise VehicleDataError(f"{src}: missing table '[bushing.{name}]'")
        entry = table[name]
        valid = COMPONENTS[kind] + ("damping",)
        extra = sorted(set(entry) - set(valid))
        if extra:
            raise VehicleDataError(f"{src}: unknown key 'bushing.{name}.{extra[0]}'; valid keys: "
                                   f"{', '.join(valid)}")
        laws, sources = {}, {}
        for component in COMPONENTS[kind]:
            if component not in entry:
                raise VehicleDataError(f"{src}: missing key 'bushing.{name}.{component}'")
            laws[component], sources[component] = _law(src, base, name, kind, component, entry[component])
        if "damping" not in entry:
            raise VehicleDataError(f"{src}: missing key 'bushing.{name}.damping'")
        damping = _value(src, f"bushing.{name}.damping", entry["damping"], "nonneg")
        out[name] = BushingSpec(name, kind, laws, damping, sources)
    extra = sorted(set(table) - set(BUSHING_TYPES))
    if extra:
        raise VehicleDataError(f"{src}: unknown key 'bushing.{extra[0]}'; valid keys: "
                               f"{', '.join(BUSHING_TYPES)}")
    return out


def vehicle_from_dict(doc: dict, source: str = "<vehicle>", base: Path | None = None) -> Vehicle:
    """Validate a parsed vehicle document; table paths are relative to ``base``."""
    src = source
    base = Path(".") if base is None else base
    _check_tables(doc, src)
    s = {name: _section(doc, src, name) for name in SCHEMA}
    part = lambda d: Part(d["mass"], d["com"], d["inertia"])
    wheel = lambda d: Wheel(d["mass"], d["spin_inertia"], d["tilt_inertia"])
    stop = lambda d: BumpStop(d["bump_clearance"], d["rebound_clearance"], d["stiffness"])
    axis = s["rear.hardpoints"]["pivot_axis"]
    if not np.linalg.norm(axis) > 0:
        raise VehicleDataError(f"{src}: key 'rear.hardpoints.pivot_axis' must be a non-zero vector")
    for side, track in (("front", "front_track"), ("rear", "rear_track")):
        y = s[f"{side}.hardpoints"]["wheel_centre"][1]
        if not np.isclose(2 * y, s["layout"][track], atol=2e-3):
            raise VehicleDataError(f"{src}: key 'layout.{track}' = {s['layout'][track]} disagrees with "
                                   f"2 x {side}.hardpoints.wheel_centre[1] = {2 * y}")
    x_rear = s["rear.hardpoints"]["wheel_centre"][0]
    if not np.isclose(-x_rear, s["layout"]["wheelbase"], atol=2e-3):
        raise VehicleDataError(f"{src}: key 'layout.wheelbase' = {s['layout']['wheelbase']} disagrees "
                               f"with -rear.hardpoints.wheel_centre[0] = {-x_rear}")
    front = McPherson(
        hardpoints=s["front.hardpoints"], lower_arm=part(s["front.lower_arm"]),
        knuckle=part(s["front.knuckle"]), strut_rod=part(s["front.strut_rod"]),
        wheel=wheel(s["front.wheel"]), spring=Spring(**s["front.spring"]),
        damper=_damper(src, "front.damper", s["front.damper"]), bump_stop=stop(s["front.bump_stop"]),
        anti_roll_bar=AntiRollBar(**s["front.anti_roll_bar"]))
    hp = dict(s["rear.hardpoints"])
    hp["pivot_axis"] = axis / np.linalg.norm(axis)
    rear = TorsionBeam(
        hardpoints=hp, trailing_arm=part(s["rear.trailing_arm"]), wheel=wheel(s["rear.wheel"]),
        spring=Spring(**s["rear.spring"]), damper=_damper(src, "rear.damper", s["rear.damper"]),
        bump_stop=stop(s["rear.bump_stop"]), beam=Beam(**s["rear.beam"]))
    tires = {axle: TireParams(**s[f"tire.{axle}"]) for axle in ("front", "rear")}
    v = s["vehicle"]
    return Vehicle(name=v["name"], source=src, gravity=v["gravity"], driven_axle=v["driven_axle"],
                   chassis=part(s["chassis"]), wheelbase=s["layout"]["wheelbase"],
                   front_track=s["layout"]["front_track"], rear_track=s["layout"]["rear_track"],
                   front=front, rear=rear, tires=tires,
                   drive_time_constant=s["drive"]["time_constant"],
                   bushings=_bushings(doc, src, base))


def is_vehicle_file(path: str | os.PathLike) -> bool:
    """True for a readable TOML file with a top-level ``[vehicle]`` table."""
    try:
        return isinstance(tomllib.loads(Path(path).read_text()).get("vehicle"), dict)
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return False


def read_vehicle(path: str | os.PathLike) -> Vehicle:
    """Read and validate a vehicle TOML file; raise :class:`VehicleDataError` naming file and key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise VehicleDataError(f"{path}: vehicle file not found") from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise VehicleDataError(f"{path}: not a readable TOML vehicle file ({exc})") from None
    return vehicle_from_dict(doc, str(path), path.parent)
