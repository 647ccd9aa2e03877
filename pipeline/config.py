"""The pipeline file (``data/pipeline.toml``): its schema, and the frozen study it describes.

The file is described once, as the msgspec structs below (:class:`PipelineFile`); validation
(strict: a number given as a string or a boolean is an error, every number is bounded), the
defaults, ``docs/keys/pipeline.md`` and ``docs/schemas/pipeline.schema.json`` all come from
them. A design variable is either a stiffness group ``[group, component]`` of the vehicle, or a
design parameter ``"<FE bushing>.<name>"`` of a bushing file: a constant of its rubber law
(``C10``, ``C01``, ``mu_1``, ``D1``, …) or a dimension (``inner_radius``, ``outer_radius``,
``length``, a void's ``void1_span`` or ``void1_fillet`` (> 0), a sleeve's ``sleeve1_inner_radius``, …,
:mod:`fecharac.geometry_parameters`); the parameter
names are checked against the bushing file. The ``[quick]`` table
uses the very same field types as the settings it replaces, so its values are checked exactly
like theirs. The ``[comfort]`` table (the comfort study, :mod:`pipeline.comfort_study`) names
a road of its own (an ISO 8608 random profile, say) and its speeds; without it there is no
comfort study. The ``[design]`` table (the design search, :mod:`pipeline.search`) names 2–4 of the
design parameters and is checked against them: bounds (span, Shore A range by Gent's relation,
:mod:`pipeline.hardness`, or explicit) that hold the baseline and keep the rubber a bushing whose
FE cases fit within it at the thinnest corner; ``--quick`` checks it but never runs it. Files that must exist are checked here too, before any
work. Every error is one line naming the file, the key and the value
(:class:`PipelineConfigError`). SI units (speeds in m/s).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from msgspec import UNSET, Meta, Struct, UnsetType, field

from bushride.schema import InputError, decode, read_toml
from fecharac.config import BushingSpec, load_bushing
from fecharac.geometry_parameters import dimension, geometry_names, parameter_problem
from fecharac.material_parameters import material_parameters
from pipeline.coverage import deformation_limit
from pipeline.design import with_parameters
from pipeline.hardness import constant_for_hardness, modulus_slope, shore_a

SCHEMES = ("direct", "forward", "central")
JOINTS = ("ideal", "bushing")
GROUP_COMPONENTS = {"front": ("radial", "axial", "angular"), "rear": ("radial", "axial", "angular"),
                    "spherical": ("radial",)}
VEHICLE_BUSHINGS = ("RB1", "RB2", "RB3", "SB")
RESPONSES = ("chassis.z", "chassis.az", "chassis.roll_acc", "chassis.roll", "chassis.pitch")


class PipelineConfigError(InputError):
    """A pipeline file that cannot be run; the message names the file, key and value."""


# --- field types shared by the main settings and [quick] -------------------------------------

Speeds = Annotated[list[Annotated[float, Meta(gt=0, le=100.0)]], Meta(
    min_length=1, description="m/s (km/h / 3.6), each > 0 and ≤ 100; the rides' speeds")]
Rtol = Annotated[float, Meta(gt=0, lt=1, description="relative tolerance of every ride's integrator")]
Atol = Annotated[float, Meta(gt=0, le=1, description="absolute tolerance of every ride's integrator "
                                                     "(m, rad, m/s, rad/s)")]
Schemes = Annotated[list[Literal["direct", "forward", "central"]], Meta(
    min_length=1, description=(
        "sensitivity schemes: direct (one ride carrying every design variable's sensitivity, "
        "direct differentiation in the integrator), forward, central (finite differences, "
        "checks: a ride at 1 + h per design variable, and at 1 - h for central; central also "
        "gives forward). The rankings, a_wz, peak and validation figures use direct if listed, "
        "else central, else forward; the tolerance study reruns the direct ride if direct is "
        "listed, else the forward rides"))]
ToleranceFactor = Annotated[float, Meta(ge=0, lt=1, description=(
    "also run the sensitivity rides with rtol, atol × this factor (the direct ride if direct is "
    "a scheme, else the reference and forward rides); 0: no tolerance study"))]
Steps = Annotated[int, Meta(ge=1, le=1000, description="load increments of every FE case")]
Duration = Annotated[float, Meta(gt=0, le=1000.0, description="s: every ride stops at this time")]
VariableNames = Annotated[list[str], Meta(min_length=1, description=(
    "the design variables kept (names of sensitivity.design_variables)"))]
PARAMETER_PATTERN = r"^[A-Za-z0-9_]+\.[A-Za-z][A-Za-z0-9_]*$"
ParameterName = Annotated[str, Meta(pattern=PARAMETER_PATTERN, description=(
    "<FE bushing>.<constant of its law or dimension>, e.g. rb1.inner_radius, sb.C10"))]


class _Table(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """Common options of every table of the file."""


class Mesh(_Table):
    """Element counts replacing each bushing file's ``[mesh]`` (the quick study)."""

    radial: Annotated[int, Meta(ge=1, le=100, description="elements through the rubber thickness")]
    circumferential: Annotated[int, Meta(ge=4, le=1000, description=(
        "elements around the circumference (a multiple of 4 for spherical bushings)"))]
    axial: Annotated[int, Meta(ge=1, le=1000, description=(
        "elements along the axis (ignored for spherical bushings)"))]


