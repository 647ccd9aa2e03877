r"""Compiled (numba) element kernels of the condensed mixed hexahedron (:mod:`fecharac.mixed`).

The hot path of a Newton iteration, per quadrature point and fused with the element
integration so that no per-point tensor is stored for the whole mesh:

* :func:`deformation_gradients` — ``F = I + Σ_a u_a ⊗ ∇_X N_a`` and ``J = det F``;
* :func:`isochoric_invariants` — ``Ī₁ = J^(−2/3) I₁``, ``Ī₂ = J^(−4/3) I₂`` from F, for the
  polynomial family's ``W_a = ∂W/∂X_a``, ``W_ab`` (evaluated by the law in NumPy);
* :func:`polynomial_element_forces` — the residual ``r_e = Σ_q (P̄ + p_e J G) ∇_X N dV``;
* :func:`polynomial_element_matrices` — the condensed ``K_e``, the chain rule of
  :mod:`fecharac.materials` from ``W_a``, ``W_ab`` to ``Ā`` done point by point;
* :func:`tangent_element_matrices` — the same ``K_e`` from a tangent ``Ā`` given per point
  (laws without a compiled chain rule: Ogden).

Per point the 81 entries ``A[i,J,k,L] = Ā + p_e ∂²J/∂F∂F`` (Pa) are built in a scratch array
and contracted with the shape-function gradients ``n_a = ∇_X N_a`` (1/m):
``K_e[3a+i, 3b+k] += dV Σ_JL n_aJ A[i,J,k,L] n_bL`` for ``b ≥ a`` only (``A`` has the major
symmetry, so ``K_e`` is symmetric); after the points the rank-one bulk term
``(U''(J̄_e)/V_e) g_e ⊗ g_e``, ``g_e = Σ_q J G n dV``, is added and the lower triangle mirrored.

Layouts as in :mod:`fecharac.mixed`: F (n_el, n_qp, 3, 3), J and dV (n_el, n_qp), gradients
(n_el, n_qp, 8, 3), element vectors (n_el, 8, 3) in N, matrices (n_el, 24, 24) in N/m,
local dof ``3 a + i``. ``W_a`` is passed as (n_el, n_qp, 2) for (Ī₁, Ī₂) and ``W_ab`` as
(n_el, n_qp, 3) = (W₁₁, W₁₂, W₂₂), in Pa. Every function uses ``cache=True`` and ``nogil``,
no ``fastmath`` and no ``parallel`` (the pipeline runs one process per core): the results equal
the NumPy formulation to round-off.
"""

from __future__ import annotations

import numpy as np
from numba import njit

JIT = dict(cache=True, nogil=True)
"""Options of every compiled function of this module."""

M1, M2 = 2.0 / 3.0, 4.0 / 3.0
"""Exponents ``m_a`` of ``X_a = J^(−m_a) I_a`` for I₁ and I₂."""


@njit(**JIT)
def _kinematics(f, jac, G, C, b):
    """``G = F^(−T) = cof F / J``, ``C = FᵀF``, ``b = F Fᵀ`` into the given 3 × 3 arrays."""
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            G[i, j] = (f[i1, j1] * f[i2, j2] - f[i1, j2] * f[i2, j1]) / jac
            C[i, j] = f[0, i] * f[0, j] + f[1, i] * f[1, j] + f[2, i] * f[2, j]
            b[i, j] = f[i, 0] * f[j, 0] + f[i, 1] * f[j, 1] + f[i, 2] * f[j, 2]


@njit(**JIT)
def _invariants(f, C):
    """``I₁ = F:F`` and ``I₂ = ½(I₁² − C:C)``."""
    i1 = 0.0
    cc = 0.0
    for i in range(3):
        for j in range(3):
            i1 += f[i, j] * f[i, j]
            cc += C[i, j] * C[i, j]
    return i1, 0.5 * (i1 * i1 - cc)


@njit(**JIT)
def _scalar_gradients(f, jac, G, C, i1, i2, dX1, dX2):
    """``∂X_a/∂F = J^(−m_a)(∂I_a/∂F − m_a I_a G)`` with ``∂I₁/∂F = 2F``,
    ``∂I₂/∂F = 2(I₁F − FC)``; returns the scales ``J^(−m_a)``."""
    s1 = jac ** (-M1)
    s2 = jac ** (-M2)
    for i in range(3):
        for j in range(3):
            fc = f[i, 0] * C[0, j] + f[i, 1] * C[1, j] + f[i, 2] * C[2, j]
            dX1[i, j] = s1 * (2.0 * f[i, j] - M1 * i1 * G[i, j])
            dX2[i, j] = s2 * (2.0 * (i1 * f[i, j] - fc) - M2 * i2 * G[i, j])
    return s1, s2


