"""Orchestration: FE → fit → rides → sensitivity rides, through the stage cache and the runner.

A design parameter of a bushing (:class:`pipeline.config.DesignParameter`) adds three things:
the FE cases of its bushing also compute the curves' exact derivatives with respect to it (the
fitted table carries them), the sensitivity rides move the laws of every vehicle bushing the
table feeds along its law direction (:mod:`pipeline.design`: in the direct ride as a sensitivity
parameter, in a finite-difference ride as a replaced table), and a validation
rerun: FE and fit of the bushing with the parameter at ``p (1 + validation_step)``, planned in the
same FE and fit stages as the study's own, and a ride on that table (with the sensitivity
rides, on the same frozen steps).

The comfort study (``[comfort]``) rides the final tables over a road of its own, in a stage of
its own run together with the sensitivity rides, in one pool (:meth:`StageRunner.stages`;
:func:`comfort_rides`): the bushing ride at each speed of
``direct_speeds`` carries the direct sensitivities of every design variable (its outputs are
those of the plain ride). The bushing rides over the comfort road take part in the FE-range
extension rounds with the bump rides (:func:`comfort_coverage_rides`), so the ranges cover them
too; the comfort stage rides what those rounds have not (the ideal-joint rides).

The design search (``[design]``, :mod:`pipeline.design_study`) runs after the study on its
record, with the same :class:`StageRunner` and the task builders :func:`fe_task`,
:func:`fit_task` and :class:`RidePlan`.

Every stage builds its tasks, takes what the cache already holds (unless ``force``), runs the
rest in parallel, and seals the entries of the tasks that succeeded. A failed task is logged
with its parameters and error; what does not depend on it still completes, and a rerun resumes
from the cache.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from bushride.table import read_table
from fecharac.config import load_bushing
from mbsim.bushings import OUTPUT_NAMES
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.ride import ride_duration
from mbsim.vehicle.road import read_road
from pipeline import stages
from pipeline.cache import CacheEntry, StageCache, code_version, file_digest, input_key
from pipeline.config import DesignParameter, PipelineConfig, PipelineConfigError
from pipeline.coverage import (Component, CoverageRow, deformation_limit, extended_range,
                               table_components, coverage)
from pipeline.executor import Task, run_tasks

if TYPE_CHECKING:
    from pipeline.design_study import DesignRecord

log = logging.getLogger("pipeline")


@dataclass(frozen=True)
class RideKey:
    """One ride of the study: speed (m/s), joints variant, scaled design variable, tolerance,
    whether it replays the step sequence of the adaptive reference ride at that tolerance
    (``frozen``; every sensitivity ride does, :mod:`mbsim.radau`), and whether it carries the
    direct sensitivities of every design variable (``direct``; its outputs are those of the
    same ride without them: the sensitivities take no part in the error control)."""

    speed: float
    joints: str
    variable: str | None = None   # design variable scaled, or None for the reference
    factor: float = 1.0           # its scale factor
    tolerance: float = 1.0        # rtol, atol multiplied by this
    frozen: bool = False
    rerun: bool = False           # on the table of an FE rerun at p × factor (a design parameter)
    direct: bool = False          # with the direct sensitivities of every design variable
    comfort: bool = False         # over the comfort study's road ([comfort] road) instead

    @property
    def label(self) -> str:
        text = ("comfort road " if self.comfort else "") + f"{self.joints} {self.speed * 3.6:.0f} km/h"
        if self.variable:
            text += f" {self.variable} x{self.factor:g}" + (" (FE rerun)" if self.rerun else "")
        if self.tolerance != 1.0:
            text += f" tol x{self.tolerance:g}"
        if self.frozen:
            text += " (frozen steps)"
        if self.direct:
            text += " with direct sensitivities"
        return text

    @property
    def schedule_source(self) -> "RideKey":
        """The adaptive ride whose steps a frozen ride replays."""
        return RideKey(self.speed, self.joints, tolerance=self.tolerance)


@dataclass(frozen=True)
class RerunKey:
    """A task of the validation rerun of a design parameter: an FE case (``case``) or, with
    ``case`` None, the fit."""

    variable: str
    case: str | None = None


@dataclass
class StudyRecord:
    """What a study produced: cache folders by task, failures, and wall time per stage."""

    fe: dict[tuple[str, str], CacheEntry] = field(default_factory=dict)
    tables: dict[str, CacheEntry] = field(default_factory=dict)
    rides: dict[RideKey, CacheEntry] = field(default_factory=dict)
    reruns: dict[str, CacheEntry] = field(default_factory=dict)
    """Design parameter → the fit (table.json) of its FE rerun at p (1 + validation_step)."""
    failures: list[tuple[str, str, str]] = field(default_factory=list)  # stage, label, error
    stage_seconds: dict[str, float] = field(default_factory=dict)      # wall time of this run
    computed: dict[str, int] = field(default_factory=dict)              # tasks run per stage
    planned: dict[str, int] = field(default_factory=dict)
    """Tasks per stage, summed over the runs of the stage (FE-range extension rounds, design
    points)."""
    task_seconds: dict[str, float | None] = field(default_factory=dict)
    """Per stage, the time of every result when it was computed, cached ones included, summed
    like :attr:`planned` (s; None if a cached result did not record it)."""
    ranges: dict[tuple[str, str], tuple[float, int]] = field(default_factory=dict)
    """(FE bushing, case) → (range, increments) the FE ran with (m or rad)."""
    rounds: int = 0                                                      # FE-fit-rides rounds
    extensions: list[str] = field(default_factory=list)                 # FE ranges extended
    coverage: list[CoverageRow] = field(default_factory=list)           # over every bushing ride
    design: "DesignRecord | None" = None                                # the design search


def validate_inputs(config: PipelineConfig) -> None:
    """Load every input file once, so a bad bushing, vehicle or road fails before any work."""
    for file in config.bushing_files.values():
        cases = load_bushing(file).cases
        named = [c for c in cases if c.name != c.case.value]
        if named:
            raise PipelineConfigError(f"{file}: key '{named[0].key}': named radial cases are no "
                                      f"laws of the study's tables; run them with 'fecharac "
                                      f"curves' alone")
        turned = [c for c in cases if c.direction]
        if turned:
            raise PipelineConfigError(f"{file}: key 'cases.radial.direction' = "
                                      f"{turned[0].direction!r}: the study's tables take the "
                                      f"radial case as the bushing's x (its radial law); run a "
                                      f"stated direction with 'fecharac curves' alone")
    car = read_vehicle(config.vehicle)
    read_road(config.road)
    if config.comfort is not None:
        road = read_road(config.comfort.road)
        for speed in config.comfort.speeds:     # the road is long enough for the ride
            ride_duration(car, road, speed)
    if config.design is not None:
        found = sorted(f"{c.bushing}.{OUTPUT_NAMES[c.component]}"
                       for c in vehicle_components(config, car))
        if config.design.constraint not in found:
            raise PipelineConfigError(f"{config.source}: key 'design.constraint' = "
                             f"{config.design.constraint!r}: is not a deformation of a bushing "
                             f"whose laws the FE gives; valid: {', '.join(found)}")


def reference_ride(config: PipelineConfig, tolerance: float = 1.0) -> RideKey:
    """The reference of the sensitivities at a tolerance (factor on rtol, atol): the ride on the
    frozen steps of the adaptive reference, with the direct sensitivities if ``direct`` is a
    scheme (the finite differences and the validation reruns, on the same steps, then take
    their reference from it too). At the tightened tolerance of the tolerance study with the
    direct scheme, where no other ride replays its steps, the adaptive ride itself carries the
    sensitivities (its outputs are those of the plain ride)."""
    direct = "direct" in config.schemes
    return RideKey(config.sensitivity_speed, "bushing", tolerance=tolerance,
                   frozen=tolerance == 1.0 or not direct, direct=direct)


def differences(config: PipelineConfig) -> bool:
    """Whether the study runs the finite-difference rides at 1 + h (forward or central)."""
    return bool({"forward", "central"} & set(config.schemes))


def sensitivity_rides(config: PipelineConfig) -> list[RideKey]:
    """Bushing rides at the sensitivity speed: the adaptive reference (whose steps the others
    replay), the reference on its frozen steps (:func:`reference_ride`, carrying the direct
    sensitivities), the perturbed rides of the finite-difference schemes on its frozen steps,
    the tolerance study at the tightened tolerance (the direct ride, or without it the forward
    differences), and the ride on the FE rerun of each design parameter (frozen steps)."""
    h, v = config.perturbation, config.sensitivity_speed
    keys = [RideKey(v, "bushing"), reference_ride(config)]
    for dv in config.design_variables if differences(config) else ():
        keys.append(RideKey(v, "bushing", dv.name, 1.0 + h, frozen=True))
        if "central" in config.schemes:
            keys.append(RideKey(v, "bushing", dv.name, 1.0 - h, frozen=True))
    if config.tolerance_factor:
        tol = config.tolerance_factor
        tight = reference_ride(config, tol)
        keys += [RideKey(v, "bushing", tolerance=tol), tight] if tight.frozen else [tight]
        if "direct" not in config.schemes:
            keys += [RideKey(v, "bushing", dv.name, 1.0 + h, tol, frozen=True)
                     for dv in config.design_variables]
    keys += [RideKey(v, "bushing", p.name, 1.0 + config.validation_step, frozen=True, rerun=True)
             for p in reruns(config)]
    return keys


def comfort_rides(config: PipelineConfig) -> list[RideKey]:
    """The rides of the comfort study, every speed and joint variant over its road, those
    carrying the direct sensitivities first (the longest tasks: started first, the short ones
    fill the other workers); none without ``[comfort]``."""
    comfort = config.comfort
    if comfort is None:
        return []
    keys = [RideKey(v, j, comfort=True, direct=j == "bushing" and v in comfort.direct_speeds)
            for v in comfort.speeds for j in comfort.joints]
    return sorted(dict.fromkeys(keys), key=lambda k: (not k.direct, k.joints != "bushing"))


def comfort_coverage_rides(config: PipelineConfig) -> list[RideKey]:
    """The comfort study's bushing rides, one per speed, as :func:`comfort_rides` has them
    (with the direct sensitivities at ``direct_speeds``: the same ride with them): they take
    part in the FE-range extension rounds with the bump rides, so that no comfort result rests
    on a law beyond its FE range; none without ``[comfort]``."""
    comfort = config.comfort
    if comfort is None or "bushing" not in comfort.joints:
        return []
    return [RideKey(v, "bushing", comfort=True, direct=v in comfort.direct_speeds)
            for v in comfort.speeds]


def design_parameters(config: PipelineConfig) -> list[DesignParameter]:
    """The study's design variables that are design parameters of a bushing."""
    return [dv for dv in config.design_variables if isinstance(dv, DesignParameter)]


