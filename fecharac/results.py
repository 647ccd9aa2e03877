"""Run records and field output of ``fecharac curves``: ``run.json`` and VTU files.

Both are written atomically (temporary file in the destination folder, then rename).

``run.json`` keys: ``format`` (:data:`RUN_FORMAT`), ``version``, ``bushing``, ``input_hash`` (sha256 of the bushing file), ``input`` (path,
sha256, parsed document), ``axisymmetric`` (the part is axisymmetric,
:func:`fecharac.symmetry.is_axisymmetric`: ``fecharac fit`` then makes a table by case, else a
six-component table), ``mesh`` (kind, counts, elements, nodes, dofs), ``material``,
``versions`` (Python and packages), ``cases`` (per case: success, message, ``stopped`` (the
case was ended where a void's faces touch, :mod:`fecharac.void_closure`: not a solver failure,
the curve is physical up to its last point), max, steps,
load factors, Newton iterations and residual norms per increment, cut-backs, residual
evaluations, tangent assemblies, factorisations and their wall times, reactions, for the
radial case and each named radial case (``[[cases.radial_along]]``, listed under its name) its
``direction_rad`` (the motion's direction from the x axis), for a named case ``load_case``
(``"radial"``), and ``csv``:
the curve file's name and sha256; with ``--derivatives`` also ``derivatives``: the
derivatives file's name and sha256, the parameters, and the refinement sweeps of each state's
adjoint solve, −1 where the tangent was factorised instead), ``success`` (every case
converged), ``partial`` (its negation: some case stopped early) and ``wall_time_s``. ``fecharac fit`` reads the cases
listed as converged and checks every curve file against its recorded sha256.

VTU (ParaView): the mesh with point data ``displacement`` (m) and cell data ``pressure``
(``p_e`` of the mixed element, Pa, positive in tension) and ``von_mises`` (Cauchy, Pa).
"""

from __future__ import annotations

import json
import os
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import meshio
import numpy as np
from skfem.io.meshio import to_meshio

from bushride.atomic import atomic_path, write_text_atomic
from fecharac.config import BushingSpec
from fecharac.loadcases import BondedBushing, CaseResult, LoadCase
from fecharac.runindex import RUN_FORMAT, RUN_VERSION, sha256_of
from fecharac.symmetry import is_axisymmetric

PACKAGES = ("numpy", "scipy", "scikit-fem", "meshio", "matplotlib", "tqdm", "bushride")


def versions() -> dict[str, str]:
    """Python and package versions of this run."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def case_record(result: CaseResult, steps: int, csv: Path | None = None,
                derivatives: Path | None = None) -> dict:
    """The JSON record of one case; ``csv`` its curve file and ``derivatives`` its derivatives
    file (with the refinement sweeps of each state's adjoint solve), by name and sha256."""
    path = result.path
    record = {
        "success": path.success,
        "message": path.message,
        "stopped": path.stopped,
        "max": result.amplitude,
        "steps": steps,
        "increments": int(path.iterations.size),
        "load_factors": path.load_factors.tolist(),
        "newton_iterations": path.iterations.tolist(),
        "residual_norms_N": [list(h) for h in path.residuals],
        "cutbacks": path.cutbacks,
        "residual_evaluations": path.n_residuals,
        "assemblies": path.n_assemblies,
        "factorisations": path.n_solves,
        "residual_time_s": path.t_residual,
        "assembly_time_s": path.t_assembly,
        "factorisation_time_s": path.t_solve,
        "wall_time_s": result.wall_time,
        "reaction_force_N": result.reactions[:, :3].tolist(),
        "reaction_moment_Nm": result.reactions[:, 3:].tolist(),
    }
    if result.case is LoadCase.RADIAL:
        record["direction_rad"] = result.direction
    if result.name != result.case.value:
        record["load_case"] = result.case.value
    if csv is not None:
        record["csv"] = {"file": csv.name, "sha256": sha256_of(csv)}
    if derivatives is not None:
        record["derivatives"] = {"file": derivatives.name, "sha256": sha256_of(derivatives),
                                 "parameters": list(result.derivatives.names),
                                 "adjoint_sweeps": list(result.adjoint_sweeps)}
    return record


def run_record(spec: BushingSpec, bushing: BondedBushing, records: dict[str, dict],
               wall_time: float) -> dict:
    """The whole ``run.json`` document."""
    mesh, material = bushing.mesh, spec.material
    success = all(r["success"] for r in records.values())
    return {
        "format": RUN_FORMAT,
        "version": RUN_VERSION,
        "bushing": spec.name,
        "input_hash": spec.sha256,
        "input": {"path": str(spec.source), "sha256": spec.sha256, "document": spec.document},
        "axisymmetric": is_axisymmetric(spec.geometry),
        "mesh": {"kind": spec.geometry.kind.value,
                 **({"radial": mesh.spec.radial, "circumferential": mesh.spec.circumferential,
                     "axial": mesh.spec.axial} if mesh.spec is not None else
                    {"file": spec.geometry.file}),
                 "elements": mesh.n_elements, "nodes": mesh.n_nodes,
                 "dofs": bushing.model.n_dofs, "free_dofs": int(bushing.assembler.free.size)},
        "material": {"law": repr(material.isochoric),
                     "initial_shear_modulus_Pa": material.initial_shear_modulus,
                     "bulk_modulus_Pa": material.bulk_modulus},
        "versions": versions(),
        "cases": records,
        "success": success,
        "partial": not success,
        "wall_time_s": wall_time,
    }


def write_run_json(record: dict, path: str | os.PathLike) -> Path:
    """Write a run record as JSON, atomically."""
    return write_text_atomic(path, json.dumps(record, indent=1) + "\n")


def write_vtu(bushing: BondedBushing, u: np.ndarray, path: str | os.PathLike) -> Path:
    """Write the mesh and the fields at displacement ``u`` (n_nodes, 3) to a VTU file."""
    state = bushing.model.state(u)
    mio = to_meshio(bushing.mesh.mesh, encode_cell_data=False)
    mio.point_data = {"displacement": np.asarray(u, dtype=float)}
    mio.cell_data = {"pressure": [state.pressure],
                     "von_mises": [bushing.model.cauchy_von_mises(u)]}
    with atomic_path(path) as tmp:
        meshio.write(tmp, mio, file_format="vtu")
    return Path(path)
