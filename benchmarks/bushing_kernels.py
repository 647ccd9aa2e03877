"""Microseconds per call of the bushing hot paths: LawSet.values and bushings.evaluate.

Usage: ``.venv/bin/python benchmarks/bushing_kernels.py [--repeat 7] [--number 2000]``.
Prints one line per case (best of ``repeat`` runs of ``number`` calls) and the load average,
since the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import sys
import timeit

import numpy as np
from scipy.spatial.transform import Rotation

from bushride.table import StiffnessLaw
from mbsim.bushings import COMPONENTS, ROTATIONAL, BushingType, bushing_set_from_global, evaluate
from mbsim.laws import LawSet

CASES = ((BushingType.GENERAL, 10), (BushingType.REVOLUTE, 8),
         (BushingType.CYLINDRICAL, 8), (BushingType.SPHERICAL, 4))


def table_law(k0: float, reach: float, knots: int = 12) -> StiffnessLaw:
    """A stiffening tabulated law like a fitted FE table (``knots`` knots up to ``reach``)."""
    x = np.linspace(0.0, reach, knots)
    return StiffnessLaw(x, k0 * x * (1 + 2 * (x / reach) ** 2), k0 * (1 + 6 * (x / reach) ** 2))


def bushing_case(kind: BushingType, n: int, rng: np.random.Generator):
    """A set of n bushings between randomly placed bodies and a deformed, moving state."""
    A_i, A_j = (Rotation.random(n, random_state=rng).as_matrix() for _ in range(2))
    r_i, r_j = rng.normal(size=(2, n, 3))
    laws = {c: [table_law(3e3 if c in ROTATIONAL else 2e6, 0.05 if c in ROTATIONAL else 4e-3)] * n
            for c in COMPONENTS[kind]}
    bset = bushing_set_from_global(kind, [f"b{m}" for m in range(n)], r_i + 0.2,
                                   rng.normal(size=(n, 3)), rng.normal(size=(n, 3)),
                                   A_i, r_i, A_j, r_j, laws,
                                   {c: [0.01] * n for c in COMPONENTS[kind]})
    tilt = Rotation.from_rotvec(rng.normal(scale=0.02, size=(n, 3))).as_matrix()
    v_i, w_i, v_j, w_j = rng.normal(size=(4, n, 3))
    state = dict(A_i=A_i, r_i=r_i, v_i=v_i, w_i=w_i, A_j=tilt @ A_j,
                 r_j=r_j + rng.normal(scale=2e-3, size=(n, 3)), v_j=v_j, w_j=w_j)
    return bset, state


def microseconds(call, number: int, repeat: int) -> float:
    return min(timeit.repeat(call, number=number, repeat=repeat)) / number * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--number", type=int, default=2000)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores; numpy {np.__version__}")
    for n in (30, 60):
        laws = LawSet.from_laws([table_law(2e6, 4e-3, int(k)) for k in rng.integers(2, 20, n)])
        x = rng.uniform(-6e-3, 6e-3, n)
        t = microseconds(lambda: laws.values(x), args.number, args.repeat)
        print(f"LawSet.values        n = {n:3d} laws         {t:7.1f} us/call")
    for kind, n in CASES:
        bset, state = bushing_case(kind, n, rng)
        t = microseconds(lambda: evaluate(bset, **state), args.number, args.repeat)
        print(f"evaluate {kind.value:12s}n = {n:3d} bushings     {t:7.1f} us/call")
    return 0


if __name__ == "__main__":
    sys.exit(main())
