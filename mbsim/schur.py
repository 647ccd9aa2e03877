"""The Schur-complement solve of the constrained accelerations (:mod:`mbsim.dynamics`).

``(Φ_q M⁻¹ Φ_qᵀ) λ = Φ_q M⁻¹ g − γ_s``, ``u̇ = M⁻¹ g − M⁻¹ Φ_qᵀ λ``, batched over states, with the
sparse block structure of Φ_q (each row touches at most two bodies) and an envelope Cholesky
factor in reverse Cuthill–McKee row order. Set-up (:func:`envelope_order`) once per model; the
solve (:func:`schur_solve`) compiled.
"""

from __future__ import annotations

import numpy as np

from mbsim.kernels.compiled import entry, inner


PIVOT_TOLERANCE = 1e-13
"""A Cholesky pivot of the Schur complement below this fraction of its diagonal entry means the
constraint Jacobian has lost rank."""


def envelope_order(row_cols):
    """Row order, envelope and sparsity plan of the Schur complement ``S = Φ_q M⁻¹ Φ_qᵀ``.

    Rows p and q couple (``S_pq ≠ 0``) only if they share a body block of columns. Reverse
    Cuthill–McKee numbering of that graph keeps the nonzeros of S near the diagonal; row a of the
    reordered S (constraint row ``order[a]``) has its first nonzero in column ``first[a] ≤ a``,
    and so does its Cholesky factor (the envelope is kept), which :func:`schur_solve` uses to skip
    the zeros. Returns ``(order, first, products, below_start, below)``, int64 arrays:

    * ``products`` (P, 6): one row ``(a, e, p, h, q, hq)`` per body shared by the rows
      ``p = order[a]`` and ``q = order[e]`` of an envelope entry ``(a, e)``, ``e ≤ a`` (the
      ``h``-th block of row p, the ``hq``-th of row q), so that ``S_ae`` is the sum of its
      products;
    * ``below[below_start[a]:below_start[a + 1]]``: the rows ``e > a`` whose envelope holds
      column a (``first[e] ≤ a``), rising: the column of the factor below the diagonal."""
    nc = row_cols.shape[0]
    cols = np.asarray(row_cols, dtype=np.int64).reshape(nc, 2)
    # shared[p, q, h, hq]: block h of row p is block hq of row q (the ground, -1, is no block)
    shared = (cols[:, None, :, None] == cols[None, :, None, :]) & (cols[:, None, :, None] >= 0)
    coupled = shared.any(axis=(2, 3))
    order = reverse_cuthill_mckee(coupled)
    permuted = coupled[np.ix_(order, order)]
    first = (np.argmax(permuted, axis=1) if nc else np.zeros(0)).astype(np.int64)   # (diagonal: coupled)
    rows = np.arange(nc)
    envelope = (rows[None, :] >= first[:, None]) & (rows[None, :] <= rows[:, None])   # [a, e]
    a, e, h, hq = np.nonzero(envelope[:, :, None, None] & shared[np.ix_(order, order)])
    products = np.column_stack([a, e, order[a], h, order[e], hq]).astype(np.int64).reshape(-1, 6)
    below_a, below_e = np.nonzero((rows[None, :] > rows[:, None]) & (first[None, :] <= rows[:, None]))
    below_start = np.concatenate([[0], np.cumsum(np.bincount(below_a, minlength=nc))]).astype(np.int64)
    return order, first, products, below_start, below_e.astype(np.int64)


def reverse_cuthill_mckee(coupled):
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


@inner
def _row_times(jac, b, p, row_cols, x, start):
    """``start`` plus row p of state b's Φ_q (its two blocks in ``jac``, :func:`schur_solve`)
    times ``x[b]`` (a 6n-vector), summed in column order."""
    total = start
    for h in range(2):
        c = row_cols[p, h]
        if c < 0:
            continue
        for k in range(6):
            total += jac[b, p, 6 * h + k] * x[b, c + k]
    return total


@inner
def _weighted_rows(jac, b, row_cols, inv_mass, inv_inertia, jm):
    """``jm[p, h] = M⁻¹`` times the 6 entries of constraint row ``p`` on its ``h``-th body
    (``jac[b, p, 6h:6h + 6]``, the body of ``row_cols[p, h]``; ``M⁻¹`` = 1/m and the inverse
    body-axis inertia), for state ``b``."""
    for p in range(jac.shape[1]):
        for h in range(2):
            c = row_cols[p, h]
            if c < 0:
                continue
            body = c // 6
            for k in range(3):
                jm[p, h, k] = inv_mass[body] * jac[b, p, 6 * h + k]
                jm[p, h, 3 + k] = (inv_inertia[body, k, 0] * jac[b, p, 6 * h + 3]
                                   + inv_inertia[body, k, 1] * jac[b, p, 6 * h + 4]
                                   + inv_inertia[body, k, 2] * jac[b, p, 6 * h + 5])


