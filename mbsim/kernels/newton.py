"""Compiled linear algebra of the implicit integrators' Newton iterations (:mod:`mbsim.radau`).

A Newton iteration of the 3-stage Radau IIA step on ``n`` bodies is a handful of operations on
arrays of ``3 × n × 12`` numbers: the stage derivatives from the model's accelerations, the
transformed residuals, two solves with the reduced iteration matrices (one real, one complex),
and the update of the stage increments. In NumPy each is a separate call on tiny arrays, and the
call overhead is several times the arithmetic; here they run as one compiled pass.

Shapes and conventions (as in :mod:`mbsim.stepper` and :mod:`mbsim.radau`): stage increments
``W`` (3, n, 12) = ``(X, V − v_0)`` with ``X = (Δr, Θ)`` (Θ a global rotation vector) and
``V = (ṙ, ω)`` global; ``Z = T⁻¹ W`` the transformed increments; an LU factorisation is the
``(lu, piv)`` pair of ``scipy.linalg.lu_factor`` (LAPACK ``getrf``: row ``i`` was interchanged
with row ``piv[i]``, in order); ``B`` (n, 6, 6) the per-body blocks of ``(μ I − D)⁻¹``.
"""

from __future__ import annotations

import math

import numpy as np

from mbsim.kernels.compiled import entry, inner


@inner
def dexp_inv_row(t0, t1, t2, w0, w1, w2):
    """``dexp⁻¹(Θ) ω = ω − ½ Θ × ω + c(θ) Θ × (Θ × ω)`` for one body (series for small θ)."""
    ang2 = t0 * t0 + t1 * t1 + t2 * t2
    ang = math.sqrt(ang2)
    if ang < 1e-4:
        c = 1.0 / 12.0 + ang2 / 720.0
    else:
        c = (1.0 - 0.5 * ang / math.tan(0.5 * ang)) / ang2
    a0, a1, a2 = t1 * w2 - t2 * w1, t2 * w0 - t0 * w2, t0 * w1 - t1 * w0
    b0, b1, b2 = t1 * a2 - t2 * a1, t2 * a0 - t0 * a2, t0 * a1 - t1 * a0
    return w0 - 0.5 * a0 + c * b0, w1 - 0.5 * a1 + c * b1, w2 - 0.5 * a2 + c * b2


@inner
def lu_solve_inplace(lu, piv, x):
    """Overwrite ``x`` with the solution of ``A x = x`` for ``A`` factored as ``(lu, piv)``."""
    m = x.shape[0]
    for i in range(m):
        k = piv[i]
        if k != i:
            x[i], x[k] = x[k], x[i]
    for i in range(m):
        s = x[i]
        for k in range(i):
            s -= lu[i, k] * x[k]
        x[i] = s
    for i in range(m - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, m):
            s -= lu[i, k] * x[k]
        x[i] = s / lu[i, i]


def reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du):
    """``(μ I − J_F) [δX; δV] = [r_X; r_V]`` with ``J_F = [[D, I], [K_x, K_u]]`` through the
    velocity block: ``(μ I − K_u − K_x B) δV = r_V + K_x B r_X``, ``δX = B (r_X + δV)``.

    ``lu, piv``: the factored velocity matrix (6n, 6n); ``kx`` (6n, 6n); ``blocks`` = B
    (n, 6, 6); ``rx``, ``ru`` (n, 6) in, ``dx``, ``du`` (n, 6) out (real, or all complex as
    ``lu``: one compiled entry each)."""
    kernel = _complex_reduced_solve if np.iscomplexobj(lu) else _real_reduced_solve
    kernel(lu, piv, kx, blocks, rx, ru, dx, du)


@entry("void(f8[::1, :], i4[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1])")
def _real_reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du):
    _reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du)


@entry("void(c16[::1, :], i4[::1], f8[:, ::1], c16[:, :, ::1], c16[:, ::1], c16[:, ::1], "
       "c16[:, ::1], c16[:, ::1])")
def _complex_reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du):
    _reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du)