def used_cases(config: PipelineConfig) -> dict[str, set[str]]:
    """FE bushing → the FE cases whose laws the vehicle uses (:func:`table_components`); the
    validation rerun of a design parameter computes only these."""
    used: dict[str, set[str]] = {name: set() for name in config.bushing_files}
    for component in vehicle_components(config):
        used[component.fe_bushing].add(component.case)
    return used


def vehicle_components(config: PipelineConfig, car=None) -> list[Component]:
    """The vehicle bushing components the study's FE tables feed, each with its FE case
    (:func:`pipeline.coverage.table_components` over the cases of each bushing file); ``car``:
    the study's vehicle if already read."""
    cases = {name: tuple(c.case.value for c in load_bushing(file).cases)
             for name, file in config.bushing_files.items()}
    return table_components(car or read_vehicle(config.vehicle), config.table_targets, cases)


def reruns(config: PipelineConfig) -> list[DesignParameter]:
    """The design parameters validated by a rerun at p (1 + validation_step) (none if 0)."""
    return design_parameters(config) if config.validation_step else []


def run_study(config: PipelineConfig, out: Path, jobs: int = 1, scheduler: str | None = None,
              force: bool = False) -> StudyRecord:
    """Run (or resume) the whole study into ``out``; returns where everything is."""
    runner = StageRunner(StageCache(out / "cache"), StudyRecord(), jobs, scheduler, force,
                     tqdm(total=planned_task_count(config), desc="study", unit="task", position=0))
    try:
        return _study(config, runner)
    finally:
        runner.overall.close()


