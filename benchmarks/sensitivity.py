"""Benchmark: ride sensitivities by direct differentiation against central differences (issue §6).

The 90 km/h ten-bump bushing ride (``ride()``, the command's own tolerances) alone; with the
sensitivities to the paper's seven stiffness groups by direct differentiation; with 30
parameters (these three timed ``--repeat`` times, interleaved, their medians compared: one timing
of the reference ride moves the ratios by a quarter on this machine; also the median of each
round's own ratios, a round's runs following each other within seconds, which a slow spell
that lasts a round moves less); and the same seven by
central differences of rides replayed on the reference ride's step sequence (``schedule``,
relative step h). Prints wall times, their ratio to the ride alone, the CPU times of this
process and of the sensitivities' helper process (``mbsim.sensitivity_runs``; two cores), and
per group the RMS difference between direct and central sensitivities of chassis z, vertical
and roll acceleration, relative to the RMS of the central ones.

    .venv/bin/python benchmarks/sensitivity.py [--t-end S] [--h 1e-3] [--skip-30] [--repeat 3]
        [--skip-central]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

import numpy as np

from mbsim.dynamics import equations
from mbsim.vehicle.build import build_vehicle
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.ride import ride
from mbsim.vehicle.road import read_road

ROOT = Path(__file__).resolve().parents[1]
SPEED = 25.0                                            # m/s (90 km/h)
GROUPS = ("front.radial.scale", "front.axial.scale", "front.angular.scale", "rear.radial.scale",
          "rear.axial.scale", "rear.angular.scale", "spherical.radial.scale")
RESPONSES = ("chassis.z", "chassis.az", "chassis.roll_acc")
TOLERANCES: dict = {}


def _cpu(who) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def timed(**kw):
    """The ride, its wall time and its CPU times (this process's, its helper processes') (s)."""
    own, helpers = _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    res = ride(CAR, ROAD, SPEED, "bushing", **TOLERANCES, **kw)
    wall = time.perf_counter() - start
    return res, wall, (_cpu(resource.RUSAGE_SELF) - own, _cpu(resource.RUSAGE_CHILDREN) - helpers)


def thirty_parameters() -> tuple[str, ...]:
    """Every bushing component's scale and damping, then spring, bar and tyre rates: the first 30."""
    names = equations(build_vehicle(CAR, ROAD, "bushing", SPEED).model).parameters.names
    ordered = [n for n in names if n.endswith(".scale")] + [n for n in names if n.endswith(".damping")]
    ordered += [n for n in names if n not in ordered and not n.startswith("drive.")]
    return tuple(ordered[:30])


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=None, help="end the rides here (s)")
    ap.add_argument("--h", type=float, default=1e-3, help="relative step of the central differences")
    ap.add_argument("--skip-30", action="store_true", help="do not time the 30-parameter run")
    ap.add_argument("--skip-central", action="store_true", help="time the direct runs only")
    ap.add_argument("--rtol", type=float, default=None, help="integrator tolerance (default: the ride's)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="time the ride and the direct runs this many times, interleaved (medians)")
    args = ap.parse_args()
    if args.rtol is not None:
        TOLERANCES.update(rtol=args.rtol, atol=args.rtol * 1e-2)
    print(f"load average {os.getloadavg()[0]:.2f}")
    runs = {"ride": {}, "7": {"sensitivity": GROUPS}}
    if not args.skip_30:
        runs["30"] = {"sensitivity": thirty_parameters()}
    times: dict = {key: [] for key in runs}
    cpu: dict = {key: [] for key in runs}
    results = {}
    timed(t_end=0.05, sensitivity=GROUPS[:1])            # a process's first run: start-up
    for _ in range(args.repeat):            # interleaved, so that a slow spell hits all alike
        for key, options in runs.items():
            results[key], wall, used = timed(t_end=args.t_end, **options)
            times[key].append(wall)
            cpu[key].append(used)
    t_base = float(np.median(times["ride"]))
    base, direct = results["ride"], results["7"]

    def spread(key):
        own, helper = np.median(np.array(cpu[key]), axis=0)
        return (f"median of {args.repeat}: " + ", ".join(f"{t:.2f}" for t in times[key]) + " s; CPU "
                f"{own:.2f} s here, {helper:.2f} s in the sensitivities' helper")
    print(f"ride alone: {t_base:.2f} s ({base.summary['steps']} steps to t = {base.summary['t_end']:.3f} s; "
          f"{spread('ride')})")
    t_direct = float(np.median(times["7"]))
    print(f"ride + 7 sensitivities (direct): {t_direct:.2f} s = {t_direct / t_base:.2f} x the ride "
          f"(extra {t_direct / t_base - 1:.2f} x; {spread('7')})")
    if "30" in runs:
        t_30 = float(np.median(times["30"]))
        print(f"ride + 30 sensitivities (direct): {t_30:.2f} s = {t_30 / t_base:.2f} x the ride "
              f"({spread('30')})")
    rounds = {key: np.array(times[key]) / np.array(times["ride"]) for key in runs if key != "ride"}
    print("median of each round's ratios: " + ", ".join(
        f"{key} sensitivities {np.median(r):.2f} x ({', '.join(f'{x:.2f}' for x in r)})" for key, r in rounds.items()))
    if args.skip_central:
        return
    start = time.perf_counter()
    central = {}
    schedule = base.step_times
    for g in GROUPS:
        plus = timed(t_end=args.t_end, parameters={g: 1 + args.h}, schedule=schedule)[0]
        minus = timed(t_end=args.t_end, parameters={g: 1 - args.h}, schedule=schedule)[0]
        central[g] = {c: (plus.columns[c] - minus.columns[c]) / (np.log1p(args.h) - np.log1p(-args.h))
                      for c in RESPONSES}
    t_central = time.perf_counter() - start
    print(f"7 sensitivities by central differences on the frozen steps: {t_central:.2f} s = "
          f"{(t_central + t_base) / t_base:.2f} x the ride (with the reference ride)")
    print(f"{'group':24s}" + "".join(f"{c:>20s}" for c in RESPONSES) + "   (RMS |direct - central| / RMS central)")
    for g in GROUPS:
        cells = []
        for c in RESPONSES:
            d, fd = direct.sensitivities[c, g], central[g][c]
            cells.append(f"{rms(d - fd) / rms(fd):20.2e}")
        print(f"{g:24s}" + "".join(cells))
    print(f"{'group':24s}" + "".join(f"{c:>20s}" for c in RESPONSES) + "   (RMS central, per unit ln p)")
    for g in GROUPS:
        print(f"{g:24s}" + "".join(f"{rms(central[g][c]):20.2e}" for c in RESPONSES))


if __name__ == "__main__":
    CAR = read_vehicle(ROOT / "data" / "vehicle" / "small_car.toml")
    ROAD = read_road(ROOT / "data" / "roads" / "ten_bumps.toml")
    main()
