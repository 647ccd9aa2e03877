"""Force elements: the protocol and the built-in elements, each vectorised over its instances.

A force element acts on a fixed list of bodies ``bodies`` (k,) (``-1`` = ground; loads on the
ground are discarded) and returns, at a state, the global force (N) and the global moment about
each body's CoM (N·m), both (k, 3). The assembler scatter-adds them and turns moments into body
axes (``n' = Aᵀ n``). Elements also report their potential energy (J; 0 for non-conservative
parts) and named scalar outputs for the result file. Any object with this interface — e.g. the
tyres of the vehicle — can be added to a model with :meth:`mbsim.model.ModelBuilder.add_element`.

Compiled elements also offer ``add_loads(kin, t, loads)``: their numba kernel adds the loads of
all instances and all states of a batch straight into the assembler's array ``loads``
(B, n + 1, 2, 3) — global force and global moment about the CoM per body, the ground row last —
with no per-element arrays to concatenate and scatter. Their ``loads`` runs the same kernel on
the kinematics gathered at ``bodies`` (:func:`slot_loads`), so both give the same numbers.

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
- :class:`BushingForces` — one :class:`mbsim.bushings.BushingSet` (docs/conventions.md §5).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit

from mbsim import bushings
from mbsim.curves import Curves, curve_at
from mbsim.kernels.vec3 import JIT, add, cross as cross3, dot as dot3, mat, matvec, norm, row, scale, sub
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
    calls it once per state. Optional method ``add_loads(kin, t, loads)`` of a batched element:
    add its loads of all states to ``loads`` (B, n + 1, 2, 3) (:func:`load_array`; row = body,
    ground last; ``[.., 0, :]`` global force, ``[.., 1, :]`` global moment about the CoM), which
    the assembler then uses instead of ``loads``."""

    names: tuple[str, ...]
    bodies: np.ndarray

    def loads(self, kin: Kinematics, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Global forces and moments about the CoMs, each (k, 3), on ``bodies``."""

    def energy(self, kin: Kinematics, t: float) -> float:
        """Potential (elastic or gravitational) energy, J."""

    def outputs(self, kin: Kinematics, t: float) -> dict[str, float | np.ndarray]:
        """Output columns ``<element>.<quantity>`` → value (SI)."""


def body_rows(*indices) -> tuple[np.ndarray, ...]:
    """Body indices as int64 arrays (``-1`` = ground, the last kinematics row), for the kernels."""
    return tuple(np.ascontiguousarray(np.atleast_1d(i), dtype=np.int64) for i in indices)


def load_array(kin: Kinematics) -> np.ndarray:
    """Zero loads ``(B, n + 1, 2, 3)`` (force, moment per body; ground last) for ``kin``."""
    r = kin.stacked[0]
    return np.zeros(r.shape[:2] + (2, 3))


def slot_loads(element, kin: Kinematics, t):
    """``loads`` of a compiled element: its kernel ``element._run(kin4, t, loads, rows)`` on the
    kinematics gathered at ``element.bodies`` (slot k is body ``bodies[k]``), with the element's
    body indices replaced by their slots ``element._slots``. Returns the global forces and moments
    about the CoMs per slot, each (..., k, 3)."""
    rows = np.asarray(element.bodies)
    local = tuple(x[:, rows] for x in kin.stacked[:4])
    loads = np.zeros((local[0].shape[0], rows.size, 2, 3))
    element._run(local, t, loads, element._slots)
    shape = kin.batch + (rows.size, 3)
    return loads[:, :, 0].reshape(shape), loads[:, :, 1].reshape(shape)


def _pair_bodies(element) -> None:
    """Set ``bodies``, ``coupled_pairs``, the kernel body rows ``_rows`` and their slots
    ``_slots`` in ``bodies`` of an element acting between body_i and body_j."""
    n = np.size(element.body_i)
    object.__setattr__(element, "bodies", np.concatenate([element.body_i, element.body_j]))
    object.__setattr__(element, "coupled_pairs", np.column_stack([element.body_i, element.body_j]))
    object.__setattr__(element, "_rows", body_rows(element.body_i, element.body_j))
    object.__setattr__(element, "_slots", body_rows(np.arange(n), n + np.arange(n)))


@njit(**JIT)
def _line(r, a, v, w, b, i, j, point_i, point_j):
    """Point pair of state b: global arms ``s = A s'`` of ``point_i`` on body i and ``point_j``
    on j, length ``|d|`` of ``d = P_j − P_i`` (m), unit ``u = d/|d|`` (i → j; 0 at ``d = 0``) and
    the rate ``u·ḋ`` with ``ḋ = v_j + ω_j × s_j − v_i − ω_i × s_i`` (m/s)."""
    s_i = matvec(mat(a[b], i), point_i)
    s_j = matvec(mat(a[b], j), point_j)
    d = sub(add(row(r[b], j), s_j), add(row(r[b], i), s_i))
    d_rate = sub(add(row(v[b], j), cross3(row(w[b], j), s_j)), add(row(v[b], i), cross3(row(w[b], i), s_i)))
    length = norm(d)
    unit = scale(1.0 / max(length, 1e-300), d)
    return s_i, s_j, length, unit, dot3(unit, d_rate)


@njit(**JIT)
def _add_pair(loads, b, i, j, s_i, s_j, f):
    """Add force ``f`` on body i at arm ``s_i`` and ``−f`` on j at ``s_j`` (moments about the
    CoMs ``s_i × f`` and ``−s_j × f``) to ``loads[b]``."""
    t_i = cross3(s_i, f)
    t_j = cross3(s_j, f)
    for c in range(3):
        loads[b, i, 0, c] += f[c]
        loads[b, j, 0, c] -= f[c]
        loads[b, i, 1, c] += t_i[c]
        loads[b, j, 1, c] -= t_j[c]


@njit(**JIT)
def _add_forces(force, loads):
    """``loads[b, k, 0] += force[k]`` for every state b and body k of ``force`` (n, 3)."""
    for b in range(loads.shape[0]):
        for k in range(force.shape[0]):
            for c in range(3):
                loads[b, k, 0, c] += force[k, c]


@njit(**JIT)
def _spring_damper_kernel(body_i, body_j, point_i, point_j, free_length, spring, damper, actuation,
                          r, a, v, w, loads, length_out, tension_out):
    """Spring–damper–actuators of all states b: ``T = F_s(L − L0) + F_d(L̇) + F_a``
    (``actuation`` (1 or B, n)), ``f_i = T u`` at ``P_i``, ``−f_i`` at ``P_j`` added to
    ``loads``; writes L and T (B, n)."""
    for b in range(r.shape[0]):
        for m in range(body_i.shape[0]):
            i, j = body_i[m], body_j[m]
            s_i, s_j, length, unit, rate = _line(r, a, v, w, b, i, j, row(point_i, m), row(point_j, m))
            tension = (curve_at(spring, m, length - free_length[m])[0] + curve_at(damper, m, rate)[0]
                       + actuation[b % actuation.shape[0], m])
            _add_pair(loads, b, i, j, s_i, s_j, scale(tension, unit))
            length_out[b, m] = length
            tension_out[b, m] = tension


@njit(**JIT)
def _bump_stop_kernel(body_i, body_j, point_i, point_j, contact_length, side, spring, damping,
                      r, a, v, w, loads, penetration_out, push_out):
    """One-sided stops of all states b: ``δ = σ (L_c − L)``, ``F = max(0, F_s(δ) + c δ̇)`` for
    ``δ > 0`` else 0, tension ``T = −σ F``: ``f_i = T u`` at ``P_i``, ``−f_i`` at ``P_j`` added to
    ``loads``; writes δ and F (B, n)."""
    for b in range(r.shape[0]):
        for m in range(body_i.shape[0]):
            i, j = body_i[m], body_j[m]
            s_i, s_j, length, unit, rate = _line(r, a, v, w, b, i, j, row(point_i, m), row(point_j, m))
            pen = side[m] * (contact_length[m] - length)
            push = 0.0
            if pen > 0.0:
                push = max(curve_at(spring, m, pen)[0] + damping[m] * (-side[m] * rate), 0.0)
            _add_pair(loads, b, i, j, s_i, s_j, scale(-side[m] * push, unit))
            penetration_out[b, m] = pen
            push_out[b, m] = push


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

    def add_loads(self, kin, t, loads):
        """Add ``m g`` to the forces of the moving bodies of ``loads`` (B, n + 1, 2, 3)."""
        _add_forces(self._force, loads)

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
        object.__setattr__(self, "_no_actuation", np.zeros((1, len(self.names))))

    def _run(self, kin4, t, loads, rows):
        """Compiled loads (:func:`_spring_damper_kernel`) added to ``loads``; returns L, T (B, n)."""
        actuation = (np.ascontiguousarray(np.reshape(motion_values(self.actuators, t), (-1, len(self.names))))
                     if self.actuators else self._no_actuation)
        shape = (kin4[0].shape[0], len(self.names))
        length, tension = np.empty(shape), np.empty(shape)
        _spring_damper_kernel(*rows, self.sp_i, self.sp_j, self.free_length, self.spring.packed,
                              self.damper.packed, actuation, *kin4, loads, length, tension)
        return length, tension

    def add_loads(self, kin, t, loads):
        self._run(kin.stacked[:4], t, loads, self._rows)

    def loads(self, kin, t):
        return slot_loads(self, kin, t)

    def _tension(self, kin, t):
        """Length L (m) and tension T (N), (..., n)."""
        length, tension = self._run(kin.stacked[:4], t, load_array(kin), self._rows)
        shape = kin.batch + (len(self.names),)
        return length.reshape(shape), tension.reshape(shape)

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Spring energy (J) and outputs ``length`` (m), ``force`` (N) from one kernel
        evaluation, at a state or a batch (then arrays per state)."""
        length, tension = self._tension(kin, t)
        energy = np.sum(self.spring.energy(length - self.free_length), axis=-1)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.length"] = length[..., m]
            out[f"{name}.force"] = tension[..., m]
        return (energy if kin.batch else float(energy)), out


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

    def _run(self, kin4, t, loads, rows):
        """Compiled loads (:func:`_bump_stop_kernel`) added to ``loads``; returns δ, F (B, n)."""
        shape = (kin4[0].shape[0], len(self.names))
        pen, push = np.empty(shape), np.empty(shape)
        _bump_stop_kernel(*rows, self.sp_i, self.sp_j, self.contact_length, self.side,
                          self.spring.packed, self.damping, *kin4, loads, pen, push)
        return pen, push

    def add_loads(self, kin, t, loads):
        self._run(kin.stacked[:4], t, loads, self._rows)

    def loads(self, kin, t):
        return slot_loads(self, kin, t)

    def _push(self, kin):
        """Penetration δ (m; negative when clear) and push F (N), (..., n)."""
        pen, push = self._run(kin.stacked[:4], 0.0, load_array(kin), self._rows)
        shape = kin.batch + (len(self.names),)
        return pen.reshape(shape), push.reshape(shape)

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Stop energy (J) and outputs ``penetration`` (m, 0 when clear), ``force`` (N) from one
        kernel evaluation, at a state or a batch (then arrays per state)."""
        pen, push = self._push(kin)
        energy = np.sum(np.where(pen > 0, self.spring.energy(np.maximum(pen, 0.0)), 0.0), axis=-1)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.penetration"] = np.maximum(pen[..., m], 0.0)
            out[f"{name}.force"] = push[..., m]
        return (energy if kin.batch else float(energy)), out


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

    def _run(self, kin4, t, loads, rows):
        """Compiled loads (:func:`mbsim.bushings.add_loads`) added to ``loads``; returns the
        deformations (components, B·n) and the elastic energy (B·n)."""
        q, _, energy, _ = bushings.add_loads(self.bset, *rows, *kin4, loads)
        return q, energy

    def add_loads(self, kin, t, loads):
        self._run(kin.stacked[:4], t, loads, self._rows)

    def loads(self, kin, t):
        return slot_loads(self, kin, t)

    def energy(self, kin, t):
        return self.report(kin, t)[0]

    def outputs(self, kin, t):
        return self.report(kin, t)[1]

    def report(self, kin, t):
        """Energy and deformation outputs from one kernel evaluation (a state or a batch)."""
        q, energy = self._run(kin.stacked[:4], t, load_array(kin), self._rows)
        shape = kin.batch + (len(self.names),)
        energy = np.sum(energy.reshape(shape), axis=-1)
        names = [bushings.OUTPUT_NAMES[c] for c in bushings.COMPONENTS[self.bset.kind]]
        return (energy if kin.batch else float(energy),
                {f"{b}.{key}": q[c].reshape(shape)[..., m] for c, key in enumerate(names)
                 for m, b in enumerate(self.names)})
