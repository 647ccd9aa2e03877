"""Force elements: the protocol and the built-in elements, each vectorised over its instances.

A force element acts on a fixed list of bodies ``bodies`` (k,) (``-1`` = ground; loads on the
ground are discarded) and returns, at a state, the global force (N) and the global moment about
each body's CoM (N·m), both (k, 3). The assembler scatter-adds them and turns moments into body
axes (``n' = Aᵀ n``). Elements also report their potential energy (J; 0 for non-conservative
parts) and named scalar outputs for the result file. Any object with this interface — e.g. the
tyres of the vehicle — can be added to a model with :meth:`mbsim.model.ModelBuilder.add_element`.

Built-in elements
-----------------
- :class:`Gravity` — ``f = m g`` on every body; ``V = −Σ m g·r``.
- :class:`SpringDamperSet` — along the line of two points, ``L = |d|``, ``u = d/L``,
  ``d = P_j − P_i``; tension ``T = F_s(L − L0) + F_d(L̇) + F_a(t)`` with piecewise-linear spring and
  damper laws (:mod:`mbsim.curves`) and an actuator force of time; ``f_i = T u``, ``f_j = −T u``
  at the points; ``V = ∫ F_s``.
- :class:`BumpStopSet` — one-sided spring–damper along a line: penetration
  ``δ = σ (L_c − L)`` (``σ = +1`` compression stop, ``−1`` extension stop), push
  ``F = max(0, F_s(δ) + c δ̇)`` for ``δ > 0``, else 0; tension ``T = −σ F``.
- :class:`RotationalSpringDamperSet` — about an axis fixed in body i: twist angle ``θ`` of body j
  (:func:`mbsim.rotations.twist_angle`), torque ``τ = F_s(θ − θ0) + F_d(θ̇)`` acting as
  ``n_j = −τ ∂θ/∂π_j``, ``n_i = −τ ∂θ/∂π_i`` (exactly ``−∂V/∂π``).
- :class:`AppliedLoadSet` — force at a body point and torque, constant vectors (global or body
  axes) times a motion ``s(t)``.
- :class:`BushingForces` — one :class:`mbsim.bushings.BushingSet` (NOTES.md §2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mbsim import bushings
from mbsim.curves import Curves
from mbsim.motion import motion_values
from mbsim.rotations import cross, dot, twist_angle
from mbsim.state import Kinematics


class ForceElement(Protocol):
    """Interface of a force element (see module docstring). Optional attribute
    ``coupled_pairs`` (p, 2): the body pairs whose states both enter the loads (default: all
    pairs of ``bodies``; an element whose loads on each body depend only on that body, like a
    tyre, declares an empty array). It only speeds up the integrator's Jacobian. Optional
    attribute ``batched = True``: ``loads`` accepts a batch of states (``kin`` arrays with leading
    axes, ``t`` a scalar or one time per state) and returns (..., k, 3); otherwise the integrator
    calls it once per state."""

    names: tuple[str, ...]
    bodies: np.ndarray

    def loads(self, kin: Kinematics, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Global forces and moments about the CoMs, each (k, 3), on ``bodies``."""

    def energy(self, kin: Kinematics, t: float) -> float:
        """Potential (elastic or gravitational) energy, J."""

    def outputs(self, kin: Kinematics, t: float) -> dict[str, float | np.ndarray]:
        """Output columns ``<element>.<quantity>`` → value (SI)."""


def _points(kin, body, sp):
    a = kin.A[..., body, :, :]
    s = (a @ sp[:, :, None])[..., 0]
    return s, kin.r[..., body, :] + s, kin.v[..., body, :] + cross(kin.w[..., body, :], s)


def _line_direction(kin, bi, bj, sp_i, sp_j):
    """For point pairs: global arms, length ``|d|`` of ``d = P_j − P_i`` (m), unit vector
    ``u = d/|d|`` (i → j) and the rate ``u·ḋ`` (m/s)."""
    s_i, p_i, v_i = _points(kin, bi, sp_i)
    s_j, p_j, v_j = _points(kin, bj, sp_j)
    d, ddot = p_j - p_i, v_j - v_i
    length = np.sqrt(dot(d, d))
    u = d / np.maximum(length, 1e-300)[..., None]
    return s_i, s_j, length, u, dot(u, ddot)


def _pair_bodies(element) -> None:
    """Set ``bodies`` and ``coupled_pairs`` of an element acting between body_i and body_j."""
    object.__setattr__(element, "bodies", np.concatenate([element.body_i, element.body_j]))
    object.__setattr__(element, "coupled_pairs", np.column_stack([element.body_i, element.body_j]))