def planned_task_count(config: PipelineConfig) -> int:
    """Tasks of a whole study (FE cases, fits, rides, sensitivity rides, the validation reruns,
    the comfort rides), cached or not, when no FE range has to be extended."""
    cases = {name: len(load_bushing(f).cases) for name, f in config.bushing_files.items()}
    validated = reruns(config)
    used = used_cases(config)
    fe = sum(cases.values()) + sum(len(used[p.bushing]) for p in validated)
    rides = {RideKey(v, j) for v in config.speeds for j in config.joints} | set(sensitivity_rides(config))
    comfort = set(comfort_rides(config)) | set(comfort_coverage_rides(config))
    return fe + len(config.bushing_files) + len(validated) + len(rides) + len(comfort)


@dataclass
class StageRunner:
    """Runs the planned tasks of a stage through the cache, sealing each result as it is done."""

    cache: StageCache
    record: StudyRecord
    jobs: int
    scheduler: str | None
    force: bool
    overall: tqdm

    def stage(self, name: str, planned: list) -> dict:
        """Run the planned ``(key, label, inputs, function, kwargs)`` tasks of stage ``name``;
        return ``key → entry`` of every complete result (cached or computed now)."""
        return self.stages({name: planned})[name]

    def stages(self, plans: dict[str, list]) -> dict[str, dict]:
        """Run the planned tasks of independent stages (name → planned tasks, as :meth:`stage`)
        together, in one pool, so that the short tasks of one fill the workers while a long
        task of another runs; return name → (key → entry). The wall time recorded for each
        stage runs from the start to its last task's end."""
        cache, record = self.cache, self.record
        t0 = time.perf_counter()
        entries = {name: {} for name in plans}
        seconds: dict[str, float | None] = {name: 0.0 for name in plans}
        ends: dict[str, float] = {}
        tasks, fresh = [], []
        for name, planned in plans.items():
            for key, label, inputs, function, kwargs in planned:
                hit = None if self.force else cache.lookup(name, inputs)
                if hit is not None:
                    entries[name][key] = hit
                    recorded = hit.metadata().get("seconds")
                    seconds[name] = (None if recorded is None or seconds[name] is None
                                     else seconds[name] + float(recorded))
                    continue
                scratch = cache.scratch(name)
                tasks.append(Task(label, function, {**kwargs, "out_dir": str(scratch.directory)}))
                fresh.append((name, key, scratch, inputs))
            computed = sum(1 for f in fresh if f[0] == name)
            log.info("stage %s: %d tasks, %d cached", name, len(planned), len(planned) - computed)
            self.overall.update(len(planned) - computed)
            ends[name] = time.perf_counter()          # its cache lookups done

        def done(k, outcome):
            name, key, scratch, inputs = fresh[k]
            seconds[name] = None if seconds[name] is None else seconds[name] + outcome.seconds
            ends[name] = time.perf_counter()
            if outcome.ok:
                entries[name][key] = cache.commit(scratch, name, inputs, {
                    "inputs": inputs, "result": outcome.value, "seconds": outcome.seconds},
                    replace=self.force)
            else:
                cache.discard(scratch)
                log.error("stage %s: %s failed: %s", name, outcome.label, outcome.error)
                record.failures.append((name, outcome.label, outcome.error))

        try:
            run_tasks(tasks, self.jobs, self.scheduler, " + ".join(plans), self.overall,
                      on_done=done)
        finally:                 # interrupted: the scratch folders of unfinished tasks go
            for _, _, scratch, _ in fresh:
                if scratch.directory.exists():
                    cache.discard(scratch)
        for name, planned in plans.items():
            record.stage_seconds[name] = record.stage_seconds.get(name, 0.0) + ends[name] - t0
            record.computed[name] = record.computed.get(name, 0) + sum(1 for f in fresh if f[0] == name)
            record.planned[name] = record.planned.get(name, 0) + len(planned)
            before = record.task_seconds.get(name, 0.0)
            record.task_seconds[name] = (None if before is None or seconds[name] is None
                                         else before + seconds[name])
        return entries


