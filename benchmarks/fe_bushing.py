"""Wall time of the four cylindrical load cases of the default 1404-hexahedron bushing.

Usage::

    .venv/bin/python benchmarks/fe_bushing.py [--bushing data/bushings/rb1.toml]
        [--mesh RADIAL CIRCUMFERENTIAL AXIAL] [--axial-grading B] [--cases radial ...] [--superlu]

``--mesh`` replaces the element counts (e.g. ``9 39 13``: 4563 hexahedra; ``12 50 17``:
10 200), ``--axial-grading`` gives that mesh an axial grading β (:class:`fecharac.mesh.MeshSpec`),
``--cases`` keeps only the named cases, ``--superlu`` uses SciPy's SuperLU even where
PARDISO is installed. The header names the sparse factorisation (:mod:`fecharac.linsolve`) and
the entries of the initial tangent ``K_ff`` and of its factors, and the CPU time of the first
residual and tangent (the compiled element kernels of :mod:`fecharac.element_kernels`: about
5 s when numba compiles them, 0.2 s when it loads them from its cache).

Without ``--bushing`` the bushing is the issue §6 example (a = 12 mm, b = 30 mm, L = 50 mm,
Mooney–Rivlin C10 = 0.5 MPa, C01 = 0.125 MPa, D1 = 2e-9 1/Pa) on the default 6 × 26 × 9 mesh,
radial/axial 3 mm, torsional 10°, conical 5°, 12 increments each. Prints per case the wall
time, increments, Newton corrections, residual evaluations, tangent assemblies and
factorisations with their mean times, the small-strain stiffness of the first increment, and
the total wall and CPU time; and the load average before and after (the machine may be
shared).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

from fecharac import linsolve
from fecharac.config import CaseSpec, load_bushing, material_from_config, mesh_bushing
from fecharac.geometry import CylindricalGeometry
from fecharac.loadcases import MOTIONS, BondedBushing, LoadCase, run_case
from fecharac.mesh import MeshSpec, build_mesh
from fecharac.newton import NewtonOptions

EXAMPLE_GEOMETRY = CylindricalGeometry(0.012, 0.030, 0.050)
EXAMPLE_MATERIAL = {"model": "mooney-rivlin", "C10": 0.5e6, "C01": 0.125e6, "D1": 2.0e-9}
EXAMPLE_CASES = (CaseSpec(LoadCase.RADIAL, 0.003, 12), CaseSpec(LoadCase.AXIAL, 0.003, 12),
                 CaseSpec(LoadCase.TORSIONAL, 0.1745, 12),
                 CaseSpec(LoadCase.CONICAL, 0.0873, 12))


def example_bushing(spec: MeshSpec = MeshSpec(6, 26, 9)) -> BondedBushing:
    """The issue §6 example bushing on the given mesh."""
    material = material_from_config(EXAMPLE_MATERIAL, "issue §6 example")
    return BondedBushing.build(build_mesh(EXAMPLE_GEOMETRY, spec), material)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bushing", help="a bushing TOML instead of the issue example")
    parser.add_argument("--mesh", type=int, nargs=3, metavar=("RADIAL", "CIRC", "AXIAL"),
                        help="element counts instead of the bushing's [mesh] (cylindrical)")
    parser.add_argument("--axial-grading", type=float, default=0.0, metavar="B",
                        help="axial grading β of the --mesh (0: uniform)")
    parser.add_argument("--cases", nargs="+", choices=[c.value for c in LoadCase],
                        help="run only these cases")
    parser.add_argument("--superlu", action="store_true",
                        help="factorise with SuperLU (the fallback) even if PARDISO is installed")
    args = parser.parse_args(argv)
    if args.superlu:
        linsolve.pypardiso = None      # what fecharac.linsolve does when pypardiso is absent
    load_before = os.getloadavg()
    if args.bushing:
        spec = load_bushing(args.bushing)
        if args.mesh:
            spec = replace(spec, mesh=MeshSpec(*args.mesh, args.axial_grading))
        t0 = time.perf_counter()
        bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
        cases, options, name = spec.cases, spec.solver, spec.name
    else:
        t0 = time.perf_counter()
        bushing = example_bushing(MeshSpec(*args.mesh, args.axial_grading) if args.mesh
                                  else MeshSpec(6, 26, 9))
        cases, options, name = EXAMPLE_CASES, NewtonOptions(), "issue §6 example"
    if args.cases:
        cases = [c for c in cases if c.case.value in args.cases]
    t_build = time.perf_counter() - t0
    mesh = bushing.mesh
    print(f"{name}: {mesh.n_elements} hexahedra, {bushing.model.n_dofs} dofs "
          f"({bushing.assembler.free.size} free); setup {t_build:.2f} s; factorisation: "
          f"{linsolve.backend()}")
    at_rest = np.zeros((mesh.mesh.p.shape[1], 3))
    t0 = time.process_time()
    bushing.model.residual(at_rest)
    kff, _ = bushing.assembler.matrices(bushing.model.stiffness(at_rest))
    t_first = time.process_time() - t0
    print(f"initial tangent: {kff.nnz} entries, its factors {linsolve.factor_entries(kff)}; "
          f"first residual and tangent {t_first:.2f} s CPU (compiling the element kernels, or "
          f"loading them from numba's cache)")
    print(f"{'case':<10} {'wall s':>7} {'incr':>5} {'newton':>6} {'resid':>6} {'asm':>5} "
          f"{'s/res':>7} {'s/asm':>7} {'s/fact':>7} {'s/iter':>7}  first-increment stiffness")
    total, cpu0 = 0.0, time.process_time()
    for case in cases:
        result = run_case(bushing, case.case, case.maximum, case.steps, options)
        p = result.path
        total += result.wall_time
        iters = int(p.iterations.sum())
        per_iter = (p.t_residual + p.t_assembly + p.t_solve) / max(iters, 1)
        k = result.curve.values[1] / result.curve.abscissa[1]
        unit = "N·m/deg" if MOTIONS[case.case].rotation else "N/mm"
        k = k * np.pi / 180 if MOTIONS[case.case].rotation else k / 1e3
        flag = "" if p.success else f"  FAILED: {p.message}"
        print(f"{case.case.value:<10} {result.wall_time:7.2f} {p.iterations.size:5d} {iters:6d} "
              f"{p.n_residuals:6d} {p.n_assemblies:5d} {p.t_residual / p.n_residuals:7.4f} "
              f"{p.t_assembly / p.n_assemblies:7.4f} {p.t_solve / p.n_solves:7.4f} "
              f"{per_iter:7.4f}  {k:.4g} {unit}{flag}")
    print(f"total {total:.2f} s wall, {time.process_time() - cpu0:.2f} s CPU for {len(cases)} "
          f"cases (+ setup {t_build:.2f} s); load average before {load_before[0]:.2f}, after "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
