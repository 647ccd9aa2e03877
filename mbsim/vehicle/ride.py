"""The ride: equilibrium at speed, then a run over the road with the issue's outputs.

Equilibrium at speed (no start-up transient)
-------------------------------------------
1. Static equilibrium at rest of the ideal variant (:func:`mbsim.statics.static_equilibrium`;
   controller off; cached per vehicle): tyre loads ``F_z,i`` and loaded radii ``ρ_i``.
2. Steady running at speed ``V`` needs, per wheel, the rolling-resistance moment
   ``M_i = f_r F_z,i ρ_i``; the rear wheels roll free, so ``F_x,i = −M_i/ρ_i``; the front (driven)
   wheels carry ``F_x,i = −½ Σ_rear F_x`` so that ``Σ F_x = 0``, with wheel torque
   ``T_i = ρ_i F_x,i + M_i``. The equilibrium is re-solved at rest with exactly these steady loads
   applied (``F_x,i`` at the contact points, the torque ``T_i − M_i = ρ_i F_x,i`` on each wheel,
   ``−Σ T_i`` on the chassis; :class:`mbsim.vehicle.build.SteadyLoads`), which includes their
   pitch effect (for either variant, from the ideal rest state; the loads change with the
   variant's equilibrium only through ``F_z`` in the rolling resistance, ~1e-3 of ``F_x``).
3. All bodies get the velocity ``V e_x``; each wheel the spin ``ω_i = (V + κ_i √(V² + v_low²))/r_e,i``
   with ``κ_i`` the Magic-Formula slip that gives ``F_x,i``; the controller's steady torque is
   ``T_ss = Σ_driven T_i``.
4. Steady state with all forces of running (:data:`STEADY_ROUNDS` rounds): positions in
   equilibrium with the velocities held at speed (this adds what the rest state lacks, e.g. the
   lateral tyre forces of the static toe), then one Newton step on the four wheel spins and
   ``T_ss`` that zeroes the wheels' spin accelerations and the car's mean forward acceleration.
   At ``t = 0`` every acceleration is then zero to Newton tolerance.

Outputs (issue §3): ride.csv columns :data:`BASE_COLUMNS` plus ``<bushing>.radial/.axial/.angle``
(``<bushing>.x/.y/.z/.rx/.ry/.rz`` for a bushing given a six-component table;
``chassis.ay``/``chassis.az``: CoM acceleration, global y/z); the summary holds the run
statistics, peaks, the static equilibrium, ``comfort`` (ISO 2631-1 values of the chassis
accelerations, :mod:`mbsim.vehicle.comfort`), ``end`` (why the ride
ended: ``t_end``, ``settled``, ``distance limit``, ``schedule`` or ``failed``) and, per bushing
deformation column, ``deformation_ranges`` with ``outside_table_range`` (the columns whose peak
lies beyond their table's range, :mod:`mbsim.vehicle.ranges`). Angles: Cardan z-y-x
(yaw ψ, pitch θ, roll φ; ``A = R_z(ψ) R_y(θ) R_x(φ)``, ISO 8855: roll positive right side down,
pitch positive nose down); ``roll_rate``/``roll_acc`` are the body-axis x components of ω and ω̇.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from types import SimpleNamespace

import numpy as np

from bushride.schema import InputError
from mbsim import rotations
from mbsim.bushings import OUTPUT_NAMES
from mbsim.dynamics import Equations, SingularConstraints, equations
from mbsim.forces import BushingForces
from mbsim.integrate import SimulationResult, Statistics, simulate
from mbsim.laws import LawDirection
from mbsim.sensitivity import Sensitivities, SensitivityParameters, equilibrium_sensitivity
from mbsim.state import State, kinematics
from mbsim.statics import EquilibriumError, static_equilibrium
from mbsim.vehicle.build import (CORNERS, SPIN_AXIS, SteadyLoads, VehicleModel, build_vehicle,
                                 bushing_kinds, scale_parameters)
from mbsim.vehicle.comfort import comfort_summary
from mbsim.vehicle.data import Vehicle
from mbsim.vehicle.limits import ATOL, MAX_T_END, RTOL, SPEED_RANGE
from mbsim.vehicle.ranges import deformation_ranges, outside
from mbsim.vehicle.road import Road
from mbsim.vehicle.settling import CHECK_FRACTION, settled
from mbsim.vehicle.suspension import Joints

BASE_COLUMNS = ("time", "chassis.x", "chassis.y", "chassis.z", "chassis.vx", "chassis.ay", "chassis.az",
                "chassis.roll", "chassis.roll_rate", "chassis.roll_acc", "chassis.pitch",
                "chassis.yaw", "tire.FL.fz", "tire.FR.fz", "tire.RL.fz", "tire.RR.fz")
DEFORMATIONS = ("radial", "axial", "angular", "x", "y", "z", "rx", "ry", "rz")
"""Bushing components whose deformations are ride.csv columns: the paper's types' and, for a
bushing given a six-component table, the general bushing's six."""


