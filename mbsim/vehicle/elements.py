"""Vehicle force elements (the :class:`mbsim.forces.ForceElement` protocol): tyres, anti-roll bar,
drive-torque speed controller. Each is vectorised over its wheels/links and over a batch of
states (``batched = True``: kinematics with leading batch axes give loads, energies and outputs
with the same leading axes); vectors are global. Parameters (:mod:`mbsim.parameters`):
``tire.<corner>.stiffness``, ``<bar>.rate`` and ``<bar>.damping``, ``drive.torque``; the loads
are linear in each (the tyre's through its normal force), which gives their derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mbsim.forces import ForceElement, ReportingElement, body_rows, load_array, slot_loads
from mbsim.kernels.compiled import entry
from mbsim.kernels.vec3 import add, column, cross, dot, mat, matvec, row, scale, sub
from mbsim.parameters import Parameter
from mbsim.state import Kinematics
from mbsim.vehicle import tire as tyre
from mbsim.vehicle.road import Road


@dataclass(frozen=True, eq=False)
class TireElement(ReportingElement):
    """Tyres on wheel bodies ``wheels`` (n,); the wheel CoM is the wheel centre and ``axis_body``
    (n, 3) the spin axis in wheel-body axes. Loads: :func:`mbsim.vehicle.tire.evaluate`.
    Outputs ``tire.<corner>.fz`` (N), ``.fx``, ``.fy`` (N), ``.kappa``, ``.alpha`` (rad),
    ``.deflection`` (m). Parameters ``tire.<corner>.stiffness`` (N/m), one per tyre."""

    corners: tuple[str, ...]
    wheels: np.ndarray
    axis_body: np.ndarray
    tires: tyre.TireSet
    road: Road
    bodies: np.ndarray = field(init=False)
    batched = True

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.asarray(self.wheels))
        object.__setattr__(self, "_rows", body_rows(self.wheels)[0])
        object.__setattr__(self, "_axis_body", np.ascontiguousarray(self.axis_body, dtype=float))
        object.__setattr__(self, "parameters", tuple(
            Parameter(f"tire.{c}.stiffness", float(k), "N/m", "tire.stiffness")
            for c, k in zip(self.corners, self.tires.vertical_stiffness)))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"tire.{c}" for c in self.corners)

    def prepare(self, p):
        """Stiffness (1, n), normal-force factors (1, n) and the sensitivity switch (1,)."""
        n = len(self.corners)
        return np.array(p, dtype=float).reshape(1, n), np.ones((1, n)), np.zeros(1, dtype=np.bool_)

    def add_loads(self, kin, t, args, loads):
        tyre.add_loads(self.tires, self.road, self._rows, self._axis_body, *args, *kin.stacked[:4], loads)

    def fused_arguments(self, args):
        """The tyres' kernel arrays; its scalars the road's lateral ramp and the sensitivity
        switch (0 here: none of the prepared arguments' variants is a derivative)."""
        stiffness, select, sensitivity = args
        if np.any(sensitivity):
            return None
        return self._fused(stiffness, select, 0.0)

    def _fused(self, stiffness, select, derivative):
        tires, road = self.tires, self.road
        return ("tires", (self._rows, self._axis_body, tires.params, tires.offsets, tires.weights,
                              road.bump_table, road.profile_grid, road.profile_samples, road.crg_axes,
                              road.crg_z, stiffness, select), (road.lateral_ramp, derivative))

    def _parameter_args(self, args, which):
        """Stiffness and normal-force selection (J, n) of the variants ``∂(loads)/∂k_m``: tyre
        m alone, with ``∂F_n/∂k`` as its normal force."""
        which = np.asarray(which, dtype=np.int64)
        select = np.zeros((which.size, len(self.corners)))
        select[np.arange(which.size), which] = 1.0
        return np.repeat(args[0], which.size, axis=0), select

    def add_parameter_loads(self, kin, t, args, which, out):
        """``∂(loads)/∂k_m``: tyre m alone with ``∂F_n/∂k`` as its normal force."""
        stiffness, select = self._parameter_args(args, which)
        tyre.add_loads(self.tires, self.road, self._rows, self._axis_body, stiffness, select,
                       np.ones(select.shape[0], dtype=np.bool_), *kin.stacked[:4],
                       out.reshape((-1,) + out.shape[2:]))

    def fused_parameter_arguments(self, args, which):
        return self._fused(*self._parameter_args(args, which), 1.0)

    def contact(self, kin: Kinematics, args=None) -> tyre.TireForces:
        w = self.wheels
        axis = (kin.A[..., w, :, :] @ self.axis_body[:, :, None])[..., 0]
        stiffness = None if args is None else args[0][0]
        return tyre.evaluate(self.tires, self.road, kin.r[..., w, :], axis, kin.v[..., w, :],
                             kin.w[..., w, :], stiffness)

    def loads(self, kin, t, args=None):
        out = self.contact(kin, args)
        return out.force, out.moment

    def report(self, kin, t, args=None):
        """Elastic energy of the tyres (J) and the outputs, from one contact evaluation."""
        out = self.contact(kin, args)
        d = np.maximum(out.deflection, 0.0)
        k = self.tires.vertical_stiffness if args is None else args[0][0]
        energy = np.sum(0.5 * k * d * d, axis=-1)
        cols = {f"tire.{c}.{key}": getattr(out, key)[..., m] for m, c in enumerate(self.corners)
                for key in ("fz", "fx", "fy", "kappa", "alpha", "deflection")}
        return (float(energy) if energy.ndim == 0 else energy), cols


@dataclass(frozen=True, eq=False)
class AntiRollBarElement(ReportingElement):
    """Torsion anti-roll bar acting between drop-link points on two bodies and the chassis.

    With ``e = A_c e_z`` (chassis vertical), ``z_s = e·(P_s − r_c)`` the height of drop-link point
    ``P_s`` (on body s = left, right) in chassis axes and ``z_s0`` its design value, the bar twist
    and potential are

        φ = [(z_L − z_L0) − (z_R − z_R0)] / a,      V = ½ k φ²,

    with ``k = G π d⁴/(32 L)`` and arm length ``a`` (drop links taken vertical in the chassis frame:
    the equivalent element of the bar). The exact gradient ``−∂V/∂q`` is the force ``∓(k φ + c φ̇)/a e``
    on body L/R at ``P_s`` and the opposite force on the chassis at the same point (so momentum and
    angular momentum are kept). Output ``<name>.twist`` (rad), ``<name>.torque`` (N m).
    Parameters ``<name>.rate`` (k, N m/rad) and ``<name>.damping`` (c, N m s/rad).
    """

    name: str
    links: np.ndarray        # (2,) body rows (left, right)
    chassis: int
    sp: np.ndarray           # (2, 3) drop-link points in the link bodies' axes (m)
    z0: np.ndarray           # (2,) design heights in chassis axes (m)
    rate: float              # k, N m/rad
    damping: float           # c, N m s/rad
    arm: float               # a, m
    bodies: np.ndarray = field(init=False)
    batched = True

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.array([self.links[0], self.links[1], self.chassis]))
        object.__setattr__(self, "_rows", body_rows(self.links, self.chassis))
        object.__setattr__(self, "_slots", body_rows([0, 1], 2))
        object.__setattr__(self, "parameters", (
            Parameter(f"{self.name}.rate", float(self.rate), "N·m/rad", "bar.rate"),
            Parameter(f"{self.name}.damping", float(self.damping), "N·m·s/rad", "bar.damping")))

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name,)

    def prepare(self, p):
        """(k, c) as one variant (1, 2)."""
        return np.array(p, dtype=float).reshape(1, 2)

    def _run(self, kin4, t, args, loads, rows):
        """Compiled loads (:func:`_anti_roll_bar`) added to ``loads``; returns φ, φ̇ (B·V,)."""
        twist, twist_rate = np.empty(loads.shape[0]), np.empty(loads.shape[0])
        _anti_roll_bar(*rows, self.sp, self.z0, args, self.arm, *kin4, loads, twist, twist_rate)
        return twist, twist_rate

    def add_loads(self, kin, t, args, loads):
        self._run(kin.stacked[:4], t, args, loads, self._rows)

    def fused_arguments(self, args):
        return "anti_roll_bar", (*self._rows, self.sp, self.z0, args), (self.arm,)

    def add_parameter_loads(self, kin, t, args, which, out):
        """``∂/∂k`` and ``∂/∂c``: the bar with (k, c) = (1, 0) and (0, 1)."""
        unit = np.eye(2)[np.asarray(which, dtype=np.int64)]
        self._run(kin.stacked[:4], t, unit, out.reshape((-1,) + out.shape[2:]), self._rows)

    def fused_parameter_arguments(self, args, which):
        return self.fused_arguments(np.eye(2)[np.asarray(which, dtype=np.int64)])

    def loads(self, kin, t, args=None):
        return slot_loads(self, kin, t, args)

    def report(self, kin, t, args=None):
        """Bar energy (J) and outputs."""
        return self.report_adding(kin, t, self.nominal_args() if args is None else args, load_array(kin))

    def report_adding(self, kin, t, args, loads):
        phi, phidot = (x.reshape(kin.batch) for x in self._run(kin.stacked[:4], t, args, loads, self._rows))
        rate, damping = args[0]
        energy = 0.5 * rate * phi**2
        return (float(energy) if np.ndim(energy) == 0 else energy), {
            f"{self.name}.twist": phi, f"{self.name}.torque": rate * phi + damping * phidot}