def _study(config: PipelineConfig, runner: StageRunner) -> StudyRecord:
    """FE, fit and adaptive rides, extending the FE ranges until they cover the rides (at most
    ``config.coverage_rounds`` times); then the sensitivity rides, the comfort rides and the
    final coverage check."""
    record = runner.record
    fe_code = code_version("fecharac", "bushride", "pipeline.stages", "pipeline.design")
    ride_code = code_version("mbsim", "fecharac", "bushride", "pipeline.stages", "pipeline.design")
    specs = {name: load_bushing(file) for name, file in config.bushing_files.items()}
    record.ranges = {(name, c.case.value): (c.maximum, config.steps_override or c.steps)
                     for name, spec in specs.items() for c in spec.cases}
    components = vehicle_components(config)
    used = used_cases(config)
    wanted = [RideKey(v, j) for v in config.speeds for j in config.joints] + sensitivity_rides(config)
    adaptive = sorted(dict.fromkeys([k for k in wanted if not k.frozen] + comfort_coverage_rides(config)),
                      key=lambda k: (not k.direct, not k.comfort))   # the longest tasks first
    for round_number in range(config.coverage_rounds + 1):
        record.rounds = round_number + 1
        fe = runner.stage("fe", _plan_fe(config, specs, record.ranges, fe_code, used))
        record.fe = {k: e for k, e in fe.items() if not isinstance(k, RerunKey)}
        tables = runner.stage("fit", _plan_fit(config, specs, record, fe, fe_code, used))
        record.tables = {k: e for k, e in tables.items() if not isinstance(k, RerunKey)}
        record.reruns = {k.variable: e for k, e in tables.items() if isinstance(k, RerunKey)}
        rides = RidePlan(config, record, ride_code)
        record.rides = runner.stage("rides", rides.plan(adaptive))
        short = [row for row in _coverage(components, record) if not row.covered]
        if record.failures or not short or not extend_ranges(config, specs, record, short, round_number):
            break
        runner.overall.total += len(short) + len(adaptive)
    later = [k for k in comfort_rides(config) if k not in record.rides]     # not ridden above
    plans = {"comfort": rides.plan(later)} if config.comfort is not None else {}
    plans["sensitivity"] = rides.plan([k for k in wanted if k.frozen])
    for found in runner.stages(plans).values():    # the comfort stage's long ride starts first
        record.rides.update(found)
    record.coverage = _coverage(components, record)
    return record