class Fe(_Table):
    """The bushings to characterise by FE."""

    bushings: Annotated[dict[str, Literal["RB1", "RB2", "RB3", "SB"]], Meta(min_length=1, description=(
        "bushing file <directory>/<name>.toml (or files.<name>) = the vehicle bushing its "
        "table feeds"))]
    directory: Annotated[str, Meta(description="folder of the bushing files, relative to the "
                                               "pipeline file")] = "."
    files: Annotated[dict[str, str], Meta(description=(
        "name = bushing file of that FE bushing, relative to the pipeline file, in place of "
        "<directory>/<name>.toml (each name one of fe.bushings)"))] = field(default_factory=dict)


class Ride(_Table):
    """The rides over the road."""

    vehicle: Annotated[str, Meta(min_length=1, description="vehicle file, relative to the pipeline file")]
    road: Annotated[str, Meta(min_length=1, description="road file, relative to the pipeline file")]
    speeds: Speeds
    joints: Annotated[list[Literal["ideal", "bushing"]], Meta(
        min_length=1, description="joint variants: ideal joints, bushing joints")]
    rtol: Rtol = 1.0e-6
    atol: Atol = 1.0e-8
    output_step: Annotated[float, Meta(gt=0, le=1.0, description="s, sampling of the ride outputs")] = 0.002


class Sensitivity(_Table):
    """The sensitivities of the rides to the design variables (stiffness groups, bushing design
    parameters): direct differentiation in the ride, finite differences as checks."""

    speed: Annotated[float, Meta(gt=0, le=100.0, description="m/s, speed of the sensitivity rides")]
    perturbation: Annotated[float, Meta(gt=0, lt=1, description=(
        "h of the finite-difference schemes: each stiffness function scaled by 1 + h (and "
        "1 − h for central differences); damping factor b unchanged"))]
    responses: Annotated[list[Literal[RESPONSES]], Meta(min_length=1, description="responses ψ")]
    design_variables: Annotated[
        dict[str, tuple[Literal["front", "rear", "spherical"], Literal["radial", "axial", "angular"]]
             | ParameterName],
        Meta(min_length=1, description=(
            "name = [bushing group, component] whose stiffness is scaled, or name = "
            "\"<FE bushing>.<parameter>\": a constant of the bushing's rubber law (C10, C01, mu_1, "
            "alpha_1, D1, ...) or a dimension (inner_radius, outer_radius, length, a void's "
            "void1_inner_radius, void1_outer_radius, void1_span, void1_fillet (> 0), a sleeve's "
            "sleeve1_inner_radius, sleeve1_outer_radius, ...), whose exact FE "
            "derivative gives the law direction F + h p dF/dp"))]
    schemes: Schemes = field(default_factory=lambda: ["direct"])
    tolerance_factor: ToleranceFactor = 0.0
    validation_step: Annotated[float, Meta(ge=0, lt=1, description=(
        "each design parameter p is also rerun through FE, fit and ride at p (1 + this), to "
        "check the first-order prediction of the sensitivity; 0: no rerun"))] = 0.02