@entry("void(i8[::1], i8[::1], f8[:, ::1], f8[::1], f8[:, ::1], f8, f8[:, :, ::1], f8[:, :, :, "
       "::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[::1], f8[::1])")
def _anti_roll_bar(links, chassis, sp, z0, rate_damping, arm, r, a, v, w, loads, twist, twist_rate):
    """:class:`AntiRollBarElement` at B states in V variants of ``rate_damping`` (V, 2) = (k, c):
    heights ``z_s = e·(P_s − r_c) − z_s0`` and their rates
    ``e·(v_s + ω_s × s_s − v_c − ω_c × (P_s − r_c))``, ``φ = (z_L − z_R)/a``; the force ``∓ g e``
    with ``g = (k φ + c φ̇)/a`` on link L/R at ``P_s`` and its opposite on the chassis at the same
    point, added to ``loads[b V + v]``; writes φ and φ̇ (B·V,)."""
    c = chassis[0]
    n_v = rate_damping.shape[0]
    for row_ in range(r.shape[0] * n_v):
        b = row_ // n_v
        rate, damping = rate_damping[row_ % n_v, 0], rate_damping[row_ % n_v, 1]
        e = column(mat(a[b], c), 2)
        r_c, v_c, w_c = row(r[b], c), row(v[b], c), row(w[b], c)
        z = [0.0, 0.0]
        z_rate = [0.0, 0.0]
        for k in range(2):
            body = links[k]
            s = matvec(mat(a[b], body), row(sp, k))
            arm_c = sub(add(row(r[b], body), s), r_c)
            rel = sub(sub(add(row(v[b], body), cross(row(w[b], body), s)), v_c), cross(w_c, arm_c))
            z[k] = dot(arm_c, e) - z0[k]
            z_rate[k] = dot(rel, e)
        phi = (z[0] - z[1]) / arm
        phidot = (z_rate[0] - z_rate[1]) / arm
        g = (rate * phi + damping * phidot) / arm
        for k in range(2):
            body = links[k]
            s = matvec(mat(a[b], body), row(sp, k))
            arm_c = sub(add(row(r[b], body), s), r_c)
            f = scale(-g if k == 0 else g, e)
            t_link = cross(s, f)
            t_chassis = cross(arm_c, f)
            for h in range(3):
                loads[row_, body, 0, h] += f[h]
                loads[row_, body, 1, h] += t_link[h]
                loads[row_, c, 0, h] -= f[h]
                loads[row_, c, 1, h] -= t_chassis[h]
        twist[row_] = phi
        twist_rate[row_] = phidot