def _pair_loads(s_i, s_j, f_i):
    """Force ``f_i`` on body i at arm ``s_i`` and ``−f_i`` on j at ``s_j``, stacked i then j."""
    force = np.concatenate([f_i, -f_i], axis=-2)
    torque = np.concatenate([cross(s_i, f_i), cross(s_j, -f_i)], axis=-2)
    return force, torque


@dataclass(frozen=True, eq=False)
class Gravity:
    """Gravity ``g`` (m/s², global) on every moving body; masses (n,) in kg."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    gravity: np.ndarray
    masses: np.ndarray
    names: tuple[str, ...] = ("gravity",)
    bodies: np.ndarray = field(init=False)

    coupled_pairs = np.zeros((0, 2), dtype=int)

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.arange(len(self.masses)))
        object.__setattr__(self, "_force", self.masses[:, None] * np.asarray(self.gravity)[None, :])

    def loads(self, kin, t):
        force = np.broadcast_to(self._force, kin.batch + self._force.shape)
        return force, np.zeros_like(force)

    def energy(self, kin, t):
        return float(-np.sum(self._force * kin.r[:-1]))

    def outputs(self, kin, t):
        return {}

    def report(self, kin, t):
        """Gravitational energy ``−Σ m g·r`` (per state for a batch) and no outputs."""
        return -np.sum(self._force * kin.r[..., :-1, :], axis=(-2, -1)), {}


@dataclass(frozen=True, eq=False)
class SpringDamperSet:
    """n translational spring–damper–actuators (module docstring); points in body coordinates."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    names: tuple[str, ...]
    body_i: np.ndarray
    body_j: np.ndarray
    sp_i: np.ndarray
    sp_j: np.ndarray
    free_length: np.ndarray
    spring: Curves
    damper: Curves
    actuators: tuple
    bodies: np.ndarray = field(init=False)

    def __post_init__(self):
        _pair_bodies(self)

    def _state(self, kin):
        return _line_direction(kin, self.body_i, self.body_j, self.sp_i, self.sp_j)

    def _tension(self, kin, t):
        s_i, s_j, length, u, rate = self._state(kin)
        tension = self.spring.force(length - self.free_length) + self.damper.force(rate)
        if self.actuators:
            tension = tension + motion_values(self.actuators, t)
        return s_i, s_j, length, u, tension

    def loads(self, kin, t):
        s_i, s_j, _, u, tension = self._tension(kin, t)
        return _pair_loads(s_i, s_j, tension[..., None] * u)

    def energy(self, kin, t):
        length = self._state(kin)[2]
        return float(np.sum(self.spring.energy(length - self.free_length)))

    def outputs(self, kin, t):
        _, _, length, _, tension = self._tension(kin, t)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.length"] = length[m]
            out[f"{name}.force"] = tension[m]
        return out


@dataclass(frozen=True, eq=False)
class BumpStopSet:
    """n one-sided stops (module docstring); ``side`` (n,) = +1 compression, −1 extension."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    names: tuple[str, ...]
    body_i: np.ndarray
    body_j: np.ndarray
    sp_i: np.ndarray
    sp_j: np.ndarray
    contact_length: np.ndarray
    side: np.ndarray
    spring: Curves
    damping: np.ndarray
    bodies: np.ndarray = field(init=False)

    def __post_init__(self):
        _pair_bodies(self)

    def _push(self, kin):
        s_i, s_j, length, u, rate = _line_direction(kin, self.body_i, self.body_j, self.sp_i,
                                                    self.sp_j)
        pen = self.side * (self.contact_length - length)
        pen_rate = -self.side * rate
        active = pen > 0
        elastic = np.where(active, self.spring.force(np.maximum(pen, 0.0)), 0.0)
        push = np.where(active, np.maximum(elastic + self.damping * pen_rate, 0.0), 0.0)
        return s_i, s_j, u, pen, push

    def loads(self, kin, t):
        s_i, s_j, u, _, push = self._push(kin)
        return _pair_loads(s_i, s_j, (-self.side * push)[..., None] * u)

    def energy(self, kin, t):
        pen = self._push(kin)[3]
        return float(np.sum(np.where(pen > 0, self.spring.energy(np.maximum(pen, 0.0)), 0.0)))

    def outputs(self, kin, t):
        _, _, _, pen, push = self._push(kin)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.penetration"] = max(pen[m], 0.0)
            out[f"{name}.force"] = push[m]
        return out


@dataclass(frozen=True, eq=False)
class RotationalSpringDamperSet:
    """n torsional spring–dampers about axes fixed in body i; ``frame_i`` (n, 3, 3) ``[f, g, h]``
    in body-i axes, ``f_j`` (n, 3) the reference direction in body-j axes; free angle ``theta0``."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    names: tuple[str, ...]
    body_i: np.ndarray
    body_j: np.ndarray
    frame_i: np.ndarray
    f_j: np.ndarray
    theta0: np.ndarray
    spring: Curves
    damper: Curves
    bodies: np.ndarray = field(init=False)

    def __post_init__(self):
        _pair_bodies(self)

    def _angle(self, kin):
        a_i = kin.A[..., self.body_i, :, :]
        fr = a_i @ self.frame_i
        f_j = (kin.A[..., self.body_j, :, :] @ self.f_j[:, :, None])[..., 0]
        theta, grad_i, grad_j = twist_angle(fr[..., 0], fr[..., 1], f_j)
        rate = dot(grad_i, kin.w[..., self.body_i, :]) + dot(grad_j, kin.w[..., self.body_j, :])
        return theta - self.theta0, rate, grad_i, grad_j

    def loads(self, kin, t):
        angle, rate, grad_i, grad_j = self._angle(kin)
        tau = (self.spring.force(angle) + self.damper.force(rate))[..., None]
        torque = np.concatenate([-tau * grad_i, -tau * grad_j], axis=-2)
        return np.zeros_like(torque), torque

    def energy(self, kin, t):
        return float(np.sum(self.spring.energy(self._angle(kin)[0])))

    def outputs(self, kin, t):
        angle, rate, _, _ = self._angle(kin)
        tau = self.spring.force(angle) + self.damper.force(rate)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.angle"] = angle[m]
            out[f"{name}.torque"] = tau[m]
        return out