def _plan_fe(config, specs, ranges, fe_code, used) -> list:
    """One task per bushing and case, over the case's current range, with the derivatives of the
    study's design parameters of that bushing; and the cases the vehicle uses (``used``) of each
    design parameter's bushing with the parameter at p (1 + validation_step) (keyed by
    :class:`RerunKey`)."""
    derivatives = {name: sorted({p.parameter for p in design_parameters(config) if p.bushing == name})
                   for name in specs}
    variants = [(name, name, None, derivatives[name]) for name in specs]
    variants += [(RerunKey(p.name), p.bushing, [[p.parameter, p.value * (1.0 + config.validation_step)]],
                  []) for p in reruns(config)]
    planned = []
    for key, name, design, names in variants:
        for case_spec in specs[name].cases:
            case = case_spec.case.value
            if design is not None and case not in used[name]:
                continue
            planned.append(fe_task(config, name, specs[name], case, ranges[(name, case)], fe_code,
                                   (name, case) if design is None else RerunKey(key.variable, case),
                                   names, design))
    return planned


def fe_task(config: PipelineConfig, name: str, spec, case: str, extent: tuple[float, int], fe_code: str,
            key, derivatives: list[str], design: list | None) -> tuple:
    """The planned FE task of one case of the FE bushing ``name`` over ``extent`` = (range, increments), with
    the exact derivatives with respect to ``derivatives`` and the ``[[parameter, value], …]``
    of ``design`` replacing the file's (None: the file's bushing)."""
    maximum, steps = extent
    inputs = {"bushing": spec.sha256, "case": case, "mesh": config.mesh_override,
              "maximum": maximum, "steps": steps, "code": fe_code}
    if derivatives:
        inputs["derivatives"] = derivatives
    if design:
        inputs["design"] = design
    label = f"{name} {case}" + "".join(f" {n} = {v:.6g}" for n, v in design or ())
    return (key, label, inputs, stages.fe_case,
            {"bushing_file": str(spec.source), "case": case, "mesh": config.mesh_override,
             "maximum": maximum, "steps": steps, "derivatives": derivatives or None,
             "design": design})


