"""Vehicle force elements (the :class:`mbsim.forces.ForceElement` protocol): tyres, anti-roll bar,
drive-torque speed controller. Each is vectorised over its wheels/links and over a batch of
states (``batched = True``: kinematics with leading batch axes give loads, energies and outputs
with the same leading axes); vectors are global.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mbsim.rotations import cross as _cross
from mbsim.state import Kinematics
from mbsim.vehicle import tire as tyre
from mbsim.vehicle.road import Road


@dataclass(frozen=True, eq=False)
class TireElement:
    """Tyres on wheel bodies ``wheels`` (n,); the wheel CoM is the wheel centre and ``axis_body``
    (n, 3) the spin axis in wheel-body axes. Loads: :func:`mbsim.vehicle.tire.evaluate`.
    Outputs ``tire.<corner>.fz`` (N), ``.fx``, ``.fy`` (N), ``.kappa``, ``.alpha`` (rad),
    ``.deflection`` (m)."""

    corners: tuple[str, ...]
    wheels: np.ndarray
    axis_body: np.ndarray
    tires: tyre.TireSet
    road: Road
    bodies: np.ndarray = field(init=False)
    batched = True

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.asarray(self.wheels))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"tire.{c}" for c in self.corners)

    def contact(self, kin: Kinematics) -> tyre.TireForces:
        w = self.wheels
        axis = (kin.A[..., w, :, :] @ self.axis_body[:, :, None])[..., 0]
        return tyre.evaluate(self.tires, self.road, kin.r[..., w, :], axis, kin.v[..., w, :],
                             kin.w[..., w, :])

    def loads(self, kin, t):
        out = self.contact(kin)
        return out.force, out.moment

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Elastic energy of the tyres (J) and the outputs, from one contact evaluation."""
        out = self.contact(kin)
        d = np.maximum(out.deflection, 0.0)
        energy = np.sum(0.5 * self.tires.vertical_stiffness * d * d, axis=-1)
        cols = {f"tire.{c}.{key}": getattr(out, key)[..., m] for m, c in enumerate(self.corners)
                for key in ("fz", "fx", "fy", "kappa", "alpha", "deflection")}
        return (float(energy) if energy.ndim == 0 else energy), cols


@dataclass(frozen=True, eq=False)
class AntiRollBarElement:
    """Torsion anti-roll bar acting between drop-link points on two bodies and the chassis.

    With ``e = A_c e_z`` (chassis vertical), ``z_s = e·(P_s − r_c)`` the height of drop-link point
    ``P_s`` (on body s = left, right) in chassis axes and ``z_s0`` its design value, the bar twist
    and potential are

        φ = [(z_L − z_L0) − (z_R − z_R0)] / a,      V = ½ k φ²,

    with ``k = G π d⁴/(32 L)`` and arm length ``a`` (drop links taken vertical in the chassis frame:
    the equivalent element of the bar). The exact gradient ``−∂V/∂q`` is the force ``∓(k φ + c φ̇)/a e``
    on body L/R at ``P_s`` and the opposite force on the chassis at the same point (so momentum and
    angular momentum are kept). Output ``<name>.twist`` (rad), ``<name>.torque`` (N m).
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

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name,)

    def _twist(self, kin):
        b = self.links
        c = self.chassis
        s = (kin.A[..., b, :, :] @ self.sp[:, :, None])[..., 0]
        p = kin.r[..., b, :] + s
        e = kin.A[..., c, :, 2][..., None, :]                      # (..., 1, 3)
        arm_c = p - kin.r[..., c, None, :]
        rel = (kin.v[..., b, :] + _cross(kin.w[..., b, :], s) - kin.v[..., c, None, :]
               - _cross(kin.w[..., c, None, :], arm_c))
        z = np.sum(arm_c * e, axis=-1) - self.z0
        zdot = np.sum(rel * e, axis=-1)
        return (z[..., 0] - z[..., 1]) / self.arm, (zdot[..., 0] - zdot[..., 1]) / self.arm, e, s, arm_c

    def loads(self, kin, t):
        phi, phidot, e, s, arm_c = self._twist(kin)
        g = (self.rate * phi + self.damping * phidot) / self.arm
        f = -(g[..., None] * np.array([1.0, -1.0]))[..., None] * e          # (..., 2, 3)
        force = np.concatenate([f, -f.sum(axis=-2, keepdims=True)], axis=-2)
        torque = np.concatenate([_cross(s, f), -_cross(arm_c, f).sum(axis=-2, keepdims=True)], axis=-2)
        return force, torque

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Bar energy (J) and outputs."""
        phi, phidot = self._twist(kin)[:2]
        energy = 0.5 * self.rate * phi**2
        return (float(energy) if np.ndim(energy) == 0 else energy), {
            f"{self.name}.twist": phi, f"{self.name}.torque": self.rate * phi + self.damping * phidot}


@dataclass(frozen=True, eq=False)
class DriveElement:
    """Drive torque on the driven wheels with its reaction on the chassis (as through drive shafts).

        T = T_ss + K (v_ref − v_x),   K = r0 m / τ,   v_x = ṙ_c · (A_c e_x),

    shared equally between the ``wheels``; each gets ``(T/n) a_w`` about its spin axis ``a_w``, the
    chassis ``−Σ (T/n) a_w``. ``T_ss`` is the steady-state torque of the equilibrium at speed
    (rolling resistance), so at ``v_x = v_ref`` the loop adds nothing; the proportional loop pulls a
    speed error back with the time constant τ (an extra longitudinal damping ``m/τ`` of the car,
    the only effect of the controller on the ride). Output ``drive.torque`` (N m).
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

    def torque(self, kin) -> float:
        c = self.chassis
        v_x = np.sum(kin.v[..., c, :] * kin.A[..., c, :, 0], axis=-1)
        return self.t_ss + self.gain * (self.v_ref - v_x)

    def loads(self, kin, t):
        w = self.wheels
        axis = (kin.A[..., w, :, :] @ self.axis_body[:, :, None])[..., 0]
        tw = (self.torque(kin) / len(w))[..., None, None] * axis
        force = np.zeros(tw.shape[:-2] + (len(w) + 1, 3))
        return force, np.concatenate([tw, -tw.sum(axis=-2, keepdims=True)], axis=-2)

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """No stored energy; the drive torque (N m)."""
        tq = self.torque(kin)
        return (0.0 if np.ndim(tq) == 0 else np.zeros_like(tq)), {"drive.torque": tq}
