"""Benchmark: the 90 km/h ten-bump ride, ideal and bushing variants (issue 4 §5), or a ride over
another road (``--road``: e.g. the 200 m ISO 8608 class C road, issue 12 §5).

Prints, per variant: wall time of the equilibrium at speed and of the ride, simulated time,
simulated/wall ratio, steps, rejected steps, function evaluations, Jacobians, LU
factorisations, largest constraint violation, the right-hand-side cost split by element type
(µs per call), and the accuracy: RMS and peak differences of chassis z, vertical and roll
acceleration and RB1_left radial deformation against a ride at tolerances ``--reference``
times tighter (0 skips it). Tolerances default to the ride's (:data:`mbsim.vehicle.ride.RTOL`).
Target: bushing variant ≥ 2× faster than real time on one core. Also prints the compiled road
lookup's cost (ns per point, 20 000 points near the wheel tracks) of the shipped roads: flat, the
ten bumps, the ISO C profile and the OpenCRG grid (issue 12 §5: a profile's lookup should cost no
more than the bumps'). Run:
``.venv/bin/python benchmarks/ride.py [--road data/roads/iso_c.toml] [--rtol 1e-3] [--atol 1e-5]
[--reference 100] [--variants bushing]``.
The machine is shared; the load average is printed with the results.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from mbsim.dynamics import equations
from mbsim.state import kinematics
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.ride import ATOL, RTOL, equilibrium_at_speed, ride
from mbsim.vehicle.road import read_road

ROOT = Path(__file__).resolve().parents[1]


def _per_call(fn, repeat=200):
    fn()
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat * 1e6


def rhs_profile(vm, state) -> dict[str, float]:
    """µs per call of the full right-hand side, the constraints and each element type."""
    eq = equations(vm.model)
    y = state.flat()
    kin = kinematics(state.q, state.u)
    out = {"rhs": _per_call(lambda: eq.rhs(0.0, y)),
           "constraints": _per_call(lambda: eq.constraints(kin, 0.0))}
    for e in vm.model.elements:
        key = type(e).__name__
        out[key] = out.get(key, 0.0) + _per_call(lambda e=e: e.loads(kin, 0.0))
    return out


LOOKUP_ROADS = ("flat.toml", "ten_bumps.toml", "iso_c.toml", "single_bump.crg")


def lookup_cost(road, points=20_000, repeat=20) -> float:
    """ns per point of the compiled road kernel (height and gradient) over ``points`` points
    along the two wheel tracks (x over the first 200 m, y within 5 cm of ±0.74 m), the fastest
    of ``repeat`` calls."""
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0.0, min(200.0, road.length), points))
    y = np.where(rng.random(points) < 0.5, 0.74, -0.74) + rng.uniform(-0.05, 0.05, points)
    road.height_and_gradient(x, y)
    best = np.inf
    for _ in range(repeat):            # the fastest of the repeats: the least disturbed by load
        t0 = time.perf_counter()
        road.height_and_gradient(x, y)
        best = min(best, time.perf_counter() - t0)
    return best / points * 1e9


ACCURACY = {"chassis.z": "z", "chassis.az": "az", "chassis.roll_acc": "roll acc",
            "RB1_left.radial": "RB1 radial"}


def accuracy(cols, ref) -> str:
    """RMS difference / RMS of the reference, and relative difference of the peaks, per column
    (chassis z about its start value)."""
    out = []
    for key, label in ACCURACY.items():
        if key not in cols:
            continue
        a, b = cols[key], ref[key]
        if key == "chassis.z":
            a, b = a - a[0], b - b[0]
        rms = np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2))
        peak = abs(np.max(np.abs(a)) / np.max(np.abs(b)) - 1.0)
        out.append(f"{label} {100 * rms:.3f} % RMS, peak {100 * peak:.3f} %")
    return "; ".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rtol", type=float, default=RTOL)
    p.add_argument("--atol", type=float, default=ATOL)
    p.add_argument("--reference", type=float, default=100.0,
                   help="accuracy against a ride at tolerances this many times tighter (0: skip)")
    p.add_argument("--speed", type=float, default=90.0, help="km/h")
    p.add_argument("--variants", default="ideal,bushing")
    p.add_argument("--road", default=str(ROOT / "data/roads/ten_bumps.toml"), help="road file")
    args = p.parse_args(argv)
    car = read_vehicle(ROOT / "data/vehicle/small_car.toml")
    road = read_road(args.road)
    print("road lookup (ns/point): " + ", ".join(
        f"{name} {lookup_cost(read_road(ROOT / 'data/roads' / name)):.1f}" for name in LOOKUP_ROADS))
    speed = args.speed / 3.6
    print(f"load average at start: {os.getloadavg()}")
    for joints in args.variants.split(","):
        vm, static = equilibrium_at_speed(car, road, joints, speed)
        prof = rhs_profile(vm, static.state)
        res = ride(car, road, speed, joints, rtol=args.rtol, atol=args.atol)
        s = res.summary
        print(f"{joints}: simulated {s['t_end']:.3f} s in {s['wall_time_s']:.2f} s wall "
              f"(simulated/wall {s['realtime_ratio']:.3f}); equilibrium {s['wall_time_equilibrium_s']:.2f} s; "
              f"steps {s['steps']} (rejected {s['rejected_steps']}), evaluations {s['function_evaluations']}, "
              f"Jacobians {s['jacobian_evaluations']}, LU {s['lu_decompositions']}, "
              f"largest violation {s['max_position_violation']:.2e} m; success {res.success}")
        print("   rhs cost (µs/call): " + ", ".join(f"{k} {v:.0f}" for k, v in prof.items()))
        print(f"   peaks: z {1e3 * s['peaks']['chassis.z_displacement_m']:.1f} mm, "
              f"az {s['peaks']['chassis.az_mps2']:.2f} m/s², roll acc {s['peaks']['chassis.roll_acc_radps2']:.2f} rad/s²")
        if args.reference > 0:
            tight = ride(car, road, speed, joints, rtol=args.rtol / args.reference,
                         atol=args.atol / args.reference)
            print(f"   accuracy vs rtol {args.rtol / args.reference:g}, atol {args.atol / args.reference:g} "
                  f"({tight.summary['wall_time_s']:.1f} s wall): " + accuracy(res.columns, tight.columns))
    print(f"load average at end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
