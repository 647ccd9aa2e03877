"""Mesh convergence of the parametric geometries: a sleeved, a voided and a tapered bushing.

Usage::

    .venv/bin/python benchmarks/fe_geometry_convergence.py [--mesh R C A] [--cases radial,...]
        [--geometries plain,...] [--bushing FILE] [--refine radial|circumferential|axial|all]

For each geometry, the small-strain stiffness of every cylindrical load case (one increment of
10 µm or 1e-4 rad) on the mesh ``R × C × A`` (default 6 × 26 × 9, uniform: the bushing files'
former default) and on its 2× refinement, and their relative difference (the 2 % criterion of issue #11 §1).
The rubber is the Mooney–Rivlin law of the issue §6 example (C10 = 0.5 MPa, C01 = 0.125 MPa,
D1 = 2e-9 1/Pa). ``--bushing FILE`` takes the geometry and the law of a cylindrical bushing
file instead (e.g. ``data/bushings/rb1.toml``); ``--refine DIRECTION`` doubles one count only
(the others kept), to see which direction carries the discretisation error;
``--axial-grading B`` grades the axial nodes toward the free end faces
(:func:`fecharac.mesh.graded`).
"""

from __future__ import annotations

import argparse
import os
import time

from dataclasses import replace

from fecharac.config import load_bushing
from fecharac.geometry import CylindricalGeometry, Sleeve, Void
from fecharac.loadcases import CASES_OF_KIND, BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import MeshSpec, build_mesh

RUBBER = NearlyIncompressible(MooneyRivlin(0.5e6, 0.125e6), Volumetric((2e-9,)))
GEOMETRIES = {
    "plain": CylindricalGeometry(0.012, 0.030, 0.050),
    "sleeved": CylindricalGeometry(0.012, 0.030, 0.050, sleeves=(Sleeve(0.0195, 0.0215),)),
    "voided": CylindricalGeometry(0.012, 0.030, 0.050, voids=(Void(0.016, 0.026, 1.745, 0.0),)),
    "tapered": CylindricalGeometry(0.012, 0.030, 0.050, inner_length=0.060),
    "rounded": CylindricalGeometry(0.012, 0.030, 0.050,
                                   voids=(Void(0.016, 0.026, 1.745, 0.0, fillet=0.003),)),
}
"""The control (the plain annulus of the issue §6 example); a 2 mm steel sleeve mid-rubber; a
kidney pair of 100° along x; an inner tube 10 mm longer than the outer sleeve; the kidneys
with their corners rounded (3 mm fillets)."""


def stiffness(bushing: BondedBushing, case: LoadCase) -> float:
    """Reaction over motion of one small increment (N/m or N·m/rad)."""
    motion = 1e-4 if case in (LoadCase.TORSIONAL, LoadCase.CONICAL, LoadCase.CONICAL_Y) else 1e-5
    result = run_case(bushing, case, motion, 1)
    if not result.success:
        raise RuntimeError(result.path.message)
    return float(result.curve.values[1] / motion)


REFINEMENTS = ("all", "radial", "circumferential", "axial")


def refined(spec: MeshSpec, direction: str) -> MeshSpec:
    """``spec`` with every count (``all``) or the named one doubled."""
    if direction == "all":
        return spec.refined(2.0)
    return replace(spec, **{direction: 2 * getattr(spec, direction)})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", type=int, nargs=3, default=(6, 26, 9), metavar=("R", "C", "A"))
    parser.add_argument("--cases", default=",".join(
        c.value for c in CASES_OF_KIND[CylindricalGeometry.kind]))
    parser.add_argument("--geometries", default=",".join(GEOMETRIES),
                        help=f"comma-separated, of {', '.join(GEOMETRIES)}")
    parser.add_argument("--bushing", help="a cylindrical bushing file: its geometry and law "
                        "instead of --geometries")
    parser.add_argument("--axial-grading", type=float, default=0.0, metavar="BETA",
                        help="axial node grading toward the end faces, 0 <= BETA < 1 (fecharac."
                        "mesh.graded; default 0, uniform)")
    parser.add_argument("--refine", default="all", choices=REFINEMENTS,
                        help="the count(s) doubled for the reference mesh (default all)")
    args = parser.parse_args(argv)
    cases = [LoadCase(c) for c in args.cases.split(",")]
    base = MeshSpec(*args.mesh, axial_grading=args.axial_grading)
    fine = refined(base, args.refine)
    geometries, rubber = {n: GEOMETRIES[n] for n in args.geometries.split(",")}, RUBBER
    if args.bushing:
        spec = load_bushing(args.bushing)
        geometries, rubber = {spec.name: spec.geometry}, spec.material
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; reference: "
          f"{args.refine} doubled")
    for name, geometry in geometries.items():
        values = {}
        for spec in (base, fine):
            t0 = time.perf_counter()
            bushing = BondedBushing.build(build_mesh(geometry, spec), rubber)
            values[spec] = [stiffness(bushing, c) for c in cases]
            print(f"{name:8s} {spec.radial} x {spec.circumferential} x {spec.axial}: "
                  f"{bushing.mesh.n_elements} hex, {time.perf_counter() - t0:.1f} s", flush=True)
        for case, k0, k1 in zip(cases, values[base], values[fine]):
            print(f"  {case.value:10s} {k0:12.5g} {k1:12.5g}  difference {k0 / k1 - 1:+.2%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
