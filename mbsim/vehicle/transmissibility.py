r"""Transmissibility: the frequency response of the chassis's vertical acceleration to the road,
from the model linearised about its equilibrium at speed.

Linear model. About the steady motion at speed (:func:`mbsim.vehicle.ride.equilibrium_at_speed`,
a flat road) the ride's equations are linearised in the integrator's global coordinates
(:mod:`mbsim.step_frames`): every body's position change ``ξ = (δr, δφ)`` (``δφ`` a global rotation
vector, ``p → exp(δφ) ⊗ p``) and velocity change ``η = (δṙ, δω)`` (global), with

    ξ̇ = η + (0, ω × δφ),      η̇ = K_x ξ + K_u η + B w,

``ω`` each body's angular velocity in the steady motion, ``K_x``, ``K_u`` central differences of
the compiled model's global accelerations (constraint forces and Baumgarte terms included) and
``w`` the road inputs: ``ẋ = A x + B w`` with ``x = (ξ, η)``, 12 n states, of which the 2 f that
satisfy the linearised position and velocity constraints (an invariant subspace, orthonormal basis
``N`` from the constraints' central differences; f independent coordinates) carry the response:
``A_f = Nᵀ A N`` (2f, 2f). These coordinates do not
turn with the spinning wheels, so the steady motion is a constant state of the linear model (the
wheels are axisymmetric). Independent coordinates built from body-frame rotations
(:func:`mbsim.modes.linearize`, right for a car at rest) turn with the wheels at ~80 rad/s; used
here they under-predicted the nonlinear ride's response by 5 % at 2 Hz and 8 % at 1 Hz. The road
does not excite the constraint-violating directions of the 12 n states (decaying Baumgarte modes:
the full model's response is the same without the Baumgarte terms to 1e-8, and the same as the
reduced one's).
The road enters each tyre only through its effective height ``z_e`` and slope ``∂z_e/∂x`` (the
enveloping window of :mod:`mbsim.vehicle.tire`), so each wheel m has two input columns: the
accelerations' derivatives with respect to a uniform rise of the road under that wheel alone and
to a uniform slope there (central differences of the ride's compiled model on a small OpenCRG grid
around the contact, :mod:`mbsim.vehicle.crg`, whose bilinear surface is exactly uniform or linear
over the tyre's window).

Road input along a wheel path. A harmonic profile ``z(x) = Z e^{i k x}`` (``k = ω/V``) gives
wheel m, its contact ``d_m`` behind the front axle, ``z_e = Z W(k) e^{−i k d_m}`` and the slope
``i k z_e``, with ``W(k) = Σ_j w_j e^{i k s_j}`` the window's filter (samples ``s_j``, weights
``w_j``). The response of the chassis CoM's vertical acceleration (global z) to a unit profile
under one wheel path (left: FL and RL; right: FR and RR) is

    H_path(ω) = Σ_{m ∈ path} (c (iω − A)⁻¹ + d) b_m(ω) W_m(k) e^{−i k d_m},

with ``b_m(ω) = B_m,height + i k B_m,slope`` and ``c``, ``d`` the chassis's z̈ row of ``A`` and of
the identity on ``B`` (the road's direct feed-through), in (m/s²)/m. ``both`` is the in-phase input of both paths.
Its displacement response ``H/(−ω²)`` tends to 1 as ω → 0 (the car follows a slow rise of the
whole road), which the tests check.

Random road. For independent tracks of displacement PSD ``G_d(n)`` (ISO 8608), the chassis
acceleration PSD at frequency f is ``Σ_path |H_path(2πf)|² G_d(f/V)/V``. For one generated
profile, whose harmonics are known, :func:`profile_response` gives the response itself, to
compare with a ride over that profile on the same record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbsim.dynamics import Equations, equations
from mbsim.rotations import skew
from mbsim.state import kinematics
from mbsim.step_frames import compose, to_body, to_global
from mbsim.vehicle.build import CORNERS, build_vehicle
from mbsim.vehicle.crg import ElevationGrid
from mbsim.vehicle.data import Vehicle
from mbsim.vehicle.modes import FLAT
from mbsim.vehicle.ride import TORQUE, equilibrium_at_speed
from mbsim.vehicle.road import Road
from mbsim.vehicle.suspension import Joints

PATHS = {"left": ("FL", "RL"), "right": ("FR", "RR")}
"""Wheel paths: the corners whose tyres run on each track."""
INPUT_STEP = 1e-4
"""Road rise (m) and slope of the central differences of the input columns."""
STATE_STEP = 1e-5
"""Position (m, rad) and velocity (m/s, rad/s) step of the central differences of ``K_x``, ``K_u``."""


@dataclass(frozen=True)
class Transmissibility:
    """``response[path]`` (m,) complex: chassis vertical acceleration per unit road profile
    ((m/s²)/m) at ``frequency_Hz`` (m,), for the paths ``left``, ``right`` and ``both``; the speed
    (m/s) and the linear model's size."""

    frequency_Hz: np.ndarray
    response: dict[str, np.ndarray]
    speed: float
    degrees_of_freedom: int
    """Independent coordinates of the constrained model (the linear model has 12 n states)."""
    front_offset: float = 0.0
    """m: the front axle's x (mean of the front wheel centres) minus the chassis CoM's x in the
    steady motion: the front axle's road position is ``chassis.x + front_offset``."""

    def displacement(self, path: str) -> np.ndarray:
        """The chassis's vertical displacement per unit profile (m/m): ``H/(−ω²)``."""
        omega = 2 * np.pi * self.frequency_Hz
        return self.response[path] / (-(omega**2))