@dataclass(frozen=True, eq=False)
class AppliedLoadSet:
    """n applied loads: force ``F`` (N) at body point ``sp`` and torque ``N`` (N·m), each times
    ``motion(t)`` (1 if None), in global axes or body axes (``body_frame`` (n,) bool)."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    names: tuple[str, ...]
    body: np.ndarray
    sp: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    body_frame: np.ndarray
    motions: tuple
    bodies: np.ndarray = field(init=False)

    coupled_pairs = np.zeros((0, 2), dtype=int)

    def __post_init__(self):
        object.__setattr__(self, "bodies", np.asarray(self.body))

    def loads(self, kin, t):
        scale = np.where([m is None for m in self.motions], 1.0, motion_values(self.motions, t))[..., None]
        a = kin.A[..., self.body, :, :]
        rot = self.body_frame[:, None]
        f = scale * np.where(rot, (a @ self.force[:, :, None])[..., 0], self.force)
        n = scale * np.where(rot, (a @ self.torque[:, :, None])[..., 0], self.torque)
        s = (a @ self.sp[:, :, None])[..., 0]
        return f, cross(s, f) + n

    def energy(self, kin, t):
        return 0.0

    def outputs(self, kin, t):
        return {}


@dataclass(frozen=True, eq=False)
class BushingForces:
    """The bushings of one :class:`mbsim.bushings.BushingSet` joining ``body_i`` and ``body_j``."""

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    bset: bushings.BushingSet
    body_i: np.ndarray
    body_j: np.ndarray
    bodies: np.ndarray = field(init=False)

    def __post_init__(self):
        _pair_bodies(self)

    @property
    def names(self) -> tuple[str, ...]:
        return self.bset.names

    def evaluate(self, kin) -> bushings.BushingLoads:
        """Bushing loads at a state or a batch of states (leading axes of ``kin``)."""
        bi, bj = self.body_i, self.body_j
        return bushings.evaluate(self.bset, kin.A[..., bi, :, :], kin.r[..., bi, :], kin.v[..., bi, :],
                                 kin.w[..., bi, :], kin.A[..., bj, :, :], kin.r[..., bj, :],
                                 kin.v[..., bj, :], kin.w[..., bj, :])

    def loads(self, kin, t):
        out = self.evaluate(kin)
        return (np.concatenate([out.force_i, out.force_j], axis=-2),
                np.concatenate([out.torque_i, out.torque_j], axis=-2))

    def energy(self, kin, t):
        return float(np.sum(self.evaluate(kin).energy))

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Energy and deformation outputs from one kernel evaluation (a state or a batch)."""
        out = self.evaluate(kin)
        energy = np.sum(out.energy, axis=-1)
        return (energy if kin.batch else float(energy),
                {f"{b}.{key}": values[..., m] for key, values in out.deformations.items()
                 for m, b in enumerate(self.names)})
