"""The work of each pipeline stage, as module-level task functions (picklable for processes
and Dask workers). Each task reads its inputs from files, writes its outputs into the cache
folder ``out_dir`` it is given, and returns a small JSON-able dict of metadata; it raises on
failure (the runner reports it and the entry is not sealed, so a rerun retries it).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from bushride.atomic import write_text_atomic
from bushride.table import StiffnessTable, read_table, write_table
from fecharac.config import load_bushing, mesh_bushing
from fecharac.curve import read_curve_csv, write_curve_csv
from fecharac.fit import fit_curve
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.mesh import MeshSpec
from fecharac.plot import plot_curves
from fecharac.results import case_record
from mbsim.bushings import DEFAULT_TABLE_CASE, ROTATIONAL
from mbsim.vehicle import output
from mbsim.vehicle.data import Vehicle, read_vehicle
from mbsim.vehicle.ride import RideFailure
from mbsim.vehicle.ride import ride as ride_vehicle
from mbsim.vehicle.road import read_road


class StageFailure(RuntimeError):
    """A stage that ran but did not produce a complete result (message says where and why)."""


def fe_case(bushing_file: str, case: str, out_dir: str, mesh: dict | None = None,
            steps: int | None = None, maximum: float | None = None) -> dict:
    """One FE load case of one bushing → ``<case>.csv`` and ``<case>.json`` in ``out_dir``.

    ``mesh`` (a ``[mesh]`` table), ``steps`` and ``maximum`` (the range, m or rad) override the
    bushing file's (the quick study; a range extended to cover the rides).
    A failed case keeps its converged part in the CSV and raises :class:`StageFailure`.
    """
    spec = load_bushing(bushing_file)
    if mesh is not None:
        spec = replace(spec, mesh=MeshSpec(int(mesh["radial"]), int(mesh["circumferential"]),
                                           int(mesh["axial"]) if spec.mesh.axial else None))
    case_spec = next(c for c in spec.cases if c.case is LoadCase(case))
    n_steps = steps or case_spec.steps
    bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
    result = run_case(bushing, case_spec.case, maximum or case_spec.maximum, n_steps, spec.solver,
                      provenance={"bushing": spec.name, "input_hash": spec.sha256})
    out = Path(out_dir)
    write_curve_csv(result.curve, out / f"{case}.csv")
    record = case_record(result, n_steps)
    record["elements"] = bushing.mesh.n_elements
    write_text_atomic(out / f"{case}.json", json.dumps(record, indent=1))
    if not result.success:
        raise StageFailure(f"{spec.source}: case {case!r} failed: {result.path.message}")
    return {"wall_time_s": result.wall_time, "increments": record["increments"],
            "newton_iterations": int(sum(record["newton_iterations"])),
            "elements": bushing.mesh.n_elements}


def fit_bushing(bushing: str, curve_files: dict[str, str], out_dir: str) -> dict:
    """Fit every curve of a bushing → ``table.json`` and the Fig. 5-style ``curves.png``."""
    curves = [read_curve_csv(path, case) for case, path in sorted(curve_files.items())]
    laws, errors = {}, {}
    for curve in curves:
        laws[curve.case], errors[curve.case] = fit_curve(curve)
    out = Path(out_dir)
    write_table(StiffnessTable(bushing, laws, {"curves": curve_files}, errors), out / "table.json")
    plot_curves(curves, out / "curves.png", title=bushing, laws=laws)
    return {"fit_errors": errors}


def vehicle_with_tables(car: Vehicle, tables: dict[str, str]) -> Vehicle:
    """``car`` with the laws of the named bushings (RB1, …, SB) taken from stiffness-table files;
    each component uses its default FE case (:data:`mbsim.bushings.DEFAULT_TABLE_CASE`)."""
    bushings = dict(car.bushings)
    for name, path in tables.items():
        spec, table = bushings[name], read_table(path)
        laws = {c: table.component_law(DEFAULT_TABLE_CASE[(spec.kind, c)], rotation=c in ROTATIONAL)
                for c in spec.laws}
        sources = {c: f"{path}:{DEFAULT_TABLE_CASE[(spec.kind, c)]}" for c in spec.laws}
        bushings[name] = replace(spec, laws=laws, sources=sources)
    return replace(car, bushings=bushings)


def ride(vehicle_file: str, road_file: str, tables: dict[str, str], speed: float, joints: str,
         scales: list, rtol: float, atol: float, output_step: float, duration: float | None,
         out_dir: str, schedule_file: str | None = None) -> dict:
    """One ride → ``ride.csv``, ``ride.json``, ``steps.csv`` (end time of every accepted step, s),
    ``ride.png`` (and ``rb1.png``) in ``out_dir``.

    ``scales``: ``[[group, component, factor], …]`` stiffness factors (damping b unchanged);
    ``duration`` (s) shortens the ride (None: the road's full ride); ``schedule_file``: the
    ``steps.csv`` of a reference ride whose steps this one replays (frozen step sequence, for
    finite-difference sensitivities). A ride that fails keeps what it computed up to the
    failure and raises :class:`StageFailure`.
    """
    car = vehicle_with_tables(read_vehicle(vehicle_file), tables)
    schedule = (np.loadtxt(schedule_file, delimiter=",", skiprows=1, ndmin=1)
                if schedule_file else None)
    try:
        result = ride_vehicle(car, read_road(road_file), speed, joints,
                              scales={(g, c): f for g, c, f in scales}, rtol=rtol, atol=atol,
                              t_end=duration, output_step=output_step, schedule=schedule)
    except RideFailure as exc:
        raise StageFailure(f"ride {joints} at {speed} m/s, scales {scales}: {exc}") from None
    out = Path(out_dir)
    output.write_csv(out / "ride.csv", result.columns)
    output.write_csv(out / "steps.csv", {"time": result.step_times})
    output.write_json(out / "ride.json", result.summary)
    output.plot_ride(out / "ride.png", result.columns, result.summary)
    if joints == "bushing":
        output.plot_rb1(out / "rb1.png", result.columns, result.summary)
    if not result.success:
        raise StageFailure(f"ride {joints} at {speed} m/s, scales {scales}: {result.message}")
    return {"wall_time_s": result.summary["wall_time_s"], "t_end": result.summary["t_end"],
            "steps": result.summary["steps"]}