@entry("b1(f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], i8[:, "
       "::1], i8[::1], i8[::1], i8[:, ::1], i8[::1], i8[::1], f8[::1], f8[:, :, ::1], f8, f8, "
       "f8[:, ::1], f8[:, ::1], f8[::1])")
def schur_solve(a0, jac, phi, gamma, nu, u, row_cols, order, first, products, below_start, below,
                inv_mass, inv_inertia, two_alpha, beta2, udot, lam, worst):
    """Constrained accelerations of B states through the Schur complement (module docstring).

    ``a0 = M⁻¹ g`` (B, 6n); ``jac`` (B, nc, 12) the two blocks of six of each row p of Φ_q
    (:meth:`mbsim.joints.types.JointTable.block_terms`), on the columns starting at
    ``row_cols[p]`` of the 6n (``-1``: the ground, not read); ``u`` (B, 6n). With
    ``ν_e = Φ_q u − ν``, ``γ_s = γ − 2α ν_e − β² Φ`` (``two_alpha = 2α``, ``beta2 = β²``, 0 without
    stabilisation), ``S = Φ_q M⁻¹ Φ_qᵀ`` (sparse block products) in the row order ``order`` is
    factored by an envelope Cholesky (row a of S and of L start at column ``first[a]``; S from
    its block ``products``, the factor's columns from ``below``: :func:`envelope_order`) and ``S λ = Φ_q a0 − γ_s``, ``u̇ = a0 − M⁻¹ Φ_qᵀ λ``. Writes ``udot``,
    ``lam`` and ``worst = (max|Φ|, max|ν_e|)``; returns False if S is singular (a pivot below
    :data:`PIVOT_TOLERANCE` of its diagonal).
    """
    nc = jac.shape[1]
    return _schur_solve(a0, jac, phi, gamma, nu, u, row_cols, order, first, products, below_start,
                        below, inv_mass, inv_inertia, two_alpha, beta2, udot, lam, worst,
                        np.empty((0, nc, nc)))


@inner
def _schur_solve(a0, jac, phi, gamma, nu, u, row_cols, order, first, products, below_start, below,
                 inv_mass, inv_inertia, two_alpha, beta2, udot, lam, worst, factors):
    """:func:`schur_solve` (its arguments), inside other kernels; also keeps each state's
    envelope factor in ``factors`` (B, nc, nc; zero outside the envelope), unless it has no
    rows."""
    nc = jac.shape[1]
    jm = np.zeros((nc, 2, 6))
    schur = np.zeros((nc, nc))
    rhs = np.empty(nc)
    y = np.empty(nc)
    for b in range(a0.shape[0]):
        _weighted_rows(jac, b, row_cols, inv_mass, inv_inertia, jm)
        for p in range(nc):
            vel = _row_times(jac, b, p, row_cols, u, -nu[b, p])
            proj = _row_times(jac, b, p, row_cols, a0, 0.0)
            worst[0] = max(worst[0], abs(phi[b, p]))
            worst[1] = max(worst[1], abs(vel))
            rhs[p] = proj - (gamma[b, p] - two_alpha * vel - beta2 * phi[b, p])
        if not _factor(jac, b, jm, first, products, below_start, below, schur):
            return False
        if factors.shape[0]:
            factors[b, :, :] = schur
        for a in range(nc):
            y[a] = rhs[order[a]]
        _substitute(schur, first, y)
        for a in range(nc):
            lam[b, order[a]] = y[a]
        _constrained(a0[b], jm, order, row_cols, y, udot[b])
    return True


@inner
def _constrained(a0, jm, order, row_cols, y, out):
    """``out = a0 − M⁻¹ Φ_qᵀ λ`` (6n) with ``λ`` = ``y`` in the row order ``order`` and ``jm``
    the rows of ``Φ_q M⁻¹`` (:func:`_weighted_rows`)."""
    for k in range(a0.shape[0]):
        out[k] = a0[k]
    for a in range(y.shape[0]):
        p = order[a]
        for h in range(2):
            c = row_cols[p, h]
            if c >= 0:
                for k in range(6):
                    out[c + k] -= jm[p, h, k] * y[a]