@dataclass(frozen=True, eq=False)
class DriveElement(ForceElement):
    """Drive torque on the driven wheels with its reaction on the chassis (as through drive shafts).

        T = T_ss + K (v_ref − v_x),   K = r0 m / τ,   v_x = ṙ_c · (A_c e_x),

    shared equally between the ``wheels``; each gets ``(T/n) a_w`` about its spin axis ``a_w``, the
    chassis ``−Σ (T/n) a_w``. ``T_ss`` is the steady-state torque of the equilibrium at speed
    (rolling resistance), so at ``v_x = v_ref`` the loop adds nothing; the proportional loop pulls a
    speed error back with the time constant τ (an extra longitudinal damping ``m/τ`` of the car,
    the only effect of the controller on the ride). Output ``drive.torque`` (N m). Parameter
    ``drive.torque`` = ``T_ss`` (N m; nominal ``t_ss``).
    """

    wheels: np.ndarray
    chassis: int
    axis_body: np.ndarray    # (n, 3) spin axes in wheel-body axes
    v_ref: float             # m/s
    gain: float              # K, N m s/m
    t_ss: float              # N m
    names: tuple[str, ...] = ("drive",)
    bodies: np.ndarray = field(init=False)
    batched = True

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.append(np.asarray(self.wheels), self.chassis))
        object.__setattr__(self, "_rows", body_rows(self.wheels, self.chassis))
        n = len(self.wheels)
        object.__setattr__(self, "_slots", body_rows(np.arange(n), n))
        object.__setattr__(self, "_axis_body", np.ascontiguousarray(self.axis_body, dtype=float))
        object.__setattr__(self, "parameters", (
            Parameter("drive.torque", float(self.t_ss), "N·m", "drive.torque"),))

    def prepare(self, p):
        """(T_ss, controller switch 1) as one variant (1, 2)."""
        return np.array([[p[0], 1.0]])

    def _run(self, kin4, t, args, loads, rows):
        """Compiled loads (:func:`_drive`) added to ``loads``; returns T (B·V,)."""
        torque = np.empty(loads.shape[0])
        _drive(*rows, self._axis_body, self.v_ref, self.gain, args, *kin4, loads, torque)
        return torque

    def torque(self, kin, args=None) -> float | np.ndarray:
        """Drive torque T (N m), one per state."""
        return self._torque(kin, self.nominal_args() if args is None else args, load_array(kin))

    def _torque(self, kin, args, loads):
        """:meth:`torque`, its loads added to ``loads``."""
        tq = self._run(kin.stacked[:4], 0.0, args, loads, self._rows).reshape(kin.batch)
        return float(tq) if tq.ndim == 0 else tq

    def add_loads(self, kin, t, args, loads):
        self._run(kin.stacked[:4], t, args, loads, self._rows)

    def fused_arguments(self, args):
        return "drive", (*self._rows, self._axis_body, args), (self.v_ref, self.gain)

    def add_parameter_loads(self, kin, t, args, which, out):
        """``∂/∂T_ss``: the torque 1 without the controller's term."""
        unit = np.tile([[1.0, 0.0]], (np.size(which), 1))
        self._run(kin.stacked[:4], t, unit, out.reshape((-1,) + out.shape[2:]), self._rows)

    def fused_parameter_arguments(self, args, which):
        return self.fused_arguments(np.tile([[1.0, 0.0]], (np.size(which), 1)))

    def loads(self, kin, t, args=None):
        return slot_loads(self, kin, t, args)

    def report(self, kin, t, args=None):
        """No stored energy; the drive torque (N m)."""
        return self.report_adding(kin, t, self.nominal_args() if args is None else args, load_array(kin))

    def report_adding(self, kin, t, args, loads):
        tq = self._torque(kin, args, loads)
        return (0.0 if np.ndim(tq) == 0 else np.zeros_like(tq)), {"drive.torque": tq}