@inner
def _reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du):
    """:func:`reduced_solve`, compiled for real or complex arguments."""
    n = rx.shape[0]
    m = 6 * n
    zero = 0.0 * lu[0, 0]                   # 0 of the solution's type (real or complex)
    brx = np.empty(m, dtype=lu.dtype)
    for b in range(n):
        for i in range(6):
            s = zero
            for k in range(6):
                s += blocks[b, i, k] * rx[b, k]
            brx[6 * b + i] = s
    rhs = np.empty(m, dtype=lu.dtype)
    for i in range(m):
        s = ru[i // 6, i % 6]
        for k in range(m):
            s += kx[i, k] * brx[k]
        rhs[i] = s
    lu_solve_inplace(lu, piv, rhs)
    for b in range(n):
        for i in range(6):
            du[b, i] = rhs[6 * b + i]
            s = zero
            for k in range(6):
                s += blocks[b, i, k] * (rx[b, k] + rhs[6 * b + k])
            dx[b, i] = s


@inner
def solve_pair(res1, resc, lu_r, piv_r, b_r, lu_c, piv_c, b_c, kx):
    """The real and the complex reduced system of one Radau IIA iteration for the residuals
    ``res1`` (n, 12) and ``resc`` (n, 12, complex), each ``(r_X, r_V)`` by body
    (:func:`reduced_solve`); returns their solutions in the same layout."""
    n = res1.shape[0]
    d1 = np.empty((n, 12))
    dc = np.empty((n, 12), dtype=np.complex128)
    r1x, r1u = np.ascontiguousarray(res1[:, :6]), np.ascontiguousarray(res1[:, 6:])
    rcx, rcu = np.ascontiguousarray(resc[:, :6]), np.ascontiguousarray(resc[:, 6:])
    d1x, d1u = np.empty((n, 6)), np.empty((n, 6))
    dcx, dcu = np.empty((n, 6), dtype=np.complex128), np.empty((n, 6), dtype=np.complex128)
    _reduced_solve(lu_r, piv_r, kx, b_r, r1x, r1u, d1x, d1u)
    _reduced_solve(lu_c, piv_c, kx, b_c, rcx, rcu, dcx, dcu)
    d1[:, :6], d1[:, 6:] = d1x, d1u
    dc[:, :6], dc[:, 6:] = dcx, dcu
    return d1, dc


@entry("f8(f8[:, :, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8, c16, f8[::1, :], "
       "i4[::1], f8[:, :, ::1], c16[::1, :], i4[::1], c16[:, :, ::1], f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1], f8[:, ::1])")
def radau_newton_update(acc, v0, w, z, mu_r, mu_c, lu_r, piv_r, b_r, lu_c, piv_c, b_c, kx,
                        t_mat, ti_mat, scale):
    """One simplified-Newton iteration of the transformed Radau IIA stage equations, in place.

    ``acc`` (3, n, 6): global accelerations ``V̇`` at the three stages ``Z_0 + W_i``; ``v0``
    (n, 6) the global velocities at the step start; ``w`` (3, n, 12) the stage increments and
    ``z = T⁻¹ w`` (both updated); ``μ_r = γ/h`` (real system ``lu_r, piv_r, b_r``) and
    ``μ_c = (α − iβ)/h`` (complex system); ``t_mat`` = T, ``ti_mat`` = T⁻¹ (3, 3); ``scale``
    (n, 12) the error weights. Stage derivatives ``F_i = (v_0 + V_i, dexp⁻¹(Θ_i) ω_i, V̇_i)``;
    residuals ``T⁻¹F − Λ Z``, solved as one real and one complex system. Returns the scaled RMS
    norm of the increment ``T ΔZ``, or NaN if an acceleration is not finite."""
    n = v0.shape[0]
    f = np.empty((3, n, 12))
    for s in range(3):
        for b in range(n):
            for k in range(6):
                a = acc[s, b, k]
                if not math.isfinite(a):
                    return math.nan
                f[s, b, 6 + k] = a
            for k in range(3):
                f[s, b, k] = v0[b, k] + w[s, b, 6 + k]
            r = dexp_inv_row(w[s, b, 3], w[s, b, 4], w[s, b, 5], v0[b, 3] + w[s, b, 9],
                             v0[b, 4] + w[s, b, 10], v0[b, 5] + w[s, b, 11])
            f[s, b, 3], f[s, b, 4], f[s, b, 5] = r[0], r[1], r[2]
    res1 = np.empty((n, 12))
    resc = np.empty((n, 12), dtype=np.complex128)
    for b in range(n):
        for k in range(12):
            g0 = ti_mat[0, 0] * f[0, b, k] + ti_mat[0, 1] * f[1, b, k] + ti_mat[0, 2] * f[2, b, k]
            g1 = ti_mat[1, 0] * f[0, b, k] + ti_mat[1, 1] * f[1, b, k] + ti_mat[1, 2] * f[2, b, k]
            g2 = ti_mat[2, 0] * f[0, b, k] + ti_mat[2, 1] * f[1, b, k] + ti_mat[2, 2] * f[2, b, k]
            res1[b, k] = g0 - mu_r * z[0, b, k]
            resc[b, k] = complex(g1, g2) - mu_c * complex(z[1, b, k], z[2, b, k])
    d1, dc = solve_pair(res1, resc, lu_r, piv_r, b_r, lu_c, piv_c, b_c, kx)
    total = 0.0
    for b in range(n):
        for k in range(12):
            dz0, dz1, dz2 = d1[b, k], dc[b, k].real, dc[b, k].imag
            z[0, b, k] += dz0
            z[1, b, k] += dz1
            z[2, b, k] += dz2
            for s in range(3):
                dw = t_mat[s, 0] * dz0 + t_mat[s, 1] * dz1 + t_mat[s, 2] * dz2
                w[s, b, k] = t_mat[s, 0] * z[0, b, k] + t_mat[s, 1] * z[1, b, k] + t_mat[s, 2] * z[2, b, k]
                total += (dw / scale[b, k]) ** 2
    return math.sqrt(total / (36.0 * n))


def velocity_matrix(mu, kx, ku, omega, blocks, out):
    """The reduced iteration matrix ``μ I − K_u − K_x B`` into ``out`` (6n, 6n) and the blocks
    ``B = (μ I − D)⁻¹`` into ``blocks`` (n, 6, 6) (:func:`_velocity_matrix`): real ``mu``,
    ``blocks`` and ``out``, or all three complex (one compiled entry each)."""
    kernel = _complex_velocity_matrix if np.iscomplexobj(out) else _real_velocity_matrix
    kernel(mu, kx, ku, omega, blocks, out)


@entry("void(f8, f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1])")
def _real_velocity_matrix(mu, kx, ku, omega, blocks, out):
    _velocity_matrix(mu, kx, ku, omega, blocks, out)


@entry("void(c16, f8[:, ::1], f8[:, ::1], f8[:, ::1], c16[:, :, ::1], c16[:, ::1])")
def _complex_velocity_matrix(mu, kx, ku, omega, blocks, out):
    _velocity_matrix(mu, kx, ku, omega, blocks, out)


@inner
def _velocity_matrix(mu, kx, ku, omega, blocks, out):
    """The reduced iteration matrix ``μ I − K_u − K_x B`` into ``out`` (6n, 6n) and the blocks
    ``B = (μ I − D)⁻¹`` into ``blocks`` (n, 6, 6): ``D = diag(0, ½ ω̃)`` per body, so
    ``B_b = diag(I/μ, (μ I − ½ ω̃_b)⁻¹)`` (3×3 inverse by cofactors). ``omega`` (n, 3) are the
    global angular velocities; ``mu``, ``blocks`` and ``out`` are all real or all complex."""
    n = omega.shape[0]
    m = 6 * n
    for b in range(n):
        for i in range(6):
            for k in range(6):
                blocks[b, i, k] = 0.0
        for i in range(3):
            blocks[b, i, i] = 1.0 / mu
        h0, h1, h2 = 0.5 * omega[b, 0], 0.5 * omega[b, 1], 0.5 * omega[b, 2]
        a = ((mu, h2, -h1), (-h2, mu, h0), (h1, -h0, mu))     # μ I − ½ ω̃
        c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1]
        c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2]
        c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0]
        det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02
        blocks[b, 3, 3] = c00 / det
        blocks[b, 3, 4] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det
        blocks[b, 3, 5] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det
        blocks[b, 4, 3] = c01 / det
        blocks[b, 4, 4] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det
        blocks[b, 4, 5] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det
        blocks[b, 5, 3] = c02 / det
        blocks[b, 5, 4] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det
        blocks[b, 5, 5] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det
    for i in range(m):           # B_c is zero outside diag(I/μ) and its rotation block
        for c in range(n):
            for j in range(3):
                out[i, 6 * c + j] = (-ku[i, 6 * c + j] + 0.0 * mu) - kx[i, 6 * c + j] * blocks[c, j, j]
            for j in range(3, 6):
                s = -ku[i, 6 * c + j] + 0.0 * mu
                for k in range(3, 6):
                    s -= kx[i, 6 * c + k] * blocks[c, k, j]
                out[i, 6 * c + j] = s
        out[i, i] += mu
