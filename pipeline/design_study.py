"""The design search in the study (``[design]``, :mod:`pipeline.search`): every design point
re-characterised by FE and ridden, through the stage cache.

A point ``p`` (values of the searched design parameters, SI) is evaluated as follows:

1. FE: every case the vehicle uses of each FE bushing with a parameter changed, with ALL its
   changed parameters at once (:func:`pipeline.design.with_parameters`) and the exact
   derivatives with respect to its searched parameters; over the study's FE ranges (those it
   ended with, after its own extensions). A bushing left at its baseline keeps the study's
   table, which carries those derivatives already.
2. fit, as in the study.
3. the ride at the sensitivity speed with bushing joints, carrying the direct sensitivities of
   the searched parameters at ``p`` (law directions ``p ∂F/∂p`` of the point's own tables), on
   the step sequence of the study's adaptive reference ride: every point rides the same steps,
   so a_wz and the peak are smooth functions of p (no step-size switching between points) and
   the direct sensitivities are their derivatives to the integration error.
4. coverage: the point's ride must stay within the FE range of every law it uses
   (:mod:`pipeline.coverage`); a case that falls short is extended for this point, as the study
   does, and steps 1–3 are redone (at most ``coverage.rounds`` times). Every point starts from
   the study's ranges, so that its result depends on ``p`` alone.

Then a_wz and its gradient (:func:`pipeline.comfort.comfort_sensitivity`), and the constrained
peak and its gradient (:func:`pipeline.analysis.peak_sensitivities`), all from that one ride.
Each stage's tasks go through the cache (stages ``design-fe``, ``design-fit``,
``design-ride``), so a point met again, or the search of an unchanged study run again, costs
nothing but reading.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from tqdm import tqdm

from bushride.table import read_table
from fecharac.config import load_bushing
from pipeline.analysis import peak_deformations, peak_sensitivities, read_direct, read_ride
from pipeline.cache import CacheEntry, StageCache, code_version
from pipeline.comfort import comfort_sensitivity, weighted_rms
from pipeline.config import PipelineConfig
from pipeline.coverage import coverage
from pipeline.design import with_parameters
from pipeline.search import Evaluation, Iterate, PointFailure, Problem, SearchResult, search
from pipeline.study import (RideKey, RidePlan, StageRunner, StudyRecord, extend_ranges, fe_task,
                            fit_task, used_cases, vehicle_components)

log = logging.getLogger("pipeline")


@dataclass
class DesignRecord:
    """What the design search produced: the search result, the ride folder of every evaluated
    point (values → entry), the FE ranges it extended, and its wall time (s)."""

    result: SearchResult
    rides: dict[tuple[float, ...], CacheEntry] = field(default_factory=dict)
    extensions: list[str] = field(default_factory=list)
    seconds: float = 0.0


def run_design(config: PipelineConfig, out, record: StudyRecord, jobs: int = 1,
               scheduler: str | None = None, force: bool = False) -> DesignRecord | None:
    """Run the design search of ``config`` on the study ``record`` (into ``out``'s cache); None
    if there is none, or if the study's baseline it needs failed (recorded as a failure)."""
    design = config.design
    if design is None:
        return None
    reference = RideKey(config.sensitivity_speed, "bushing")
    if reference not in record.rides or len(record.tables) != len(config.bushing_files):
        record.failures.append(("design", "search", "skipped: the study's tables or its "
                                f"adaptive reference ride ({reference.label}) failed"))
        return None
    t0 = time.perf_counter()
    bar = tqdm(desc="design", unit="task", position=0)
    runner = StageRunner(StageCache(out / "cache"), record, jobs, scheduler, force, bar)
    points = DesignPoints(config, record, runner)
    problem = Problem(tuple(v.name for v in design.variables),
                      tuple(v.value for v in design.variables), design.lower, design.upper,
                      design.peak_limit, design.method, design.penalty, design.max_iterations,
                      design.tolerance)

    def progress(iterate: Iterate) -> None:
        e = iterate.evaluation
        text = (f"iteration {iterate.iteration}: a_wz {e.objective:.5g} m/s², "
                f"{design.constraint} {e.peak:.5g}, " + ", ".join(
                    f"{n} {v:.5g}" for n, v in zip(problem.names, e.values)))
        bar.set_postfix_str(text)
        log.info("design %s (%d points evaluated)", text, iterate.evaluations)

    try:
        result = search(problem, points.evaluate, on_iterate=progress)
    except PointFailure as exc:        # the baseline itself
        record.failures.append(("design", "baseline", str(exc)))
        return None
    finally:
        bar.close()
    if not result.success:
        log.warning("design search: %s", result.message)
    seconds = time.perf_counter() - t0
    log.info("design search: %d iterations, %d points, %.1f s: %s", len(result.path) - 1,
             result.evaluations, seconds, result.message)
    return DesignRecord(result, points.rides, points.extensions, seconds)


class DesignPoints:
    """The evaluation of design points (see the module's docstring)."""

    def __init__(self, config: PipelineConfig, record: StudyRecord, runner: StageRunner):
        self.config, self.record, self.runner = config, record, runner
        self.variables = config.design.variables
        self.specs = {name: load_bushing(f) for name, f in config.bushing_files.items()}
        self.used = used_cases(config)
        self.components = vehicle_components(config)
        self.fe_code = code_version("fecharac", "bushride", "pipeline.stages", "pipeline.design")
        self.ride_code = code_version("mbsim", "fecharac", "bushride", "pipeline.stages",
                                      "pipeline.design")
        self.rides: dict[tuple[float, ...], CacheEntry] = {}
        self.extensions: list[str] = []

    def evaluate(self, values: tuple[float, ...]) -> Evaluation:
        config, record = self.config, self.record
        changes: dict[str, dict[str, float]] = {}
        for dv, value in zip(self.variables, values):
            if value != dv.value:
                changes.setdefault(dv.bushing, {})[dv.parameter] = value
        specs = {**self.specs, **{n: with_parameters(self.specs[n], c) for n, c in changes.items()}}
        what = ", ".join(f"{dv.name} = {v:.6g}" for dv, v in zip(self.variables, values))
        local = StudyRecord(ranges=dict(record.ranges))      # this point's FE ranges
        for round_number in range(config.coverage_rounds + 1):
            tables = self._tables(changes, specs, local.ranges, what)
            entry = self._ride(tables, values, what)
            reach = {(name, case): law.reach for name, e in tables.items()
                     for case, law in read_table(e.directory / "table.json").laws.items()}
            peaks = read_ride(entry.directory)[1]["peaks"]
            short = [row for row in coverage(self.components, reach, {RideKey(
                config.sensitivity_speed, "bushing", frozen=True, direct=True): peaks})
                if not row.covered]
            if not short:
                break
            if not extend_ranges(config, specs, local, short, round_number):
                raise PointFailure(f"design point {what}: " + "; ".join(
                    f"{label}: {error}" for _, label, error in local.failures))
        self.extensions += [f"{what}: {text}" for text in local.extensions]
        self.rides[tuple(values)] = entry
        return self._read(entry, values)

    def _tables(self, changes, specs, ranges, what) -> dict[str, CacheEntry]:
        """FE bushing → fit entry at this point: the study's, or that of a new FE and fit of a
        bushing with parameters changed or FE ranges extended."""
        tables, fe_planned, bushings = dict(self.record.tables), [], []
        for name in self.config.bushing_files:
            extended = any(ranges[(name, c)] != self.record.ranges[(name, c)] for c in self.used[name])
            if name not in changes and not extended:
                continue
            design = [[n, v] for n, v in sorted(changes.get(name, {}).items())] or None
            derivatives = sorted(dv.parameter for dv in self.variables if dv.bushing == name)
            fe_planned += [fe_task(self.config, name, specs[name], case, ranges[(name, case)],
                                   self.fe_code, (name, case), derivatives, design)
                           for case in sorted(self.used[name])]
            bushings.append(name)
        if not bushings:
            return tables
        fe = self._stage("design-fe", fe_planned, what)
        fits = self._stage("design-fit", [fit_task(
            name, name, f"{name} (design point)", {c: fe[(name, c)] for c in self.used[name]},
            self.fe_code) for name in bushings], what)
        return {**tables, **fits}

    def _ride(self, tables, values, what) -> CacheEntry:
        key = RideKey(self.config.sensitivity_speed, "bushing", frozen=True, direct=True)
        plan = RidePlan(self.config, self.record, self.ride_code, tables=tables,
                        direct=list(zip(self.variables, values)))
        planned = [(k, f"design point {what}", *rest) for k, _, *rest in plan.plan([key])]
        return self._stage("design-ride", planned, what)[key]

    def _stage(self, name: str, planned: list, what: str) -> dict:
        failures = len(self.record.failures)
        entries = self.runner.stage(name, planned)
        if len(self.record.failures) > failures or len(entries) < len(planned):
            errors = "; ".join(f"{label}: {error}" for _, label, error in self.record.failures[failures:])
            raise PointFailure(f"design point {what}: {errors or 'a task failed'}")
        return entries

    def _read(self, entry: CacheEntry, values) -> Evaluation:
        """a_wz, the constrained peak and their sensitivities to the searched parameters, from
        the point's ride."""
        cols, summary = read_ride(entry.directory)
        direct = read_direct(entry.directory)
        t, az, constraint = cols["time"], cols["chassis.az"], self.config.design.constraint
        peaks = {dv.name: peak_sensitivities(cols, summary, direct, dv.name)[constraint]
                 for dv in self.variables}
        return Evaluation(tuple(values), weighted_rms(t, az),
                          tuple(comfort_sensitivity(t, az, direct["chassis.az", dv.name])
                                for dv in self.variables),
                          peak_deformations(summary)[constraint][0],
                          tuple(peaks[dv.name] for dv in self.variables))
