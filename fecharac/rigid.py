r"""The unknowns of the Newton iteration: free nodal dofs, and rigid intermediate sleeves.

A load case prescribes the dofs of the inner part and the outer sleeve; the rest are free
(``assembler.free``). Without intermediate sleeves every free dof is an unknown
(:class:`FreeDofs`). With them (:class:`RigidSleeves`) the nodes on both bonded faces of a
sleeve move as one rigid body that carries no net load, and the unknowns are

.. math::

    y = [u_r;\ q_1; …; q_m], \qquad q_s = (δt_s,\ ρ_s δω_s) ,

``u_r`` the other free dofs (m), ``δt_s`` an increment of the sleeve's translation (m) and
``δω_s`` of its rotation (rad), scaled by the sleeve's radius of gyration about its centroid
``ρ_s = (mean |X_i − X̄|²)^{1/2}`` (m) so that every unknown is a length and every reduced
force a force (N). About the current state, node ``i`` of sleeve ``s`` at ``x_i`` moves by

.. math::

    δu_i = δt_s + δω_s × a_i , \qquad a_i = x_i − x̄_s ,

``x̄_s`` the sleeve nodes' current centroid: ``δu_free = P δy`` with ``P`` the identity on
``u_r`` and, on the sleeve's node rows, ``[I, −[a_i]_× / ρ_s]``. This is the reduction
``u = T q`` of the sleeve's nodes, built at the current positions.

Residual and tangent. ``r_y = Pᵀ r_free``: on ``u_r`` the nodal residual, and for a sleeve
``(Σ f_i, Σ a_i × f_i / ρ_s)``, its net force (N) and moment about its centroid (N·m, over
``ρ_s``), ``f_i`` the nodal forces the rubber exerts on it; both vanish at equilibrium. The
tangent is the Hessian of the energy in ``y``,

.. math::

    K_{yy} = Pᵀ K_{ff} P + \frac{1}{ρ_s²}\sum_i \big[\operatorname{sym}(f_i a_iᵀ) − (f_i·a_i) I\big]

on the rotation block of each sleeve (the second term is ``Σ f_i · ∂²x_i/∂ω²`` of the exact
rotation below; it keeps Newton quadratic at finite rotation), and ``K_yp = Pᵀ K_fp``.

Update. ``u_r += δu_r``; each sleeve's nodes move exactly rigidly,
``x_i ← x̄_s + δt_s + exp(δω_s) a_i`` (Rodrigues, ``scipy.spatial.transform``), the same
exact finite rotation as the outer sleeve's (:mod:`fecharac.loadcases`), so a sleeve stays
rigid at any rotation and its centroid moves by ``δt_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class FreeDofs:
    """Every free dof an unknown (no intermediate sleeve): the identity reduction.

    Parameters
    ----------
    free : global indices of the free dofs, ascending.
    """

    free: np.ndarray

    def residual(self, u: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``r_free`` (N) of the nodal residual ``r`` (n_dofs,) at ``u`` (n_dofs,)."""
        return r[self.free]

    def tangent(self, kff, kfp, u: np.ndarray, r: np.ndarray):
        """``K_ff``, ``K_fp`` unchanged."""
        return kff, kfp

    def advance(self, u: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """``u`` (n_dofs,, m) with the free dofs incremented by ``dy``; a new array."""
        u = u.copy()
        u[self.free] += dy
        return u

    def expand(self, u: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``P y`` over the free dofs: ``y`` itself."""
        return y

    def design_terms(self, u: np.ndarray, r: np.ndarray, velocity: np.ndarray):
        """No rigid member moves with the design: zero ``m`` (n_free,) and ``e`` (n_free,)."""
        return np.zeros(self.free.size), np.zeros(self.free.size)


@dataclass(frozen=True)
class RigidSleeves:
    """The reduction of the module docstring for the sleeves' node sets.

    Build with :meth:`build`. Attributes: ``free`` (global free dofs), ``reference`` (node
    coordinates (n_nodes, 3), m), ``sleeves`` (node indices of each sleeve), ``radii`` (ρ_s,
    m), ``keep`` (positions in ``free`` that are not sleeve dofs), ``slots`` (per sleeve, the
    positions in ``free`` of its nodes' dofs, (n_i, 3)).
    """

    free: np.ndarray
    reference: np.ndarray
    sleeves: tuple[np.ndarray, ...]
    radii: np.ndarray
    keep: np.ndarray
    slots: tuple[np.ndarray, ...]
    pattern: sp.csc_matrix | None = None

    @classmethod
    def build(cls, free: np.ndarray, reference: np.ndarray, sleeves: tuple[np.ndarray, ...],
              kff_pattern: sp.csc_matrix) -> "RigidSleeves":
        """For free dofs ``free``, nodes at ``reference`` (n_nodes, 3) (m), the sleeves'
        node sets (none of them prescribed) and the sparsity pattern of ``K_ff`` (its
        entries positive): ``K_yy`` is then always returned on the one pattern of
        ``|P|ᵀ K_ff |P|`` (a sparse product drops the entries that happen to cancel, and a
        changing pattern would make the factorisation analyse it again)."""
        slots = tuple(np.searchsorted(free, 3 * nodes[:, None] + np.arange(3)) for nodes in sleeves)
        for nodes, s in zip(sleeves, slots):
            if not np.array_equal(free[np.minimum(s, free.size - 1)],
                                  3 * nodes[:, None] + np.arange(3)):
                raise ValueError("a sleeve node is bonded to the inner part or the outer sleeve")
        is_sleeve = np.zeros(free.size, dtype=bool)
        for s in slots:
            is_sleeve[s.ravel()] = True
        radii = np.array([np.sqrt(np.mean(np.sum((reference[n] - reference[n].mean(axis=0))**2,
                                                 axis=1))) for n in sleeves])
        out = cls(free, reference, tuple(sleeves), radii, np.flatnonzero(~is_sleeve), slots)
        structural = abs(out.basis(np.ones(3 * reference.shape[0])))
        structural.data[:] = 1.0
        pattern = (structural.T @ kff_pattern @ structural).tocsc()
        pattern.sort_indices()
        return cls(free, reference, tuple(sleeves), radii, out.keep, slots, pattern)

    @property
    def n_unknowns(self) -> int:
        return self.keep.size + 6 * len(self.sleeves)

    def _arms(self, u: np.ndarray):
        """Per sleeve, the arms ``a_i = x_i − x̄`` (n_i, 3) (m) and the centroid ``x̄`` (3,)."""
        out = []
        for nodes in self.sleeves:
            x = self.reference[nodes] + u.reshape(-1, 3)[nodes]
            centroid = x.mean(axis=0)
            out.append((x - centroid, centroid))
        return out

    def basis(self, u: np.ndarray) -> sp.csr_matrix:
        """``P`` (n_free, n_unknowns) at displacement ``u`` (n_dofs,) (m)."""
        rows, cols, vals = [self.keep], [np.arange(self.keep.size)], [np.ones(self.keep.size)]
        for s, ((arms, _), slot, rho) in enumerate(zip(self._arms(u), self.slots, self.radii)):
            first = self.keep.size + 6 * s
            n = arms.shape[0]
            skew = -_skew(arms) / rho                       # (n, 3, 3): δu = skew · (ρ δω)
            block = np.concatenate([np.broadcast_to(np.eye(3), (n, 3, 3)), skew], axis=2)
            rows.append(np.repeat(slot.ravel(), 6))
            cols.append(np.tile(first + np.arange(6), 3 * n))
            vals.append(block.ravel())
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(self.free.size, self.n_unknowns))

    def residual(self, u: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``r_y = Pᵀ r_free`` (N) at ``u`` (n_dofs,) with nodal residual ``r`` (n_dofs,)."""
        return self.basis(u).T @ r[self.free]

    def tangent(self, kff, kfp, u: np.ndarray, r: np.ndarray):
        """``K_yy`` (CSC) and ``K_yp`` (CSR) of the module docstring."""
        P = self.basis(u)
        f = r.reshape(-1, 3)
        rows, cols, vals = [], [], []
        for s, ((arms, _), nodes, rho) in enumerate(zip(self._arms(u), self.sleeves, self.radii)):
            fa = f[nodes].T @ arms                            # Σ f_i a_iᵀ
            geometric = (0.5 * (fa + fa.T) - np.trace(fa) * np.eye(3)) / rho**2
            first = self.keep.size + 6 * s + 3
            i, j = np.meshgrid(first + np.arange(3), first + np.arange(3), indexing="ij")
            rows.append(i.ravel())
            cols.append(j.ravel())
            vals.append(geometric.ravel())
        G = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.n_unknowns,) * 2)
        kyy = self._on_pattern((P.T @ kff @ P).tocsc(), G)
        return kyy, (P.T @ kfp).tocsr()

    def _on_pattern(self, *parts: sp.csc_matrix) -> sp.csc_matrix:
        """The sum of ``parts`` stored on :attr:`pattern` (each part's entries lie in it)."""
        data = np.zeros(self.pattern.nnz)
        for part in parts:
            part.sum_duplicates()                          # canonical: sorted, no duplicates
            data[_slots(self.pattern.indptr, self.pattern.indices, part.indptr,
                        part.indices)] += part.data
        out = sp.csc_matrix((data, self.pattern.indices, self.pattern.indptr),
                            shape=self.pattern.shape)
        out.has_sorted_indices = True
        return out

    def advance(self, u: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """``u`` (n_dofs,, m) after the increment ``dy`` of the unknowns (exact rigid update)."""
        u = u.copy()
        u[self.free[self.keep]] += dy[:self.keep.size]
        nodal = u.reshape(-1, 3)
        for s, ((arms, centroid), nodes, rho) in enumerate(zip(self._arms(u), self.sleeves,
                                                               self.radii)):
            q = dy[self.keep.size + 6 * s: self.keep.size + 6 * s + 6]
            R = Rotation.from_rotvec(q[3:] / rho).as_matrix()
            nodal[nodes] = centroid + q[:3] + arms @ R.T - self.reference[nodes]
        return u

    def expand(self, u: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``P y`` (n_free,): a vector of the unknowns (an adjoint) over the free dofs at ``u``."""
        return self.basis(u) @ y

    def design_terms(self, u: np.ndarray, r: np.ndarray, velocity: np.ndarray):
        """What the sleeves add to a design derivative when the nodes move with ``velocity``
        ``V = dX/dθ`` (n_nodes, 3), at the state ``u`` with nodal residual ``r`` (n_dofs,):
        ``(m, e)`` of :mod:`fecharac.derivatives`. At a fixed rigid motion ``(t_s, R_s)`` a
        sleeve node sits at ``x_i = X̄_s + t_s + R_s (X_i − X̄_s)``, so its displacement changes
        by ``m_i = (R_s − I)(V_i − V̄_s)`` (m per unit of θ; ``m`` over the free dofs, zero off
        the sleeves) and its arm by ``a_i' = R_s (V_i − V̄_s)``: the reduced residual's moment
        row ``Σ a_i × f_i / ρ_s`` changes by ``e = Σ a_i' × f_i / ρ_s`` (N per unit of θ;
        ``e`` (n_unknowns,), on the sleeves' rotation rows; the change of ``ρ_s`` multiplies the
        sleeve's net moment, zero at equilibrium)."""
        m, e = np.zeros(self.free.size), np.zeros(self.n_unknowns)
        f = r.reshape(-1, 3)
        for s, ((R, _), nodes, slot, rho) in enumerate(zip(self.rigid_motion(u), self.sleeves,
                                                           self.slots, self.radii)):
            relative = velocity[nodes] - velocity[nodes].mean(axis=0)
            m[slot] = relative @ (R - np.eye(3)).T
            first = self.keep.size + 6 * s + 3
            e[first:first + 3] = np.cross(relative @ R.T, f[nodes]).sum(axis=0) / rho
        return m, e

    def rigid_motion(self, u: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per sleeve, its rotation ``R`` (3, 3) and the displacement of its centroid (3,) (m)
        at ``u`` (n_dofs,): the best fit ``x_i − x̄ = R (X_i − X̄)`` (exact for a rigid motion)."""
        out = []
        for (arms, centroid), nodes in zip(self._arms(u), self.sleeves):
            X = self.reference[nodes]
            Xbar = X.mean(axis=0)
            U, _, Vt = np.linalg.svd(arms.T @ (X - Xbar))
            out.append((U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt, centroid - Xbar))
        return out


@njit(cache=True, nogil=True)
def _slots(indptr, indices, part_indptr, part_indices):
    """Position in a compressed pattern (``indptr``, sorted ``indices``) of every entry of a part
    with the same layout and sorted indices whose entries lie in the pattern: one merge per
    column."""
    out = np.empty(part_indices.size, dtype=np.int64)
    for j in range(indptr.size - 1):
        k = indptr[j]
        for p in range(part_indptr[j], part_indptr[j + 1]):
            while k < indptr[j + 1] and indices[k] < part_indices[p]:
                k += 1
            if k == indptr[j + 1] or indices[k] != part_indices[p]:
                raise ValueError("an entry outside the pattern")
            out[p] = k
    return out


def _skew(a: np.ndarray) -> np.ndarray:
    """``[a]_×`` (n, 3, 3) of vectors ``a`` (n, 3): ``[a]_× b = a × b``."""
    z = np.zeros(a.shape[0])
    return np.stack([np.stack([z, -a[:, 2], a[:, 1]], axis=1),
                     np.stack([a[:, 2], z, -a[:, 0]], axis=1),
                     np.stack([-a[:, 1], a[:, 0], z], axis=1)], axis=1)