@njit(**JIT)
def deformation_gradients(u, elements, grad):
    """``F_iJ = δ_iJ + Σ_a u_{a i} ∂N_a/∂X_J`` (n_el, n_qp, 3, 3) and ``J = det F`` (n_el, n_qp)
    from nodal displacements u (n_nodes, 3) in m and the element nodes (n_el, 8)."""
    n_el, n_qp = grad.shape[0], grad.shape[1]
    F = np.empty((n_el, n_qp, 3, 3))
    J = np.empty((n_el, n_qp))
    ue = np.empty((8, 3))
    for e in range(n_el):
        for a in range(8):
            for i in range(3):
                ue[a, i] = u[elements[e, a], i]
        for q in range(n_qp):
            f, n = F[e, q], grad[e, q]
            for i in range(3):
                for j in range(3):
                    h = 0.0
                    for a in range(8):
                        h += ue[a, i] * n[a, j]
                    f[i, j] = h + (1.0 if i == j else 0.0)
            J[e, q] = (f[0, 0] * (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1])
                       - f[0, 1] * (f[1, 0] * f[2, 2] - f[1, 2] * f[2, 0])
                       + f[0, 2] * (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]))
    return F, J


@njit(**JIT)
def isochoric_invariants(F, J):
    """``(Ī₁, Ī₂)`` at every point, (2, n_el, n_qp), from F (n_el, n_qp, 3, 3) and J."""
    n_el, n_qp = J.shape
    out = np.empty((2, n_el, n_qp))
    C = np.empty((3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            f = F[e, q]
            for i in range(3):
                for j in range(3):
                    C[i, j] = f[0, i] * f[0, j] + f[1, i] * f[1, j] + f[2, i] * f[2, j]
            i1, i2 = _invariants(f, C)
            out[0, e, q] = J[e, q] ** (-M1) * i1
            out[1, e, q] = J[e, q] ** (-M2) * i2
    return out


@njit(**JIT)
def polynomial_element_forces(F, J, grad, dV, pressure, dW):
    """``r_e[a, i] = Σ_q (P̄ + p_e J G)_iJ n_aJ dV`` (N), (n_el, 8, 3), with
    ``P̄ = Σ_a W_a ∂X_a/∂F``; ``pressure`` p_e (Pa), (n_el,)."""
    n_el, n_qp = J.shape
    out = np.zeros((n_el, 8, 3))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dX1, dX2, T = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            f, jac, n = F[e, q], J[e, q], grad[e, q]
            _kinematics(f, jac, G, C, b)
            i1, i2 = _invariants(f, C)
            _scalar_gradients(f, jac, G, C, i1, i2, dX1, dX2)
            pj = pressure[e] * jac
            for i in range(3):
                for j in range(3):
                    T[i, j] = dV[e, q] * (dW[e, q, 0] * dX1[i, j] + dW[e, q, 1] * dX2[i, j]
                                          + pj * G[i, j])
            for a in range(8):
                for i in range(3):
                    out[e, a, i] += T[i, 0] * n[a, 0] + T[i, 1] * n[a, 1] + T[i, 2] * n[a, 2]
    return out


@njit(**JIT)
def _polynomial_tangent(f, jac, G, C, b, dW, d2W, pj, dX1, dX2, lin, A):
    """``A = Ā + p_e ∂²J/∂F∂F`` (Pa) at one point; ``pj`` = p_e J.

    With ``c_a = W_a J^(−m_a)`` (see :class:`fecharac.materials._IsochoricLaw`)
    ``Ā = Σ c_a ∂²I_a/∂F² − (l ⊗ G + G ⊗ l) + (Σ c_a m_a² I_a) G ⊗ G + (Σ c_a m_a I_a) G ⊙ G
    + Σ W_ab ∂X_a/∂F ⊗ ∂X_b/∂F``, ``l = Σ c_a m_a ∂I_a/∂F``, ``∂²I₁/∂F² = 2 δ_ik δ_JL``,
    ``∂²I₂/∂F² = 4 F ⊗ F + 2 I₁ δ_ik δ_JL − 2(δ_ik C_JL + F_iL F_kJ + b_ik δ_JL)``, and
    ``∂²J/∂F∂F = J (G ⊗ G − G ⊙ G)``.
    """
    i1, i2 = _invariants(f, C)
    s1, s2 = _scalar_gradients(f, jac, G, C, i1, i2, dX1, dX2)
    c1, c2 = dW[0] * s1, dW[1] * s2
    for i in range(3):
        for j in range(3):
            fc = f[i, 0] * C[0, j] + f[i, 1] * C[1, j] + f[i, 2] * C[2, j]
            lin[i, j] = c1 * M1 * 2.0 * f[i, j] + c2 * M2 * 2.0 * (i1 * f[i, j] - fc)
    gg = c1 * M1 * M1 * i1 + c2 * M2 * M2 * i2 + pj          # G ⊗ G
    cross = c1 * M1 * i1 + c2 * M2 * i2 - pj                  # G ⊙ G
    diagonal = 2.0 * c1 + 2.0 * c2 * i1                       # δ_ik δ_JL
    w11, w12, w22 = d2W[0], d2W[1], d2W[2]
    for i in range(3):
        for j in range(3):
            for k in range(3):
                for m in range(3):
                    a = (4.0 * c2 * f[i, j] * f[k, m] - 2.0 * c2 * f[i, m] * f[k, j]
                         - lin[i, j] * G[k, m] - G[i, j] * lin[k, m]
                         + gg * G[i, j] * G[k, m] + cross * G[i, m] * G[k, j]
                         + w11 * dX1[i, j] * dX1[k, m] + w22 * dX2[i, j] * dX2[k, m]
                         + w12 * (dX1[i, j] * dX2[k, m] + dX2[i, j] * dX1[k, m]))
                    if i == k:
                        a -= 2.0 * c2 * C[j, m]
                        if j == m:
                            a += diagonal
                    if j == m:
                        a -= 2.0 * c2 * b[i, k]
                    A[i, j, k, m] = a


@njit(**JIT)
def _add_point(Ke, g, A, n, G, jac, dv, T):
    """``K_e[3a+i, 3b+k] += dV Σ_JL n_aJ A[i,J,k,L] n_bL`` (b ≥ a), ``g_e += J G n dV``."""
    for a in range(8):
        for i in range(3):
            for k in range(3):
                for m in range(3):
                    T[i, k, m] = dv * (n[a, 0] * A[i, 0, k, m] + n[a, 1] * A[i, 1, k, m]
                                       + n[a, 2] * A[i, 2, k, m])
        for bb in range(a, 8):
            for i in range(3):
                for k in range(3):
                    Ke[3 * a + i, 3 * bb + k] += (T[i, k, 0] * n[bb, 0] + T[i, k, 1] * n[bb, 1]
                                                  + T[i, k, 2] * n[bb, 2])
        for i in range(3):
            g[3 * a + i] += jac * dv * (G[i, 0] * n[a, 0] + G[i, 1] * n[a, 1] + G[i, 2] * n[a, 2])


@njit(**JIT)
def _finish(Ke, g, bulk):
    """Add ``bulk · g ⊗ g`` to the upper triangle and mirror it into the lower one."""
    for r in range(24):
        for c in range(r, 24):
            v = Ke[r, c] + bulk * g[r] * g[c]
            Ke[r, c] = v
            Ke[c, r] = v


@njit(**JIT)
def polynomial_element_matrices(F, J, grad, dV, pressure, bulk, dW, d2W):
    """Condensed ``K_e`` (N/m), (n_el, 24, 24), of a polynomial-family law from its
    ``W_a`` (n_el, n_qp, 2) and ``W_ab`` (n_el, n_qp, 3); ``pressure`` p_e (Pa) and
    ``bulk`` = U''(J̄_e)/V_e (Pa/m³), both (n_el,)."""
    n_el, n_qp = J.shape
    K = np.zeros((n_el, 24, 24))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dX1, dX2, lin = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    A, T, g = np.empty((3, 3, 3, 3)), np.empty((3, 3, 3)), np.empty(24)
    for e in range(n_el):
        g[:] = 0.0
        for q in range(n_qp):
            f, jac = F[e, q], J[e, q]
            _kinematics(f, jac, G, C, b)
            _polynomial_tangent(f, jac, G, C, b, dW[e, q], d2W[e, q], pressure[e] * jac,
                                dX1, dX2, lin, A)
            _add_point(K[e], g, A, grad[e, q], G, jac, dV[e, q], T)
        _finish(K[e], g, bulk[e])
    return K


@njit(**JIT)
def tangent_element_matrices(F, J, grad, dV, pressure, bulk, tangent):
    """Condensed ``K_e`` (N/m), (n_el, 24, 24), from the isochoric tangent ``Ā`` (Pa) given
    per point as (n_el, n_qp, 3, 3, 3, 3) [i, J, k, L]; other arguments as
    :func:`polynomial_element_matrices`."""
    n_el, n_qp = J.shape
    K = np.zeros((n_el, 24, 24))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    A, T, g = np.empty((3, 3, 3, 3)), np.empty((3, 3, 3)), np.empty(24)
    for e in range(n_el):
        g[:] = 0.0
        for q in range(n_qp):
            f, jac = F[e, q], J[e, q]
            _kinematics(f, jac, G, C, b)
            pj = pressure[e] * jac
            for i in range(3):
                for j in range(3):
                    for k in range(3):
                        for m in range(3):
                            A[i, j, k, m] = (tangent[e, q, i, j, k, m]
                                             + pj * (G[i, j] * G[k, m] - G[i, m] * G[k, j]))
            _add_point(K[e], g, A, grad[e, q], G, jac, dV[e, q], T)
        _finish(K[e], g, bulk[e])
    return K
