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

import functools
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from mbsim import rotations
from mbsim.joints.types import JointTable
from mbsim.kernels.vec3 import JIT, cross, mat, matvec, matvec_t, row, sub
from mbsim.model import Model
from mbsim.state import Kinematics, State, displaced, kinematics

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
    """Precomputed structure of a model's equations; all methods are pure in their arguments.

    ``nc`` independent joint equations: rows ``active_rows`` of the model's full list
    ``model.constraint_rows`` (all of them unless some were removed as redundant); ``rows`` are
    their :class:`mbsim.redundancy.ConstraintRow` records, in the order of Φ and λ.
    """

    model: Model
    alpha: float = BAUMGARTE
    beta: float = BAUMGARTE
    n: int = field(init=False)
    nc: int = field(init=False)
    active_rows: np.ndarray = field(init=False)
    rows: tuple = field(init=False)

    def __post_init__(self):
        m = self.model
        n = m.n_bodies
        removed = [r.row for r in m.removed_constraints]
        active = np.setdiff1d(np.arange(m.n_constraints), removed).astype(np.int64)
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
        object.__setattr__(self, "_order", _envelope_order(self._row_cols))
        object.__setattr__(self, "_element_passes", tuple(
            (e.add_loads if getattr(e, "batched", False) and hasattr(e, "add_loads") else None, e,
             np.where(np.asarray(e.bodies) < 0, n, e.bodies).astype(np.int64)) for e in m.elements))
        object.__setattr__(self, "colors", _colors(m))

    # -- pieces ------------------------------------------------------------------------------
    def kinematics(self, q, u) -> Kinematics:
        return kinematics(q, u)

    def generalized_forces(self, kin: Kinematics, t) -> np.ndarray:
        """``g`` (..., n, 6): global forces and body-axis moments minus the gyroscopic term.

        With a batch of states (``kin`` with a leading axis of B, ``t`` a scalar or (B,)),
        elements with ``batched = True`` are called once, the others once per state."""
        return self._forces(kin, t)[0].reshape(kin.batch + (self.n, 6))

    def _forces(self, kin: Kinematics, t):
        """``g`` and ``M⁻¹ g``, both (B, 6n). Elements with ``batched = True`` and ``add_loads``
        add into one array of global forces and moments (B, n + 1, 2, 3); the loads of the others
        are scatter-added to it (:func:`_scatter_loads`); :func:`_body_forces` finishes."""
        loads = np.zeros(kin.stacked[0].shape[:2] + (2, 3))
        for add, e, rows in self._element_passes:
            if add is not None:
                add(kin, t, loads)
            else:
                f, tq = _element_loads(e, kin, t)
                _scatter_loads(rows, np.ascontiguousarray(f, dtype=float).reshape(loads.shape[0], -1, 3),
                               np.ascontiguousarray(tq, dtype=float).reshape(loads.shape[0], -1, 3), loads)
        g = np.empty((loads.shape[0], 6 * self.n))
        a0 = np.empty_like(g)
        _, a, _, _, wb = kin.stacked
        _body_forces(loads, a, wb, self._inertia, self._inv_mass, self._inv_inertia, g, a0)
        return g, a0

    def constraints(self, kin: Kinematics, t) -> ConstraintTerms:
        """Φ, Φ_q (..., nc, 6n), γ and ν of all joints (leading axes: a batch of states)."""
        batch = kin.batch
        phi, jac, gamma, nu = self._joints.terms(kin, t, 6 * self.n)
        return ConstraintTerms(phi.reshape(batch + phi.shape[1:]), jac.reshape(batch + jac.shape[1:]),
                               gamma.reshape(batch + gamma.shape[1:]), nu.reshape(batch + nu.shape[1:]))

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
        Baumgarte terms if ``stabilize``; with ``violations`` also ``(max|Φ|, max|Φ_q u − ν|)``."""
        kin = kinematics(q, u)
        _, a0 = self._forces(kin, t)
        batch = q.shape[:-2]
        if self.nc == 0:
            return ((a0.reshape(batch + (self.n, 6)), np.zeros(batch + (0,)))
                    + (((0.0, 0.0),) if violations else ()))
        c = self.constraints(kin, t)
        nb = a0.shape[0]
        udot = np.empty((nb, 6 * self.n))
        lam = np.empty((nb, self.nc))
        worst = np.zeros(2)
        ok = _schur_solve(a0, c.jac.reshape(nb, self.nc, -1),
                          c.phi.reshape(nb, -1), c.gamma.reshape(nb, -1), c.nu.reshape(nb, -1),
                          np.ascontiguousarray(u, dtype=float).reshape(nb, -1), self._row_cols,
                          *self._order, self._inv_mass, self._inv_inertia, 2.0 * self.alpha if stabilize else 0.0,
                          self.beta**2 if stabilize else 0.0, udot, lam, worst)
        if not ok:
            raise SingularConstraints("constraint Jacobian is rank deficient (a singular "
                                      "configuration of the joints)")
        udot, lam = udot.reshape(batch + (self.n, 6)), lam.reshape(batch + (self.nc,))
        if violations:
            return udot, lam, (float(worst[0]), float(worst[1]))
        return udot, lam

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
        kinetic-energy change with ``Φ_q u = ν`` (``S = Φ_q M⁻¹ Φ_qᵀ``). Both are one batched
        Schur-complement solve (the acceleration kernel with ``a0 = 0, γ = −Φ`` and
        ``a0 = u, γ = ν``, no stabilisation)."""
        if self.nc == 0:
            return np.zeros((self.n, 6)), u
        c = self.constraints(kinematics(q, u), t)
        m = 6 * self.n
        jac = np.ascontiguousarray(np.broadcast_to(c.jac.reshape(1, self.nc, m), (2, self.nc, m)))
        a0 = np.zeros((2, m))
        a0[1] = u.ravel()
        gamma = np.stack([-c.phi.ravel(), c.nu.ravel()])
        zeros = np.zeros((2, self.nc))
        out = np.empty((2, m))
        lam = np.empty((2, self.nc))
        ok = _schur_solve(a0, jac, zeros, gamma, zeros, np.zeros((2, m)), self._row_cols, *self._order,
                          self._inv_mass, self._inv_inertia, 0.0, 0.0, out, lam, np.zeros(2))
        if not ok:
            raise SingularConstraints("constraint Jacobian is rank deficient (a singular "
                                      "configuration of the joints)")
        return out[0].reshape(self.n, 6), out[1].reshape(self.n, 6)

    def projection_derivative(self, q, u, t, dx, du):
        """First-order changes of :meth:`projection`'s corrected state for changes ``dx``
        (k, n, 6) = ``(δr, δπ')`` (rotation in body axes) of the positions ``q`` (n, 7) and ``du``
        (k, n, 6) of the body-frame velocities ``u`` (n, 6), at a state on the constraints: the
        mass-orthogonal projections onto the linearised constraints

            dx − M⁻¹ Φ_qᵀ S⁻¹ Φ_q dx,      du − M⁻¹ Φ_qᵀ S⁻¹ (Φ_q du + ∂(Φ_q u − ν)/∂q · dx),

        (terms proportional to the constraint violation dropped); the directional derivative
        ``∂(Φ_q u − ν)/∂q · dx`` is a difference quotient (relative step 1e-7). One batched
        Schur-complement solve for all 2k columns."""
        k = dx.shape[0]
        if self.nc == 0 or k == 0:
            return dx, du
        m = 6 * self.n
        size = np.max(np.abs(dx).reshape(k, -1), axis=1)
        sigma = 1e-7 / np.where(size > 0, size, 1.0)
        moved = displaced(np.broadcast_to(q, (k,) + q.shape), sigma[:, None, None] * dx)
        ub = np.broadcast_to(u, (k + 1,) + u.shape)
        c = self.constraints(kinematics(np.concatenate([q[None], moved]), ub), t)
        residual = np.einsum("kij,j->ki", c.jac, u.ravel()) - c.nu
        rate = (residual[1:] - residual[:1]) / sigma[:, None]
        jac = np.ascontiguousarray(np.broadcast_to(c.jac[:1], (2 * k, self.nc, m)))
        a0 = np.concatenate([dx.reshape(k, m), du.reshape(k, m)])
        gamma = np.concatenate([np.zeros((k, self.nc)), -rate])
        zeros = np.zeros((2 * k, self.nc))
        out = np.empty((2 * k, m))
        ok = _schur_solve(a0, jac, zeros, gamma, zeros, np.zeros((2 * k, m)), self._row_cols,
                          *self._order, self._inv_mass, self._inv_inertia, 0.0, 0.0, out,
                          np.empty((2 * k, self.nc)), np.zeros(2))
        if not ok:
            raise SingularConstraints("constraint Jacobian is rank deficient (a singular "
                                      "configuration of the joints)")
        return out[:k].reshape(dx.shape), out[k:].reshape(du.shape)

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
        return float(kinetic + sum(e.energy(kin, t) for e in self.model.elements))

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
        batch of states (one leading axis; then arrays per state). Elements with
        ``batched = True`` and a ``report(kin, t) -> (energy, outputs)`` method are evaluated once."""
        kin = kinematics(q, u)
        wb = u[..., 3:]
        energy = 0.5 * np.sum(self.model.masses * np.sum(u[..., :3] ** 2, axis=-1), axis=-1)
        energy = energy + 0.5 * np.sum(wb * (self._inertia @ wb[..., None])[..., 0], axis=(-2, -1))
        out: dict = {}
        for e in self.model.elements:
            if hasattr(e, "report") and (not kin.batch or getattr(e, "batched", False)):
                v, o = e.report(kin, t)
            elif not kin.batch:
                v, o = e.energy(kin, t), e.outputs(kin, t)
            else:
                times = np.broadcast_to(np.asarray(t, dtype=float), kin.batch)
                parts = [(e.energy(kin.member(k), float(times[k])), e.outputs(kin.member(k), float(times[k])))
                         for k in range(kin.batch[0])]
                v = np.array([p[0] for p in parts])
                o = {key: np.array([p[1][key] for p in parts]) for key in (parts[0][1] if parts else {})}
            energy = energy + v
            out.update(o)
        if not kin.batch:
            return float(energy), {k: float(x) for k, x in out.items()}
        return energy, out


PIVOT_TOLERANCE = 1e-13
"""A Cholesky pivot of the Schur complement below this fraction of its diagonal entry means the
constraint Jacobian has lost rank."""


def _envelope_order(row_cols):
    """Row order and envelope of the Schur complement ``S = Φ_q M⁻¹ Φ_qᵀ``.

    Rows p and q couple (``S_pq ≠ 0``) only if they share a body block of columns. Reverse
    Cuthill–McKee numbering of that graph keeps the nonzeros of S near the diagonal; row a of the
    reordered S (constraint row ``order[a]``) has its first nonzero in column ``first[a] ≤ a``,
    and so does its Cholesky factor (the envelope is kept), which :func:`_schur_solve` uses to skip
    the zeros. Returns ``(order, first)``, int64 arrays of length nc."""
    nc = row_cols.shape[0]
    blocks = [set(int(c) for c in cols if c >= 0) for cols in row_cols]
    coupled = np.array([[bool(blocks[p] & blocks[q]) for q in range(nc)] for p in range(nc)],
                       dtype=bool).reshape(nc, nc)
    order = _reverse_cuthill_mckee(coupled)
    permuted = coupled[np.ix_(order, order)]
    first = np.array([np.flatnonzero(permuted[a, :a + 1])[0] for a in range(nc)], dtype=np.int64)
    return order, first


def _reverse_cuthill_mckee(coupled):
    """Reverse Cuthill–McKee numbering (int64) of the graph of a symmetric boolean matrix, the
    one ``scipy.sparse.csgraph.reverse_cuthill_mckee`` gives (same seeds and tie-breaks: each
    component from its lowest-degree row in ``argsort`` order, a self-coupling counting twice
    in the degree, every row's new neighbours by rising degree, stably), without importing
    SciPy's sparse modules at start-up. Set-up only; the loop is over constraint rows once."""
    nc = coupled.shape[0]
    neighbours = [np.flatnonzero(row) for row in coupled]
    degree = (coupled.sum(axis=1) + np.diagonal(coupled)).astype(np.int32)
    seeds = np.argsort(degree)
    rank = np.argsort(seeds)
    order = np.zeros(nc, dtype=np.int64)
    done = 0
    for z in range(nc):
        if seeds[z] < 0:
            continue
        order[done] = seeds[z]
        seeds[rank[seeds[z]]] = -1
        head, done = done, done + 1
        while head < done:
            found = done
            for j in neighbours[order[head]]:
                if seeds[rank[j]] >= 0:
                    seeds[rank[j]] = -1
                    order[done] = j
                    done += 1
            new = order[found:done]
            order[found:done] = new[np.argsort(degree[new], kind="stable")]
            head += 1
        if done == nc:
            break
    return order[::-1].copy()


@njit(**JIT)
def _schur_solve(a0, jac, phi, gamma, nu, u, row_cols, order, first, inv_mass, inv_inertia,
                 two_alpha, beta2, udot, lam, worst):
    """Constrained accelerations of B states through the Schur complement (module docstring).

    ``a0 = M⁻¹ g`` (B, 6n); ``jac`` (B, nc, 6n) with the nonzeros of row p in the two blocks of six
    columns starting at ``row_cols[p]`` (``-1``: none); ``u`` (B, 6n). With
    ``ν_e = Φ_q u − ν``, ``γ_s = γ − 2α ν_e − β² Φ`` (``two_alpha = 2α``, ``beta2 = β²``, 0 without
    stabilisation), ``S = Φ_q M⁻¹ Φ_qᵀ`` (sparse block products) in the row order ``order`` is
    factored by an envelope Cholesky (row a of S and of L start at column ``first[a]``,
    :func:`_envelope_order`) and ``S λ = Φ_q a0 − γ_s``, ``u̇ = a0 − M⁻¹ Φ_qᵀ λ``. Writes ``udot``,
    ``lam`` and ``worst = (max|Φ|, max|ν_e|)``; returns False if S is singular (a pivot below
    :data:`PIVOT_TOLERANCE` of its diagonal).
    """
    nc = jac.shape[1]
    jm = np.zeros((nc, 2, 6))
    schur = np.zeros((nc, nc))
    rhs = np.empty(nc)
    y = np.empty(nc)
    for b in range(a0.shape[0]):
        for p in range(nc):
            vel = -nu[b, p]
            proj = 0.0
            for h in range(2):
                c = row_cols[p, h]
                if c < 0:
                    continue
                body = c // 6
                for k in range(6):
                    vel += jac[b, p, c + k] * u[b, c + k]
                    proj += jac[b, p, c + k] * a0[b, c + k]
                for k in range(3):
                    jm[p, h, k] = inv_mass[body] * jac[b, p, c + k]
                    jm[p, h, 3 + k] = (inv_inertia[body, k, 0] * jac[b, p, c + 3]
                                       + inv_inertia[body, k, 1] * jac[b, p, c + 4]
                                       + inv_inertia[body, k, 2] * jac[b, p, c + 5])
            worst[0] = max(worst[0], abs(phi[b, p]))
            worst[1] = max(worst[1], abs(vel))
            rhs[p] = proj - (gamma[b, p] - two_alpha * vel - beta2 * phi[b, p])
        for a in range(nc):                     # S in the envelope, reordered rows
            p = order[a]
            for e in range(first[a], a + 1):
                q = order[e]
                total = 0.0
                for h in range(2):
                    c = row_cols[p, h]
                    if c < 0:
                        continue
                    for hq in range(2):
                        if row_cols[q, hq] == c:
                            for k in range(6):
                                total += jm[p, h, k] * jac[b, q, c + k]
                schur[a, e] = total
        for a in range(nc):                     # Cholesky S = L Lᵀ, L in the lower envelope
            diag = schur[a, a]
            for k in range(first[a], a):
                schur[a, a] -= schur[a, k] * schur[a, k]
            if not schur[a, a] > PIVOT_TOLERANCE * diag:
                return False
            schur[a, a] = np.sqrt(schur[a, a])
            for e in range(a + 1, nc):
                if first[e] > a:
                    continue
                for k in range(max(first[a], first[e]), a):
                    schur[e, a] -= schur[e, k] * schur[a, k]
                schur[e, a] /= schur[a, a]
        for a in range(nc):                     # L z = rhs (reordered)
            y[a] = rhs[order[a]]
            for k in range(first[a], a):
                y[a] -= schur[a, k] * y[k]
            y[a] /= schur[a, a]
        for a in range(nc - 1, -1, -1):         # Lᵀ λ = z
            for k in range(a + 1, nc):
                if first[k] <= a:
                    y[a] -= schur[k, a] * y[k]
            y[a] /= schur[a, a]
        for k in range(a0.shape[1]):
            udot[b, k] = a0[b, k]
        for a in range(nc):
            p = order[a]
            lam[b, p] = y[a]
            for h in range(2):
                c = row_cols[p, h]
                if c >= 0:
                    for k in range(6):
                        udot[b, c + k] -= jm[p, h, k] * y[a]
    return True


@njit(**JIT)
def _scatter_loads(rows, force, torque, loads):
    """``loads[b, rows[k]] += (force[b, k], torque[b, k])`` (repeated rows add up)."""
    for b in range(loads.shape[0]):
        for k in range(rows.shape[0]):
            for c in range(3):
                loads[b, rows[k], 0, c] += force[b, k, c]
                loads[b, rows[k], 1, c] += torque[b, k, c]


@njit(**JIT)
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


def _element_loads(element, kin: Kinematics, t):
    """Loads of one element at a state or a batch of states (one leading axis)."""
    if not kin.batch or getattr(element, "batched", False):
        return element.loads(kin, t)
    times = np.broadcast_to(np.asarray(t, dtype=float), kin.batch)
    parts = [element.loads(kin.member(k), float(times[k])) for k in range(kin.batch[0])]
    return np.stack([p[0] for p in parts]), np.stack([p[1] for p in parts])


def _coupled_pairs(element):
    """Body pairs whose states both enter the loads of an element (``coupled_pairs`` if the
    element declares it, else every pair of its bodies)."""
    pairs = getattr(element, "coupled_pairs", None)
    if pairs is not None:
        return np.asarray(pairs, dtype=int).reshape(-1, 2)
    b = np.unique(np.asarray(element.bodies))
    return np.array([(x, y) for x in b for y in b if x < y], dtype=int).reshape(-1, 2)


def _colors(model: Model):
    """Groups of bodies whose columns of ``∂u̇/∂(x, u)`` can be differenced together.

    Perturbing body c changes the loads on c and on the bodies coupled to it by force elements,
    and the constraints of c's joint cluster; the accelerations then change on the joint
    clusters of all those bodies, ``R(c)``. Bodies with disjoint ``R`` share a colour (greedy).
    Returns a tuple of ``(bodies, rows)``: the bodies of a colour and, per body, ``R(c)``.
    """
    n = model.n_bodies
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for s in model.joint_sets:
        for i, j in zip(s.body_i, s.body_j):
            if i >= 0 and j >= 0:
                parent[find(i)] = find(j)
    cluster = {}
    for b in range(n):
        cluster.setdefault(find(b), set()).add(b)
    neighbours = [{b} for b in range(n)]
    for e in model.elements:
        for i, j in _coupled_pairs(e):
            if i >= 0 and j >= 0:
                neighbours[i].add(j)
                neighbours[j].add(i)
    reach = [set().union(*(cluster[find(d)] for d in neighbours[c])) for c in range(n)]
    colors: list[tuple[list[int], set[int]]] = []
    for c in range(n):
        for members, used in colors:
            if not (reach[c] & used):
                members.append(c)
                used |= reach[c]
                break
        else:
            colors.append(([c], set(reach[c])))
    return tuple((np.array(m), {c: np.array(sorted(reach[c])) for c in m}) for m, _ in colors)


@functools.lru_cache(maxsize=32)
def equations(model: Model, alpha: float = BAUMGARTE, beta: float = BAUMGARTE) -> Equations:
    """Cached :class:`Equations` of a model (models hash by identity)."""
    return Equations(model, alpha, beta)


def initial_state(model: Model, t: float = 0.0) -> State:
    """The model's initial state as given (not assembled)."""
    return State(t, model.q0.copy(), model.u0.copy())