def _plan_fit(config, specs, record, fe, fe_code, used) -> list:
    """One table per bushing whose every case converged (with the derivatives its FE computed),
    and one per design parameter's FE rerun (the cases the vehicle uses)."""
    variants = [(name, name) for name in specs] + [(RerunKey(p.name), p.bushing)
                                                   for p in reruns(config)]
    planned = []
    for key, name in variants:
        cases = [c.case.value for c in specs[name].cases
                 if isinstance(key, str) or c.case.value in used[name]]
        entries = {c: fe.get((name, c) if isinstance(key, str) else RerunKey(key.variable, c))
                   for c in cases}
        label = name if isinstance(key, str) else f"{name} ({key.variable} rerun)"
        if not all(entries.values()):
            record.failures.append(("fit", label, "skipped: an FE case of this bushing failed"))
            continue
        planned.append(fit_task(key, name, label, entries, fe_code))
    return planned


def fit_task(key, name: str, label: str, entries: dict[str, CacheEntry], fe_code: str) -> tuple:
    """The planned fit of the FE bushing ``name`` from its cases' entries (case → entry), with
    the derivatives they computed."""
    curves = {c: str(e.directory / f"{c}.csv") for c, e in entries.items()}
    derivatives = {c: str(e.directory / f"{c}.derivatives.csv") for c, e in entries.items()
                   if (e.directory / f"{c}.derivatives.csv").is_file()}
    inputs = {"curves": {c: file_digest(p) for c, p in curves.items()}, "code": fe_code}
    if derivatives:
        inputs["derivatives"] = {c: file_digest(p) for c, p in derivatives.items()}
    return (key, f"fit {label}", inputs, stages.fit_bushing,
            {"bushing": name, "curve_files": curves, "derivative_files": derivatives or None})