@entry("void(i8[::1], i8[::1], f8[:, ::1], f8, f8, f8[:, ::1], f8[:, :, ::1], f8[:, :, :, ::1], "
       "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[::1])")
def _drive(wheels, chassis, axis_body, v_ref, gain, torque_on, r, a, v, w, loads, torque):
    """:class:`DriveElement` at B states in V variants of ``torque_on`` (V, 2) = (T_ss, s):
    ``T = T_ss + s K (v_ref − v_c·(A_c e_x))``, moment ``(T/n) A_w a'_w`` on each wheel and the
    opposite sum on the chassis, added to ``loads[b V + v]``; writes T (B·V,)."""
    c = chassis[0]
    n = wheels.shape[0]
    n_v = torque_on.shape[0]
    for row_ in range(r.shape[0] * n_v):
        b = row_ // n_v
        t_ss, on = torque_on[row_ % n_v, 0], torque_on[row_ % n_v, 1]
        tq = t_ss + on * gain * (v_ref - dot(row(v[b], c), column(mat(a[b], c), 0)))
        for m in range(n):
            k = wheels[m]
            moment = scale(tq / n, matvec(mat(a[b], k), row(axis_body, m)))
            for h in range(3):
                loads[row_, k, 1, h] += moment[h]
                loads[row_, c, 1, h] -= moment[h]
        torque[row_] = tq
