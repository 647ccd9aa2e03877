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
from bushride.table import KnotDerivative, StiffnessTable, read_table, write_table
from fecharac.config import load_bushing, mesh_bushing
from fecharac.curve import read_curve_csv, write_curve_csv
from fecharac.curve_derivatives import read_derivatives_csv, write_derivatives_csv
from fecharac.fit import fit_curve
from fecharac.geometry import MeshGeometry
from fecharac.geometry_parameters import geometry_parameter
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.material_parameters import material_parameters
from fecharac.mesh import MeshSpec
from fecharac.plot import plot_curves
from fecharac.results import case_record
from mbsim.bushings import ROTATIONAL, table_key
from mbsim.io import write_sensitivity_csv
from mbsim.vehicle import output
from mbsim.vehicle.data import Vehicle, read_vehicle
from mbsim.vehicle.ride import RideFailure
from mbsim.vehicle.ride import ride as ride_vehicle
from mbsim.vehicle.road import read_road
from pipeline.design import direct_parameters, law_direction, with_parameters


class StageFailure(RuntimeError):
    """A stage that ran but did not produce a complete result (message says where and why)."""


def fe_case(bushing_file: str, case: str, out_dir: str, mesh: dict | None = None,
            steps: int | None = None, maximum: float | None = None,
            derivatives: list[str] | None = None, design: list | None = None) -> dict:
    """One FE load case of one bushing → ``<case>.csv`` and ``<case>.json`` in ``out_dir``.

    ``mesh`` (a ``[mesh]`` table), ``steps`` and ``maximum`` (the range, m or rad) override the
    bushing file's (the quick study; a range extended to cover the rides); a user mesh
    (``[geometry] kind = "mesh"``) has no element counts to override and is used as it is. ``derivatives``:
    design parameters (constants of the law, dimensions) whose exact derivatives of the curve
    go into ``<case>.derivatives.csv`` (:mod:`fecharac.derivatives`). ``design``:
    ``[[parameter, value], …]`` replaces those constants or dimensions of the bushing file (SI),
    all at once.
    A failed case keeps its converged part in the CSV and raises :class:`StageFailure`.
    """
    spec = load_bushing(bushing_file)
    if mesh is not None and not isinstance(spec.geometry, MeshGeometry):   # a user mesh is kept
        spec = replace(spec, mesh=MeshSpec(int(mesh["radial"]), int(mesh["circumferential"]),
                                           int(mesh["axial"]) if spec.mesh.axial else None))
    if design:
        spec = with_parameters(spec, {name: float(value) for name, value in design})
    case_spec = next(c for c in spec.cases if c.case is LoadCase(case))
    n_steps = steps or case_spec.steps
    bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
    material = material_parameters(spec.material)
    parameters = tuple(material[n] if n in material else
                       geometry_parameter(spec.geometry, spec.mesh, n) for n in derivatives or ())
    result = run_case(bushing, case_spec.case, maximum or case_spec.maximum, n_steps, spec.solver,
                      provenance={"bushing": spec.name, "input_hash": spec.sha256},
                      parameters=parameters, direction=case_spec.direction)
    out = Path(out_dir)
    write_curve_csv(result.curve, out / f"{case}.csv")
    if result.derivatives is not None:
        write_derivatives_csv(result.derivatives, out / f"{case}.derivatives.csv")
    record = case_record(result, n_steps)
    record["elements"] = bushing.mesh.n_elements
    write_text_atomic(out / f"{case}.json", json.dumps(record, indent=1))
    if not result.success:
        raise StageFailure(f"{spec.source}: case {case!r} failed: {result.path.message}")
    return {"wall_time_s": result.wall_time, "increments": record["increments"],
            "newton_iterations": int(sum(record["newton_iterations"])),
            "elements": bushing.mesh.n_elements}


def fit_bushing(bushing: str, curve_files: dict[str, str], out_dir: str,
                derivative_files: dict[str, str] | None = None) -> dict:
    """Fit every curve of a bushing → ``table.json`` and the Fig. 5-style ``curves.png``.

    ``derivative_files``: by case, the ``<case>.derivatives.csv`` of the FE; the table carries
    those derivatives on the law's knots (the curve's points).
    """
    curves = [read_curve_csv(path, case) for case, path in sorted(curve_files.items())]
    laws, errors, derivatives = {}, {}, {}
    for curve in curves:
        laws[curve.case], errors[curve.case] = fit_curve(curve)
        if derivative_files and curve.case in derivative_files:
            found = read_derivatives_csv(derivative_files[curve.case], curve.case)
            if not np.array_equal(found.abscissa, curve.abscissa):
                raise StageFailure(f"{derivative_files[curve.case]}: its abscissa is not that of "
                                   f"the curve {curve_files[curve.case]}")
            derivatives[curve.case] = {n: KnotDerivative(u, found.column(n))
                                       for n, u in zip(found.names, found.units)}
    out = Path(out_dir)
    provenance = {"curves": curve_files, **({"derivatives": derivative_files} if derivatives else {})}
    write_table(StiffnessTable(bushing, laws, provenance, errors, derivatives=derivatives),
                out / "table.json")
    plot_curves(curves, out / "curves.png", title=bushing, laws=laws)
    return {"fit_errors": errors}


