"""Benchmark: cost of one right-hand-side evaluation, ``Equations.accelerations``, split by part.

Models: the vehicle (bushing and ideal variants at 90 km/h, positions of the rest equilibrium,
velocities of steady running) and chain16 (``benchmarks/chain16.toml``, assembled
initial state). For a single state and batches of 3 (one Radau Newton iteration) and 156 (a
finite-difference Jacobian) it prints µs per call of the whole ``accelerations`` and of its
parts: kinematics, each force-element type (``add_loads`` into the assembler's array at the
nominal parameters, as :meth:`mbsim.dynamics.Equations.generalized_forces` calls it),
all generalised forces, the constraints and the Schur-complement solve (the remainder). BLAS runs single-threaded as in the integrators; the
load average is printed since the machine may be shared.

    .venv/bin/python benchmarks/rhs.py [--models vehicle-bushing,vehicle-ideal,chain16] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from mbsim.assembly import assemble
from mbsim.dynamics import equations
from mbsim.forces import load_array
from mbsim.io import load_model
from mbsim.state import kinematics
from mbsim.threads import blas_single_thread

ROOT = Path(__file__).resolve().parents[1]
CHAIN = ROOT / "benchmarks" / "chain16.toml"
BATCHES = (1, 3, 156)
SPEED = 25.0
"""m/s (90 km/h)."""


def _vehicle(variant: str):
    from mbsim.vehicle.build import SPIN_AXIS, build_vehicle
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.ride import rest_equilibrium
    from mbsim.vehicle.road import read_road

    car = read_vehicle(ROOT / "data/vehicle/small_car.toml")
    road = read_road(ROOT / "data/roads/ten_bumps.toml")
    vm = build_vehicle(car, road, variant, SPEED)
    q = rest_equilibrium(car, road).q
    u = np.zeros((q.shape[0], 6))
    u[:, 0] = SPEED
    u[vm.wheels, 3:] = SPEED / car.tires["front"].radius * SPIN_AXIS
    return vm.model, q, u


def _chain():
    model, _ = load_model(CHAIN)
    state = assemble(model)
    return model, state.q, state.u


def _per_call(fn, repeat: int, budget: float = 0.25) -> float:
    """Best over ``repeat`` rounds of the mean µs per call (each round about ``budget`` s)."""
    fn()
    t0 = time.perf_counter()
    fn()
    number = max(1, int(budget / max(time.perf_counter() - t0, 1e-7)))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def _perturbed(q, u, batch, rng):
    """A batch of slightly different states (so no kernel sees identical rows)."""
    if batch == 1:
        return q, u
    qs = q[None] + 1e-6 * rng.standard_normal((batch,) + q.shape)
    us = u[None] + 1e-4 * rng.standard_normal((batch,) + u.shape)
    return qs, us


def profile(model, q, u, repeat: int) -> dict[int, dict[str, float]]:
    """µs per call of ``accelerations`` and its parts for each batch size."""
    eq = equations(model)
    rng = np.random.default_rng(0)
    out = {}
    for batch in BATCHES:
        qb, ub = _perturbed(q, u, batch, rng)
        kin = kinematics(qb, ub)
        row = {"accelerations": _per_call(lambda: eq.accelerations(qb, ub, 0.0), repeat),
               "kinematics": _per_call(lambda: kinematics(qb, ub), repeat)}
        loads = load_array(kin)
        for e in eq.elements:
            key = type(e).__name__
            call = lambda e=e: e.add_loads(kin, 0.0, eq.args_of(e), loads)   # noqa: E731
            row[key] = row.get(key, 0.0) + _per_call(call, repeat)
        row["generalized_forces"] = _per_call(lambda: eq.generalized_forces(kin, 0.0), repeat)
        row["constraints"] = _per_call(lambda: eq.constraints(kin, 0.0), repeat) if eq.nc else 0.0
        row["solve (rest)"] = (row["accelerations"] - row["kinematics"] - row["generalized_forces"]
                               - row["constraints"])
        out[batch] = row
    return out


MODELS = {"vehicle-bushing": lambda: _vehicle("bushing"), "vehicle-ideal": lambda: _vehicle("ideal"),
          "chain16": _chain}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", default=",".join(MODELS))
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    print(f"load average at start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for name in args.models.split(","):
        model, q, u = MODELS[name]()
        eq = equations(model)
        print(f"{name}: {model.n_bodies} bodies, {eq.nc} constraint equations, "
              f"{len(model.elements)} force elements")
        with blas_single_thread():
            table = profile(model, q, u, args.repeat)
        keys = list(table[BATCHES[0]])
        print(f"  {'µs per call':<26}" + "".join(f"{f'batch {b}':>12}" for b in BATCHES)
              + f"{'µs/state @156':>16}")
        for k in keys:
            print(f"  {k:<26}" + "".join(f"{table[b][k]:12.1f}" for b in BATCHES)
                  + f"{table[BATCHES[-1]][k] / BATCHES[-1]:16.2f}")
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
