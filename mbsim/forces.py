"""Force elements: the protocol and the built-in elements, each vectorised over its instances.

A force element acts on a fixed list of bodies ``bodies`` (k,) (``-1`` = ground; loads on the
ground are discarded) and returns, at a state, the global force (N) and the global moment about
each body's CoM (N·m), both (k, 3). The assembler scatter-adds them and turns moments into body
axes (``n' = Aᵀ n``). Elements also report their potential energy (J; 0 for non-conservative
parts) and named scalar outputs for the result file. Any subclass of :class:`ForceElement` —
e.g. the tyres of the vehicle — can be added to a model with
:meth:`mbsim.model.ModelBuilder.add_element`.

The protocol is :class:`ForceElement`, written out in full with the default of every member.
Compiled elements override ``add_loads``: their numba kernel adds the loads of all instances and
all states of a batch straight into the assembler's array ``loads`` (B, n + 1, 2, 3) — global
force and global moment about the CoM per body, the ground row last — with no per-element
arrays to concatenate and scatter. Their ``loads`` runs the same kernel on the kinematics
gathered at ``bodies`` (:func:`slot_loads`), so both give the same numbers.

Parameters (:mod:`mbsim.parameters`): an element declares them in ``parameters`` and reads their
values at evaluation time (``prepare``); ``add_parameter_loads`` adds the analytic derivatives of
its loads with respect to them, from the same kernels run over one variant of the parameter
values per derivative (the loads are linear in each parameter the elements declare).

Built-in elements
-----------------
- :class:`Gravity` — ``f = m g`` on every body; ``V = −Σ m g·r``.
- :class:`SpringDamperSet` — along the line of two points, ``L = |d|``, ``u = d/L``,
  ``d = P_j − P_i``; tension ``T = s_s F_s(L − L0) + s_d F_d(L̇) + F_a(t)`` with piecewise-linear
  spring and damper laws (:mod:`mbsim.curves`), their scales (parameters) and an actuator force
  of time; ``f_i = T u``, ``f_j = −T u`` at the points; ``V = s_s ∫ F_s``.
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

import numpy as np

from mbsim import bushings
from mbsim.curves import Curves, curve_at
from mbsim.kernels.compiled import entry, inner
from mbsim.kernels.vec3 import add, cross as cross3, dot as dot3, mat, matvec, norm, row, scale, sub
from mbsim.motion import motion_values
from mbsim.parameters import Parameter
from mbsim.rotations import cross, dot, twist_angle
from mbsim.state import Kinematics


class ForceElement:
    """The force-element protocol, in full: every member an element may have, with its default.

    Subclass it and give at least ``names``, ``bodies`` and :meth:`loads`; override the rest where
    the default does not fit. :class:`mbsim.dynamics.Equations` uses exactly these members.

    Attributes
    ----------
    names : the element's names (output prefixes; unique in the model).
    bodies : (k,) body rows the loads act on, ``-1`` = ground (loads on it are discarded).
    coupled_pairs : (p, 2) body pairs whose states both enter the loads, or None (default) for
        every pair of ``bodies``; an element whose loads on each body depend only on that body
        (a tyre) declares an empty array. Only the integrator's Jacobian colouring uses it.
    batched : whether :meth:`loads` and :meth:`report` accept a batch of states (``kin`` arrays
        with leading axes, ``t`` a scalar or one time per state); default False (called once per
        state).
    parameters : the element's parameters (:class:`mbsim.parameters.Parameter`, nominal values
        those it was built with), in the order of its slice ``p`` of the model's parameter
        vector; default none.

    Parameter values reach the element through :meth:`prepare`: the equations call it once per
    parameter vector (never per evaluation) and pass what it returns, ``args``, to the
    evaluating methods; ``args=None`` there means the nominal values.
    """

    names: tuple[str, ...]
    bodies: np.ndarray
    coupled_pairs: np.ndarray | None = None
    batched: bool = False
    parameters: tuple[Parameter, ...] = ()

    def prepare(self, p: np.ndarray):
        """The evaluation arguments for the element's parameter values ``p`` (k,) (default:
        ``p`` itself)."""
        return p

    def nominal_args(self):
        """:meth:`prepare` of the nominal parameter values."""
        return self.prepare(np.array([x.nominal for x in self.parameters], dtype=float))

    def loads(self, kin: Kinematics, t, args=None) -> tuple[np.ndarray, np.ndarray]:
        """Global forces (N) and moments about the CoMs (N·m), each (..., k, 3), on ``bodies``."""
        raise NotImplementedError(f"{type(self).__name__} must define loads()")

    def add_loads(self, kin: Kinematics, t, args, loads: np.ndarray) -> None:
        """Add the loads of all states of ``kin`` to ``loads`` (B, n + 1, 2, 3) (:func:`load_array`:
        row = body, ground last; ``[.., 0, :]`` global force, ``[.., 1, :]`` global moment about
        the CoM). Default: :meth:`loads` (per state unless ``batched``) scattered onto the rows;
        compiled elements add straight from their kernels."""
        batch = loads.shape[0]
        if self.batched or not kin.batch:
            f, tq = self.loads(kin, t, args)
        else:
            times = np.broadcast_to(np.asarray(t, dtype=float), kin.batch)
            parts = [self.loads(kin.member(k), float(times[k]), args) for k in range(batch)]
            f, tq = np.stack([x[0] for x in parts]), np.stack([x[1] for x in parts])
        rows = np.where(np.asarray(self.bodies) < 0, loads.shape[1] - 1, self.bodies).astype(np.int64)
        _scatter_loads(rows, np.ascontiguousarray(f, dtype=float).reshape(batch, -1, 3),
                       np.ascontiguousarray(tq, dtype=float).reshape(batch, -1, 3), loads)

    def report_adding(self, kin: Kinematics, t, args, loads: np.ndarray):
        """:meth:`report` at the states of ``kin`` (a batch of one leading axis) with the
        element's loads added to ``loads`` as :meth:`add_loads` adds them, bit for bit. Default:
        both in turn; an element whose report evaluates its loads anyway does both in that one
        pass (:meth:`mbsim.dynamics.Equations.accelerations_and_report`)."""
        self.add_loads(kin, t, args, loads)
        return self.report(kin, t, args)

    def add_parameter_loads(self, kin: Kinematics, t, args, which: np.ndarray,
                            out: np.ndarray) -> None:
        """Add ``∂(loads)/∂p_w`` for the element's parameters ``which`` (J,) (local indices into
        ``parameters``) at all states of ``kin`` to ``out`` (B, J, n + 1, 2, 3) (rows as in
        :meth:`add_loads`), analytic. Default: nothing (an element without parameters)."""
        if np.size(which):
            raise NotImplementedError(f"{type(self).__name__} declares parameters but no "
                                      "add_parameter_loads()")

    def fused_arguments(self, args):
        """The element's part in the one-call evaluation of a batch
        (:mod:`mbsim.kernels.fused`), for its prepared arguments ``args``: ``(kernel, arrays,
        scalars)`` — its kernel's name (a key of :data:`mbsim.kernels.fused.KERNELS`), the fixed
        arrays that kernel takes in its order
        (C-contiguous float64 or int64, alive as long as the element) and its scalars — or
        None (default): the model is then evaluated kernel by kernel. Only an element whose
        loads do not depend on time and that :meth:`add_loads` adds with one of those kernels
        has them; they must add the same loads."""
        return None

    def fused_parameter_arguments(self, args, which: np.ndarray):
        """The element's part in the one-call parameter derivatives
        (:func:`mbsim.kernels.fused.parameter_accelerations`): like :meth:`fused_arguments`,
        for a run of its kernel in J variants (J = ``which.size``, the local indices of its
        parameters) whose loads are ``∂(loads)/∂p_w`` — variant v that of ``which[v]``, as
        :meth:`add_parameter_loads` adds them — or None (default): the derivatives are then
        taken element by element."""
        return None

    def energy(self, kin: Kinematics, t, args=None) -> float:
        """Potential (elastic or gravitational) energy, J (default 0)."""
        return 0.0

    def outputs(self, kin: Kinematics, t, args=None) -> dict[str, float | np.ndarray]:
        """Output columns ``<element>.<quantity>`` → value (SI) (default none)."""
        return {}

    def report(self, kin: Kinematics, t, args=None):
        """Energy and outputs in one pass, at a state or (one leading axis) a batch of states,
        then arrays per state. Default: :meth:`energy` and :meth:`outputs`, once per state."""
        if not kin.batch:
            return self.energy(kin, t, args), self.outputs(kin, t, args)
        times = np.broadcast_to(np.asarray(t, dtype=float), kin.batch)
        parts = [(self.energy(kin.member(k), float(times[k]), args),
                  self.outputs(kin.member(k), float(times[k]), args)) for k in range(kin.batch[0])]
        return (np.array([x[0] for x in parts]),
                {key: np.array([x[1][key] for x in parts]) for key in (parts[0][1] if parts else {})})


class ReportingElement(ForceElement):
    """An element whose :meth:`report` gives its energy and outputs in one kernel pass (it must
    override it): :meth:`energy` and :meth:`outputs` are read from the report."""

    def energy(self, kin: Kinematics, t, args=None):
        return self.report(kin, t, args)[0]

    def outputs(self, kin: Kinematics, t, args=None):
        return self.report(kin, t, args)[1]

def pairs(element: ForceElement) -> np.ndarray:
    """Body pairs whose states both enter the loads of ``element`` (its ``coupled_pairs``, or
    every pair of its bodies when that is None), (p, 2)."""
    if element.coupled_pairs is not None:
        return np.asarray(element.coupled_pairs, dtype=int).reshape(-1, 2)
    b = sorted(set(np.asarray(element.bodies).ravel().tolist()))   # (np.unique imports numpy.ma: 10-40 ms)
    return np.array([(x, y) for x in b for y in b if x < y], dtype=int).reshape(-1, 2)


@entry("void(i8[::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1])")
def _scatter_loads(rows, force, torque, loads):
    """``loads[b, rows[k]] += (force[b, k], torque[b, k])`` (repeated rows add up)."""
    for b in range(loads.shape[0]):
        for k in range(rows.shape[0]):
            for c in range(3):
                loads[b, rows[k], 0, c] += force[b, k, c]
                loads[b, rows[k], 1, c] += torque[b, k, c]


def body_rows(*indices) -> tuple[np.ndarray, ...]:
    """Body indices as int64 arrays (``-1`` = ground, the last kinematics row), for the kernels."""
    return tuple(np.ascontiguousarray(np.atleast_1d(i), dtype=np.int64) for i in indices)


def load_array(kin: Kinematics) -> np.ndarray:
    """Zero loads ``(B, n + 1, 2, 3)`` (force, moment per body; ground last) for ``kin``."""
    r = kin.stacked[0]
    return np.zeros(r.shape[:2] + (2, 3))


def slot_loads(element, kin: Kinematics, t, args):
    """``loads`` of a compiled element: its kernel ``element._run(kin4, t, args, loads, rows)`` on the
    kinematics gathered at ``element.bodies`` (slot k is body ``bodies[k]``), with the element's
    body indices replaced by their slots ``element._slots``. Returns the global forces and moments
    about the CoMs per slot, each (..., k, 3)."""
    rows = np.asarray(element.bodies)
    local = tuple(x[:, rows] for x in kin.stacked[:4])
    loads = np.zeros((local[0].shape[0], rows.size, 2, 3))
    element._run(local, t, element.nominal_args() if args is None else args, loads, element._slots)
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


@inner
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


@inner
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


@entry("void(f8[:, ::1], f8[:, :, :, ::1])")
def _add_forces(force, loads):
    """``loads[b, k, 0] += force[k]`` for every state b and body k of ``force`` (n, 3)."""
    for b in range(loads.shape[0]):
        for k in range(force.shape[0]):
            for c in range(3):
                loads[b, k, 0, c] += force[k, c]


@entry("void(i8[::1], i8[::1], f8[:, ::1], f8[:, ::1], f8[::1], Tuple((f8[:, ::1], f8[:, ::1], "
       "i8[::1], f8[:, ::1], f8[::1])), Tuple((f8[:, ::1], f8[:, ::1], i8[::1], f8[:, ::1], "
       "f8[::1])), f8[:, ::1], f8[:, ::1], f8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, :, ::1], "
       "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[:, ::1], f8[:, ::1])")
def _spring_damper_kernel(body_i, body_j, point_i, point_j, free_length, spring, damper,
                          spring_scale, damper_scale, actuated, actuation, r, a, v, w, loads,
                          length_out, tension_out):
    """Spring–damper–actuators of all states b in V variants: ``T = s_s F_s(L − L0) +
    s_d F_d(L̇) + a F_a`` with ``s_s = spring_scale[v]``, ``s_d = damper_scale[v]`` (V, n),
    ``a = actuated[v]`` and ``F_a = actuation`` (1 or B, n); ``f_i = T u`` at ``P_i``, ``−f_i`` at
    ``P_j`` added to ``loads[b V + v]``; writes L and T (B·V, n). Of several variants
    (derivatives), one in which element m has no spring, damper or actuator part skips it
    (zero tension; its length there written as zero)."""
    n_v = spring_scale.shape[0]
    for row_ in range(r.shape[0] * n_v):
        b, vv = row_ // n_v, row_ % n_v
        for m in range(body_i.shape[0]):
            if (n_v > 1 and spring_scale[vv, m] == 0.0 and damper_scale[vv, m] == 0.0
                    and actuated[vv] == 0.0):
                length_out[row_, m], tension_out[row_, m] = 0.0, 0.0
                continue
            i, j = body_i[m], body_j[m]
            s_i, s_j, length, unit, rate = _line(r, a, v, w, b, i, j, row(point_i, m), row(point_j, m))
            tension = (spring_scale[vv, m] * curve_at(spring, m, length - free_length[m])[0]
                       + damper_scale[vv, m] * curve_at(damper, m, rate)[0]
                       + actuated[vv] * actuation[b % actuation.shape[0], m])
            _add_pair(loads, row_, i, j, s_i, s_j, scale(tension, unit))
            length_out[row_, m] = length
            tension_out[row_, m] = tension


@entry("void(i8[::1], i8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], Tuple((f8[:, ::1], "
       "f8[:, ::1], i8[::1], f8[:, ::1], f8[::1])), f8[::1], f8[:, :, ::1], f8[:, :, :, ::1], "
       "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[:, ::1], f8[:, ::1])")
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
class Gravity(ForceElement):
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

    def loads(self, kin, t, args=None):
        force = np.broadcast_to(self._force, kin.batch + self._force.shape)
        return force, np.zeros_like(force)

    def add_loads(self, kin, t, args, loads):
        """Add ``m g`` to the forces of the moving bodies of ``loads`` (B, n + 1, 2, 3)."""
        _add_forces(self._force, loads)

    def fused_arguments(self, args):
        return "gravity", (self._force,), ()

    def energy(self, kin, t, args=None):
        return float(-np.sum(self._force * kin.r[:-1]))

    def report(self, kin, t, args=None):
        """Gravitational energy ``−Σ m g·r`` (per state for a batch) and no outputs."""
        return -np.sum(self._force * kin.r[..., :-1, :], axis=(-2, -1)), {}


@dataclass(frozen=True, eq=False)
class SpringDamperSet(ReportingElement):
    """n translational spring–damper–actuators (module docstring); points in body coordinates.
    Parameters: ``<name>.spring.scale`` and ``<name>.damper.scale`` (factors s_s, s_d on the
    spring and damper laws, nominal 1) per element, in that order (all springs, then dampers)."""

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
        object.__setattr__(self, "parameters", tuple(
            Parameter(f"{name}.{part}.scale", 1.0, "1", f"{part}.scale")
            for part in ("spring", "damper") for name in self.names))

    def prepare(self, p):
        """Spring and damper scales (1, n) each, and the actuator switch (1,)."""
        n = len(self.names)
        return np.array(p[:n], dtype=float).reshape(1, n), np.array(p[n:], dtype=float).reshape(1, n), _ON

    def _run(self, kin4, t, args, loads, rows):
        """Compiled loads (:func:`_spring_damper_kernel`) added to ``loads``; returns L, T (B·V, n)."""
        actuation = (np.ascontiguousarray(np.reshape(motion_values(self.actuators, t), (-1, len(self.names))))
                     if self.actuators else self._no_actuation)
        shape = (loads.shape[0], len(self.names))
        length, tension = np.empty(shape), np.empty(shape)
        _spring_damper_kernel(*rows, self.sp_i, self.sp_j, self.free_length, self.spring.packed,
                              self.damper.packed, *args, actuation, *kin4, loads, length, tension)
        return length, tension

    def add_loads(self, kin, t, args, loads):
        self._run(kin.stacked[:4], t, args, loads, self._rows)

    def fused_arguments(self, args):
        """None with actuators (their force is a function of time)."""
        if self.actuators:
            return None
        return ("springs", (*self._rows, self.sp_i, self.sp_j, self.free_length, *self.spring.packed,
                                *self.damper.packed, *args, self._no_actuation), ())

    def _parameter_args(self, which):
        """Kernel arguments of the J variants ``∂T/∂s_s = F_s`` and ``∂T/∂s_d = F_d`` (the
        spring or damper alone, no actuator) for the local parameters ``which`` (J,)."""
        n = len(self.names)
        which = np.asarray(which, dtype=np.int64)
        rows = np.arange(which.size)
        spring, damper = np.zeros((which.size, n)), np.zeros((which.size, n))
        spring[rows[which < n], which[which < n]] = 1.0
        damper[rows[which >= n], which[which >= n] - n] = 1.0
        return spring, damper, np.zeros(which.size)

    def add_parameter_loads(self, kin, t, args, which, out):
        """``∂T/∂s_s = F_s`` and ``∂T/∂s_d = F_d`` of the spring or damper alone, as loads."""
        self._run(kin.stacked[:4], t, self._parameter_args(which), out.reshape((-1,) + out.shape[2:]),
                  self._rows)

    def fused_parameter_arguments(self, args, which):
        """None with actuators (as :meth:`fused_arguments`)."""
        return None if self.actuators else self.fused_arguments(self._parameter_args(which))

    def loads(self, kin, t, args=None):
        return slot_loads(self, kin, t, args)

    def report(self, kin, t, args=None):
        """Spring energy (J) and outputs ``length`` (m), ``force`` (N) from one kernel
        evaluation, at a state or a batch (then arrays per state)."""
        return self.report_adding(kin, t, self.nominal_args() if args is None else args, load_array(kin))

    def report_adding(self, kin, t, args, loads):
        length, tension = self._run(kin.stacked[:4], t, args, loads, self._rows)
        shape = kin.batch + (len(self.names),)
        length, tension = length.reshape(shape), tension.reshape(shape)
        energy = np.sum(args[0][0] * self.spring.energy(length - self.free_length), axis=-1)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.length"] = length[..., m]
            out[f"{name}.force"] = tension[..., m]
        return (energy if kin.batch else float(energy)), out


_ON = np.ones(1)
"""The actuator switch of the loads themselves (variant 0 of :func:`_spring_damper_kernel`)."""


@dataclass(frozen=True, eq=False)
class BumpStopSet(ForceElement):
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

    def _run(self, kin4, t, args, loads, rows):
        """Compiled loads (:func:`_bump_stop_kernel`) added to ``loads``; returns δ, F (B, n)."""
        shape = (kin4[0].shape[0], len(self.names))
        pen, push = np.empty(shape), np.empty(shape)
        _bump_stop_kernel(*rows, self.sp_i, self.sp_j, self.contact_length, self.side,
                          self.spring.packed, self.damping, *kin4, loads, pen, push)
        return pen, push

    def add_loads(self, kin, t, args, loads):
        self._run(kin.stacked[:4], t, args, loads, self._rows)

    def fused_arguments(self, args):
        return ("bump_stops", (*self._rows, self.sp_i, self.sp_j, self.contact_length, self.side,
                                   *self.spring.packed, self.damping), ())

    def loads(self, kin, t, args=None):
        return slot_loads(self, kin, t, args)

    def _push(self, kin, loads):
        """Penetration δ (m; negative when clear) and push F (N), (..., n); the loads are added
        to ``loads``."""
        pen, push = self._run(kin.stacked[:4], 0.0, None, loads, self._rows)
        shape = kin.batch + (len(self.names),)
        return pen.reshape(shape), push.reshape(shape)

    def energy(self, kin, t, args=None):
        return self.report(kin, t)[0]

    def outputs(self, kin, t, args=None):
        return self.report(kin, t)[1]

    def report(self, kin, t, args=None):
        """Stop energy (J) and outputs ``penetration`` (m, 0 when clear), ``force`` (N) from one
        kernel evaluation, at a state or a batch (then arrays per state)."""
        return self.report_adding(kin, t, args, load_array(kin))

    def report_adding(self, kin, t, args, loads):
        pen, push = self._push(kin, loads)
        energy = np.sum(np.where(pen > 0, self.spring.energy(np.maximum(pen, 0.0)), 0.0), axis=-1)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.penetration"] = np.maximum(pen[..., m], 0.0)
            out[f"{name}.force"] = push[..., m]
        return (energy if kin.batch else float(energy)), out


@dataclass(frozen=True, eq=False)
class RotationalSpringDamperSet(ForceElement):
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

    def loads(self, kin, t, args=None):
        angle, rate, grad_i, grad_j = self._angle(kin)
        tau = (self.spring.force(angle) + self.damper.force(rate))[..., None]
        torque = np.concatenate([-tau * grad_i, -tau * grad_j], axis=-2)
        return np.zeros_like(torque), torque

    def energy(self, kin, t, args=None):
        return float(np.sum(self.spring.energy(self._angle(kin)[0])))

    def outputs(self, kin, t, args=None):
        angle, rate, _, _ = self._angle(kin)
        tau = self.spring.force(angle) + self.damper.force(rate)
        out = {}
        for m, name in enumerate(self.names):
            out[f"{name}.angle"] = angle[m]
            out[f"{name}.torque"] = tau[m]
        return out


@dataclass(frozen=True, eq=False)
class AppliedLoadSet(ForceElement):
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

    def loads(self, kin, t, args=None):
        scale = np.where([m is None for m in self.motions], 1.0, motion_values(self.motions, t))[..., None]
        a = kin.A[..., self.body, :, :]
        rot = self.body_frame[:, None]
        f = scale * np.where(rot, (a @ self.force[:, :, None])[..., 0], self.force)
        n = scale * np.where(rot, (a @ self.torque[:, :, None])[..., 0], self.torque)
        s = (a @ self.sp[:, :, None])[..., 0]
        return f, cross(s, f) + n


@dataclass(frozen=True, eq=False)
class BushingForces(ReportingElement):
    """The bushings of one :class:`mbsim.bushings.BushingSet` joining ``body_i`` and ``body_j``.

    Parameters, entry ``e = c n + m`` for component c (``COMPONENTS[kind]`` order) of bushing m:
    the law scales ``<bushing>.<component>.scale`` (entries 0…N−1), the damping factors
    ``<bushing>.<component>.damping`` (s; the next N), then the amplitudes
    ``<bushing>.<component>.direction:<name>`` of the law directions ``directions``
    (:meth:`with_directions`; (entry, name, :class:`mbsim.laws.LawDirection`), sorted by entry).
    """

    batched = True   # loads() accepts a batch of states (leading axes of kin)

    bset: bushings.BushingSet
    body_i: np.ndarray
    body_j: np.ndarray
    directions: tuple = ()
    bodies: np.ndarray = field(init=False)

    def __post_init__(self):
        _pair_bodies(self)
        bset = self.bset
        comps = bushings.COMPONENTS[bset.kind]
        entries = [(b, c) for c in comps for b in bset.names]
        items = [Parameter(f"{b}.{c}.scale", float(s), "1", "bushing.scale")
                 for (b, c), s in zip(entries, bset.packed_scale)]
        items += [Parameter(f"{b}.{c}.damping", float(x), "s", "bushing.damping")
                  for (b, c), x in zip(entries, bset.packed_damping)]
        items += [Parameter(f"{entries[e][0]}.{entries[e][1]}.direction:{name}", 0.0, "1",
                            "bushing.direction") for e, name, _ in self.directions]
        object.__setattr__(self, "parameters", tuple(items))
        object.__setattr__(self, "_parameter_factors", {})
        entry = np.array([e for e, _, _ in self.directions], dtype=np.int64)
        if np.any(np.diff(entry) < 0):
            raise ValueError("bushing directions must be sorted by entry")
        laws = (bset.packed if not self.directions else bushings.LawSet.concatenate(
            [bset.packed, bushings.LawSet.from_laws([d for _, _, d in self.directions])]))
        # pieces of each direction (rows of laws.blocks) and of the law it perturbs
        count = np.array([d.x.size for _, _, d in self.directions], dtype=np.int64)
        piece = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        d_law = bset.entries + np.arange(entry.size, dtype=np.int64)
        object.__setattr__(self, "_laws", laws)
        object.__setattr__(self, "_direction_entry", entry)
        object.__setattr__(self, "_direction_law", d_law)
        object.__setattr__(self, "_piece_of", np.repeat(np.arange(entry.size), count))
        object.__setattr__(self, "_target_rows", laws.first_row[np.repeat(entry, count)] + piece)
        object.__setattr__(self, "_source_rows", laws.first_row[np.repeat(d_law, count)] + piece)

    @property
    def names(self) -> tuple[str, ...]:
        return self.bset.names

    def with_directions(self, directions) -> "BushingForces":
        """The element with law directions ``directions`` added: (bushing, component, name,
        :class:`mbsim.laws.LawDirection`) each, on the law's own knots (:class:`ValueError`
        naming the bushing otherwise)."""
        comps = bushings.COMPONENTS[self.bset.kind]
        n = len(self.bset)
        added = list(self.directions)
        for bushing, comp, name, direction in directions:
            m, c = self.bset.names.index(bushing), comps.index(comp)
            law = self.bset.laws[comp]
            row = law.first_row[m]
            count = law.starts.shape[1] + 1 - int(np.isinf(law.starts[m]).sum())
            if not np.array_equal(law.piece_start[row:row + count], direction.x):
                raise ValueError(f"bushing {bushing!r}, component {comp!r}: direction {name!r} "
                                 "must be given on the law's knots")
            added.append((c * n + m, name, direction))
        added.sort(key=lambda d: d[0])
        return BushingForces(self.bset, self.body_i, self.body_j, tuple(added))

    def prepare(self, p):
        """The kernel's :class:`mbsim.bushings.Factors` for parameter values ``p``: scales and
        damping factors, and the laws' piece coefficients with the directions added,
        ``F + Σ ε δF`` on the same knots (the pieces are linear in their values and slopes)."""
        n_e = self.bset.entries
        p = np.array(p, dtype=float)          # writable: one compiled signature with the derivatives'
        blocks = self._laws.blocks
        if self.directions:
            blocks = blocks.copy()
            eps = p[2 * n_e:][self._piece_of]
            np.add.at(blocks, self._target_rows, eps[:, None, None] * blocks[self._source_rows])
        return bushings.Factors(p[:n_e].reshape(1, n_e), np.ones((1, n_e)),
                                p[n_e:2 * n_e].reshape(1, n_e),
                                np.arange(n_e, dtype=np.int64)[None], blocks)

    def _run(self, kin4, t, args, loads, rows):
        """Compiled loads (:func:`mbsim.bushings.add_loads`) added to ``loads``; returns the
        deformations (components, B·n) and the elastic energy (B·n)."""
        q, _, energy, _ = bushings.add_loads(self.bset, self._laws, args, *rows, *kin4, loads)
        return q, energy

    def add_loads(self, kin, t, args, loads):
        self._run(kin.stacked[:4], t, args, loads, self._rows)

    def fused_arguments(self, args):
        kind, *geometry = self.bset.kernel_arguments
        laws = self._laws
        return ("bushings", (*self._rows, *geometry, laws.starts, laws.piece_start, args.blocks,
                                 laws.first_row, args.scale, args.elastic, args.damping, args.law),
                (kind, len(self.bset.laws)))

    def add_parameter_loads(self, kin, t, args, which, out):
        """The kernel run with :func:`mbsim.bushings.parameter_factors`: one variant per
        parameter, the loads being linear in each scale, damping factor and amplitude (the
        factors kept for the prepared arguments ``args`` of one p and the same ``which``)."""
        self._run(kin.stacked[:4], t, self._variant_factors(args, which), out.reshape((-1,) + out.shape[2:]),
                  self._rows)

    def fused_parameter_arguments(self, args, which):
        return self.fused_arguments(self._variant_factors(args, which))

    def _variant_factors(self, args, which):
        """:func:`mbsim.bushings.parameter_factors` of the prepared arguments ``args`` and the
        local parameters ``which`` (kept a while for the arguments of one p)."""
        key = (id(args), np.asarray(which, dtype=np.int64).tobytes())
        kept = self._parameter_factors.get(key)
        if kept is None or kept[0] is not args:
            if len(self._parameter_factors) > 32:
                self._parameter_factors.clear()
            kept = self._parameter_factors[key] = (args, bushings.parameter_factors(
                args, which, self._direction_entry, self._direction_law))
        return kept[1]

    def loads(self, kin, t, args=None):
        return slot_loads(self, kin, t, args)

    def report(self, kin, t, args=None):
        """Energy and deformation outputs from one kernel evaluation (a state or a batch)."""
        return self.report_adding(kin, t, self.nominal_args() if args is None else args, load_array(kin))

    def report_adding(self, kin, t, args, loads):
        q, energy = self._run(kin.stacked[:4], t, args, loads, self._rows)
        shape = kin.batch + (len(self.names),)
        energy = np.sum(energy.reshape(shape), axis=-1)
        names = [bushings.OUTPUT_NAMES[c] for c in bushings.COMPONENTS[self.bset.kind]]
        return (energy if kin.batch else float(energy),
                {f"{b}.{key}": q[c].reshape(shape)[..., m] for c, key in enumerate(names)
                 for m, b in enumerate(self.names)})