class RidePlan:
    """Ride tasks on the study's current tables, or on ``tables`` (FE bushing → fit entry) in
    their place; the direct ride carries the sensitivities of ``direct`` (``(design variable,
    value)`` pairs: a design parameter's law direction is ``p ∂F/∂p`` at that value; default:
    every design variable of the study at its value)."""

    def __init__(self, config, record, ride_code, tables: dict[str, CacheEntry] | None = None,
                 direct: list | None = None):
        self.config, self.record = config, record
        self.fe_tables = record.tables if tables is None else tables
        self.direct = ([(dv, dv.value if isinstance(dv, DesignParameter) else None)
                        for dv in config.design_variables] if direct is None else direct)
        self.tables = {config.table_targets[name]: str(entry.directory / "table.json")
                       for name, entry in self.fe_tables.items()}
        self.vehicle_inputs = {
            "vehicle": file_digest(config.vehicle), "road": file_digest(config.road),
            "tables": {k: laws_digest(p) for k, p in sorted(self.tables.items())},
            "output_step": config.output_step, "duration": config.ride_duration, "code": ride_code}
        self.roads = {False: (config.road, config.ride_duration)}
        """``RideKey.comfort`` → (road file, duration or None) of the ride."""
        if config.comfort is not None:
            self.roads[True] = (config.comfort.road, config.comfort.duration)
        self.complete_tables = len(self.tables) == len(config.bushing_files)
        self.variables = {dv.name: dv for dv in config.design_variables}

    def _variable(self, key: RideKey) -> tuple[dict, dict]:
        """(inputs, ride arguments) that perturb the ride by ``key``'s design variable: a
        stiffness scale, the law direction of a design parameter in every vehicle bushing its
        table feeds, or the table of its FE rerun."""
        if key.direct:
            return self._direct()
        if key.variable is None:
            return {"scales": []}, {"scales": []}
        dv = self.variables[key.variable]
        if not isinstance(dv, DesignParameter):
            scale = [[dv.group, dv.component, key.factor]]
            return {"scales": scale}, {"scales": scale}
        targets = [v for fe, v in self.config.table_targets.items() if fe == dv.bushing]
        if key.rerun:
            table = self.record.reruns.get(dv.name)
            if table is None:
                return {}, {}
            path = str(table.directory / "table.json")
            return ({"scales": [], "rerun": {v: laws_digest(path) for v in targets}},
                    {"scales": [], "tables": {**self.tables, **{v: path for v in targets}}})
        step = self.config.perturbation if key.factor > 1.0 else -self.config.perturbation
        directions = [[v, dv.parameter, dv.value, step] for v in targets]
        table = read_table(self.fe_tables[dv.bushing].directory / "table.json")
        derivative = input_key({c: d[dv.parameter].df.tolist()
                                for c, d in sorted(table.derivatives.items()) if dv.parameter in d})
        return ({"scales": [], "directions": directions, "derivative": derivative},
                {"scales": [], "directions": directions})

    def _direct(self) -> tuple[dict, dict]:
        """(inputs, ride arguments) of the ride with the direct sensitivities of :attr:`direct`
        (:func:`pipeline.design.direct_parameters`); the inputs hold the knot derivatives of
        the design parameters, besides the laws."""
        variables, derivatives = [], {}
        for dv, value in self.direct:
            if not isinstance(dv, DesignParameter):
                variables.append([dv.name, "scale", dv.group, dv.component])
                continue
            targets = [v for fe, v in self.config.table_targets.items() if fe == dv.bushing]
            variables.append([dv.name, "direction", dv.parameter, value, targets])
            table = read_table(self.fe_tables[dv.bushing].directory / "table.json")
            derivatives[dv.name] = input_key({c: d[dv.parameter].df.tolist()
                                              for c, d in sorted(table.derivatives.items())
                                              if dv.parameter in d})
        return ({"scales": [], "sensitivity": variables, "derivatives": derivatives},
                {"scales": [], "sensitivity": variables})

    def plan(self, keys) -> list:
        """The ride tasks of ``keys``. Only the adaptive rides at the study's tolerance draw
        their figures (~0.5 s a ride): the reports show those and no others."""
        config, record = self.config, self.record
        planned = []
        for key in keys:
            if key.joints == "bushing" and not self.complete_tables:
                record.failures.append(("rides", key.label, "skipped: a stiffness table is missing"))
                continue
            schedule = None
            if key.frozen:
                source = record.rides.get(key.schedule_source)
                if source is None:
                    record.failures.append(("sensitivity", key.label, "skipped: its adaptive "
                                            f"reference ({key.schedule_source.label}) failed"))
                    continue
                schedule = str(source.directory / "steps.csv")
            perturbation, arguments = self._variable(key)
            if not perturbation:
                record.failures.append(("sensitivity", key.label, "skipped: the FE rerun of "
                                        f"{key.variable} failed"))
                continue
            road, duration = self.roads[key.comfort]
            inputs = {**self.vehicle_inputs, "speed": key.speed, "joints": key.joints,
                      **perturbation, "rtol": config.rtol * key.tolerance,
                      "atol": config.atol * key.tolerance,
                      "schedule": file_digest(schedule) if schedule else None}
            if key.comfort:
                inputs.update(road=file_digest(road), duration=duration)
            if key.joints == "ideal":
                inputs.pop("tables")  # the ideal variant has no bushings
            planned.append((key, key.label, inputs, stages.ride,
                            {"vehicle_file": str(config.vehicle), "road_file": str(road),
                             "tables": self.tables, "speed": key.speed, "joints": key.joints,
                             "rtol": inputs["rtol"], "atol": inputs["atol"],
                             "output_step": config.output_step,
                             "duration": duration, "schedule_file": schedule,
                             "figures": key.tolerance == 1.0 and not key.frozen, **arguments}))
        return planned