class Coverage(_Table):
    """Making the FE ranges cover the rides (no stiffness law used beyond its FE range)."""

    margin: Annotated[float, Meta(ge=1.0, le=3.0, description=(
        "an FE case that falls short of a ride's peak deformation is extended to margin × peak"))] = 1.25
    rounds: Annotated[int, Meta(ge=0, le=10, description=(
        "at most this many extend-and-rerun rounds; 0: only check and report"))] = 4


DESIGN_METHODS = ("SLSQP", "L-BFGS-B")
PEAK_PATTERN = r"^(RB1|RB2|RB3|SB)\.(radial|axial|angle)$"


class Design(_Table):
    """The design search: minimise the ISO 2631-1 a_wz of the bushing ride at the sensitivity
    speed over a few bushing design parameters, within packaging and hardness bounds, with the
    peak deformation of one bushing component at most a limit (:mod:`pipeline.search`)."""

    variables: Annotated[list[str], Meta(min_length=2, max_length=4, description=(
        "2 to 4 names of sensitivity.design_variables that are bushing design parameters "
        "(\"<FE bushing>.<parameter>\"), e.g. rb1_C10, rb1_length"))]
    enabled: Annotated[bool, Meta(description="run the search (never in --quick)")] = True
    span: Annotated[float, Meta(gt=0, le=0.5, description=(
        "bounds of a variable not in design.bounds and without Shore bounds: baseline × (1 ± "
        "span), e.g. packaging of radii and length ± 20 %"))] = 0.2
    shore_a: Annotated[tuple[Annotated[float, Meta(ge=10, le=95)],
                             Annotated[float, Meta(ge=10, le=95)]], Meta(description=(
        "[lowest, highest] Shore A hardness of the rubber: bounds of every modulus constant "
        "(C10, C01, mu_p: those the small-strain shear modulus depends on) by Gent's relation "
        "E(S), G = E/3, the other constants kept (pipeline.hardness; approximate, about ± 20 % "
        "in G)"))] | UnsetType = UNSET
    bounds: Annotated[dict[str, tuple[float, float]], Meta(description=(
        "variable = [lower, upper] in SI (m, Pa, ...), replacing its span or Shore bounds; the "
        "baseline must lie within"))] = field(default_factory=dict)
    constraint: Annotated[str, Meta(pattern=PEAK_PATTERN, description=(
        "<vehicle bushing>.<radial|axial|angle>: the peak deformation over the ride (larger "
        "of left and right) that must not exceed peak_limit"))] = "RB1.radial"
    peak_limit: Annotated[float, Meta(gt=0, le=1.0, description=(
        "m (rad for angle): the constraint's limit; default: its peak in the baseline ride "
        "(no worse than today)"))] | UnsetType = UNSET
    method: Annotated[Literal["SLSQP", "L-BFGS-B"], Meta(description=(
        "scipy.optimize.minimize method: SLSQP (the constraint as such) or L-BFGS-B (bounds "
        "only; the constraint as the exterior penalty a_wz0 × penalty × max(0, peak/limit − "
        "1)², so it may end slightly beyond the limit)"))] = "SLSQP"
    penalty: Annotated[float, Meta(gt=0, le=1e6, description=(
        "weight of the L-BFGS-B penalty (dimensionless; ignored by SLSQP)"))] = 100.0
    max_iterations: Annotated[int, Meta(ge=1, le=100, description=(
        "iterations of the optimiser (each at least one FE + fit + ride evaluation)"))] = 10
    tolerance: Annotated[float, Meta(gt=0, lt=1, description=(
        "ftol of the optimiser on the objective a_wz / a_wz0 (dimensionless): it stops when an "
        "iteration changes it by less (bushing design moves a_wz by per mille, so keep it "
        "small)"))] = 1e-6