@inner
def _factor(jac, b, jm, first, products, below_start, below, schur):
    """``S = Φ_q M⁻¹ Φ_qᵀ`` of state b in the envelope, rows reordered (``jm`` = the rows of
    ``Φ_q M⁻¹``; the block ``products`` of :func:`envelope_order`), factored in place as
    ``S = L Lᵀ`` (L in the lower envelope of ``schur``); False if a pivot falls below
    :data:`PIVOT_TOLERANCE` of its diagonal."""
    nc = jac.shape[1]
    for a in range(nc):
        for e in range(first[a], a + 1):
            schur[a, e] = 0.0
    for k in range(products.shape[0]):      # S in the envelope, reordered rows
        a, e, p, h, q, hq = (products[k, 0], products[k, 1], products[k, 2], products[k, 3],
                             products[k, 4], products[k, 5])
        total = 0.0
        for i in range(6):
            total += jm[p, h, i] * jac[b, q, 6 * hq + i]
        schur[a, e] += total
    for a in range(nc):                     # Cholesky S = L Lᵀ, L in the lower envelope
        diag = schur[a, a]
        for k in range(first[a], a):
            schur[a, a] -= schur[a, k] * schur[a, k]
        if not schur[a, a] > PIVOT_TOLERANCE * diag:
            return False
        schur[a, a] = np.sqrt(schur[a, a])
        for j in range(below_start[a], below_start[a + 1]):
            e = below[j]
            for k in range(max(first[a], first[e]), a):
                schur[e, a] -= schur[e, k] * schur[a, k]
            schur[e, a] /= schur[a, a]
    return True


@inner
def _substitute(schur, first, y):
    """``y ← S⁻¹ y`` (reordered rows) with the envelope factor of :func:`_factor`."""
    nc = y.shape[0]
    for a in range(nc):                     # L z = y
        for k in range(first[a], a):
            y[a] -= schur[a, k] * y[k]
        y[a] /= schur[a, a]
    for a in range(nc - 1, -1, -1):         # Lᵀ λ = z, by columns of Lᵀ (rows of L)
        y[a] /= schur[a, a]
        for k in range(first[a], a):
            y[k] -= schur[a, k] * y[a]


@entry("void(f8[:, :, ::1], f8[:, ::1], f8[:, ::1], i8[:, ::1], f8[:, ::1])")
def velocity_residuals(jac, nu, u, row_cols, out):
    """``ν_e = Φ_q u − ν`` (B, nc) of B states (``jac`` (B, nc, 12) as in :func:`schur_solve`,
    ``u`` (B, 6n)), summed as :func:`schur_solve` sums it."""
    for b in range(jac.shape[0]):
        for p in range(jac.shape[1]):
            out[b, p] = _row_times(jac, b, p, row_cols, u, -nu[b, p])


@entry("b1(f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], i8[:, ::1], i8[::1], i8[::1], "
       "i8[:, ::1], i8[::1], i8[::1], f8[::1], f8[:, :, ::1], f8[:, :, ::1])")
def schur_project(a0, gamma, jac, row_cols, order, first, products, below_start, below, inv_mass,
                  inv_inertia, out):
    """``out[b, r] = a0[b, r] − M⁻¹ Φ_qᵀ S⁻¹ (Φ_q a0[b, r] − γ[b, r])`` for the R right-hand
    sides ``a0`` (B, R, 6n) and ``gamma`` (B, R, nc) of each of B states (``jac`` (B, nc, 12) as
    in :func:`schur_solve`): the response constrained to ``Φ_q out = γ`` (γ = 0: to extra
    accelerations), S factored once per state. Returns False if S is singular."""
    nc = jac.shape[1]
    jm = np.zeros((nc, 2, 6))
    schur = np.zeros((nc, nc))
    y = np.empty(nc)
    for b in range(a0.shape[0]):
        _weighted_rows(jac, b, row_cols, inv_mass, inv_inertia, jm)
        if not _factor(jac, b, jm, first, products, below_start, below, schur):
            return False
        for r in range(a0.shape[1]):
            rows = a0[:, r]
            for a in range(nc):
                p = order[a]
                y[a] = _row_times(jac, b, p, row_cols, rows, 0.0) - gamma[b, r, p]
            _substitute(schur, first, y)
            _constrained(a0[b, r], jm, order, row_cols, y, out[b, r])
    return True
