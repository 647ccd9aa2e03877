"""Vehicle subcommands for ``python -m mbsim`` (hooked in by :mod:`mbsim.cli`).

``ride VEHICLE --road ROAD --speed 90[,60,...] --joints bushing[,ideal] --out DIR``: speeds in
km/h (converted once here). One combination writes ``DIR/ride.csv``, ``DIR/ride.json``,
``DIR/ride.png`` (and ``DIR/rb1.png`` for the bushing variant). Several write each run to
``DIR/<joints>_<speed>kmh/`` plus the overlays ``DIR/vertical_displacement.png`` (paper Fig. 12),
``DIR/roll_acceleration.png`` (Fig. 13), ``DIR/vertical_acceleration.png`` and ``DIR/rides.json``.
All inputs are validated before any work; errors are one line, exit status 2 (by mbsim.cli).
``describe`` and ``modes`` for vehicle files take ``--joints ideal|bushing`` (default: both).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mbsim.vehicle import output
from mbsim.vehicle.data import is_vehicle_file, read_vehicle
from mbsim.vehicle.ride import ATOL, RTOL, RideError, ride, ride_duration
from mbsim.vehicle.road import read_road
from mbsim.vehicle.suspension import Joints

KMH = 1.0 / 3.6


def handles(path) -> bool:
    """True for a vehicle file (a TOML with a top-level ``[vehicle]`` table)."""
    return is_vehicle_file(path)


def _speeds(text: str) -> list[float]:
    out = []
    for item in str(text).split(","):
        try:
            v = float(item)
        except ValueError:
            raise RideError(f"--speed: {item!r} is not a number (km/h)") from None
        if not v > 0 or v != v or v == float("inf"):
            raise RideError(f"--speed: speed must be > 0 km/h, got {item!r}")
        out.append(v)
    return out


def _variants(text) -> list[Joints]:
    if text is None:
        return [Joints.IDEAL, Joints.BUSHING]
    try:
        return [Joints.from_name(x.strip()) for x in str(text).split(",")]
    except ValueError as exc:
        raise RideError(f"--joints: {exc}") from None


def _ride(args) -> int:
    car = read_vehicle(args.vehicle)
    road = read_road(args.road)
    speeds = _speeds(args.speed)
    variants = _variants(args.joints)
    for v in speeds:
        ride_duration(car, road, v * KMH)           # validates the road length for every speed
    out = Path(args.out)
    single = len(speeds) == 1 and len(variants) == 1
    runs, failures = [], []
    for joints in variants:
        for v in speeds:
            res = ride(car, road, v * KMH, joints, rtol=args.rtol, atol=args.atol, t_end=args.t_end,
                       output_step=args.output_step, progress=not args.quiet)
            folder = out if single else out / f"{joints.value}_{v:g}kmh"
            output.write_csv(folder / "ride.csv", res.columns)
            output.write_json(folder / "ride.json", res.summary)
            output.plot_ride(folder / "ride.png", res.columns, res.summary)
            if joints is Joints.BUSHING:
                output.plot_rb1(folder / "rb1.png", res.columns, res.summary)
            s = res.summary
            print(f"{joints.value} {v:g} km/h: {'completed' if res.success else 'FAILED'} to "
                  f"t = {s['t_end']:.3f} s, wall {s['wall_time_s']:.1f} s (+{s['wall_time_equilibrium_s']:.1f} s "
                  f"equilibrium), steps {s['steps']}, largest violation {s['max_position_violation']:.2g} m; "
                  f"peak z {1e3 * s['peaks']['chassis.z_displacement_m']:.1f} mm, "
                  f"roll acc {s['peaks']['chassis.roll_acc_radps2']:.2f} rad/s²; wrote {folder}")
            runs.append((res.columns, res.summary))
            if not res.success:
                failures.append(f"{joints.value} {v:g} km/h: {res.message}")
    if not single:
        output.plot_overlay(out / "vertical_displacement.png", runs, "chassis.z",
                            "CoM vertical displacement (mm)", 1e3, relative=True)
        output.plot_overlay(out / "roll_acceleration.png", runs, "chassis.roll_acc",
                            "roll acceleration (rad/s²)")
        output.plot_overlay(out / "vertical_acceleration.png", runs, "chassis.az",
                            "vertical acceleration (m/s²)")
        output.write_json(out / "rides.json", [s for _, s in runs])
    if failures:
        raise RideError("; ".join(failures) + f" (results up to the failure in {out})")
    return 0


def describe(args) -> int:
    from mbsim.describe import describe_text
    from mbsim.vehicle.build import build_vehicle
    from mbsim.vehicle.modes import FLAT
    car = read_vehicle(args.model)
    for joints in _variants(args.joints):
        vm = build_vehicle(car, FLAT, joints, 0.0)
        print(f"== {car.name}: {joints.value} variant ==")
        print(describe_text(vm.model))
        print(f"force elements: {', '.join(n for e in vm.model.elements for n in e.names)}")
    return 0


def modes(args) -> int:
    from mbsim.vehicle.modes import vehicle_modes
    car = read_vehicle(args.model)
    variants = _variants(args.joints)
    doc = []
    for joints in variants:
        for m in vehicle_modes(car, joints):
            doc.append(m if len(variants) == 1 else {"joints": joints.value, **m})
    output.write_json(args.out, doc)
    for m in doc:
        print(f"{m.get('joints', variants[0].value):8s} {m['frequency_Hz']:9.3f} Hz  "
              f"damping ratio {m['damping_ratio']:.3f}  {m['label']}")
    print(f"wrote {args.out}")
    return 0


def register(subparsers) -> None:
    """Add the ``ride`` subcommand to ``python -m mbsim``."""
    p = subparsers.add_parser("ride", help="ride a vehicle file over a road file",
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("vehicle", help="vehicle TOML (e.g. data/vehicle/small_car.toml)")
    p.add_argument("--road", required=True, help="road TOML (e.g. data/roads/ten_bumps.toml)")
    p.add_argument("--speed", required=True, help="forward speed(s), km/h, comma separated")
    p.add_argument("--joints", default="bushing", help="ideal, bushing or a comma list")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--rtol", type=float, default=RTOL, help="integrator relative tolerance")
    p.add_argument("--atol", type=float, default=ATOL, help="integrator absolute tolerance (SI)")
    p.add_argument("--t-end", type=float, default=None, help="stop after this time (s); default: the road's ride")
    p.add_argument("--output-step", type=float, default=0.002, help="output step (s)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_ride)