class Comfort(_Table):
    """The comfort study: bushing (and ideal-joint) rides over a road of its own, an ISO 8608
    random profile say, their ISO 2631-1 values per speed, and the sensitivities of a_wz, a_wy
    (W_d, lateral) and the vertical VDV to the design variables by direct differentiation
    (:mod:`pipeline.comfort_study`)."""

    road: Annotated[str, Meta(min_length=1, description=(
        "road file of the comfort rides, relative to the pipeline file"))]
    speeds: Speeds
    joints: Annotated[list[Literal["ideal", "bushing"]], Meta(min_length=1, description=(
        "joint variants ridden at every speed; the sensitivities need the bushing variant"))] = \
        field(default_factory=lambda: ["ideal", "bushing"])
    sensitivities: Annotated[Literal["sensitivity_speed", "every_speed", "none"], Meta(description=(
        "which bushing rides carry the direct sensitivities of every design variable (one ride "
        "each, in place of the plain ride: its outputs are the same): sensitivity_speed, the one "
        "at sensitivity.speed, which must be one of comfort.speeds (side by side with the bump "
        "study's a_wz sensitivities); every_speed; none"))] = "sensitivity_speed"


class QuickComfort(_Table):
    """``--quick`` settings of the comfort study (a key left out keeps the study's)."""

    speeds: Speeds | UnsetType = UNSET
    duration: Annotated[float, Meta(gt=0, le=1000.0, description=(
        "s: every comfort ride stops at this time (default: quick.ride_duration, if given)"))] \
        | UnsetType = UNSET


class Quick(_Table):
    """``--quick``: settings replacing the study's, with the same types and bounds as the
    settings they replace (a key left out keeps the study's value); the whole chain on coarse
    meshes and short rides, a smoke test."""

    mesh: Annotated[Mesh, Meta(description="replaces every bushing file's [mesh]")] | UnsetType = UNSET
    steps: Steps | UnsetType = UNSET
    ride_duration: Duration | UnsetType = UNSET
    speeds: Speeds | UnsetType = UNSET
    rtol: Rtol | UnsetType = UNSET
    atol: Atol | UnsetType = UNSET
    schemes: Schemes | UnsetType = UNSET
    tolerance_factor: ToleranceFactor | UnsetType = UNSET
    design_variables: VariableNames | UnsetType = UNSET
    comfort: Annotated[QuickComfort, Meta(description=(
        "replaces comfort.speeds and the comfort rides' duration"))] | UnsetType = UNSET


class PipelineFile(_Table):
    """A study: FE curves of the bushings, fitted tables, rides, design sensitivities."""

    fe: Annotated[Fe, Meta(description="FE characterisation of the bushings")]
    ride: Annotated[Ride, Meta(description="rides over the road, every speed and joint variant")]
    sensitivity: Annotated[Sensitivity, Meta(description=(
        "sensitivities to stiffness groups and bushing design parameters"))]
    coverage: Annotated[Coverage, Meta(description=(
        "FE ranges made to cover the rides' bushing deformations"))] = field(default_factory=Coverage)
    comfort: Annotated[Comfort, Meta(description=(
        "comfort study over a road of its own (absent: none)"))] | UnsetType = UNSET
    design: Annotated[Design, Meta(description=(
        "design search over bushing design parameters (off in --quick)"))] | UnsetType = UNSET
    quick: Annotated[Quick, Meta(description=(
        "--quick (a smoke test): each key given replaces the study's; same types and bounds; "
        "no design search"))] = field(default_factory=Quick)


# --- the study -------------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignVariable:
    """A stiffness function scaled for sensitivities: ``(group, component)`` of the vehicle."""

    name: str
    group: str
    component: str


@dataclass(frozen=True)
class DesignParameter:
    """A design parameter of an FE bushing: a constant of its rubber law or a dimension.

    Attributes
    ----------
    name : the design variable's name in the pipeline file.
    bushing : the FE bushing (a key of ``fe.bushings``).
    parameter : the constant or dimension (``C10``, ``D1``, ``inner_radius``, …).
    value : its value in the bushing file (SI: Pa, 1/Pa, m, or dimensionless).
    unit : its SI unit (``Pa``, ``Pa^-1``, ``m``, ``rad``, ``1``).
    """

    name: str
    bushing: str
    parameter: str
    value: float
    unit: str