def vehicle_with_tables(car: Vehicle, tables: dict[str, str]) -> Vehicle:
    """``car`` with the laws of the named bushings (RB1, …, SB) taken from stiffness-table files;
    each component uses its default law of the table (:func:`mbsim.bushings.table_key`: its FE
    case, for a general bushing its directional case or component where the table has one)."""
    bushings = dict(car.bushings)
    for name, path in tables.items():
        spec, table = bushings[name], read_table(path)
        keys = {c: table_key(spec.kind, c, table) for c in spec.laws}
        laws = {c: table.component_law(keys[c], rotation=c in ROTATIONAL) for c in spec.laws}
        sources = {c: f"{path}:{keys[c]}" for c in spec.laws}
        bushings[name] = replace(spec, laws=laws, sources=sources)
    return replace(car, bushings=bushings)


def ride(vehicle_file: str, road_file: str, tables: dict[str, str], speed: float, joints: str,
         scales: list, rtol: float, atol: float, output_step: float, duration: float | None,
         out_dir: str, schedule_file: str | None = None, directions: list | None = None,
         sensitivity: list | None = None, figures: bool = True) -> dict:
    """One ride → ``ride.csv``, ``ride.json``, ``steps.csv`` (end time of every accepted step, s),
    with ``figures`` ``ride.png`` (and ``rb1.png``) in ``out_dir``.

    ``scales``: ``[[group, component, factor], …]`` stiffness factors (damping b unchanged);
    ``duration`` (s) shortens the ride (None: the road's full ride); ``schedule_file``: the
    ``steps.csv`` of a reference ride whose steps this one replays (frozen step sequence, for
    finite-difference sensitivities). ``directions``: ``[[vehicle bushing, parameter, value,
    step], …]``: that bushing's table is replaced by its law direction
    (:func:`pipeline.design.law_direction`), written as ``<vehicle bushing>.table.json`` in
    ``out_dir`` and read from there. ``sensitivity``: the design variables whose sensitivities
    the ride carries by direct differentiation (:func:`pipeline.design.direct_parameters`),
    written to ``sensitivities.csv`` (``time``, ``<column>/<design variable>`` = ∂column/∂ln p,
    :func:`mbsim.io.write_sensitivity_csv`). A ride that fails keeps what it computed up to the
    failure and raises :class:`StageFailure`.
    """
    out = Path(out_dir)
    tables = dict(tables)
    for name, parameter, value, step in directions or ():
        path = out / f"{name}.table.json"
        write_table(law_direction(read_table(tables[name]), parameter, value, step), path)
        tables[name] = str(path)
    car = vehicle_with_tables(read_vehicle(vehicle_file), tables)
    combined, law_directions = (direct_parameters(car, {v: read_table(tables[v]) for v in tables},
                                                  sensitivity) if sensitivity else (None, None))
    what = f"ride {joints} at {speed} m/s, scales {scales}" + (
        f", law directions {directions}" if directions else "") + (
        f", direct sensitivities to {', '.join(combined)}" if combined else "")
    schedule = (np.loadtxt(schedule_file, delimiter=",", skiprows=1, ndmin=1)
                if schedule_file else None)
    try:
        result = ride_vehicle(car, read_road(road_file), speed, joints,
                              scales={(g, c): f for g, c, f in scales}, rtol=rtol, atol=atol,
                              t_end=duration, output_step=output_step, schedule=schedule,
                              sensitivity=combined, directions=law_directions)
    except RideFailure as exc:
        raise StageFailure(f"{what}: {exc}") from None
    output.write_csv(out / "ride.csv", result.columns)
    output.write_csv(out / "steps.csv", {"time": result.step_times})
    output.write_json(out / "ride.json", result.summary)
    if result.sensitivities is not None:
        write_sensitivity_csv(out / "sensitivities.csv", result.columns["time"], result.sensitivities)
    if figures:
        output.plot_ride(out / "ride.png", result.columns, result.summary)
        if joints == "bushing":
            output.plot_rb1(out / "rb1.png", result.columns, result.summary)
    if not result.success:
        raise StageFailure(f"{what}: {result.message}")
    return {"wall_time_s": result.summary["wall_time_s"], "t_end": result.summary["t_end"],
            "steps": result.summary["steps"]}
