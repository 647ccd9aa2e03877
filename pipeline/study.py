"""Orchestration: FE → fit → rides → sensitivity rides, through the stage cache and the runner.

Every stage builds its tasks, takes what the cache already holds (unless ``force``), runs the
rest in parallel, and seals the entries of the tasks that succeeded. A failed task is logged
with its parameters and error; what does not depend on it still completes, and a rerun resumes
from the cache.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from fecharac.config import load_bushing
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.road import read_road
from pipeline import stages
from pipeline.cache import CacheEntry, StageCache, code_version, file_digest
from pipeline.config import PipelineConfig
from pipeline.executor import Task, run_tasks

log = logging.getLogger("pipeline")


@dataclass(frozen=True)
class RideKey:
    """One ride of the study: speed (m/s), joints variant, scaled design variable, tolerance, and
    whether it replays the step sequence of the adaptive reference ride at that tolerance
    (``frozen``; every sensitivity ride does, :mod:`mbsim.radau`)."""

    speed: float
    joints: str
    variable: str | None = None   # design variable scaled, or None for the reference
    factor: float = 1.0           # its scale factor
    tolerance: float = 1.0        # rtol, atol multiplied by this
    frozen: bool = False

    @property
    def label(self) -> str:
        text = f"{self.joints} {self.speed * 3.6:.0f} km/h"
        if self.variable:
            text += f" {self.variable} x{self.factor:g}"
        if self.tolerance != 1.0:
            text += f" tol x{self.tolerance:g}"
        if self.frozen:
            text += " (frozen steps)"
        return text

    @property
    def schedule_source(self) -> "RideKey":
        """The adaptive ride whose steps a frozen ride replays."""
        return RideKey(self.speed, self.joints, tolerance=self.tolerance)


@dataclass
class StudyRecord:
    """What a study produced: cache folders by task, failures, and wall time per stage."""

    fe: dict[tuple[str, str], CacheEntry] = field(default_factory=dict)
    tables: dict[str, CacheEntry] = field(default_factory=dict)
    rides: dict[RideKey, CacheEntry] = field(default_factory=dict)
    failures: list[tuple[str, str, str]] = field(default_factory=list)  # stage, label, error
    stage_seconds: dict[str, float] = field(default_factory=dict)      # wall time of this run
    computed: dict[str, int] = field(default_factory=dict)              # tasks run per stage
    planned: dict[str, int] = field(default_factory=dict)               # tasks per stage
    task_seconds: dict[str, float | None] = field(default_factory=dict)
    """Per stage, the time of every result when it was computed, cached ones included (s; None
    if a cached result did not record it)."""


def validate_inputs(config: PipelineConfig) -> None:
    """Load every input file once, so a bad bushing, vehicle or road fails before any work."""
    for file in config.bushing_files.values():
        load_bushing(file)
    read_vehicle(config.vehicle)
    read_road(config.road)


def sensitivity_rides(config: PipelineConfig) -> list[RideKey]:
    """Bushing rides at the sensitivity speed: the adaptive reference (whose steps the others
    replay), the reference and the perturbed rides on its frozen steps, and the same at the
    tightened tolerance of the tolerance study (forward differences)."""
    h, v = config.perturbation, config.sensitivity_speed
    keys = [RideKey(v, "bushing"), RideKey(v, "bushing", frozen=True)]
    for dv in config.design_variables:
        keys.append(RideKey(v, "bushing", dv.name, 1.0 + h, frozen=True))
        if "central" in config.schemes:
            keys.append(RideKey(v, "bushing", dv.name, 1.0 - h, frozen=True))
    if config.tolerance_factor:
        tol = config.tolerance_factor
        keys += [RideKey(v, "bushing", tolerance=tol), RideKey(v, "bushing", tolerance=tol, frozen=True)]
        keys += [RideKey(v, "bushing", dv.name, 1.0 + h, tol, frozen=True) for dv in config.design_variables]
    return keys


def run_study(config: PipelineConfig, out: Path, jobs: int = 1, scheduler: str | None = None,
              force: bool = False) -> StudyRecord:
    """Run (or resume) the whole study into ``out``; returns where everything is."""
    cache = StageCache(out / "cache")
    record = StudyRecord()
    fe_code = code_version("fecharac", "bushride", "pipeline.stages")
    ride_code = code_version("mbsim", "fecharac", "bushride", "pipeline.stages")
    overall = tqdm(total=planned_task_count(config), desc="study", unit="task", position=0)
    try:
        return _stages(config, cache, record, fe_code, ride_code, jobs, scheduler, force, overall)
    finally:
        overall.close()


def planned_task_count(config: PipelineConfig) -> int:
    """Tasks of a whole study (FE cases, fits, rides, sensitivity rides), cached or not."""
    fe = sum(len(load_bushing(f).cases) for f in config.bushing_files.values())
    rides = {RideKey(v, j) for v in config.speeds for j in config.joints} | set(sensitivity_rides(config))
    return fe + len(config.bushing_files) + len(rides)


def _stages(config, cache, record, fe_code, ride_code, jobs, scheduler, force, overall):

    def stage(name, planned):
        """Run the planned (label, inputs, function, kwargs) tasks of a stage through the cache."""
        t0 = time.perf_counter()
        entries, tasks, fresh = {}, [], []
        seconds = 0.0
        for key, label, inputs, function, kwargs in planned:
            hit = None if force else cache.lookup(name, inputs)
            if hit is not None:
                entries[key] = hit
                recorded = hit.metadata().get("seconds")
                seconds = None if recorded is None or seconds is None else seconds + float(recorded)
                continue
            entry = cache.fresh(name, inputs)
            tasks.append(Task(label, function, {**kwargs, "out_dir": str(entry.directory)}))
            fresh.append((key, entry, inputs))
        log.info("stage %s: %d tasks, %d cached", name, len(planned), len(planned) - len(tasks))
        overall.update(len(planned) - len(tasks))
        for (key, entry, inputs), outcome in zip(fresh, run_tasks(tasks, jobs, scheduler, name, overall)):
            seconds = None if seconds is None else seconds + outcome.seconds
            if outcome.ok:
                entry.seal({"inputs": inputs, "result": outcome.value, "seconds": outcome.seconds})
                entries[key] = entry
            else:
                log.error("stage %s: %s failed: %s", name, outcome.label, outcome.error)
                record.failures.append((name, outcome.label, outcome.error))
        record.stage_seconds[name] = time.perf_counter() - t0
        record.computed[name] = len(tasks)
        record.planned[name] = len(planned)
        record.task_seconds[name] = seconds
        return entries

    # 1. FE curves, one task per bushing and case.
    planned = []
    for name, file in config.bushing_files.items():
        spec = load_bushing(file)
        for case_spec in spec.cases:
            case = case_spec.case.value
            inputs = {"bushing": spec.sha256, "case": case, "mesh": config.mesh_override,
                      "steps": config.steps_override, "code": fe_code}
            planned.append(((name, case), f"{name} {case}", inputs, stages.fe_case,
                            {"bushing_file": str(file), "case": case,
                             "mesh": config.mesh_override, "steps": config.steps_override}))
    record.fe = stage("fe", planned)

    # 2. Stiffness tables, one per bushing whose every case converged.
    planned = []
    for name, file in config.bushing_files.items():
        cases = [c.case.value for c in load_bushing(file).cases]
        if not all((name, c) in record.fe for c in cases):
            record.failures.append(("fit", name, "skipped: an FE case of this bushing failed"))
            continue
        curves = {c: str(record.fe[(name, c)].directory / f"{c}.csv") for c in cases}
        inputs = {"curves": {c: file_digest(p) for c, p in curves.items()}, "code": fe_code}
        planned.append((name, f"fit {name}", inputs, stages.fit_bushing,
                        {"bushing": name, "curve_files": curves}))
    record.tables = stage("fit", planned)

    # 3-4. Rides: every speed and variant, then the sensitivity rides.
    tables = {config.table_targets[name]: str(entry.directory / "table.json")
              for name, entry in record.tables.items()}
    vehicle_inputs = {"vehicle": file_digest(config.vehicle), "road": file_digest(config.road),
                      "tables": {k: file_digest(p) for k, p in sorted(tables.items())},
                      "output_step": config.output_step, "duration": config.ride_duration,
                      "code": ride_code}
    complete_tables = len(tables) == len(config.bushing_files)
    scales = {dv.name: (dv.group, dv.component) for dv in config.design_variables}

    def plan_rides(keys):
        planned = []
        for key in keys:
            if key.joints == "bushing" and not complete_tables:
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
            scale = [[*scales[key.variable], key.factor]] if key.variable else []
            inputs = {**vehicle_inputs, "speed": key.speed, "joints": key.joints, "scales": scale,
                      "rtol": config.rtol * key.tolerance, "atol": config.atol * key.tolerance,
                      "schedule": file_digest(schedule) if schedule else None}
            if key.joints == "ideal":
                inputs.pop("tables")  # the ideal variant has no bushings
            planned.append((key, key.label, inputs, stages.ride,
                            {"vehicle_file": str(config.vehicle), "road_file": str(config.road),
                             "tables": tables, "speed": key.speed, "joints": key.joints,
                             "scales": scale, "rtol": inputs["rtol"], "atol": inputs["atol"],
                             "output_step": config.output_step,
                             "duration": config.ride_duration, "schedule_file": schedule}))
        return planned

    # adaptive rides first (every speed and variant, and the references of the sensitivities),
    # then the sensitivity rides on their references' frozen steps
    wanted = [RideKey(v, j) for v in config.speeds for j in config.joints] + sensitivity_rides(config)
    adaptive = list(dict.fromkeys(k for k in wanted if not k.frozen))
    record.rides = stage("rides", plan_rides(adaptive))
    record.rides.update(stage("sensitivity", plan_rides([k for k in wanted if k.frozen])))
    return record