@dataclass(frozen=True)
class DesignSearch:
    """A validated ``[design]`` table: the search over bushing design parameters.

    Attributes
    ----------
    variables : the design parameters searched (2 to 4).
    lower, upper : their bounds (SI, per variable), the baseline within.
    bound_sources : how each variable's bounds came about (for the report).
    constraint : ``<vehicle bushing>.<output>`` (``RB1.radial``) whose peak deformation is limited.
    peak_limit : the limit (m or rad); None: the baseline ride's peak.
    method, penalty, max_iterations, tolerance : of the optimiser (:class:`Design`, whose
        defaults they take).
    """

    variables: tuple[DesignParameter, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    bound_sources: tuple[str, ...]
    constraint: str
    peak_limit: float | None
    method: str
    penalty: float
    max_iterations: int
    tolerance: float


@dataclass(frozen=True)
class ComfortStudy:
    """A validated ``[comfort]`` table.

    Attributes
    ----------
    road : the comfort rides' road file (absolute).
    speeds : m/s.
    joints : the joint variants ridden at every speed.
    direct_speeds : the speeds (m/s, of ``speeds``) whose bushing ride carries the direct
        sensitivities of every design variable.
    duration : s, every comfort ride stops then (``--quick``); None: the road's full ride.
    """

    road: Path
    speeds: tuple[float, ...]
    joints: tuple[str, ...]
    direct_speeds: tuple[float, ...]
    duration: float | None = None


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
    design_variables: tuple[DesignVariable | DesignParameter, ...]
    validation_step: float = 0.02
    coverage_margin: float = 1.25
    coverage_rounds: int = 4
    mesh_override: dict | None = None     # --quick: [mesh] table replacing the bushing files' own
    steps_override: int | None = None
    ride_duration: float | None = None    # s; None: the road's full ride
    quick: bool = False
    design: DesignSearch | None = None    # None: no design search (no [design], off, or --quick)
    comfort: ComfortStudy | None = None   # None: no comfort study (no [comfort])


def load_config(path: str | os.PathLike, quick: bool = False) -> PipelineConfig:
    """Read and validate a pipeline file; ``quick`` applies its ``[quick]`` table."""
    path = Path(path).resolve()
    try:
        doc, _ = read_toml(path)
        _check_named_entries(doc, path)
        study = decode(doc, PipelineFile, path)
    except InputError as exc:
        raise PipelineConfigError(str(exc)) from None
    base = path.parent
    fe, ride, sens = study.fe, study.ride, study.sensitivity

    def existing(key: str, relative: str) -> Path:
        file = (base / relative).resolve()
        if not file.is_file():
            raise PipelineConfigError(f"{path}: key '{key}' = {relative!r}: file {file} does not exist")
        return file

    for name, relative in fe.files.items():
        if name not in fe.bushings:
            raise PipelineConfigError(f"{path}: key 'fe.files.{name}' = {relative!r}: {name!r} "
                                      f"is not one of fe.bushings ({', '.join(fe.bushings)})")
    directory = base / fe.directory
    bushing_files = {name: existing(f"fe.files.{name}", fe.files[name]) if name in fe.files
                     else existing(f"fe.bushings.{name}", str(directory / f"{name}.toml"))
                     for name in fe.bushings}
    q = study.quick if quick else Quick()
    variables = _design_variables(sens.design_variables, _pick(study.quick.design_variables, None),
                                  bushing_files, path, quick)
    speeds = tuple(_pick(q.speeds, ride.speeds))
    sensitivity_speed = speeds[0] if q.speeds is not UNSET else sens.speed
    vehicle, road = existing("ride.vehicle", ride.vehicle), existing("ride.road", ride.road)
    comfort = (None if study.comfort is UNSET else
               _comfort(study.comfort, q, sensitivity_speed, existing, path))
    design = None
    if study.design is not UNSET:      # checked even where it does not run
        design = _design_search(study.design, _design_variables(
            sens.design_variables, None, bushing_files, path, False), bushing_files, path)
    return PipelineConfig(
        source=path, bushing_files=bushing_files, table_targets=dict(fe.bushings),
        vehicle=vehicle, road=road,
        speeds=speeds, joints=tuple(ride.joints),
        rtol=_pick(q.rtol, ride.rtol), atol=_pick(q.atol, ride.atol), output_step=ride.output_step,
        sensitivity_speed=sensitivity_speed,
        perturbation=sens.perturbation, schemes=tuple(_pick(q.schemes, sens.schemes)),
        tolerance_factor=_pick(q.tolerance_factor, sens.tolerance_factor),
        responses=tuple(sens.responses),
        design_variables=variables, validation_step=sens.validation_step,
        coverage_margin=study.coverage.margin, coverage_rounds=study.coverage.rounds,
        mesh_override=({"radial": q.mesh.radial, "circumferential": q.mesh.circumferential,
                        "axial": q.mesh.axial} if q.mesh is not UNSET else None),
        steps_override=_pick(q.steps, None), ride_duration=_pick(q.ride_duration, None),
        quick=quick, design=design if design is not None and study.design.enabled and not quick
        else None, comfort=comfort)


def _comfort(table: Comfort, q: Quick, sensitivity_speed: float, existing, path: Path) -> ComfortStudy:
    """The ``[comfort]`` table with the ``[quick]`` settings ``q`` applied: the speeds whose
    bushing ride carries the direct sensitivities resolved, and checked (the bushing variant
    ridden; the sensitivity speed one of the speeds)."""
    quick = q.comfort if q.comfort is not UNSET else QuickComfort()
    speeds = tuple(_pick(quick.speeds, table.speeds))
    key = "quick.comfort.speeds" if quick.speeds is not UNSET else "comfort.speeds"
    if table.sensitivities != "none" and "bushing" not in table.joints:
        raise PipelineConfigError(f"{path}: key 'comfort.joints' = {table.joints!r}: the "
                                  f"sensitivities (comfort.sensitivities = "
                                  f"{table.sensitivities!r}) need the bushing variant")
    if table.sensitivities == "every_speed":
        direct = speeds
    elif table.sensitivities == "sensitivity_speed":
        direct = tuple(v for v in speeds if math.isclose(v, sensitivity_speed, rel_tol=1e-9))
        if not direct:
            raise PipelineConfigError(
                f"{path}: key '{key}' = {list(speeds)}: does not hold the sensitivity speed "
                f"{sensitivity_speed:.6g} m/s, at which comfort.sensitivities = "
                f"'sensitivity_speed' computes the sensitivities")
    else:
        direct = ()
    duration = _pick(quick.duration, _pick(q.ride_duration, None))
    return ComfortStudy(existing("comfort.road", table.road), speeds, tuple(table.joints),
                        direct[:1] if table.sensitivities == "sensitivity_speed" else direct,
                        duration)


def _check_named_entries(doc: dict, path: Path) -> None:
    """The entries of the two name = value tables, each blamed by its own key (the schema checks
    them too, but would name only the table): vehicle bushings and (group, component) pairs."""
    def table(*keys):
        node = doc
        for key in keys:
            node = node.get(key) if isinstance(node, dict) else None
        return node if isinstance(node, dict) else {}

    for name, target in table("fe", "bushings").items():
        if target not in VEHICLE_BUSHINGS:
            raise PipelineConfigError(f"{path}: key 'fe.bushings.{name}' = {target!r}: is not a "
                                      f"vehicle bushing; valid: {', '.join(VEHICLE_BUSHINGS)}")
    pairs = [[g, c] for g, cs in GROUP_COMPONENTS.items() for c in cs]
    for name, pair in table("sensitivity", "design_variables").items():
        if not isinstance(pair, list) and not (isinstance(pair, str) and
                                               re.fullmatch(PARAMETER_PATTERN, pair)):
            raise PipelineConfigError(
                f"{path}: key 'sensitivity.design_variables.{name}' = {pair!r}: is neither a "
                f"[group, component] of the vehicle nor '<FE bushing>.<parameter>' (e.g. "
                f"'rb1.inner_radius')")
        if isinstance(pair, list) and pair not in pairs:
            raise PipelineConfigError(
                f"{path}: key 'sensitivity.design_variables.{name}' = {pair!r}: is not a "
                f"[group, component] of the vehicle; valid: {', '.join(map(str, pairs))}")


def _design_variables(table: dict, kept: list[str] | None, bushing_files: dict[str, Path],
                      path: Path, quick: bool) -> tuple[DesignVariable | DesignParameter, ...]:
    """The design variables of ``sensitivity.design_variables``, each design parameter checked
    against its bushing file; with ``quick``, only those named in ``kept`` (the ``[quick]``
    subset, whose names are checked either way)."""
    for k, name in enumerate(kept or []):
        if name not in table:
            raise PipelineConfigError(f"{path}: key 'quick.design_variables[#{k + 1}]' = {name!r}: "
                                      f"is not a design variable of the study; valid: "
                                      f"{', '.join(table)}")
    specs: dict[str, BushingSpec] = {}
    out = []
    for name, value in table.items():
        if quick and kept is not None and name not in kept:
            continue
        if not isinstance(value, str):
            out.append(DesignVariable(name, *value))
            continue
        key = f"sensitivity.design_variables.{name}"
        bushing, parameter = value.split(".")
        if bushing not in bushing_files:
            raise PipelineConfigError(f"{path}: key '{key}' = {value!r}: {bushing!r} is not an FE "
                                      f"bushing of the study; valid: {', '.join(bushing_files)}")
        if bushing not in specs:
            specs[bushing] = load_bushing(bushing_files[bushing])
        spec = specs[bushing]
        found = design_parameters(spec)
        if parameter not in found:
            raise PipelineConfigError(f"{path}: key '{key}' = {value!r}: {parameter!r} is not a "
                                      f"constant of the law or a dimension of {spec.source}; "
                                      f"valid: {', '.join(found)}")
        problem = parameter_problem(spec.geometry, parameter)
        if problem is not None:
            raise PipelineConfigError(f"{path}: key '{key}' = {value!r}: {problem} in "
                                      f"{spec.source}")
        out.append(DesignParameter(name, bushing, parameter, *found[parameter]))
    return tuple(out)


def _design_search(table: Design, variables: tuple, bushing_files: dict[str, Path],
                   path: Path) -> DesignSearch:
    """The ``[design]`` table checked against the study's design variables and their bushing
    files: names, bounds (the baseline within, positive: the search works on ln p), Shore
    bounds of the modulus constants, and a valid geometry at every corner of the bounds."""
    by_name = {v.name: v for v in variables}
    chosen: list[DesignParameter] = []
    for k, name in enumerate(table.variables):
        key = f"design.variables[#{k + 1}]"
        found = by_name.get(name)
        if not isinstance(found, DesignParameter):
            valid = ", ".join(v.name for v in variables if isinstance(v, DesignParameter)) or "none"
            raise PipelineConfigError(f"{path}: key '{key}' = {name!r}: is not a bushing design "
                                      f"parameter of sensitivity.design_variables; valid: {valid}")
        if found in chosen:
            raise PipelineConfigError(f"{path}: key '{key}' = {name!r}: is named twice")
        if not found.value > 0.0:
            raise PipelineConfigError(f"{path}: key '{key}' = {name!r}: its baseline value "
                                      f"{found.value!r} is not positive (the search works on ln p)")
        chosen.append(found)
    for name in table.bounds:
        if name not in table.variables:
            raise PipelineConfigError(f"{path}: key 'design.bounds.{name}': is not one of "
                                      f"design.variables ({', '.join(table.variables)})")
    if table.shore_a is not UNSET and not table.shore_a[0] < table.shore_a[1]:
        raise PipelineConfigError(f"{path}: key 'design.shore_a' = {list(table.shore_a)}: the "
                                  f"lowest hardness must be below the highest")
    specs = {v.bushing: load_bushing(bushing_files[v.bushing]) for v in chosen}
    lower, upper, sources = [], [], []
    for v in chosen:
        law = specs[v.bushing].material
        modulus = (v.parameter in material_parameters(law) and table.shore_a is not UNSET
                   and modulus_slope(law, v.parameter) != 0.0)
        if v.name in table.bounds:
            lo, hi = table.bounds[v.name]
            key, value, source = f"design.bounds.{v.name}", [lo, hi], "design.bounds"
        elif modulus:
            lo, hi = (constant_for_hardness(law, v.parameter, s) for s in table.shore_a)
            key, value = "design.shore_a", list(table.shore_a)
            source = f"Shore A {table.shore_a[0]:g}–{table.shore_a[1]:g} (Gent)"
            if not lo <= v.value <= hi:
                raise PipelineConfigError(
                    f"{path}: key '{key}' = {value}: the baseline {v.name} = {v.value:.6g} {v.unit} "
                    f"(Shore A {shore_a(3.0 * law.initial_shear_modulus):.3g} by Gent's relation) "
                    f"lies outside")
        else:
            lo, hi = v.value * (1.0 - table.span), v.value * (1.0 + table.span)
            key, value, source = "design.span", table.span, f"baseline ± {100 * table.span:g} %"
        if not 0.0 < lo < hi:
            raise PipelineConfigError(f"{path}: key '{key}' = {value}: gives {v.name} bounds "
                                      f"[{lo:.6g}, {hi:.6g}] {v.unit}; they must be positive and "
                                      f"increasing")
        if not lo <= v.value <= hi:
            raise PipelineConfigError(f"{path}: key '{key}' = {value}: the baseline {v.name} = "
                                      f"{v.value:.6g} {v.unit} lies outside")
        lower.append(lo), upper.append(hi), sources.append(source)
    for bushing, spec in specs.items():
        _check_corners(spec, bushing, chosen, lower, upper, table, path)
    return DesignSearch(tuple(chosen), tuple(lower), tuple(upper), tuple(sources),
                        table.constraint, _pick(table.peak_limit, None), table.method,
                        table.penalty, table.max_iterations, table.tolerance)


def _check_corners(spec: BushingSpec, bushing: str, chosen, lower, upper, table: Design,
                   path: Path) -> None:
    """The thinnest rubber the bounds allow (largest inner, smallest outer radius, longest:
    the conical range is limited by the thickness over the half length) must still be a bushing
    whose FE cases fit within it."""
    mine = {v.parameter: (v, lo, hi) for v, lo, hi in zip(chosen, lower, upper) if v.bushing == bushing}
    extreme = {n: (mine[n][1] if n == "outer_radius" else mine[n][2])
               for n in ("inner_radius", "outer_radius", "length") if n in mine}
    if not extreme:
        return
    names = [mine[n][0].name for n in extreme]
    key = ("design.bounds" if any(n in table.bounds for n in names) else "design.span")
    value = {n: list(table.bounds[n]) for n in names if n in table.bounds} or table.span
    corner = ", ".join(f"{n} = {v:.6g} m" for n, v in extreme.items())
    try:
        thin = with_parameters(spec, extreme)
    except ValueError as exc:
        raise PipelineConfigError(f"{path}: key '{key}' = {value}: {bushing} at the corner "
                                  f"({corner}) of the bounds is no bushing: {exc}") from None
    for case in thin.cases:
        limit = deformation_limit(thin, case.case.value)
        if case.maximum > limit:
            raise PipelineConfigError(
                f"{path}: key '{key}' = {value}: {bushing} at the corner ({corner}) of the bounds "
                f"leaves the rubber too thin for its {case.case.value} case ({case.maximum:.4g} > "
                f"{limit:.4g})")


def design_parameters(spec: BushingSpec) -> dict[str, tuple[float, str]]:
    """Every design parameter of a bushing: name → (value, SI unit); the law's constants in
    the law's order, then the dimensions (:func:`fecharac.geometry_parameters.geometry_names`)."""
    found = {n: (p.value, p.unit) for n, p in material_parameters(spec.material).items()}
    found.update({n: dimension(spec.geometry, n) for n in geometry_names(spec.geometry)})
    return found


def _pick(override, value):
    return value if override is UNSET else override
