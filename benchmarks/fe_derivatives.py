"""Wall time of a shipped bushing's curves with and without their design derivatives.

Usage::

    .venv/bin/python benchmarks/fe_derivatives.py [--bushing data/bushings/rb1.toml] [--repeat 2]

For every case of the bushing file (its own mesh, steps and solver tolerances) the curve is run
without and with the derivatives with respect to every constant of the file's law, the two
runs alternating ``--repeat`` times; the fastest of each is kept (the machine may be shared).
The derivatives are with respect to every constant of the file's law and every dimension
(``--material-only``: the constants alone).
Prints per case both wall times, their ratio, the adjoint refinement sweeps per increment and
the derivatives at the last increment, then the totals (wall, and CPU summed over the repeats)
and the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from fecharac.config import load_bushing, mesh_bushing
from fecharac.geometry_parameters import geometry_names, geometry_parameter
from fecharac.loadcases import BondedBushing, run_case
from fecharac.material_parameters import material_parameters


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bushing", default="data/bushings/rb1.toml")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--material-only", action="store_true")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    spec = load_bushing(args.bushing)
    bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
    parameters = tuple(material_parameters(spec.material).values())
    if not args.material_only:
        parameters += tuple(geometry_parameter(spec.geometry, spec.mesh, name)
                            for name in geometry_names(spec.geometry))
    names = ", ".join(p.name for p in parameters)
    print(f"{spec.name}: {bushing.mesh.n_elements} hexahedra, {bushing.model.n_dofs} dofs; "
          f"parameters {names}")
    print(f"{'case':<10} {'plain s':>8} {'deriv s':>8} {'ratio':>6}  sweeps  derivatives at max")
    totals, cpu = [0.0, 0.0], [0.0, 0.0]
    for case in spec.cases:
        plain, derived, result = float("inf"), float("inf"), None
        for _ in range(args.repeat):
            t0 = time.process_time()
            plain = min(plain, run_case(bushing, case.case, case.maximum, case.steps,
                                        spec.solver).wall_time)
            t1 = time.process_time()
            result = run_case(bushing, case.case, case.maximum, case.steps, spec.solver,
                              parameters=parameters)
            cpu[0] += t1 - t0
            cpu[1] += time.process_time() - t1
            derived = min(derived, result.wall_time)
        totals[0] += plain
        totals[1] += derived
        last = ", ".join(f"{p.name} {v:.4g}" for p, v in zip(parameters,
                                                             result.derivatives.values[-1]))
        sweeps = "".join(str(s) if s >= 0 else "F" for s in result.adjoint_sweeps[1:])
        print(f"{case.case.value:<10} {plain:8.2f} {derived:8.2f} {derived / plain:6.2f}  "
              f"{sweeps:<6}  {last}")
    print(f"total {totals[0]:.2f} s plain, {totals[1]:.2f} s with derivatives, ratio "
          f"{totals[1] / totals[0]:.2f} (CPU over all repeats {cpu[0]:.2f} s and {cpu[1]:.2f} s, "
          f"ratio {cpu[1] / cpu[0]:.2f}); load average before {load_before[0]:.2f}, after "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
