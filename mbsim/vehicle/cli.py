"""Vehicle subcommands for ``python -m mbsim`` (hooked in by :mod:`mbsim.cli`).

``ride VEHICLE --road ROAD --speed 90[,60,...] --joints bushing[,ideal] --out DIR``: speeds in
km/h (converted once here). One combination writes ``DIR/ride.csv``, ``DIR/ride.json``,
``DIR/ride.png`` (and ``DIR/rb1.png`` for the bushing variant); ``DIR/psd.csv`` and ``DIR/psd.png``
with ``--psd``, the default over a random-profile or OpenCRG road.
Several write each run to ``DIR/<joints>_<speed>kmh/`` plus the overlays
``DIR/vertical_displacement.png`` (paper Fig. 12), ``DIR/roll_acceleration.png`` (Fig. 13),
``DIR/vertical_acceleration.png``, ``DIR/vertical_acceleration_psd.png`` and ``DIR/rides.json``.

Every input (options, vehicle and road files, the output folder) is checked before any work; bad
input raises :class:`bushride.schema.InputError` (one line, exit status 2). A ride that cannot be
computed (no equilibrium at speed, integrator failure) is reported in one line naming the variant
and speed, the other rides still run, what was computed is kept, and the exit status is 1. A
bushing deformation beyond its stiffness table's range is one warning line per component.
``describe`` and ``modes`` for vehicle files take ``--joints ideal|bushing`` (default: both).
``road ROAD --crg OUT.crg [--plot OUT.png]`` writes a road file's surface as an OpenCRG file
(:mod:`mbsim.vehicle.crg`).

The vehicle's modules (numba kernels, SciPy, matplotlib) are imported inside the commands, so that
``mbsim --help`` and ``mbsim ride --help`` answer without loading them.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from bushride.cli import EXIT_FAILED, EXIT_OK, HelpFormatter, bounded, output_file, output_folder
from bushride.schema import InputError
from mbsim.options import parameter_names
from mbsim.vehicle.limits import ATOL, MAX_T_END, RTOL, SPEED_RANGE

if TYPE_CHECKING:
    from mbsim.vehicle.suspension import Joints

PROG = "mbsim ride"
CRG_DU, CRG_DV, CRG_WIDTH = 0.02, 0.1, 4.0
"""Default grid of ``mbsim road --crg`` (m): cross sections every 2 cm, long sections every 10 cm
over 4 m (the bumps' 0.1 m lateral ramps are then one cell wide)."""
CRG_NODES_MAX = 5e7
"""Most grid nodes ``mbsim road --crg`` writes (400 MB of doubles)."""
SENSITIVITY_RTOL = 1e-4
"""Loosest ``--rtol`` that ``--sensitivity`` runs without a warning."""
KMH = 1.0 / 3.6
SPEED_KMH = tuple(round(3.6 * v, 9) for v in SPEED_RANGE)
"""Speeds the command line accepts (km/h): :data:`mbsim.vehicle.limits.SPEED_RANGE`."""
EXAMPLE = """\
example:
  python -m mbsim ride data/vehicle/small_car.toml --road data/roads/ten_bumps.toml \\
      --speed 60,90,120 --joints ideal,bushing --out results/rides

Units: speeds in km/h, times in s, tolerances in SI units of the state (m, rad, m/s, rad/s).
Without --t-end a ride lasts until the road's settling criterion is met, at the latest until the
rear axle is the road's settling_distance past its last bump (docs/vehicle.md)."""


def handles(path) -> bool:
    """True for a vehicle file (a TOML with a top-level ``[vehicle]`` table)."""
    from mbsim.vehicle.data import is_vehicle_file
    return is_vehicle_file(path)


def _speeds(text: str) -> list[float]:
    """``--speed``: comma-separated speeds in km/h, each within :data:`SPEED_KMH`."""
    parse = bounded(float, gt=0.0, le=SPEED_KMH[1], unit="km/h")
    out = [parse(item.strip()) for item in str(text).split(",")]
    low = [v for v in out if v < SPEED_KMH[0]]
    if low:
        raise argparse.ArgumentTypeError(f"{low[0]:g} km/h is below {SPEED_KMH[0]:g} km/h")
    return out


def _variants(text) -> list[Joints]:
    """``--joints``: ideal, bushing or a comma list (None: both)."""
    from mbsim.vehicle.suspension import Joints
    if text is None:
        return [Joints.IDEAL, Joints.BUSHING]
    try:
        return [Joints.from_name(x.strip()) for x in str(text).split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _warn(line: str) -> None:
    print(f"{PROG}: warning: {line}", file=sys.stderr)


def _ride(args) -> int:
    from bushride.figures import PRELOAD, FigureProcess
    # first: it forks before the heavy imports; the child also computes the spectra (SciPy's
    # signal module takes about a second to import: off the command's path)
    args.psd = args.psd or _random_road(args.road)
    with FigureProcess(PRELOAD + ("mbsim.vehicle.output:prepare_stacked",)
                       + (("scipy.signal",) if args.psd else ())) as figures:
        return _rides(args, figures)


def _random_road(path) -> bool:
    """Whether the road file holds a random profile or is an OpenCRG surface (its rides get
    their acceleration spectrum by default); False for anything unreadable (read later, with
    its one-line error)."""
    from pathlib import Path

    from bushride.schema import read_toml
    if Path(path).suffix.lower() == ".crg":
        return True
    try:
        return "profile" in read_toml(path)[0]
    except InputError:
        return False


def _rides(args, figures) -> int:
    from mbsim.vehicle import output
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.ranges import warning_lines
    from mbsim.vehicle.ride import RideFailure, ride, ride_duration
    from mbsim.vehicle.road import read_road
    out = output_folder(args.out, "--out")
    car = read_vehicle(args.vehicle)
    road = read_road(args.road)
    for v in args.speed:
        limit = ride_duration(car, road, v * KMH)        # validates the road length for every speed
        t_end = args.t_end if args.t_end is not None else limit
        if args.output_step > t_end:
            raise InputError(f"--output-step: {args.output_step:g} s is longer than the ride "
                             f"({t_end:g} s at {v:g} km/h)")
    if args.sensitivity:
        _check_sensitivity(car, road, args)
        if args.rtol > SENSITIVITY_RTOL:
            _warn(f"--rtol {args.rtol:g}: the sensitivities carry the ride's discretisation "
                  f"error (several per cent for accelerations at 1e-3); --rtol "
                  f"{SENSITIVITY_RTOL:g} or tighter is advised (docs/sensitivities.md)")
    single = len(args.speed) == 1 and len(args.joints) == 1
    runs, spectra, failures = [], [], []
    for joints in args.joints:
        for v in args.speed:
            folder = out if single else out / f"{joints.value}_{v:g}kmh"
            try:
                res = ride(car, road, v * KMH, joints, rtol=args.rtol, atol=args.atol,
                           t_end=args.t_end, output_step=args.output_step, progress=not args.quiet,
                           sensitivity=args.sensitivity)
            except RideFailure as exc:
                print(f"{PROG}: error: {exc}", file=sys.stderr)
                failures.append(f"{joints.value} {v:g} km/h")
                continue
            record = _write(folder, joints, res, figures, args.psd)
            s = res.summary
            print(f"{joints.value} {v:g} km/h: {'completed' if res.success else 'FAILED'} to "
                  f"t = {s['t_end']:.3f} s ({s['end']['reason']}), wall {s['wall_time_s']:.1f} s "
                  f"(+{s['wall_time_equilibrium_s']:.1f} s equilibrium), steps {s['steps']}, "
                  f"largest violation {s['max_position_violation']:.2g} m; peak z "
                  f"{1e3 * s['peaks']['chassis.z_displacement_m']:.1f} mm, roll acc "
                  f"{s['peaks']['chassis.roll_acc_radps2']:.2f} rad/s²{_comfort(s)}; wrote "
                  f"{folder}")
            for line in warning_lines(s["deformation_ranges"]):
                _warn(line)
            runs.append((res.columns, s))
            spectra.append((record, s))
            if not res.success:
                print(f"{PROG}: error: {joints.value} {v:g} km/h: {res.message}; results up to "
                      f"then in {folder}", file=sys.stderr)
                failures.append(f"{joints.value} {v:g} km/h")
    if not single and runs:
        figures.draw(output.plot_overlay, out / "vertical_displacement.png", runs, "chassis.z",
                     "CoM vertical displacement (mm)", 1e3, True)
        figures.draw(output.plot_overlay, out / "roll_acceleration.png", runs, "chassis.roll_acc",
                     "roll acceleration (rad/s²)")
        figures.draw(output.plot_overlay, out / "vertical_acceleration.png", runs, "chassis.az",
                     "vertical acceleration (m/s²)")
        if args.psd:
            figures.draw(output.plot_psd_overlay, out / "vertical_acceleration_psd.png", spectra)
        output.write_json(out / "rides.json", [s for _, s in runs])
    return EXIT_FAILED if failures else EXIT_OK


def _comfort(summary) -> str:
    """``, a_wz … m/s²`` of a ride's summary (nothing for a record too short for it)."""
    z = summary["comfort"]["z"]
    return "" if z is None else f", a_wz {z['a_w_mps2']:.3f} m/s²"


def _check_sensitivity(car, road, args) -> None:
    """``--sensitivity`` names every variant's parameters (one line naming the unknown one)."""
    from mbsim.options import checked_parameters
    from mbsim.dynamics import equations
    from mbsim.vehicle.build import build_vehicle
    for joints in args.joints:
        checked_parameters(equations(build_vehicle(car, road, joints, args.speed[0] * KMH).model),
                           args.sensitivity)


def _write(folder, joints: Joints, res, figures, spectrum: bool) -> dict:
    """Write one ride's files (the figures, and psd.csv with ``spectrum``, by the figure
    process); return the columns its spectrum comes from (for the overlay of several rides)."""
    from mbsim.io import write_sensitivity_csv
    from mbsim.vehicle import output
    from mbsim.vehicle.suspension import Joints
    output.write_csv(folder / "ride.csv", res.columns)
    record = {k: res.columns[k] for k in ("time", "chassis.az")}
    if res.sensitivities is not None:
        write_sensitivity_csv(folder / "sensitivities.csv", res.columns["time"], res.sensitivities)
    output.write_json(folder / "ride.json", res.summary)
    figures.draw(output.plot_ride, folder / "ride.png", res.columns, res.summary)
    if spectrum:
        figures.draw(output.write_psd, folder, record, res.summary)
    if joints is Joints.BUSHING:
        figures.draw(output.plot_rb1, folder / "rb1.png", res.columns, res.summary)
    return record


def describe(args) -> int:
    """``describe VEHICLE [--joints ...]``: bodies, joints, DOF, bushings and force elements."""
    from mbsim.describe import describe_text
    from mbsim.vehicle.build import build_vehicle
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.modes import FLAT
    car = read_vehicle(args.model)
    for joints in _variants(args.joints):
        vm = build_vehicle(car, FLAT, joints, 0.0)
        print(f"== {car.name}: {joints.value} variant ==")
        print(describe_text(vm.model))
        print(f"force elements: {', '.join(n for e in vm.model.elements for n in e.names)}")
    return EXIT_OK


def modes(args) -> int:
    """``modes VEHICLE [--joints ...] --out FILE``: the modes document of every variant."""
    from mbsim.vehicle import output
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.modes import modes_document
    out = output_file(args.out, "--out")
    car = read_vehicle(args.model)
    doc = modes_document(car, args.model, _variants(args.joints))
    output.write_json(out, doc)
    for variant in doc["variants"]:
        for m in variant["modes"]:
            print(f"{variant['joints']:8s} {m['frequency_Hz']:9.3f} Hz  "
                  f"damping ratio {m['damping_ratio']:.3f}  {m['label']}")
    print(f"wrote {out}")
    return EXIT_OK


def register(subparsers) -> None:
    """Add the ``ride`` subcommand to ``python -m mbsim``."""
    p = subparsers.add_parser(
        "ride", help="ride a vehicle file over a road file", formatter_class=HelpFormatter,
        description="Ride a vehicle over a road: equilibrium at speed, then the run; writes "
                    "ride.csv, ride.json and plots.", epilog=EXAMPLE)
    p.add_argument("vehicle", help="vehicle TOML file (keys: docs/keys/vehicle.md)")
    p.add_argument("--road", required=True, help="road TOML file (keys: docs/keys/road.md)")
    p.add_argument("--speed", required=True, type=_speeds, metavar="KMH[,KMH...]",
                   help=f"forward speed(s), km/h, comma separated, each in "
                        f"[{SPEED_KMH[0]:g}, {SPEED_KMH[1]:g}]")
    p.add_argument("--joints", default="bushing", type=_variants, metavar="VARIANTS",
                   help="ideal, bushing or a comma list")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--rtol", type=bounded(float, gt=0.0, le=0.1), default=RTOL,
                   help="integrator relative tolerance, in (0, 0.1]")
    p.add_argument("--atol", type=bounded(float, gt=0.0, le=1.0), default=ATOL,
                   help="integrator absolute tolerance, SI units of each state component, in (0, 1]")
    p.add_argument("--t-end", type=bounded(float, gt=0.0, le=MAX_T_END, unit="s"), default=None,
                   metavar="S", help=f"stop after this time, s, in (0, {MAX_T_END:g}] "
                                     f"(default: until settled, see below)")
    p.add_argument("--output-step", type=bounded(float, gt=0.0, le=1.0, unit="s"), default=0.002,
                   metavar="S", help="output step, s, in (0, 1], at most the ride's duration")
    p.add_argument("--sensitivity", type=parameter_names, metavar="NAME[,NAME...]",
                   help="also integrate the sensitivities of the ride columns and bushing "
                        "deformations to these parameters or groups (docs/parameters.md; e.g. "
                        "front.radial.scale) by direct differentiation; writes "
                        "DIR/sensitivities.csv: time, then <column>/<parameter> = d(column)/d ln p")
    p.add_argument("--psd", action="store_true",
                   help="also write psd.csv and psd.png, the chassis vertical acceleration's "
                        "spectrum (default for a road with a random profile or an OpenCRG surface)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_ride)
    r = subparsers.add_parser(
        "road", help="write a road file's surface as an OpenCRG file", formatter_class=HelpFormatter,
        description="Sample a road's surface on a grid (x from 0 to the road's length, y across "
                    "the given width; bilinear between the nodes, as OpenCRG evaluates) and write "
                    "it as an OpenCRG file (docs/vehicle.md, section OpenCRG roads).",
        epilog="example:\n  python -m mbsim road data/roads/ten_bumps.toml --crg ten_bumps.crg "
               "--plot ten_bumps.png\n\nUnits: m.")
    r.add_argument("road", help="road TOML file (keys: docs/keys/road.md)")
    r.add_argument("--crg", required=True, metavar="OUT.crg", help="OpenCRG file to write")
    r.add_argument("--plot", metavar="OUT.png", help="also draw the surface and the wheel tracks")
    r.add_argument("--du", type=bounded(float, gt=0.0, le=10.0, unit="m"), default=CRG_DU,
                   metavar="M", help="spacing of the cross sections along x, m, in (0, 10]")
    r.add_argument("--dv", type=bounded(float, gt=0.0, le=10.0, unit="m"), default=CRG_DV,
                   metavar="M", help="spacing of the long sections across y, m, in (0, 10]")
    r.add_argument("--width", type=bounded(float, gt=0.0, le=100.0, unit="m"), default=CRG_WIDTH,
                   metavar="M", help="width of the grid, centred on y = 0, m, in (0, 100]")
    r.set_defaults(func=_road)
    t = subparsers.add_parser(
        "transmissibility", formatter_class=HelpFormatter,
        help="frequency response of the chassis vertical acceleration to the road",
        description="Linearise the ride model about its equilibrium at speed (flat road) and write "
                    "the chassis CoM's vertical acceleration per unit road profile under the left "
                    "path, the right path and both in phase (wheelbase delay and tyre window "
                    "included): transmissibility.csv, .json and .png (docs/vehicle.md).",
        epilog="example:\n  python -m mbsim transmissibility data/vehicle/small_car.toml --speed 90 "
               "--out results/transmissibility\n\nUnits: speed km/h, frequencies Hz, "
               "magnitudes (m/s²)/m.")
    t.add_argument("vehicle", help="vehicle TOML file (keys: docs/keys/vehicle.md)")
    t.add_argument("--speed", required=True, type=bounded(float, gt=0.0, le=SPEED_KMH[1], unit="km/h"),
                   metavar="KMH", help=f"forward speed, km/h, in [{SPEED_KMH[0]:g}, {SPEED_KMH[1]:g}]")
    t.add_argument("--joints", default="bushing", choices=("ideal", "bushing"))
    t.add_argument("--band", default="0.5,25", metavar="LO,HI",
                   help="frequency band, Hz (default 0.5,25), 400 frequencies log-spaced")
    t.add_argument("--out", required=True, metavar="DIR", help="output folder")
    t.set_defaults(func=_transmissibility)


def _band(text: str) -> tuple[float, float]:
    parse = bounded(float, gt=0.0, le=1000.0, unit="Hz")
    try:
        lo, hi = (parse(v.strip()) for v in str(text).split(","))
    except ValueError:
        raise InputError(f"--band {text!r}: give two frequencies LO,HI in Hz") from None
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"--band {text!r}: {exc}") from None
    if not lo < hi:
        raise InputError(f"--band {text!r}: LO must be below HI")
    return lo, hi


def _transmissibility(args) -> int:
    """``transmissibility VEHICLE --speed KMH --out DIR``."""
    import numpy as np
    lo, hi = _band(args.band)
    if args.speed < SPEED_KMH[0]:
        raise InputError(f"--speed {args.speed!r}: below {SPEED_KMH[0]:g} km/h")
    out = output_folder(args.out, "--out")
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.transmissibility import transmissibility, write_outputs
    car = read_vehicle(args.vehicle)
    tr = transmissibility(car, args.joints, args.speed * KMH, np.geomspace(lo, hi, 400))
    write_outputs(out, tr, f"{car.name}, {args.joints}")
    peak = int(np.argmax(np.abs(tr.displacement("both"))))
    print(f"{out}: {tr.degrees_of_freedom} degrees of freedom; largest displacement "
          f"transmissibility {np.abs(tr.displacement('both'))[peak]:.3g} at {tr.frequency_Hz[peak]:.3g} Hz "
          f"(both paths)")
    return EXIT_OK


def _road(args) -> int:
    """``road ROAD --crg OUT.crg [--plot OUT.png]``: the road's surface as an OpenCRG grid."""
    from bushride.cli import distinct_outputs
    from mbsim.vehicle.crg import plot_grid, sample_road, write_crg
    from mbsim.vehicle.road import read_road
    crg = output_file(args.crg, "--crg")
    outputs = {"--crg": crg}
    if args.plot is not None:
        outputs["--plot"] = output_file(args.plot, "--plot")
    distinct_outputs(outputs)
    road = read_road(args.road)
    nodes = (road.length / args.du + 1.0) * (args.width / args.dv + 1.0)
    if nodes > CRG_NODES_MAX:
        raise InputError(f"--du {args.du!r}, --dv {args.dv!r}: {nodes:.3g} grid nodes over "
                         f"{road.length:g} m x {args.width:g} m; at most {CRG_NODES_MAX:.0e}")
    grid = sample_road(road.height, road.length, args.width, args.du, args.dv, str(args.road))
    write_crg(grid, crg, comment=f"road {road.name} from {args.road}, written by mbsim")
    if args.plot is not None:
        plot_grid(args.plot, grid)
    print(f"{crg}: {grid.z.shape[0]} x {grid.z.shape[1]} elevations, x 0..{grid.length:g} m, "
          f"y {grid.y[0]:g}..{grid.y[-1]:g} m")
    return EXIT_OK
