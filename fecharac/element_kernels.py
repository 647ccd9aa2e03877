r"""Compiled (numba) element kernels of the condensed mixed hexahedron (:mod:`fecharac.mixed`).

The hot path of a Newton iteration, per quadrature point and fused with the element
integration so that no per-point tensor is stored for the whole mesh:

* :func:`deformation_gradients` — ``F = I + Σ_a u_a ⊗ ∇_X N_a`` and ``J = det F``;
* :func:`isochoric_invariants` — ``Ī₁ = J^(−2/3) I₁``, ``Ī₂ = J^(−4/3) I₂`` from F, for the
  polynomial family's ``W_a = ∂W/∂X_a``, ``W_ab`` (evaluated by the law in NumPy);
* :func:`polynomial_element_forces` — the residual ``r_e = Σ_q (P̄ + p_e J G) ∇_X N dV``;
* :func:`polynomial_element_matrices` — the condensed ``K_e``, the chain rule of
  :mod:`fecharac.materials` from ``W_a``, ``W_ab`` to ``Ā`` done point by point;
* :func:`polynomial_stresses`, :func:`polynomial_tangent_products` — ``P̄`` and ``Ā : H`` per
  point, for the shape derivatives of the residual (:meth:`fecharac.mixed.MixedHex.shape_forces`);
* :func:`volume_gradients` — ``g_e = Σ_q J G ∇_X N dV`` (the derivative of the element volume);
* :func:`design_velocity_gradients`, :func:`shape_derivative_forces` — the rest of the shape
  derivative of the residual, per design velocity;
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
def nodal_gradients(v, elements, grad):
    """``Σ_a v_a ⊗ ∂N_a/∂X`` (n_el, n_qp, 3, 3), the reference gradient of a nodal field v
    (n_nodes, 3), at every quadrature point of the elements (nodes (n_el, 8))."""
    n_el, n_qp = grad.shape[0], grad.shape[1]
    out = np.empty((n_el, n_qp, 3, 3))
    ve = np.empty((8, 3))
    for e in range(n_el):
        for a in range(8):
            for i in range(3):
                ve[a, i] = v[elements[e, a], i]
        for q in range(n_qp):
            n, g = grad[e, q], out[e, q]
            for i in range(3):
                for j in range(3):
                    h = 0.0
                    for a in range(8):
                        h += ve[a, i] * n[a, j]
                    g[i, j] = h
    return out


@njit(**JIT)
def deformation_gradients(u, elements, grad):
    """``F = I + Σ_a u_a ⊗ ∂N_a/∂X`` (n_el, n_qp, 3, 3) and ``J = det F`` (n_el, n_qp)
    from nodal displacements u (n_nodes, 3) in m and the element nodes (n_el, 8)."""
    F = nodal_gradients(u, elements, grad)
    J = np.empty(F.shape[:2])
    for e in range(F.shape[0]):
        for q in range(F.shape[1]):
            f = F[e, q]
            for i in range(3):
                f[i, i] += 1.0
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
def polynomial_stresses(F, J, dW):
    """``P̄ = Σ_a W_a ∂X_a/∂F`` (Pa), (n_el, n_qp, 3, 3)."""
    n_el, n_qp = J.shape
    P = np.empty((n_el, n_qp, 3, 3))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dX1, dX2 = np.empty((3, 3)), np.empty((3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            f, jac = F[e, q], J[e, q]
            _kinematics(f, jac, G, C, b)
            i1, i2 = _invariants(f, C)
            _scalar_gradients(f, jac, G, C, i1, i2, dX1, dX2)
            for i in range(3):
                for j in range(3):
                    P[e, q, i, j] = dW[e, q, 0] * dX1[i, j] + dW[e, q, 1] * dX2[i, j]
    return P


@njit(**JIT)
def polynomial_tangent_products(F, J, dW, d2W, H):
    """``(Ā : H_v)_iJ = Σ_kL Ā[i,J,k,L] (H_v)_kL`` (Pa per unit of H), (n_v, n_el, n_qp, 3, 3),
    for fields H (n_v, n_el, n_qp, 3, 3): directional derivatives of ``P̄`` along ``F' = H_v``,
    ``Ā`` built once per point for all v."""
    n_el, n_qp = J.shape
    out = np.empty(H.shape)
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dX1, dX2, lin, w = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((5, 3, 3))
    A = np.empty((3, 3, 3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            f, jac = F[e, q], J[e, q]
            _kinematics(f, jac, G, C, b)
            _polynomial_tangent(f, jac, G, C, b, dW[e, q], d2W[e, q], 0.0, dX1, dX2, lin, w, A)
            for v in range(H.shape[0]):
                h = H[v, e, q]
                for i in range(3):
                    for j in range(3):
                        x = 0.0
                        for k in range(3):
                            for m in range(3):
                                x += A[i, j, k, m] * h[k, m]
                        out[v, e, q, i, j] = x
    return out


@njit(**JIT)
def volume_gradients(F, J, grad, dV):
    """``g_e[a, i] = Σ_q J (G ∇_X N_a)_i dV`` (m², the derivative of the deformed element volume
    by the nodal displacements), (n_el, 8, 3)."""
    n_el, n_qp = J.shape
    out = np.zeros((n_el, 8, 3))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            n, jac = grad[e, q], J[e, q]
            _kinematics(F[e, q], jac, G, C, b)
            w = jac * dV[e, q]
            for a in range(8):
                for i in range(3):
                    out[e, a, i] += w * (G[i, 0] * n[a, 0] + G[i, 1] * n[a, 1] + G[i, 2] * n[a, 2])
    return out


@njit(**JIT)
def design_velocity_gradients(V, elements, grad, F):
    """``L = Σ_a V_a ⊗ ∇_X N_a`` and ``F' = −(F − I) L`` (n_el, n_qp, 3, 3) each, for a design
    velocity field V (n_nodes, 3) (m per unit of the parameter)."""
    L = nodal_gradients(V, elements, grad)
    F_d = np.empty(L.shape)
    for e in range(L.shape[0]):
        for q in range(L.shape[1]):
            f, l = F[e, q], L[e, q]
            for i in range(3):
                for j in range(3):
                    F_d[e, q, i, j] = -((f[i, 0] - (1.0 if i == 0 else 0.0)) * l[0, j]
                                        + (f[i, 1] - (1.0 if i == 1 else 0.0)) * l[1, j]
                                        + (f[i, 2] - (1.0 if i == 2 else 0.0)) * l[2, j])
    return L, F_d


@njit(**JIT)
def shape_derivative_forces(F, J, grad, dV, pressure, P, L, F_d, P_d):
    """Element forces of the shape derivative at fixed ``p_e`` (N per unit of the parameter),
    (n_el, 8, 3), and the derivatives of the deformed and reference element volumes ``v_e'``,
    ``V_e'`` (m³ per unit), (n_el,) each, of :meth:`fecharac.mixed.MixedHex.shape_forces`:
    with ``T = P̄ + p_e J G``, the integrand ``T' = P̄' + p_e J [(G : F') G − G F'ᵀ G]
    + T tr L − T Lᵀ`` times ``∇_X N dV``; ``v_e' = Σ_q J (G : F' + tr L) dV``,
    ``V_e' = Σ_q tr L dV``. ``P`` = P̄, ``P_d`` = P̄' (Pa), (n_el, n_qp, 3, 3)."""
    n_el, n_qp = J.shape
    forces = np.zeros((n_el, 8, 3))
    v_d = np.zeros(n_el)
    V_d = np.zeros(n_el)
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    T, GFG, T_d = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for e in range(n_el):
        for q in range(n_qp):
            f, jac, n, dv = F[e, q], J[e, q], grad[e, q], dV[e, q]
            l, fd = L[e, q], F_d[e, q]
            _kinematics(f, jac, G, C, b)
            pj = pressure[e] * jac
            tr = l[0, 0] + l[1, 1] + l[2, 2]
            gf = 0.0
            for i in range(3):
                for j in range(3):
                    T[i, j] = P[e, q, i, j] + pj * G[i, j]
                    gf += G[i, j] * fd[i, j]
            for i in range(3):
                for j in range(3):
                    v = 0.0
                    for k in range(3):
                        for m in range(3):
                            v += G[i, k] * fd[m, k] * G[m, j]
                    GFG[i, j] = v
            for i in range(3):
                for j in range(3):
                    T_d[i, j] = dv * (P_d[e, q, i, j] + pj * (gf * G[i, j] - GFG[i, j])
                                      + T[i, j] * tr
                                      - (T[i, 0] * l[j, 0] + T[i, 1] * l[j, 1] + T[i, 2] * l[j, 2]))
            for a in range(8):
                for i in range(3):
                    forces[e, a, i] += (T_d[i, 0] * n[a, 0] + T_d[i, 1] * n[a, 1]
                                        + T_d[i, 2] * n[a, 2])
            v_d[e] += jac * (gf + tr) * dv
            V_d[e] += tr * dv
    return forces, v_d, V_d


@njit(**JIT)
def _polynomial_tangent(f, jac, G, C, b, dW, d2W, pj, dX1, dX2, lin, w, A):
    """``A = Ā + p_e ∂²J/∂F∂F`` (Pa) at one point; ``pj`` = p_e J; ``w`` scratch (5, 3, 3).

    With ``c_a = W_a J^(−m_a)`` (see :class:`fecharac.materials._IsochoricLaw`)
    ``Ā = Σ c_a ∂²I_a/∂F² − (l ⊗ G + G ⊗ l) + (Σ c_a m_a² I_a) G ⊗ G + (Σ c_a m_a I_a) G ⊙ G
    + Σ W_ab ∂X_a/∂F ⊗ ∂X_b/∂F``, ``l = Σ c_a m_a ∂I_a/∂F``, ``∂²I₁/∂F² = 2 δ_ik δ_JL``,
    ``∂²I₂/∂F² = 4 F ⊗ F + 2 I₁ δ_ik δ_JL − 2(δ_ik C_JL + F_iL F_kJ + b_ik δ_JL)``, and
    ``∂²J/∂F∂F = J (G ⊗ G − G ⊙ G)``. The outer products are summed as
    ``Σ_r w_r ⊗ v_r`` over ``v = (F, G, l, ∂X₁/∂F, ∂X₂/∂F)`` with ``w_0 = 4 c₂ F``,
    ``w_1 = (Σ c_a m_a² I_a + p_e J) G − l``, ``w_2 = −G``, ``w_3 = W₁₁ ∂X₁/∂F + W₁₂ ∂X₂/∂F``,
    ``w_4 = W₁₂ ∂X₁/∂F + W₂₂ ∂X₂/∂F``.
    """
    i1, i2 = _invariants(f, C)
    s1, s2 = _scalar_gradients(f, jac, G, C, i1, i2, dX1, dX2)
    c1, c2 = dW[0] * s1, dW[1] * s2
    gg = c1 * M1 * M1 * i1 + c2 * M2 * M2 * i2 + pj          # G ⊗ G
    cross = c1 * M1 * i1 + c2 * M2 * i2 - pj                  # G ⊙ G
    diagonal = 2.0 * c1 + 2.0 * c2 * i1                       # δ_ik δ_JL
    w11, w12, w22 = d2W[0], d2W[1], d2W[2]
    for i in range(3):
        for j in range(3):
            fc = f[i, 0] * C[0, j] + f[i, 1] * C[1, j] + f[i, 2] * C[2, j]
            lin[i, j] = c1 * M1 * 2.0 * f[i, j] + c2 * M2 * 2.0 * (i1 * f[i, j] - fc)
            w[0, i, j] = 4.0 * c2 * f[i, j]
            w[1, i, j] = gg * G[i, j] - lin[i, j]
            w[2, i, j] = -G[i, j]
            w[3, i, j] = w11 * dX1[i, j] + w12 * dX2[i, j]
            w[4, i, j] = w12 * dX1[i, j] + w22 * dX2[i, j]
    for i in range(3):
        for j in range(3):
            w0, w1, w2, w3, w4 = w[0, i, j], w[1, i, j], w[2, i, j], w[3, i, j], w[4, i, j]
            for k in range(3):
                for m in range(3):
                    a = (w0 * f[k, m] + w1 * G[k, m] + w2 * lin[k, m] + w3 * dX1[k, m]
                         + w4 * dX2[k, m] + cross * G[i, m] * G[k, j]
                         - 2.0 * c2 * f[i, m] * f[k, j])
                    if i == k:
                        a -= 2.0 * c2 * C[j, m]
                        if j == m:
                            a += diagonal
                    if j == m:
                        a -= 2.0 * c2 * b[i, k]
                    A[i, j, k, m] = a


@njit(**JIT)
def _add_point(Kl, g, A, n, G, jac, dv, R):
    """``K_e[3a+i, 3b+k] += dV Σ_JL n_aJ A[i,J,k,L] n_bL`` into ``Kl[a, i, k, b]`` (b ≥ a),
    ``g_e += J G n dV``; ``R`` scratch (3, 3, 3, 8)."""
    for i in range(3):
        for j in range(3):
            for k in range(3):
                a0, a1, a2 = dv * A[i, j, k, 0], dv * A[i, j, k, 1], dv * A[i, j, k, 2]
                for bb in range(8):
                    R[i, j, k, bb] = a0 * n[bb, 0] + a1 * n[bb, 1] + a2 * n[bb, 2]
    for a in range(8):
        n0, n1, n2 = n[a, 0], n[a, 1], n[a, 2]
        for i in range(3):
            for k in range(3):
                for bb in range(a, 8):
                    Kl[a, i, k, bb] += n0 * R[i, 0, k, bb] + n1 * R[i, 1, k, bb] + n2 * R[i, 2, k, bb]
        for i in range(3):
            g[3 * a + i] += jac * dv * (G[i, 0] * n0 + G[i, 1] * n1 + G[i, 2] * n2)


@njit(**JIT)
def _finish(Ke, Kl, g, bulk):
    """``K_e = Kl + bulk · g ⊗ g`` from the upper blocks ``Kl[a, i, k, b]`` (b ≥ a), mirrored."""
    for a in range(8):
        for i in range(3):
            r = 3 * a + i
            for bb in range(a, 8):
                for k in range(3):
                    c = 3 * bb + k
                    v = Kl[a, i, k, bb] + bulk * g[r] * g[c]
                    Ke[r, c] = v
                    Ke[c, r] = v


@njit(**JIT)
def polynomial_element_matrices(F, J, grad, dV, pressure, bulk, dW, d2W):
    """Condensed ``K_e`` (N/m), (n_el, 24, 24), of a polynomial-family law from its
    ``W_a`` (n_el, n_qp, 2) and ``W_ab`` (n_el, n_qp, 3); ``pressure`` p_e (Pa) and
    ``bulk`` = U''(J̄_e)/V_e (Pa/m³), both (n_el,)."""
    n_el, n_qp = J.shape
    K = np.empty((n_el, 24, 24))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dX1, dX2, lin, w = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((5, 3, 3))
    A, R, g, Kl = np.empty((3, 3, 3, 3)), np.empty((3, 3, 3, 8)), np.empty(24), np.empty((8, 3, 3, 8))
    for e in range(n_el):
        g[:] = 0.0
        Kl[:] = 0.0
        for q in range(n_qp):
            f, jac = F[e, q], J[e, q]
            _kinematics(f, jac, G, C, b)
            _polynomial_tangent(f, jac, G, C, b, dW[e, q], d2W[e, q], pressure[e] * jac,
                                dX1, dX2, lin, w, A)
            _add_point(Kl, g, A, grad[e, q], G, jac, dV[e, q], R)
        _finish(K[e], Kl, g, bulk[e])
    return K


@njit(**JIT)
def tangent_element_matrices(F, J, grad, dV, pressure, bulk, tangent):
    """Condensed ``K_e`` (N/m), (n_el, 24, 24), from the isochoric tangent ``Ā`` (Pa) given
    per point as (n_el, n_qp, 3, 3, 3, 3) [i, J, k, L]; other arguments as
    :func:`polynomial_element_matrices`."""
    n_el, n_qp = J.shape
    K = np.empty((n_el, 24, 24))
    G, C, b = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    A, R, g, Kl = np.empty((3, 3, 3, 3)), np.empty((3, 3, 3, 8)), np.empty(24), np.empty((8, 3, 3, 8))
    for e in range(n_el):
        g[:] = 0.0
        Kl[:] = 0.0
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
            _add_point(Kl, g, A, grad[e, q], G, jac, dV[e, q], R)
        _finish(K[e], Kl, g, bulk[e])
    return K