class RideError(InputError):
    """A ride that cannot be set up (bad speed, road too short); names the argument or key."""


class RideFailure(RuntimeError):
    """A ride that could not be computed (no equilibrium at speed); names variant and speed."""


@dataclass(frozen=True)
class Static:
    """Equilibrium at speed: state, tyre loads (N, per corner), the controller's ``T_ss``, and
    the ``equations`` of the ride model with the parameter values (``drive.torque`` = ``T_ss``
    included) at which ``state`` is in equilibrium: the ride integrates those."""

    state: State
    tire_loads: dict[str, float]
    drive_torque: float
    weight: float
    ride_heights: dict[str, float]
    residual: float
    fixed_residual: float
    equations: Equations


@dataclass(frozen=True)
class RideResult:
    """A finished (or failed) ride: output ``columns`` (name → (k,)), the ``summary`` dict written
    to ride.json, ``success``, ``message`` and the accepted steps' end times ``step_times`` (s; a
    ``schedule`` that replays the run)."""

    columns: dict[str, np.ndarray]
    summary: dict
    success: bool
    message: str
    step_times: np.ndarray
    sensitivities: Sensitivities | None = None
    """``∂(column)/∂ln p`` of the ride columns (but time) for ``ride(sensitivity=…)``."""


def cardan(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw (rad) of rotation matrices ``a`` (..., 3, 3), ``A = R_z(ψ) R_y(θ) R_x(φ)``."""
    roll = np.arctan2(a[..., 2, 1], a[..., 2, 2])
    pitch = -np.arcsin(np.clip(a[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(a[..., 1, 0], a[..., 0, 0])
    return roll, pitch, yaw


def _inverse_slip(params_row, fx, fz):
    """Slip ``κ`` with ``μ F_z sin(C atan(B κ)) = F_x``."""
    mu, c_x, c_k = params_row
    b_x = c_k / (c_x * mu)
    return np.tan(np.arcsin(fx / (mu * fz)) / c_x) / b_x


def _contact(vm: VehicleModel, state: State, eq: Equations | None = None):
    """Tyre contact at ``state`` (with the tyre parameters of ``eq``, default nominal)."""
    return vm.tire.contact(kinematics(state.q, state.u), None if eq is None else eq.args_of(vm.tire))


_REST: dict[tuple, State] = {}
"""Ideal-variant rest equilibria (a start guess for every other equilibrium), keyed by the vehicle
file and its modification time (or the object's id for a vehicle not read from a file)."""


def _key(car: Vehicle) -> tuple:
    try:
        return (car.source, os.stat(car.source).st_mtime_ns)
    except OSError:
        return ("<object>", id(car))


def rest_equilibrium(car: Vehicle, road: Road, ideal: VehicleModel | None = None) -> State:
    """Static equilibrium at rest of the ideal variant (cached, see :data:`_REST`); ``ideal``:
    that variant at rest, if already built."""
    key = _key(car)
    if key not in _REST:
        vm = build_vehicle(car, road, Joints.IDEAL, 0.0) if ideal is None else ideal
        _REST[key] = static_equilibrium(vm.model, fixed=vm.neutral).state
    return _REST[key]


def steady_loads(vm: VehicleModel, state: State, driven: np.ndarray) -> SteadyLoads:
    """Loads of steady running from the tyre loads at ``state`` (module docstring, step 2)."""
    out = _contact(vm, state)
    rho = state.q[vm.wheels, 2] - out.point[:, 2]
    resist = vm.tire.tires.rolling_resistance * out.fz * rho
    fx = np.where(driven, 0.0, -resist / rho)
    fx = np.where(driven, -fx[~driven].sum() / driven.sum(), fx)
    drive = np.where(driven, rho * fx + resist, 0.0)
    # the load point is fixed in the wheel body: give it at the model's initial (design) pose
    points = vm.model.q0[vm.wheels, :3] + (out.point - state.q[vm.wheels, :3])
    return SteadyLoads(fx=fx, points=points, torques=rho * fx, drive_reaction=float(drive.sum()))


STEADY_ROUNDS = 2
TORQUE = "drive.torque"
"""The parameter of the speed controller's steady-state torque."""
"""Rounds of (positions at speed, then wheel spins and drive torque) in the steady-state solve."""


def _speed_velocities(u_like, vm: VehicleModel, speed, spin):
    u = np.zeros_like(u_like)
    u[:, 0] = speed
    u[vm.wheels, 3:] = spin[:, None] * SPIN_AXIS          # body axes: wheels keep their y axis
    return u


def _steady_round(eq: Equations, vm: VehicleModel, speed, state, spin):
    """Positions in equilibrium with every force of steady running (velocities held at speed)."""
    start = State(0.0, state.q, _speed_velocities(state.u, vm, speed, spin))
    result = static_equilibrium(eq, start, fixed=vm.neutral)
    return result.state, result


def _balance(eq: Equations, vm: VehicleModel, speed, state, spin, torque, h=1e-3):
    """Wheel spins and drive torque that zero the wheels' spin and the car's forward accelerations
    (one Newton step, derivatives by differences; the positions stay). ``eq`` has the drive
    torque ``torque``; its difference is another value of the parameter ``drive.torque``."""
    def residual(system, spin_):
        udot, _ = system.accelerations(state.q, _speed_velocities(state.u, vm, speed, spin_), 0.0)
        total_x = float(vm.model.masses @ udot[:, 0]) / float(vm.model.masses.sum())
        return np.append(udot[vm.wheels, 4], total_x)
    x = np.append(spin, torque)
    r0 = residual(eq, spin)
    jac = np.empty((5, 5))
    for k in range(5):
        dx = np.zeros(5)
        dx[k] = h * max(1.0, abs(x[k]))
        y = x + dx
        system = eq if k < 4 else eq.with_parameters({TORQUE: float(y[4])})
        jac[:, k] = (residual(system, y[:4]) - r0) / dx[k]
    x = x - np.linalg.solve(jac, r0)
    return x[:4], float(x[4])


def equilibrium_at_speed(car: Vehicle, road: Road, joints: Joints | str, speed: float, *,
                         parameters=None, guess: State | None = None,
                         directions=None) -> tuple[VehicleModel, Static]:
    """The ride model at ``speed`` (m/s) and its equilibrium at speed (module docstring), at the
    parameter values ``parameters`` (name or group → value, :mod:`mbsim.parameters`; default
    nominal): the models are built once, the parameters only change the equations' p.

    ``guess``: a start for the Newton iteration (default: the ideal variant's rest equilibrium).
    """
    joints = Joints.from_name(joints) if isinstance(joints, str) else joints
    ideal = build_vehicle(car, road, Joints.IDEAL, 0.0)
    rest = rest_equilibrium(car, road, ideal)
    driven = np.array([c[0] == car.driven_axle[0].upper() for c in CORNERS])
    steady = steady_loads(ideal, rest, driven)
    loaded = build_vehicle(car, road, joints, 0.0, steady=steady)
    loaded_eq = _equations(loaded, directions, parameters)
    start = rest if guess is None else State(0.0, guess.q.copy(), np.zeros_like(guess.u))
    eq = static_equilibrium(loaded_eq, start, fixed=loaded.neutral)
    state = eq.state
    out = _contact(loaded, state, loaded_eq)
    tires = loaded.tire.tires
    params = np.column_stack([tires.friction, tires.shape_longitudinal, tires.slip_stiffness])
    kappa = np.array([_inverse_slip(params[m], steady.fx[m], out.fz[m]) for m in range(4)])
    spin = (speed + kappa * np.hypot(speed, tires.low_speed)) / out.rolling_radius
    torque = steady.drive_reaction
    model = build_vehicle(car, road, joints, speed)
    at_speed = _equations(model, directions, parameters)
    for _ in range(STEADY_ROUNDS):
        system = at_speed.with_parameters({TORQUE: torque})
        state, eq = _steady_round(system, model, speed, state, spin)
        spin, torque = _balance(system, model, speed, state, spin, torque)
    system = at_speed.with_parameters({TORQUE: torque})
    u = _speed_velocities(state.u, model, speed, spin)
    out = _contact(model, State(0.0, state.q, u), system)
    heights = {"chassis_com_z": float(state.q[model.chassis, 2]),
               "chassis_com_z_design": float(car.chassis.com[2]),
               "chassis_pitch": float(cardan(rotations.rotation_matrix(state.q[model.chassis, 3:]))[1])}
    for m, c in enumerate(CORNERS):
        heights[f"wheel_{c}_z"] = float(state.q[model.wheels[m], 2])
    return model, Static(state=State(0.0, state.q.copy(), u),
                         tire_loads={c: float(out.fz[m]) for m, c in enumerate(CORNERS)},
                         drive_torque=torque, weight=car.total_mass * car.gravity,
                         ride_heights=heights, residual=eq.residual, fixed_residual=eq.fixed_residual,
                         equations=system)


def _equations(vm: VehicleModel, directions, parameters) -> Equations:
    """The equations of ``vm`` with the law ``directions`` registered (name → LawDirection)
    and the ``parameters`` set."""
    eq = equations(vm.model)
    if directions:
        eq = eq.with_directions(directions)
    return eq.with_parameters(parameters)


def ride_duration(car: Vehicle, road: Road, speed: float) -> float:
    """Longest ride (s): until the rear axle is ``settling_distance`` past the road's last feature."""
    lo, hi = SPEED_RANGE
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not lo <= speed <= hi:
        raise RideError(f"speed = {speed!r} m/s: must be within [{lo:.4g}, {hi:.4g}] m/s "
                        f"(1 to 250 km/h)")
    end = road.ride_end(car.wheelbase)
    reach = max(t.envelope_half_length for t in car.tires.values())
    if end + reach > road.length:
        raise RideError(f"{road.source}: key 'road.length' = {road.length!r}: shorter than the ride "
                        f"({end + reach:.1f} m of front-axle travel)")
    return end / speed


def ride(car: Vehicle, road: Road, speed: float, joints: Joints | str, *, scales=None,
         parameters=None, rtol: float = RTOL, atol: float = ATOL, t_end: float | None = None,
         output_step: float = 0.002, method: str = "radau5", schedule: np.ndarray | None = None,
         progress: bool = False, sensitivity: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
         directions: Mapping[str, LawDirection] | None = None) -> RideResult:
    """Ride ``car`` over ``road`` at ``speed`` (m/s) with ``joints`` = ideal | bushing.

    ``scales``: bushing stiffness factors ``{(group, component): factor}``
    (:func:`mbsim.vehicle.build.scale_parameters`; damping b unchanged), applied after
    ``parameters`` (name or group → value, :mod:`mbsim.parameters`): both only set the
    parameter vector of the one built model. The ride ends at ``t_end``
    (s) if given; else, replaying a ``schedule`` of a settled ride, at its last step; else when
    the road's settling criterion is met (:mod:`mbsim.vehicle.settling`), at the latest at
    :func:`ride_duration`. Returns the ride.csv columns and the ride.json summary (with the
    bushings' ``deformation_ranges``, :mod:`mbsim.vehicle.ranges`). ``sensitivity``: parameter
    or group names (``docs/parameters.md``) whose sensitivities the ride integrates by direct
    differentiation (:mod:`mbsim.sensitivity`), starting from the change of the equilibrium at
    speed (:func:`mbsim.sensitivity.equilibrium_sensitivity`, drive torque held).

    Raises
    ------
    RideFailure
        No equilibrium at speed (the message names the variant, the speed and what failed).
    """
    joints = Joints.from_name(joints) if isinstance(joints, str) else joints
    limit = ride_duration(car, road, speed)
    if t_end is not None and not 0.0 < t_end <= MAX_T_END:
        raise RideError(f"t_end = {t_end!r} s: must be within (0, {MAX_T_END:g}] s")
    if not 0.0 < output_step <= (limit if t_end is None else t_end):
        raise RideError(f"output_step = {output_step!r} s: must be > 0 and at most the ride's "
                        f"duration ({limit if t_end is None else t_end:g} s)")
    wall0 = time.perf_counter()
    try:
        values = {**(parameters or {}), **scale_parameters(scales, bushing_kinds(car))}
        model, static = equilibrium_at_speed(car, road, joints, speed, parameters=values,
                                             directions=directions)
    except (EquilibriumError, SingularConstraints, np.linalg.LinAlgError) as exc:
        raise RideFailure(f"{joints.value} at {speed * 3.6:g} km/h ({speed:g} m/s): no equilibrium "
                          f"at speed: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                          ) from None
    wall_static = time.perf_counter() - wall0
    run = dict(rtol=rtol, atol=atol, method=method, schedule=schedule, progress=progress)
    if sensitivity:
        params, initial = _steady_sensitivity(model, static, sensitivity)
        run.update(sensitivity=params, initial_sensitivity=initial,
                   sensitivity_columns=lambda eq, t, q, u, udot: _state_columns(model, eq, t, q, u, udot))
    if t_end is not None or road.settling is None or schedule is not None:
        if t_end is not None:
            duration, reason = float(t_end), "t_end"
        elif schedule is not None and road.settling is not None:
            duration, reason = float(schedule[-1]), "schedule"
        else:
            duration, reason = limit, "distance limit"
        res = simulate(static.equations, duration, output_step, state=static.state, **run)
    else:
        res, reason = _until_settled(model, static, limit, output_step, run)
    cols = _columns(model, res)
    summary = _summary(model, static, res, cols, wall_static, rtol, atol)
    summary["end"] = {"reason": reason if res.success else "failed", "limit_s": limit,
                      "settling": None if road.settling is None else asdict(road.settling),
                      "settled": reason == "settled" and res.success}
    summary["comfort"] = comfort_summary(cols)
    summary["deformation_ranges"] = deformation_ranges(car, cols)
    summary["outside_table_range"] = outside(summary["deformation_ranges"])
    return RideResult(cols, summary, res.success, res.message, res.step_times, res.sensitivities)


def _steady_sensitivity(vm: VehicleModel, static: Static, names):
    """The sensitivity parameters ``names`` of the ride, with the drive torque that follows each
    of them, and the change of the equilibrium at speed: positions, and the wheels' spins and
    the drive torque that keep it steady (:func:`mbsim.sensitivity.equilibrium_sensitivity`)."""
    eq, state = static.equations, static.state
    spins = np.zeros((len(vm.wheels), vm.model.n_bodies, 6))
    rot = rotations.rotation_matrix(state.q[vm.wheels, 3:])
    spins[np.arange(len(vm.wheels)), vm.wheels, 3:] = rot @ SPIN_AXIS       # global spin axes
    combined = tuple((label, tuple(members)) for label, members in names.items()) \
        if isinstance(names, Mapping) else ()
    names = tuple(names)
    plain = SensitivityParameters(eq, names, combined=combined)
    xi, eta, torque = equilibrium_sensitivity(plain, state, vm.neutral, spins, (TORQUE,))
    coupled = SensitivityParameters(eq, names, followers=((TORQUE, tuple(torque[:, 0])),),
                                    combined=combined)
    return coupled, (xi, eta)


def settle_start(car: Vehicle, road: Road, speed: float) -> float:
    """Time (s) at which the rear tyres' enveloping windows have left the road's last bump."""
    reach = max(t.envelope_half_length for t in car.tires.values())
    return (road.last_feature_end + car.wheelbase + reach) / speed


def _until_settled(vm: VehicleModel, static: Static, limit: float, output_step: float, run):
    """Integrate in pieces until :func:`mbsim.vehicle.settling.settled` or ``limit`` (s)."""
    criterion, c = vm.road.settling, vm.chassis
    t_pass = min(settle_start(vm.car, vm.road, vm.speed), limit)
    piece = max(output_step, CHECK_FRACTION * criterion.hold)
    on_grid = lambda t: min(limit, output_step * np.ceil(t / output_step - 1e-9))
    parts = [simulate(static.equations, on_grid(t_pass + criterion.hold), output_step,
                      state=static.state, **run)]
    while True:
        res = join(parts)
        if not res.success:
            return res, "failed"
        if settled(res.times, res.u[:, c, 2], res.u[:, c, 4], res.u[:, c, 3], criterion, t_pass):
            return res, "settled"
        t = res.final.t
        if t >= limit - 1e-9:
            return res, "distance limit"
        if res.sensitivities is not None:
            run = {**run, "initial_sensitivity": res.sensitivities.final}
        parts.append(simulate(static.equations, on_grid(t + piece), output_step, state=res.final, **run))


def join(parts: list[SimulationResult]) -> SimulationResult:
    """Runs that continue each other (each starts at the previous one's final state) as one run;
    the first output of every later run repeats the previous last one and is dropped."""
    if len(parts) == 1:
        return parts[0]
    first, last = parts[0], parts[-1]
    cat = lambda get: np.concatenate([get(first)] + [get(p)[1:] for p in parts[1:]])
    stats = [p.stats for p in parts]
    total = lambda name: sum(getattr(s, name) for s in stats)
    rejected = None if any(s.rejected_steps is None for s in stats) else total("rejected_steps")
    joined = Statistics(first.stats.method, total("steps"), rejected, total("function_evaluations"),
                        total("jacobian_evaluations"), total("lu_decompositions"),
                        total("wall_time_s"), max(s.max_position_violation for s in stats),
                        max(s.max_velocity_violation for s in stats))
    return SimulationResult(
        times=cat(lambda p: p.times), q=cat(lambda p: p.q), u=cat(lambda p: p.u),
        udot=cat(lambda p: p.udot), energy=cat(lambda p: p.energy),
        outputs={k: cat(lambda p, k=k: p.outputs[k]) for k in first.outputs}, stats=joined,
        success=last.success, message=last.message, final=last.final,
        step_times=np.concatenate([p.step_times for p in parts]),
        column_names=first.column_names, sensitivities=_joined(parts))


def _joined(parts):
    if parts[0].sensitivities is None:
        return None
    out = parts[0].sensitivities
    for p in parts[1:]:
        out = out.joined(p.sensitivities)
    return out


def _state_columns(vm: VehicleModel, eq: Equations, times, q, u, udot) -> dict[str, np.ndarray]:
    """The ride columns (:func:`_columns`) of a batch of states of ``eq`` with their body-frame
    accelerations ``udot``: of the elements' outputs, only the tyres' and the bushings' are
    evaluated (the only ones the columns read)."""
    elements = tuple(e for e in vm.model.elements if e is vm.tire or isinstance(e, BushingForces))
    outputs = eq.outputs_of(elements, q, u, times)
    states = SimpleNamespace(times=times, q=q, u=u, udot=udot, outputs=outputs)
    return {k: v for k, v in _columns(vm, states).items() if k != "time"}


def _columns(vm: VehicleModel, res) -> dict[str, np.ndarray]:
    c = vm.chassis
    q, u, udot = res.q[:, c], res.u[:, c], res.udot[:, c]
    roll, pitch, yaw = cardan(rotations.rotation_matrix(rotations.normalize(q[:, 3:])))
    cols = {"time": res.times, "chassis.x": q[:, 0], "chassis.y": q[:, 1], "chassis.z": q[:, 2],
            "chassis.vx": u[:, 0], "chassis.ay": udot[:, 1], "chassis.az": udot[:, 2], "chassis.roll": roll,
            "chassis.roll_rate": u[:, 3], "chassis.roll_acc": udot[:, 3], "chassis.pitch": pitch,
            "chassis.yaw": yaw}
    for corner in CORNERS:
        cols[f"tire.{corner}.fz"] = res.outputs[f"tire.{corner}.fz"]
    for name in vm.bushing_names:
        for comp in DEFORMATIONS:
            key = f"{name}.{OUTPUT_NAMES[comp]}"
            if key in res.outputs:
                cols[key] = res.outputs[key]
    return cols


def _summary(vm, static, res, cols, wall_static, rtol, atol) -> dict:
    z0 = cols["chassis.z"][0]
    peaks = {"chassis.z_displacement_m": float(np.max(np.abs(cols["chassis.z"] - z0))),
             "chassis.az_mps2": float(np.max(np.abs(cols["chassis.az"]))),
             "chassis.roll_rad": float(np.max(np.abs(cols["chassis.roll"]))),
             "chassis.roll_acc_radps2": float(np.max(np.abs(cols["chassis.roll_acc"]))),
             "chassis.pitch_rad": float(np.max(np.abs(cols["chassis.pitch"] - cols["chassis.pitch"][0]))),
             "chassis.vx_error_rel": float(np.max(np.abs(cols["chassis.vx"] / vm.speed - 1.0)))}
    for key, values in cols.items():
        if key.split(".")[0] in vm.bushing_names:
            peaks[key] = float(np.max(np.abs(values)))
    st = res.stats
    loads = static.tire_loads
    return {
        "vehicle": vm.car.name, "road": vm.road.name, "joints": vm.joints.value,
        "speed_mps": vm.speed, "speed_kmh": vm.speed * 3.6,
        "t_end": float(res.times[-1]), "success": res.success, "message": res.message,
        "wall_time_s": st.wall_time_s, "wall_time_equilibrium_s": wall_static, "steps": st.steps,
        "rejected_steps": st.rejected_steps, "function_evaluations": st.function_evaluations,
        "jacobian_evaluations": st.jacobian_evaluations, "lu_decompositions": st.lu_decompositions, "method": st.method, "rtol": rtol, "atol": atol,
        "max_position_violation": st.max_position_violation,
        "max_velocity_violation": st.max_velocity_violation,
        "realtime_ratio": float(res.times[-1] / st.wall_time_s) if st.wall_time_s > 0 else None,
        "peaks": peaks,
        "static": {"tire_loads_N": loads, "weight_N": static.weight,
                   "sum_tire_loads_N": float(sum(loads.values())),
                   "front_axle_load_N": loads["FL"] + loads["FR"],
                   "rear_axle_load_N": loads["RL"] + loads["RR"],
                   "drive_torque_Nm": static.drive_torque, "ride_heights_m": static.ride_heights,
                   "force_residual": static.residual,
                   "neutral_residual": static.fixed_residual},
    }