def _local_road(x_c: float, y_c: float, slope: float, rise: float) -> Road:
    """A flat road with, around ``(x_c, y_c)`` only, the surface ``rise + slope (x − x_c)``
    (exact over ±1 m along x and ±0.3 m across; zero beyond ±1.5 m and ±0.6 m)."""
    x = x_c + 0.5 * np.arange(-3, 4)
    y = y_c + np.array([-0.6, -0.3, 0.3, 0.6])
    z = (rise + slope * (x - x_c))[:, None] * np.array([0.0, 1.0, 1.0, 0.0])[None, :]
    z[[0, -1]] = 0.0
    grid = ElevationGrid(x0=float(x[0]), dx=0.5, y=y, z=z)
    return Road(name="input", length=FLAT.length, settling_distance=0.0,
                lateral_ramp=FLAT.lateral_ramp, crg=grid)


def global_accelerations(eq: Equations, q0, t, x, v) -> np.ndarray:
    """Global accelerations (..., 6n) at the states ``q0 ⊕ x`` with global velocities ``v``
    (x, v (..., n, 6)), in one batch."""
    q = compose(q0, x)
    return to_global(q, eq.accelerations(q, to_body(q, v), t)[0]).reshape(x.shape[:-2] + (-1,))


def _perturbed_states(state) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``q0``, the global velocities ``v0`` of ``state`` and the 2 × 12 n states of the central
    differences: ``x`` (position changes) and ``v`` (global velocities), (2, 2, 6n, n, 6) flattened
    to (24 n, n, 6): positions then velocities, +step then −step, each coordinate."""
    n = state.q.shape[0]
    q0, v0 = state.q, to_global(state.q, state.u)
    steps = STATE_STEP * np.concatenate([np.eye(6 * n), -np.eye(6 * n)]).reshape(12 * n, n, 6)
    x = np.concatenate([steps, np.zeros_like(steps)])
    v = np.concatenate([np.broadcast_to(v0, steps.shape), v0 + steps])
    return q0, v0, x, v


def _central(values: np.ndarray, m: int) -> np.ndarray:
    """``(∂/∂ξ, ∂/∂η)`` (2, k, m) of ``values`` (24 n, k) at :func:`_perturbed_states`."""
    values = values.reshape(2, 2, m, -1)
    return ((values[:, 0] - values[:, 1]) / (2 * STATE_STEP)).transpose(0, 2, 1)


def steady_linearization(eq: Equations, state) -> np.ndarray:
    """``A`` (12n, 12n) of ``ẋ = A x`` about the steady motion ``state`` (module docstring), the
    2 × 12 n perturbed states in one batch."""
    n = eq.n
    m = 6 * n
    q0, v0, x, v = _perturbed_states(state)
    kx, ku = _central(global_accelerations(eq, q0, state.t, x, v), m)
    turn = np.zeros((n, 6, n, 6))
    turn[np.arange(n), 3:, np.arange(n), 3:] = skew(v0[:, 3:])          # δφ̇ ∋ ω × δφ
    return np.block([[turn.reshape(m, m), np.eye(m)], [kx, ku]])


def consistent_basis(eq: Equations, state) -> np.ndarray:
    """Orthonormal basis ``N`` (12n, 12n − 2 nc) of the states ``(ξ, η)`` that satisfy the
    linearised constraints ``δΦ = 0`` and ``δ(Φ_q u − ν) = 0`` about ``state`` (central
    differences, the 2 × 12 n perturbed states in one batch; the model's constraints are
    independent, so their linearisation has rank 2 nc)."""
    nc, m = eq.nc, 6 * eq.n
    q0, _, x, v = _perturbed_states(state)
    q = compose(q0, x)
    u = to_body(q, v)
    c = eq.constraints(kinematics(q, u), state.t)
    rate = np.einsum("bij,bj->bi", c.jac.reshape(-1, nc, m), u.reshape(-1, m)) - c.nu.reshape(-1, nc)
    by_x, by_v = _central(np.concatenate([c.phi.reshape(-1, nc), rate], axis=1), m)
    return np.linalg.svd(np.concatenate([by_x, by_v], axis=1))[2][2 * nc:].T


def road_inputs(car: Vehicle, joints: Joints, speed: float, state, torque: float, wheels) -> dict:
    """Per corner, the input columns ``(∂V̇/∂z_e, ∂V̇/∂(∂z_e/∂x))`` (6n,) of the global
    accelerations, by central differences of the ride's model (``wheels``: the wheel bodies, in
    :data:`CORNERS` order)."""
    q0, v0 = state.q, to_global(state.q, state.u)
    still = np.zeros((state.q.shape[0], 6))
    out = {}
    for m, corner in enumerate(CORNERS):
        columns = []
        for slope, rise in ((0.0, INPUT_STEP), (INPUT_STEP, 0.0)):
            acc = []
            for sign in (1.0, -1.0):
                wheel = wheels[m]
                road = _local_road(float(state.q[wheel, 0]), float(state.q[wheel, 1]),
                                   sign * slope, sign * rise)
                eq = equations(build_vehicle(car, road, joints, speed).model).with_parameters(
                    {TORQUE: torque})
                acc.append(global_accelerations(eq, q0, state.t, still, v0))
            columns.append((acc[0] - acc[1]) / (2 * INPUT_STEP))
        out[corner] = tuple(columns)
    return out


def transmissibility(car: Vehicle, joints, speed: float, frequency_Hz) -> Transmissibility:
    """The :class:`Transmissibility` of ``car`` (``joints`` variant) at ``speed`` (m/s) at the
    frequencies ``frequency_Hz`` (Hz, > 0; module docstring)."""
    joints = Joints.from_name(joints) if isinstance(joints, str) else joints
    vm, static = equilibrium_at_speed(car, FLAT, joints, speed)
    a = steady_linearization(static.equations, static.state)
    m = a.shape[0] // 2
    basis = consistent_basis(static.equations, static.state)
    reduced = basis.T @ a @ basis
    inputs = road_inputs(car, joints, speed, static.state, static.drive_torque, vm.wheels)
    row = m + 6 * vm.chassis + 2                           # η̇ of the chassis CoM's global z
    output = a[row] @ basis
    tires = vm.tire.tires
    x_front = static.state.q[vm.wheels[:2], 0].mean()
    freq = np.asarray(frequency_Hz, dtype=float)
    omega = 2 * np.pi * freq
    k = omega / speed
    resolvent = 1j * omega[:, None, None] * np.eye(reduced.shape[0]) - reduced       # (F, 2f, 2f)
    drive = np.zeros((freq.size, reduced.shape[0], len(PATHS)), dtype=complex)      # Nᵀ b
    through = np.zeros((freq.size, len(PATHS)), dtype=complex)                      # b at the row
    for p, corners in enumerate(PATHS.values()):
        for c in corners:
            w = CORNERS.index(c)
            behind = float(x_front - static.state.q[vm.wheels[w], 0])
            gain = (np.exp(1j * np.outer(k, tires.offsets[w])) @ tires.weights[w]) * np.exp(-1j * k * behind)
            height, slope = inputs[c]
            column = (height[None] + 1j * k[:, None] * slope[None]) * gain[:, None]   # (F, 6n): η̇
            drive[:, :, p] += column @ basis[m:]
            through[:, p] += column[:, row - m]
    states = np.linalg.solve(resolvent, drive)                                      # (F, 2f, paths)
    h = np.einsum("s,fsp->fp", output, states) + through
    response = {path: h[:, p] for p, path in enumerate(PATHS)}
    response["both"] = response["left"] + response["right"]
    return Transmissibility(freq, response, float(speed), basis.shape[1] // 2,
                            float(x_front - static.state.q[vm.chassis, 0]))


def profile_response(car: Vehicle, joints, speed: float, profile, chassis_x,
                     max_frequency_Hz: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """The linear model's steady response of the chassis CoM's vertical acceleration to the very
    harmonics of a random profile (:class:`mbsim.vehicle.iso8608.RandomProfile`), with the
    chassis CoM at road positions ``chassis_x`` (m, (T,)): ``(acceleration (m/s²), x_front (m))``,
    both (T,), ``x_front`` the front axle's road position (``chassis_x + front_offset``). Valid
    where both axles are on the class section.

    Track j is ``z_j(x) = Σ_k a_k cos(2π n_k (x − start) + φ_kj)`` (its own amplitudes and
    phases), so the response is ``Σ_j Σ_k Re[H_j(n_k V) a_k e^{i(2π n_k (x_front − start) + φ_kj)}]``
    (``H_left``, ``H_right`` of :func:`transmissibility`), over the harmonics up to
    ``max_frequency_Hz`` at ``speed``. A nonlinear ride over the same profile compares with it on
    the same record, with no statistics in between (the harmonics are the realisation's own)."""
    n, a = profile.amplitudes()
    phases = profile.phases()
    use = n * speed <= max_frequency_Hz
    tr = transmissibility(car, joints, speed, n[use] * speed)
    x_front = np.asarray(chassis_x, dtype=float) + tr.front_offset
    carrier = np.exp(2j * np.pi * np.outer(x_front - profile.start, n[use]))
    acceleration = sum(np.real(carrier @ (tr.response[path] * a[use] * np.exp(1j * phases[j, use])))
                       for j, path in enumerate(("left", "right")))
    return acceleration, x_front


def write_outputs(folder, tr: Transmissibility, label: str) -> dict:
    """``transmissibility.csv`` (frequency_Hz, then per path the magnitude ((m/s²)/m) and phase
    (rad) of H), ``transmissibility.json`` (the same as lists, with the speed and the model) and
    ``transmissibility.png`` (magnitudes over the frequencies, log–log), written atomically."""
    from pathlib import Path

    from mbsim.vehicle.output import write_csv, write_json
    folder = Path(folder)
    columns = {"frequency_Hz": tr.frequency_Hz}
    for path, h in tr.response.items():
        columns[f"{path}.magnitude_mps2_per_m"] = np.abs(h)
        columns[f"{path}.phase_rad"] = np.angle(h)
    write_csv(folder / "transmissibility.csv", columns)
    doc = {"model": label, "speed_mps": tr.speed, "degrees_of_freedom": tr.degrees_of_freedom,
           "output": "chassis CoM vertical acceleration (global z), m/s² per m of road profile",
           "frequency_Hz": tr.frequency_Hz.tolist(),
           "paths": {p: {"magnitude": np.abs(h).tolist(), "phase_rad": np.angle(h).tolist()}
                     for p, h in tr.response.items()}}
    write_json(folder / "transmissibility.json", doc)
    plot(folder / "transmissibility.png", tr, label)
    return doc


def plot(path, tr: Transmissibility, label: str):
    """Magnitude of the acceleration transmissibility per path, 0.5–25 Hz (or the computed band)."""
    from mbsim.vehicle.output import TITLED, _figure, _save
    fig = _figure(8, 5, TITLED)
    ax = fig.subplots()
    for p, style in (("left", "-"), ("right", ":"), ("both", "--")):
        ax.loglog(tr.frequency_Hz, np.abs(tr.response[p]), style, label=f"{p} path" if p != "both"
                  else "both paths in phase")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|a_z / road profile| ((m/s²)/m)")
    ax.set_title(f"{label}: chassis vertical acceleration per unit road input, "
                 f"{3.6 * tr.speed:g} km/h")
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    _save(fig, path)