def laws_digest(path: str | Path) -> str:
    """Digest of the laws of a table file (knots, values, slopes), not of its derivatives or
    provenance: a ride depends on the laws alone, so asking for another design parameter's
    derivatives does not invalidate the rides."""
    table = read_table(path)
    return input_key({case: [law.x.tolist(), law.f.tolist(), law.k.tolist()]
                      for case, law in sorted(table.laws.items())})


def _coverage(components, record) -> list[CoverageRow]:
    """Peak deformation against the reach of its law, per component, over the bushing rides."""
    reach = {}
    for name, entry in record.tables.items():
        table = read_table(entry.directory / "table.json")
        reach.update({(name, case): law.reach for case, law in table.laws.items()})
    peaks = {key: json.loads((entry.directory / "ride.json").read_text())["peaks"]
             for key, entry in record.rides.items() if key.joints == "bushing"}
    return coverage([c for c in components if c.fe_bushing in record.tables], reach, peaks)


def extend_ranges(config, specs, record, short, round_number) -> bool:
    """Extend the FE cases behind the ``short`` rows; False (and a failure recorded) if no more
    rounds are allowed or a range would exceed what the rubber can take."""
    if round_number == config.coverage_rounds:
        for row in short:
            record.failures.append(("coverage", f"{row.component.bushing} {row.component.component}",
                                    f"still beyond its FE range after {config.coverage_rounds} "
                                    "extension rounds (coverage.rounds)"))
        return False
    peaks: dict[tuple[str, str], tuple[float, CoverageRow]] = {}
    for row in short:
        case = (row.component.fe_bushing, row.component.case)
        if case not in peaks or row.worst[1] > peaks[case][0]:
            peaks[case] = (row.worst[1], row)
    for (name, case), (peak, row) in sorted(peaks.items()):
        maximum, steps = record.ranges[(name, case)]
        new, new_steps = extended_range(peak, config.coverage_margin, maximum, steps,
                                        row.component.rotation)
        limit = deformation_limit(specs[name], case)
        unit, scale = ("deg", 180 / math.pi) if row.component.rotation else ("mm", 1e3)
        if new > limit:
            record.failures.append(("coverage", f"{name} {case}", (
                f"the ride {row.worst[0].label} deforms {row.component.bushing} {row.component.component} "
                f"by {peak * scale:.3g} {unit}; a range of {new * scale:.3g} {unit} would exceed "
                f"what the rubber can take ({limit * scale:.3g} {unit}): not extended")))
            return False
        text = (f"{name} {case}: {maximum * scale:.3g} -> {new * scale:.3g} {unit} in {new_steps} "
                f"increments (peak {peak * scale:.3g} {unit}, {row.worst[0].label})")
        log.info("coverage round %d: extending %s", round_number + 1, text)
        record.extensions.append(text)
        record.ranges[(name, case)] = (new, new_steps)
    return True
