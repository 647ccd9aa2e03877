"""The pipeline file (``data/pipeline.toml``) as a frozen, validated configuration.

Everything is checked before any work starts: files that must exist, design variables that must
name a bushing group and component of the vehicle, positive perturbation and tolerances. Errors
name the file, the key and the value (:class:`PipelineConfigError`). Format: the commented
``data/pipeline.toml``; SI units (speeds in m/s).
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

SCHEMES = ("forward", "central")
JOINTS = ("ideal", "bushing")
GROUP_COMPONENTS = {"front": ("radial", "axial", "angular"), "rear": ("radial", "axial", "angular"),
                    "spherical": ("radial",)}
VEHICLE_BUSHINGS = ("RB1", "RB2", "RB3", "SB")
RESPONSES = ("chassis.z", "chassis.az", "chassis.roll_acc", "chassis.roll", "chassis.pitch")


class PipelineConfigError(ValueError):
    """A pipeline file that cannot be run; the message names the file, key and value."""


@dataclass(frozen=True)
class DesignVariable:
    """A stiffness function scaled for sensitivities: ``(group, component)`` of the vehicle."""

    name: str
    group: str
    component: str


@dataclass(frozen=True)
class PipelineConfig:
    """A validated study. Paths are absolute; speeds in m/s; tolerances relative/absolute."""

    source: Path
    bushing_files: dict[str, Path]        # FE bushing name -> bushing TOML
    table_targets: dict[str, str]         # FE bushing name -> vehicle bushing (RB1, ..., SB)
    vehicle: Path
    road: Path
    speeds: tuple[float, ...]
    joints: tuple[str, ...]
    rtol: float
    atol: float
    output_step: float
    sensitivity_speed: float
    perturbation: float
    schemes: tuple[str, ...]
    tolerance_factor: float               # 0: no tolerance study
    responses: tuple[str, ...]
    design_variables: tuple[DesignVariable, ...]
    mesh_override: dict | None = None     # --quick: [mesh] table replacing the bushing files' own
    steps_override: int | None = None
    ride_duration: float | None = None    # s; None: the road's full ride
    quick: bool = False


def load_config(path: str | os.PathLike, quick: bool = False) -> PipelineConfig:
    """Read and validate a pipeline file; ``quick`` applies its ``[quick]`` table."""
    path = Path(path).resolve()
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise PipelineConfigError(f"{path}: pipeline file not found") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise PipelineConfigError(f"{path}: cannot read ({exc})") from None
    check = _Checker(path)
    check.keys("", doc, required=("fe", "ride", "sensitivity"), optional=("quick",))
    fe, ride, sens = doc["fe"], doc["ride"], doc["sensitivity"]
    check.keys("fe.", fe, required=("bushings",), optional=("directory",))
    check.keys("ride.", ride, required=("vehicle", "road", "speeds", "joints"),
               optional=("rtol", "atol", "output_step"))
    check.keys("sensitivity.", sens, required=("speed", "perturbation", "responses",
                                               "design_variables"),
               optional=("schemes", "tolerance_factor"))
    base = path.parent
    directory = base / str(fe.get("directory", "."))
    if not isinstance(fe["bushings"], dict) or not fe["bushings"]:
        check.fail("fe.bushings", fe["bushings"], "must be a non-empty table name = vehicle bushing")
    bushing_files, targets = {}, {}
    for name, target in fe["bushings"].items():
        file = directory / f"{name}.toml"
        if not file.is_file():
            check.fail(f"fe.bushings.{name}", str(file), "bushing file does not exist")
        if target not in VEHICLE_BUSHINGS:
            check.fail(f"fe.bushings.{name}", target, f"valid: {', '.join(VEHICLE_BUSHINGS)}")
        bushing_files[name], targets[name] = file, target
    config = PipelineConfig(
        source=path, bushing_files=bushing_files, table_targets=targets,
        vehicle=check.file("ride.vehicle", base, ride["vehicle"]),
        road=check.file("ride.road", base, ride["road"]),
        speeds=check.speeds("ride.speeds", ride["speeds"]),
        joints=check.choices("ride.joints", ride["joints"], JOINTS),
        rtol=check.positive("ride.rtol", ride.get("rtol", 1e-6)),
        atol=check.positive("ride.atol", ride.get("atol", 1e-8)),
        output_step=check.positive("ride.output_step", ride.get("output_step", 0.002)),
        sensitivity_speed=check.speeds("sensitivity.speed", [sens["speed"]])[0],
        perturbation=check.positive("sensitivity.perturbation", sens["perturbation"], below=1.0),
        schemes=check.choices("sensitivity.schemes", sens.get("schemes", ["forward"]), SCHEMES),
        tolerance_factor=check.fraction("sensitivity.tolerance_factor",
                                        sens.get("tolerance_factor", 0.0)),
        responses=check.choices("sensitivity.responses", sens["responses"], RESPONSES),
        design_variables=check.design_variables(sens["design_variables"]),
    )
    if quick:
        config = _apply_quick(config, doc.get("quick", {}), check)
    return config


def _apply_quick(config: PipelineConfig, quick: dict, check: "_Checker") -> PipelineConfig:
    check.keys("quick.", quick, required=(),
               optional=("mesh", "steps", "ride_duration", "speeds", "schemes", "tolerance_factor",
                         "rtol", "atol"))
    changes = {"quick": True}
    if "mesh" in quick:
        changes["mesh_override"] = dict(quick["mesh"])
    if "steps" in quick:
        changes["steps_override"] = int(check.positive("quick.steps", quick["steps"]))
    if "ride_duration" in quick:
        changes["ride_duration"] = check.positive("quick.ride_duration", quick["ride_duration"])
    if "speeds" in quick:
        changes["speeds"] = check.speeds("quick.speeds", quick["speeds"])
        changes["sensitivity_speed"] = changes["speeds"][0]
    if "schemes" in quick:
        changes["schemes"] = check.choices("quick.schemes", quick["schemes"], SCHEMES)
    if "tolerance_factor" in quick:
        changes["tolerance_factor"] = check.fraction("quick.tolerance_factor",
                                                     quick["tolerance_factor"])
    for key in ("rtol", "atol"):
        if key in quick:
            changes[key] = check.positive(f"quick.{key}", quick[key])
    return replace(config, **changes)


class _Checker:
    """Validation helpers that raise errors naming the file and the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key, value, why):
        raise PipelineConfigError(f"{self.path}: key '{key}' = {value!r}: {why}")

    def keys(self, prefix, table, required, optional=()):
        if not isinstance(table, dict):
            self.fail(prefix.rstrip(".") or "<top>", table, "must be a table")
        for key in required:
            if key not in table:
                raise PipelineConfigError(f"{self.path}: missing key '{prefix}{key}'")
        valid = tuple(required) + tuple(optional)
        for key in table:
            if key not in valid:
                raise PipelineConfigError(f"{self.path}: unknown key '{prefix}{key}'; "
                                          f"valid: {', '.join(valid)}")

    def file(self, key, base, value):
        file = (base / str(value)).resolve()
        if not file.is_file():
            self.fail(key, str(value), f"file {file} does not exist")
        return file

    def positive(self, key, value, below=None):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            self.fail(key, value, "must be a positive number")
        if below is not None and not value < below:
            self.fail(key, value, f"must be below {below}")
        return float(value)

    def fraction(self, key, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
            self.fail(key, value, "must be a number in [0, 1)")
        return float(value)

    def speeds(self, key, values):
        if not isinstance(values, list) or not values:
            self.fail(key, values, "must be a non-empty list of speeds in m/s")
        return tuple(self.positive(key, v) for v in values)

    def choices(self, key, values, valid):
        if not isinstance(values, list) or not values:
            self.fail(key, values, f"must be a non-empty list; valid entries: {', '.join(valid)}")
        for v in values:
            if v not in valid:
                self.fail(key, v, f"valid entries: {', '.join(valid)}")
        return tuple(values)

    def design_variables(self, table):
        if not isinstance(table, dict) or not table:
            self.fail("sensitivity.design_variables", table,
                      "must be a non-empty table name = [group, component]")
        out = []
        for name, pair in table.items():
            key = f"sensitivity.design_variables.{name}"
            if (not isinstance(pair, list) or len(pair) != 2
                    or pair[0] not in GROUP_COMPONENTS or pair[1] not in GROUP_COMPONENTS[pair[0]]):
                valid = "; ".join(f"[{g!r}, {c!r}]" for g, cs in GROUP_COMPONENTS.items() for c in cs)
                self.fail(key, pair, f"valid: {valid}")
            out.append(DesignVariable(name, pair[0], pair[1]))
        return tuple(out)
