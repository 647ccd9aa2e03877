"""Equations of motion in body coordinates with Lagrange multipliers (paper Eq. (1), docs/conventions.md §3.4).

Velocity variables per body ``u = (ṙ, ω')``; ``M = diag(m I, J')``; generalised force
``g = [f ; n' − ω̃' J' ω']`` (global force, body-axis moment about the CoM); constraint
Jacobian ``Φ_q`` with respect to ``(δr, δπ')``:

    M u̇ + Φ_qᵀ λ = g,        Φ_q u̇ = γ − 2α (Φ_q u − ν) − β² Φ       (Baumgarte)

solved through the Schur complement ``(Φ_q M⁻¹ Φ_qᵀ) λ = Φ_q M⁻¹ g − γ_s``. Joint reactions
follow Eq. (2): the generalised load of joint k on body b is ``−Φ_{q_b}^{(k)ᵀ} λ^{(k)}``.
Φ, Φ_q, γ, ν and λ have one row per *independent* joint equation: the equations found redundant
when the model was built (``model.removed_constraints``, :mod:`mbsim.redundancy`) are left out,
and :meth:`Equations.full_multipliers` puts λ back on the full list with zeros on them.
Position derivatives: ``ṙ`` and ``ṗ = ½ Lᵀ(p) ω'``.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mbsim import rotations
from mbsim.coloring import colors
from mbsim.forces import BushingForces
from mbsim.joints.types import JointTable
from mbsim.kernels.compiled import entry
from mbsim.kernels.vec3 import cross, mat, matvec, matvec_t, row, sub
from mbsim.laws import LawDirection
from mbsim.model import Model
from mbsim.parameters import ParameterError, Parameters
from mbsim.schur import envelope_order, schur_project, schur_solve, velocity_residuals
from mbsim.state import Kinematics, State, kinematics
from mbsim.step_frames import displace

BAUMGARTE = 10.0
"""Default Baumgarte coefficients α = β (1/s)."""


class SingularConstraints(ValueError):
    """The constraint Jacobian lost rank (a singular configuration: redundant equations are
    removed when the model is built)."""


@dataclass(frozen=True)
class ConstraintTerms:
    """``phi`` (m,), ``jac`` (m, 6n) w.r.t. ``(δr, δπ')``, ``gamma`` (m,), ``nu`` (m,)."""

    phi: np.ndarray
    jac: np.ndarray
    gamma: np.ndarray
    nu: np.ndarray


@dataclass(frozen=True)
class Reaction:
    """Reaction loads of one joint (paper Eq. (2)): global force (N) and global moment about the
    CoM (N·m) on body i and on body j."""

    name: str
    force_i: np.ndarray
    torque_i: np.ndarray
    force_j: np.ndarray
    torque_j: np.ndarray


@dataclass(frozen=True, eq=False)
class Equations:
    """Precomputed structure of a model's equations and the parameter values they read; all
    methods are pure in their arguments.

    ``nc`` independent joint equations: rows ``active_rows`` of the model's full list
    ``model.constraint_rows`` (all of them unless some were removed as redundant); ``rows`` are
    their :class:`mbsim.redundancy.ConstraintRow` records, in the order of Φ and λ.

    Parameters (docs/parameters.md). ``parameters`` (:class:`mbsim.parameters.Parameters`) names
    the slots of ``p`` (k,), the read-only vector every evaluation reads (the model's nominal
    values in ``equations(model)``). :meth:`with_parameters` gives the same equations with other
    values, :meth:`with_directions` with law directions added (their amplitudes 0); both share
    all precomputed structure, so changing p costs nothing, and nothing is rebuilt or compiled.
    ``elements`` are the force elements evaluated (the model's, with any directions attached).
    :meth:`parameter_derivatives` gives ``∂u̇/∂p``. :func:`mbsim.integrate.simulate`,
    :func:`mbsim.statics.static_equilibrium` and :func:`mbsim.modes.linearize` take a model or
    its equations (:func:`as_equations`).
    """

    model: Model
    alpha: float = BAUMGARTE
    beta: float = BAUMGARTE
    n: int = field(init=False)
    nc: int = field(init=False)
    active_rows: np.ndarray = field(init=False)
    rows: tuple = field(init=False)
    elements: tuple = field(init=False)
    parameters: Parameters = field(init=False)
    p: np.ndarray = field(init=False)

    def __post_init__(self):
        m = self.model
        n = m.n_bodies
        removed = [r.row for r in m.removed_constraints]
        kept = np.ones(m.n_constraints, dtype=bool)
        kept[np.array(removed, dtype=np.int64)] = False
        active = np.flatnonzero(kept).astype(np.int64)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "nc", int(active.size))
        object.__setattr__(self, "active_rows", active)
        object.__setattr__(self, "rows", tuple(m.constraint_rows[k] for k in active))
        object.__setattr__(self, "_inv_mass", 1.0 / m.masses)
        object.__setattr__(self, "_inertia", m.inertias)
        object.__setattr__(self, "_inv_inertia", np.linalg.inv(m.inertias))
        diagonal = np.all(m.inertias * (1.0 - np.eye(3)) == 0.0)
        object.__setattr__(self, "_inv_inertia_diag",
                           1.0 / np.diagonal(m.inertias, axis1=1, axis2=2) if diagonal else None)
        slots, row = [], 0
        for s in m.joint_sets:
            nj = len(s.names)
            slots.append(row + np.arange(nj * s.n_eq).reshape(nj, s.n_eq))
            row += nj * s.n_eq
        object.__setattr__(self, "_slots", tuple(slots))
        full = JointTable.pack(m.joint_sets)
        table = full.select(active) if removed else full
        object.__setattr__(self, "_joints", table)
        object.__setattr__(self, "_all_joints", full)
        owner = np.repeat(np.arange(table.body_i.size), [s.n_eq for s in m.joint_sets
                                                          for _ in s.names])[active]
        object.__setattr__(self, "_row_cols", np.ascontiguousarray(
            np.column_stack([table.col_i[owner], table.col_j[owner]]).astype(np.int64).reshape(-1, 2)))
        object.__setattr__(self, "_order", envelope_order(self._row_cols))
        object.__setattr__(self, "colors", colors(m))
        self._set_elements(m.elements, None)

    def _set_elements(self, elements, values):
        """Elements, their parameters (the model's groups) and p (nominal, then ``values``)."""
        items = tuple(x for e in elements for x in e.parameters)
        parameters = Parameters(items, self.model.parameter_groups)
        bounds = np.cumsum([0] + [len(e.parameters) for e in elements])
        object.__setattr__(self, "elements", tuple(elements))
        object.__setattr__(self, "parameters", parameters)
        object.__setattr__(self, "_bounds", bounds)
        object.__setattr__(self, "_derivative_plans", {})
        self._set_p(parameters.vector(values))

    def _set_p(self, p):
        """p and each element's evaluation arguments for it (prepared once, here)."""
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "_args", tuple(
            e.prepare(p[lo:hi]) for e, lo, hi in zip(self.elements, self._bounds[:-1], self._bounds[1:])))
        object.__setattr__(self, "_passes", tuple(
            (e.add_loads, args) for e, args in zip(self.elements, self._args)))
        object.__setattr__(self, "_plan", None)
        object.__setattr__(self, "_parameter_plans", {})

    # -- parameters ------------------------------------------------------------------------------
    def args_of(self, element):
        """The evaluation arguments prepared for ``element`` (one of :attr:`elements`, or the
        model's element it replaced) at the current p."""
        for k, e in enumerate(self.elements):
            if e is element or self.model.elements[k] is element:
                return self._args[k]
        raise ValueError(f"{type(element).__name__} is not an element of these equations")

    def with_parameters(self, values: Mapping[str, float] | np.ndarray | None) -> "Equations":
        """These equations with parameter values ``values`` (name or group → value, applied to
        the current p, later entries winning; or a whole vector (k,)); nothing is rebuilt.

        Raises
        ------
        mbsim.parameters.ParameterError
            an unknown name (the message lists the valid ones).
        """
        out = copy.copy(self)
        out._set_p(self.parameters.vector(values, base=self.p))
        return out

    def with_directions(self, directions: Mapping[str, LawDirection]) -> "Equations":
        """These equations with law directions added: ``directions`` maps a parameter name
        ``<bushing>.<component>.direction:<name>`` to its :class:`mbsim.laws.LawDirection`
        (on the law's knots); each amplitude starts at 0, the other parameters keep their values.

        Raises
        ------
        mbsim.parameters.ParameterError
            a name that is not of that form or names no bushing component of the model.
        """
        by_element: dict[int, list] = {}
        for name, direction in directions.items():
            head, sep, label = name.partition(".direction:")
            bushing, _, comp = head.rpartition(".")
            k = next((k for k, e in enumerate(self.elements) if isinstance(e, BushingForces)
                      and bushing in e.names and comp in e.bset.laws), None)
            if not sep or not label or k is None:
                raise ParameterError(f"law direction {name!r}: need "
                                     "'<bushing>.<component>.direction:<name>' naming a bushing "
                                     "component of the model")
            by_element.setdefault(k, []).append((bushing, comp, label, direction))
        try:
            elements = [e.with_directions(by_element[k]) if k in by_element else e
                        for k, e in enumerate(self.elements)]
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        out = copy.copy(self)
        out._set_elements(elements, dict(zip(self.parameters.names, self.p)))
        return out

    # -- pieces ------------------------------------------------------------------------------
    def kinematics(self, q, u) -> Kinematics:
        return kinematics(q, u)

    def generalized_forces(self, kin: Kinematics, t) -> np.ndarray:
        """``g`` (..., n, 6): global forces and body-axis moments minus the gyroscopic term.

        With a batch of states (``kin`` with a leading axis of B, ``t`` a scalar or (B,)),
        elements with ``batched = True`` are called once, the others once per state."""
        return self._forces(kin, t)[0].reshape(kin.batch + (self.n, 6))

    def _forces(self, kin: Kinematics, t):
        """``g`` and ``M⁻¹ g``, both (B, 6n). Every element adds its loads into one array of
        global forces and moments (B, n + 1, 2, 3) (``add_loads``, with the arguments prepared
        for p); :func:`_body_forces` finishes."""
        loads = np.zeros(kin.stacked[0].shape[:2] + (2, 3))
        for add, args in self._passes:
            add(kin, t, args, loads)
        return self._body_accelerations(kin, loads)

    def _body_accelerations(self, kin: Kinematics, loads):
        """``g`` and ``M⁻¹ g`` (B, 6n) of the global ``loads`` (B, n + 1, 2, 3) at ``kin``."""
        g = np.empty((loads.shape[0], 6 * self.n))
        a0 = np.empty_like(g)
        _, a, _, _, wb = kin.stacked
        _body_forces(loads, a, wb, self._inertia, self._inv_mass, self._inv_inertia, g, a0)
        return g, a0

    def constraints(self, kin: Kinematics, t) -> ConstraintTerms:
        """Φ, Φ_q (..., nc, 6n), γ and ν of all joints (leading axes: a batch of states)."""
        return _batched(kin.batch, self._joints.terms(kin, t, 6 * self.n))

    def _block_constraints(self, kin: Kinematics, t) -> ConstraintTerms:
        """:meth:`constraints` with Φ_q as its blocks (..., nc, 12) of six columns on each row's
        two bodies (:meth:`mbsim.joints.types.JointTable.block_terms`; their columns in the 6n
        are ``_row_cols``): what the Schur-complement kernels read, a sixth of the dense size."""
        return _batched(kin.batch, self._joints.block_terms(kin, t))

    def _velocity_residuals(self, c: ConstraintTerms, u: np.ndarray) -> np.ndarray:
        """``Φ_q u − ν`` (B, nc) of the block terms ``c`` (:meth:`_block_constraints`, B states)
        and the body-frame velocities ``u`` (B, n, 6) (compiled,
        :func:`mbsim.schur.velocity_residuals`)."""
        nb = c.jac.shape[0]
        out = np.empty((nb, self.nc))
        velocity_residuals(c.jac, c.nu, np.ascontiguousarray(u, dtype=float).reshape(nb, -1),
                           self._row_cols, out)
        return out

    def removed_residuals(self, q, t) -> np.ndarray:
        """Φ (..., k) of the k equations removed as redundant, at positions ``q`` (..., n, 7):
        zero wherever the removed equations are implied by the others, as they must be."""
        kin = kinematics(q, np.zeros(q.shape[:-1] + (6,)))
        phi = self._all_joints.terms(kin, t, 6 * self.n)[0].reshape(q.shape[:-2] + (-1,))
        return phi[..., [r.row for r in self.model.removed_constraints]]

    def inverse_mass_times(self, x: np.ndarray) -> np.ndarray:
        """``M⁻¹ x`` for x of shape (..., n, 6)."""
        out = np.empty_like(x)
        out[..., :3] = x[..., :3] * self._inv_mass[:, None]
        if self._inv_inertia_diag is not None:      # principal body axes (the usual case)
            out[..., 3:] = x[..., 3:] * self._inv_inertia_diag
        else:
            out[..., 3:] = (self._inv_inertia @ x[..., 3:, None])[..., 0]
        return out

    # -- solution ------------------------------------------------------------------------------
    def accelerations(self, q, u, t, stabilize: bool = True, violations: bool = False):
        """``u̇`` (..., n, 6) and ``λ`` (..., nc) at a state or a batch of states (leading axes of
        ``q`` (..., n, 7), ``u`` (..., n, 6); ``t`` scalar or one time per state), with the
        Baumgarte terms if ``stabilize``; with ``violations`` also ``(max|Φ|, max|Φ_q u − ν|)``.
        In one compiled call where the model allows (:meth:`fused_plan`), else kernel by kernel
        (:meth:`accelerations_by_kernels`): the same numbers."""
        plan = self.fused_plan()
        if not plan:
            return self.accelerations_by_kernels(q, u, t, stabilize, violations)
        n, batch = self.n, q.shape[:-2]
        udot, lam, worst, solved = plan.accelerations(
            np.ascontiguousarray(q, dtype=float).reshape(-1, n, 7),
            np.ascontiguousarray(u, dtype=float).reshape(-1, n, 6), stabilize)
        _require_rank(solved)
        udot = udot.reshape(batch + (n, 6))
        if len(batch) != 1:
            lam = lam.reshape(batch + (self.nc,))
        return (udot, lam, (float(worst[0]), float(worst[1]))) if violations else (udot, lam)

    def fused_plan(self):
        """The arrays of these equations as :func:`mbsim.kernels.fused.constrained_accelerations`
        reads them (a :class:`mbsim.kernels.fused.Plan`, made at first use, once per p), or False where an
        element has no fused kernel (:meth:`mbsim.forces.ForceElement.fused_arguments`) or a
        joint is driven (its terms depend on time)."""
        if self._plan is not None:
            return self._plan
        from mbsim.kernels import fused
        parts = [e.fused_arguments(args) for e, args in zip(self.elements, self._args)]
        plan = False
        if not self._joints.drivers and all(part is not None for part in parts):
            plan = fused.Plan(parts, (self._inertia, self._inv_mass, self._inv_inertia),
                              self._joints.fused_arguments() if self.nc else None,
                              (self._row_cols, *self._order) if self.nc else None, self.nc,
                              2.0 * self.alpha, self.beta**2)
        object.__setattr__(self, "_plan", plan)
        return plan

    def nearby(self, q, u, lam) -> "NearbyStates | None":
        """For base states ``q`` (S, n, 7), ``u`` (S, n, 6) with their multipliers ``lam``
        (S, nc) (:meth:`accelerations`, with the Baumgarte terms): the :class:`NearbyStates` of
        those bases, whose call ``(q', u', base) → u̇'`` (B, n, 6) evaluates B states each close
        to the base state ``base[b]``, with multipliers that are one correction of the base's
        instead of a factorisation of their own (:func:`mbsim.kernels.fused.nearby_accelerations`:
        error second order in the distance, for difference quotients along small steps); None
        where the model is not evaluated in one call (:meth:`fused_plan`)."""
        plan = self.fused_plan()
        if not plan:
            return None
        q = np.ascontiguousarray(q, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        lam = np.ascontiguousarray(lam, dtype=float).reshape(q.shape[0], self.nc)
        return NearbyStates(plan, lam, self._schur_factors(plan, q, u))

    def _schur_factors(self, plan, q, u) -> np.ndarray:
        """The Schur complements' factors (B, nc, nc) at the flat batch ``q``, ``u``
        (C-contiguous), in one call of the model's ``plan``
        (:func:`mbsim.kernels.fused.schur_factors`)."""
        from mbsim.kernels.fused import schur_factors
        factors = np.zeros((q.shape[0], self.nc, self.nc))
        if self.nc:
            _require_rank(schur_factors(plan.table, plan.scalars, plan.elements, plan.system, q, u,
                                        factors))
        return factors

    def accelerations_by_kernels(self, q, u, t, stabilize: bool = True, violations: bool = False):
        """:meth:`accelerations` kernel by kernel from Python (any model)."""
        kin = kinematics(q, u)
        _, a0 = self._forces(kin, t)
        return self._constrained(kin, a0, q.shape[:-2], u, t, stabilize, violations)

    def accelerations_and_report(self, q, u, t):
        """:meth:`accelerations` and :meth:`report` of a batch of states (one leading axis),
        ``(u̇, λ, energy, outputs)``, with one load evaluation for both where an element's report
        computes its loads anyway (:meth:`mbsim.forces.ForceElement.report_adding`): the same
        numbers as the two calls, bit for bit."""
        kin = kinematics(q, u)
        loads = np.zeros(kin.stacked[0].shape[:2] + (2, 3))
        energy, out = self._element_reports(kin, u, t, loads)
        a0 = self._body_accelerations(kin, loads)[1]
        udot, lam = self._constrained(kin, a0, q.shape[:-2], u, t, True, False)
        return udot, lam, energy, out

    def _constrained(self, kin, a0, batch, u, t, stabilize, violations):
        """The constrained accelerations of :meth:`accelerations` from the unconstrained ``a0``
        (B, 6n) at the states of ``kin``."""
        if self.nc == 0:
            return ((a0.reshape(batch + (self.n, 6)), np.zeros(batch + (0,)))
                    + (((0.0, 0.0),) if violations else ()))
        phi, jac, gamma, nu = self._joints.block_terms(kin, t)      # flat: (B, nc, 12), (B, nc)
        nb = a0.shape[0]
        udot = np.empty((nb, 6 * self.n))
        lam = np.empty((nb, self.nc))
        worst = np.zeros(2)
        ok = schur_solve(a0, jac, phi, gamma, nu,
                         np.ascontiguousarray(u, dtype=float).reshape(nb, -1), self._row_cols,
                         *self._order, self._inv_mass, self._inv_inertia, 2.0 * self.alpha if stabilize else 0.0,
                         self.beta**2 if stabilize else 0.0, udot, lam, worst)
        _require_rank(ok)
        udot = udot.reshape(batch + (self.n, 6))
        if len(batch) != 1:
            lam = lam.reshape(batch + (self.nc,))
        if violations:
            return udot, lam, (float(worst[0]), float(worst[1]))
        return udot, lam

    def accelerations_at_position(self, q, u, t) -> np.ndarray:
        """``u̇`` (B, n, 6) at one position ``q`` (n, 7) and B velocities ``u`` (B, n, 6) (with
        the Baumgarte terms; ``t`` scalar or (B,)): :meth:`accelerations` of those B states,
        with the Schur complement ``S = Φ_q M⁻¹ Φ_qᵀ``, which depends on the positions only,
        factored once for all of them (:func:`mbsim.schur.schur_project`, with the right-hand
        sides ``γ − 2α ν_e − β² Φ`` that :func:`mbsim.schur.schur_solve` builds). The velocity
        columns of a difference Jacobian are such a batch."""
        nb = u.shape[0]
        kin = kinematics(np.broadcast_to(q, (nb,) + q.shape), u)
        _, a0 = self._forces(kin, t)
        if self.nc == 0:
            return a0.reshape(nb, self.n, 6)
        c = self._block_constraints(kin, t)
        gamma_s = c.gamma - 2.0 * self.alpha * self._velocity_residuals(c, u) - self.beta**2 * c.phi
        out = np.empty((1, nb, 6 * self.n))
        ok = schur_project(a0[None], gamma_s[None], np.ascontiguousarray(c.jac[:1]), self._row_cols,
                           *self._order, self._inv_mass, self._inv_inertia, out)
        _require_rank(ok)
        return out.reshape(nb, self.n, 6)

    def _derivative_plan(self, names: tuple[str, ...]):
        """For :meth:`parameter_derivatives` of ``names`` (independent of p, kept per tuple of
        names): the sorted slots they touch, the (J, slots) 0/1 matrix summing each name's
        slots, and per element its index, the positions of its slots in that list and the
        slots in its own numbering."""
        plan = self._derivative_plans.get(names)
        if plan is None:
            slots = np.unique(np.concatenate([self.parameters.slots(x) for x in names]
                                             or [np.zeros(0, int)]))
            combine = np.zeros((len(names), slots.size))      # output column j ← slot columns
            for j, x in enumerate(names):
                combine[j, np.searchsorted(slots, self.parameters.slots(x))] = 1.0
            element = np.searchsorted(self._bounds, slots, side="right") - 1
            by_element = tuple((int(k), np.flatnonzero(element == k), slots[element == k] - self._bounds[k])
                               for k in np.unique(element))
            plan = self._derivative_plans[names] = (slots, combine, by_element)
        return plan

    def _parameter_plan(self, names: tuple[str, ...]):
        """The derivative elements of :meth:`parameter_derivatives` of ``names`` in one call
        (:class:`mbsim.kernels.fused.ParameterPlan`, kept per tuple of names at this p), or False
        where the model is not evaluated in one call or an element of theirs has no
        :meth:`~mbsim.forces.ForceElement.fused_parameter_arguments`."""
        plan = self._parameter_plans.get(names)
        if plan is None:
            from mbsim.kernels import fused
            plan = False
            if self.fused_plan():
                parts, variants, columns = [], [], []
                for k, sel, local in self._derivative_plan(names)[2]:
                    part = self.elements[k].fused_parameter_arguments(self._args[k], local)
                    if part is None:
                        break
                    parts.append(part)
                    variants.append(local.size)
                    columns.append(int(sel[0]))
                else:
                    plan = fused.ParameterPlan(parts, variants, columns)
            self._parameter_plans[names] = plan
        return plan

    def parameter_derivatives(self, q, u, t, names: Sequence[str], relative: bool = False,
                              weights: np.ndarray | None = None, factors: np.ndarray | None = None
                              ) -> np.ndarray:
        """``∂u̇/∂p`` (..., J, n, 6) for the J parameters or groups ``names``, at a state or a
        batch of states (leading axes of ``q`` (..., n, 7), ``u`` (..., n, 6); ``t`` scalar or one
        time per state), positions and velocities held; with ``relative`` ``∂u̇/∂ln p`` instead
        (each parameter's column times its value: per unit relative change, for a group of all
        its members together); with ``weights`` (K, J) the K combinations ``Σ_j w_kj ∂u̇/∂p_j``
        (..., K, n, 6) instead.

        The elements add the analytic ``∂(loads)/∂p`` of their own parameters
        (``add_parameter_loads``, compiled, batched over the parameters); with ``∂g/∂p =
        [∂f ; Aᵀ ∂n]`` (the gyroscopic term does not depend on p), ``∂a0 = M⁻¹ ∂g/∂p``, and as
        Φ, Φ_q, γ and the Baumgarte terms do not depend on p either,

            ∂u̇/∂p = ∂a0 − M⁻¹ Φ_qᵀ S⁻¹ Φ_q ∂a0,     S = Φ_q M⁻¹ Φ_qᵀ

        (S factored once per state, :func:`mbsim.schur.schur_project`). A group's derivative is the
        sum of its members'. ``∂q̇/∂p = 0``, so ``∂ẏ/∂p = [0 ; ∂u̇/∂p]``. All of this is linear in
        the loads' derivatives, so the columns are combined (groups, ``relative``, ``weights``)
        right after the elements' ``∂(loads)/∂p``: the mass and constraint steps run once per
        output column, not per parameter. Where the model is evaluated in one call and every
        element concerned has its part in it, all of this is one compiled call
        (:func:`mbsim.kernels.fused.parameter_accelerations`), with the Schur factors
        ``factors`` (B, nc, nc) of the states when given (:meth:`nearby` has them) — the same
        derivatives to round-off.
        """
        slots, _, by_element = self._derivative_plan(tuple(names))
        combine = self._combination(names, relative, weights)
        derivative_plan = self._parameter_plan(tuple(names))
        if derivative_plan:
            return self._parameter_accelerations(derivative_plan, q, u, combine, factors)
        kin = kinematics(q, u)
        batch = q.shape[:-2]
        nb, n, count = kin.stacked[0].shape[0], self.n, slots.size
        dloads = np.zeros((nb, count, n + 1, 2, 3))
        for k, sel, local in by_element:
            part = np.zeros((nb, local.size, n + 1, 2, 3))
            self.elements[k].add_parameter_loads(kin, t, self._args[k], local, part)
            dloads[:, sel] = part
        _, a, _, _, _ = kin.stacked
        cols = combine.shape[0]
        rot = np.repeat(a, cols, axis=0)
        flat = np.ascontiguousarray(np.einsum("jc,bc...->bj...", combine, dloads)).reshape(
            nb * cols, n + 1, 2, 3)
        dg, da0 = np.empty((nb * cols, 6 * n)), np.empty((nb * cols, 6 * n))
        _body_forces(flat, rot, np.zeros((nb * cols, n + 1, 3)), self._inertia, self._inv_mass,
                     self._inv_inertia, dg, da0)
        da0 = da0.reshape(nb, cols, 6 * n)
        if self.nc:
            c = self._block_constraints(kin, t)
            out = np.empty_like(da0)
            ok = schur_project(da0, np.zeros((nb, cols, self.nc)),
                               np.ascontiguousarray(c.jac.reshape(nb, self.nc, 12)),
                               self._row_cols, *self._order, self._inv_mass, self._inv_inertia, out)
            _require_rank(ok)
            da0 = out
        return da0.reshape(batch + (cols, n, 6))

    def _combination(self, names, relative=False, weights=None) -> np.ndarray:
        """The (K, slots) matrix that sums the slots' load derivatives into the columns of
        :meth:`parameter_derivatives` of ``names`` (its ``relative`` and ``weights``)."""
        slots, combine, _ = self._derivative_plan(tuple(names))
        if relative:
            combine = combine * self.p[slots][None, :]
        if weights is not None:
            combine = np.asarray(weights, dtype=float) @ combine
        return np.ascontiguousarray(combine, dtype=float)

    def stage_terms(self, q, u, t, names: Sequence[str], weights: np.ndarray | None = None):
        """``(u̇, λ, nearby, ∂u̇/∂θ)`` of a flat batch of states ``q`` (B, n, 7), ``u`` (B, n, 6):
        :meth:`accelerations` (with the Baumgarte terms), :meth:`nearby` of those states and
        :meth:`parameter_derivatives` of ``names`` with ``weights`` (B, K, n, 6) at their Schur
        factors. Where the model and the derivative elements are evaluated in one call, all of
        it is one compiled call (:func:`mbsim.kernels.fused.stage_terms`: kinematics and joint
        terms once, each Schur complement factored once; the same numbers as the three)."""
        plan = self.fused_plan()
        derivative_plan = self._parameter_plan(tuple(names)) if plan and self.nc else False
        if not derivative_plan:
            udot, lam = self.accelerations(q, u, t)
            near = self.nearby(q, u, lam)
            d = self.parameter_derivatives(q, u, t, names, weights=weights,
                                           factors=None if near is None else near.factors)
            return udot, lam, near, d
        from mbsim.kernels.fused import stage_terms
        n, nb = self.n, q.shape[0]
        qf = np.ascontiguousarray(q, dtype=float)
        uf = np.ascontiguousarray(u, dtype=float)
        combine = self._combination(names, weights=weights)
        udot, lam = np.empty((nb, 6 * n)), np.empty((nb, self.nc))
        factors, out = np.zeros((nb, self.nc, self.nc)), np.empty((nb, combine.shape[0], 6 * n))
        status = stage_terms(plan.table, plan.scalars, plan.elements, plan.system,
                             derivative_plan.table, derivative_plan.scalars, derivative_plan.elements,
                             combine, qf, uf, plan.two_alpha, plan.beta2, udot, lam, factors, out)
        if status == 2:
            raise ValueError("a derivative element's kernel is not one of the one-call kernels")
        _require_rank(status == 0)
        return (udot.reshape(nb, n, 6), lam, NearbyStates(plan, lam, factors),
                out.reshape(nb, combine.shape[0], n, 6))

    def _parameter_accelerations(self, derivative_plan, q, u, combine, factors):
        """:meth:`parameter_derivatives` in one compiled call (its combined columns
        ``combine``)."""
        from mbsim.kernels.fused import parameter_accelerations
        plan, n = self.fused_plan(), self.n
        batch = q.shape[:-2]
        qf = np.ascontiguousarray(np.reshape(q, (-1, n, 7)), dtype=float)
        uf = np.ascontiguousarray(np.reshape(u, (-1, n, 6)), dtype=float)
        if factors is None:
            factors = self._schur_factors(plan, qf, uf)
        out = np.empty((qf.shape[0], combine.shape[0], 6 * n))
        if not parameter_accelerations(plan.table, plan.scalars, plan.elements, plan.system,
                                       derivative_plan.table, derivative_plan.scalars,
                                       derivative_plan.elements, combine, qf, uf,
                                       np.ascontiguousarray(factors, dtype=float), out):
            raise ValueError("a derivative element's kernel is not one of the one-call kernels")
        return out.reshape(batch + (combine.shape[0], n, 6))

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ẏ`` for ``y = [q.ravel(), u.ravel()]`` (the ODE the integrators solve)."""
        n = self.n
        q = y[: 7 * n].reshape(n, 7)
        u = y[7 * n:].reshape(n, 6)
        udot, _ = self.accelerations(q, u, t)
        pdot = rotations.p_dot(q[:, 3:], u[:, 3:])
        return np.concatenate([np.concatenate([u[:, :3], pdot], axis=1).ravel(), udot.ravel()])

    def projection(self, q, u, t):
        """Mass-orthogonal corrections of one state ``q`` (n, 7), ``u`` (n, 6) onto the
        constraints, from the Jacobian at ``q``: the position step ``δx = −M⁻¹ Φ_qᵀ S⁻¹ Φ``
        (n, 6; ``(δr, δπ')`` with the rotation in body axes), which minimises ``½ δxᵀ M δx``
        subject to ``Φ + Φ_q δx = 0``, and the velocities ``u − M⁻¹ Φ_qᵀ S⁻¹ (Φ_q u − ν)`` of least
        kinetic-energy change with ``Φ_q u = ν`` (``S = Φ_q M⁻¹ Φ_qᵀ``). Both are the right-hand
        sides ``a0 = 0, γ = −Φ`` and ``a0 = u, γ = ν`` of one Schur-complement solve with S
        factored once (:func:`mbsim.schur.schur_project`)."""
        if self.nc == 0:
            return np.zeros((self.n, 6)), u
        c = self._block_constraints(kinematics(q, u), t)
        m = 6 * self.n
        a0 = np.zeros((1, 2, m))
        a0[0, 1] = u.ravel()
        gamma = np.empty((1, 2, self.nc))
        gamma[0, 0] = -c.phi.ravel()
        gamma[0, 1] = c.nu.ravel()
        out = np.empty((1, 2, m))
        ok = schur_project(a0, gamma, c.jac.reshape(1, self.nc, 12), self._row_cols, *self._order,
                           self._inv_mass, self._inv_inertia, out)
        _require_rank(ok)
        return out[0, 0].reshape(self.n, 6), out[0, 1].reshape(self.n, 6)

    def projection_derivative(self, q, u, t, dx, du):
        """First-order changes of :meth:`projection`'s corrected state for changes ``dx``
        (k, n, 6) = ``(δr, δπ')`` (rotation in body axes) of the positions ``q`` (n, 7) and ``du``
        (k, n, 6) of the body-frame velocities ``u`` (n, 6), at a state on the constraints: the
        mass-orthogonal projections onto the linearised constraints

            dx − M⁻¹ Φ_qᵀ S⁻¹ Φ_q dx,      du − M⁻¹ Φ_qᵀ S⁻¹ (Φ_q du + ∂(Φ_q u − ν)/∂q · dx),

        (terms proportional to the constraint violation dropped); the directional derivative
        ``∂(Φ_q u − ν)/∂q · dx`` is a difference quotient (relative step 1e-7). S is factored
        once for all 2k columns (:func:`mbsim.schur.schur_project`)."""
        k = dx.shape[0]
        if self.nc == 0 or k == 0:
            return dx, du
        m = 6 * self.n
        size = np.max(np.abs(dx).reshape(k, -1), axis=1)
        sigma = 1e-7 / np.where(size > 0, size, 1.0)
        moved = displace(q, sigma[:, None, None] * dx)
        ub = np.broadcast_to(u, (k + 1,) + u.shape)
        c = self._block_constraints(kinematics(np.concatenate([q[None], moved]), ub), t)
        residual = self._velocity_residuals(c, ub)
        rate = (residual[1:] - residual[:1]) / sigma[:, None]
        a0 = np.concatenate([dx.reshape(k, m), du.reshape(k, m)])[None]
        gamma = np.concatenate([np.zeros((k, self.nc)), -rate])[None]
        out = np.empty_like(a0)
        ok = schur_project(a0, gamma, np.ascontiguousarray(c.jac[:1]), self._row_cols,
                           *self._order, self._inv_mass, self._inv_inertia, out)
        _require_rank(ok)
        return out[0, :k].reshape(dx.shape), out[0, k:].reshape(du.shape)

    # -- diagnostics ------------------------------------------------------------------------------
    def violations(self, q, u, t) -> tuple[float, float]:
        """Largest ``|Φ|`` (m or dimensionless) and ``|Φ_q u − ν|`` of a state."""
        if self.nc == 0:
            return 0.0, 0.0
        c = self.constraints(kinematics(q, u), t)
        return float(np.max(np.abs(c.phi))), float(np.max(np.abs(c.jac @ u.ravel() - c.nu)))

    def energy(self, q, u, t) -> float:
        """Kinetic + potential (gravity, springs, bushings) energy, J."""
        kin = kinematics(q, u)
        wb = u[:, 3:]
        kinetic = 0.5 * np.sum(self.model.masses * np.sum(u[:, :3] ** 2, axis=1))
        kinetic += 0.5 * np.sum(wb * (self._inertia @ wb[:, :, None])[:, :, 0])
        return float(kinetic + sum(e.energy(kin, t, args) for e, args in zip(self.elements, self._args)))

    def full_multipliers(self, lam: np.ndarray) -> np.ndarray:
        """λ (..., nc) on the model's full list of joint equations (..., model.n_constraints),
        zero on the equations removed as redundant: a solution of the full, redundant system
        (``Φ_qᵀ λ`` is unchanged)."""
        out = np.zeros(lam.shape[:-1] + (self.model.n_constraints,))
        out[..., self.active_rows] = lam
        return out

    def reactions(self, q, u, t) -> list[Reaction]:
        """Joint reactions from the multipliers (paper Eq. (2)), per joint, global axes; a joint
        with equations removed as redundant carries no load in those directions."""
        lam = self.full_multipliers(self.accelerations(q, u, t)[1])
        kin = kinematics(q, u)
        out = []
        for s, rows in zip(self.model.joint_sets, self._slots):
            jac = s.evaluate(kin, t).jac
            gen = -np.einsum("nmk,nm->nk", jac, lam[rows])
            a_i, a_j = kin.A[s.body_i], kin.A[s.body_j]
            ti = (a_i @ gen[:, 3:6, None])[:, :, 0]
            tj = (a_j @ gen[:, 9:12, None])[:, :, 0]
            out += [Reaction(name, gen[k, 0:3], ti[k], gen[k, 6:9], tj[k]) for k, name in enumerate(s.names)]
        return out

    def outputs(self, q, u, t) -> dict[str, float]:
        """Named outputs of all force elements (bushing deformations, spring lengths, ...)."""
        return self.report(q, u, t)[1]

    def report(self, q, u, t):
        """Total energy (J, as :meth:`energy`) and the element outputs in one pass, at a state or a
        batch of states (one leading axis; then arrays per state; each element's ``report``)."""
        kin = kinematics(q, u)
        energy, out = self._element_reports(kin, u, t)
        if not kin.batch:
            return float(energy), {k: float(x) for k, x in out.items()}
        return energy, out

    def outputs_of(self, elements, q, u, t) -> dict[str, np.ndarray]:
        """The outputs of the force elements ``elements`` alone (each one of :attr:`elements` or
        the model's element it replaced, as :meth:`args_of`), at a batch of states (one leading
        axis; arrays per state): what :meth:`report` gives for them, without the other
        elements' reports or any energy."""
        kin = kinematics(q, u)
        out: dict = {}
        for e, own, args in zip(self.elements, self.model.elements, self._args):
            if any(e is x or own is x for x in elements):
                out.update(e.report(kin, t, args)[1])
        return out

    def _element_reports(self, kin, u, t, loads=None):
        """Kinetic plus every element's energy, and the elements' outputs, at the states of
        ``kin`` (body-frame velocities ``u``); with ``loads``, the elements also add their loads
        to it (:meth:`mbsim.forces.ForceElement.report_adding`)."""
        wb = u[..., 3:]
        energy = 0.5 * np.sum(self.model.masses * np.sum(u[..., :3] ** 2, axis=-1), axis=-1)
        energy = energy + 0.5 * np.sum(wb * (self._inertia @ wb[..., None])[..., 0], axis=(-2, -1))
        out: dict = {}
        for e, args in zip(self.elements, self._args):
            v, o = e.report(kin, t, args) if loads is None else e.report_adding(kin, t, args, loads)
            energy = energy + v
            out.update(o)
        return energy, out


@entry("void(f8[:, :, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[::1], f8[:, :, "
       "::1], f8[:, ::1], f8[:, ::1])")
def _body_forces(loads, a, w_body, inertia, inv_mass, inv_inertia, g, a0):
    """From the global forces ``f`` and moments ``n`` per body (``loads`` (B, n + 1, 2, 3), the
    ground row ignored): ``g = [f ; Aᵀ n − ω' × J' ω']`` and ``a0 = M⁻¹ g``, both (B, 6n), with
    ``a`` (B, n + 1, 3, 3) the rotations and ``w_body`` (B, n + 1, 3) the body-axis ω'."""
    n = inv_mass.shape[0]
    for b in range(loads.shape[0]):
        for k in range(n):
            rot = mat(a[b], k)
            wb = row(w_body[b], k)
            jw = matvec(mat(inertia, k), wb)
            moment = sub(matvec_t(rot, (loads[b, k, 1, 0], loads[b, k, 1, 1], loads[b, k, 1, 2])),
                         cross(wb, jw))
            acc = matvec(mat(inv_inertia, k), moment)
            for c in range(3):
                g[b, 6 * k + c] = loads[b, k, 0, c]
                g[b, 6 * k + 3 + c] = moment[c]
                a0[b, 6 * k + c] = inv_mass[k] * loads[b, k, 0, c]
                a0[b, 6 * k + 3 + c] = acc[c]


@dataclass(frozen=True)
class NearbyStates:
    """Base states of :meth:`Equations.nearby`: the model's one-call ``plan``
    (:class:`mbsim.kernels.fused.Plan`), the bases' multipliers ``lam`` (S, nc) and Schur factors
    ``factors`` (S, nc, nc) (:func:`mbsim.kernels.fused.schur_factors`), as the kernels that
    evaluate states near them read them (:func:`mbsim.kernels.fused.nearby_accelerations`,
    :func:`mbsim.kernels.newton.sensitivity_solve`)."""

    plan: object
    lam: np.ndarray
    factors: np.ndarray

    def of(self, eq: "Equations") -> "NearbyStates | None":
        """The same bases for the equations ``eq`` of the same model at other parameters (the
        Schur complement depends on the positions and the masses only; the multipliers' change
        with the parameters is corrected like that with the states), or None where ``eq`` is
        not evaluated in one call."""
        plan = eq.fused_plan()
        return NearbyStates(plan, self.lam, self.factors) if plan else None

    def __call__(self, q, u, base) -> np.ndarray:
        """Body-frame accelerations u̇ (B, n, 6) of the states ``q`` (B, n, 7), ``u`` (B, n, 6)
        (C-contiguous) near the bases ``base`` (B,) (int64)."""
        from mbsim.kernels.fused import nearby_accelerations
        plan, nb, n = self.plan, q.shape[0], q.shape[1]
        out = np.empty((nb, 6 * n))
        nearby_accelerations(plan.table, plan.scalars, plan.elements, plan.system, plan.two_alpha,
                             plan.beta2, q, u, base, self.lam, self.factors, out)
        return out.reshape(nb, n, 6)


SINGULAR = "constraint Jacobian is rank deficient (a singular configuration of the joints)"
"""The message of :class:`SingularConstraints` when a Schur-complement kernel found S singular."""


def _require_rank(solved: bool) -> None:
    """Raise :class:`SingularConstraints` if a Schur-complement kernel found S singular."""
    if not solved:
        raise SingularConstraints(SINGULAR)


def _batched(batch: tuple[int, ...], terms) -> ConstraintTerms:
    """The joint terms ``(Φ, Φ_q, γ, ν)`` of a flattened batch with its leading axes ``batch``."""
    if len(batch) == 1:                             # already flat
        return ConstraintTerms(*terms)
    phi, jac, gamma, nu = terms
    return ConstraintTerms(phi.reshape(batch + phi.shape[1:]), jac.reshape(batch + jac.shape[1:]),
                           gamma.reshape(batch + gamma.shape[1:]), nu.reshape(batch + nu.shape[1:]))


@functools.lru_cache(maxsize=32)
def equations(model: Model, alpha: float = BAUMGARTE, beta: float = BAUMGARTE) -> Equations:
    """Cached :class:`Equations` of a model (models hash by identity), at its nominal parameters."""
    return Equations(model, alpha, beta)


def as_equations(system: Model | Equations) -> Equations:
    """The equations of ``system``: itself if it is an :class:`Equations` (with its parameter
    values), else ``equations(system)`` (nominal values)."""
    return system if isinstance(system, Equations) else equations(system)


def initial_state(model: Model, t: float = 0.0) -> State:
    """The model's initial state as given (not assembled)."""
    return State(t, model.q0.copy(), model.u0.copy())
