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
from mbsim.kernels.foreign import DGEMM, DGETRS, ZGETRS, add_product_transposed, getrs
from mbsim.kernels.fused import _nearby, evaluate
from mbsim.step_frames import _local, _polynomial_bodies, _rotate, _rotate_rows, _stage_bodies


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


@entry("void(f8[:, ::1], f8[:, ::1], f8, f8, f8[:, ::1])")
def error_scale(q, v, rtol, atol, out):
    """The error weights (n, 12) of a step from ``(q, v)`` (n, 7), (n, 6): ``atol + rtol |r|``
    for the positions, ``atol + rtol`` for the rotations, ``atol + rtol |v|`` for the
    velocities (:meth:`mbsim.stepper.LocalStepper._scales`, side by side)."""
    for b in range(q.shape[0]):
        for c in range(3):
            out[b, c] = atol + rtol * abs(q[b, c])
            out[b, 3 + c] = atol + rtol
        for c in range(6):
            out[b, 6 + c] = atol + rtol * abs(v[b, c])


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1, :], i4[::1], f8[:, ::1], f8[:, :, ::1], "
       "f8[:, ::1])")
def radau_error(v, a0, ze, lu, piv, kx, blocks, out):
    """RADAU5's error estimate ``(γ/h I − J_F)⁻¹ (F(Z_0) + ze)`` (n, 12) into ``out``, with
    ``F(Z_0) = (v, a0)`` and ``ze = Σ e_i W_i / h`` (n, 12), through the real reduced system
    (:func:`reduced_solve`)."""
    n = v.shape[0]
    rx, ru = np.empty((n, 6)), np.empty((n, 6))
    for b in range(n):
        for c in range(6):
            rx[b, c] = v[b, c] + ze[b, c]
            ru[b, c] = a0[b, c] + ze[b, 6 + c]
    dx, du = np.empty((n, 6)), np.empty((n, 6))
    _reduced_solve(lu, piv, kx, blocks, rx, ru, dx, du)
    for b in range(n):
        for c in range(6):
            out[b, c] = dx[b, c]
            out[b, 6 + c] = du[b, c]


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[::1], f8[::1], f8[::1], f8[:, ::1], "
       "f8[:, ::1], f8[:, ::1])")
def radau_prediction(q0, v0, coeff, s1, s2, s3, q, v, w):
    """Stage increments ``w`` (3n, 12) about the step start ``(q, v)`` (n, 7), (n, 6) predicted
    by the previous step's collocation polynomial (start ``q0``, ``v0``, ``coeff`` (3, n, 12))
    at the three normalised times ``s1`` (and their squares and cubes): the local displacement
    and the global velocity change of each stage (:func:`mbsim.step_frames.polynomial_bodies`,
    :func:`mbsim.step_frames.local` and :func:`mbsim.step_frames.to_global` in one call)."""
    n = q.shape[0]
    rows = s1.shape[0] * n
    qs, us = np.empty((rows, 7)), np.empty((rows, 6))
    _polynomial_bodies(q0, v0, coeff, s1, s2, s3, qs, us)
    x, g = np.empty((rows, 6)), np.empty((rows, 6))
    _local(q, qs, x)
    _rotate_rows(qs, us, g, False)
    for k in range(rows):
        for c in range(6):
            w[k, c] = x[k, c]
            w[k, 6 + c] = g[k, c] - v[k % n, c]


@entry("f8(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, i8, f8[:, ::1], f8[:, ::1], "
       "f8[:, :, ::1], f8[:, :, ::1], f8, c16, f8[::1, :], i4[::1], f8[:, :, ::1], c16[::1, :], "
       "i4[::1], c16[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def radau_iteration(table, scalars, elements, system, two_alpha, beta2, nc, q0, v0, w, z, mu_r,
                    mu_c, lu_r, piv_r, b_r, lu_c, piv_c, b_c, kx, t_mat, ti_mat, scale):
    """One Radau IIA Newton iteration with the model evaluated in the same call: the stage
    states ``(q_0, v_0) ⊕ W_i`` (:func:`mbsim.step_frames.stage_bodies`), their constrained
    accelerations (:func:`mbsim.kernels.fused.constrained_accelerations` of the model's plan
    ``table, scalars, elements, system`` with Baumgarte terms ``two_alpha``, ``beta2``; ``nc``
    constraint rows) made global, then :func:`radau_newton_update` (its arguments and its
    return, the scaled increment norm or NaN); −1 if the Schur complement is singular. The
    same numbers as those calls one by one."""
    n = q0.shape[0]
    q = np.empty((3 * n, 7))
    u = np.empty((3 * n, 6))
    _stage_bodies(q0, v0, w.reshape(3 * n, 12), q, u)
    udot = np.empty((3, 6 * n))
    worst = np.zeros(2)
    if not evaluate(table, scalars, elements, system, q.reshape(3, n, 7), u.reshape(3, n, 6),
                    two_alpha, beta2, udot, np.empty((3, nc)), worst):
        return -1.0
    acc = np.empty((3 * n, 6))
    _rotate_rows(q, udot.reshape(3 * n, 6), acc, False)
    return radau_newton_update(acc.reshape(3, n, 6), v0, w, z, mu_r, mu_c, lu_r, piv_r, b_r, lu_c,
                               piv_c, b_c, kx, t_mat, ti_mat, scale)


@entry("void(f8[:, :, ::1], f8[:, :, :, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], "
       "f8[:, :, :, ::1])")
def sensitivity_prediction(s0, coeff, powers, xi, eta, out):
    """The sensitivities' stage prediction (:mod:`mbsim.sensitivity`): the previous step's
    collocation polynomial ``s0 + Σ_j τ^j c_j`` (s0 (k, n, 12), coeff (k, 3, n, 12); ``powers``
    (3, m) the powers τ, τ², τ³ of the normalised stage times) at the m stage times, less the
    current ``(ξ, η)`` (k, n, 6) each, into ``out`` (k, m, n, 12)."""
    k, n, m = s0.shape[0], s0.shape[1], powers.shape[1]
    for p in range(k):
        for i in range(m):
            for b in range(n):
                for c in range(12):
                    acc = 0.0
                    for j in range(3):
                        acc += powers[j, i] * coeff[p, j, b, c]
                    now = xi[p, b, c] if c < 6 else eta[p, b, c - 6]
                    out[p, i, b, c] = (s0[p, b, c] + acc) - now


@entry("void(f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8, f8[:, ::1], "
       "f8[:, :, :, ::1], f8[:, :, :, ::1])")
def sensitivity_moves(qs, vs, s0, ds, step, sigma, q_out, u_out):
    """The states at which the accelerations are differenced along the stage sensitivities
    (:mod:`mbsim.sensitivity`): for each parameter ``p`` and stage ``i`` the stage state
    ``(qs_i, vs_i)`` (3, n, 7), (3, n, 6) moved by ``σ_pi S_pi``, ``S = s0 + ds`` (s0 (k, n, 12),
    ds (k, 3, n, 12)), with ``σ_pi = step (1 + max|(r_i, v_i)|) / max|S_pi|`` (a state of unit
    size moves by ``step``; ``max|S_pi|`` read as 1 where it is zero). Writes ``sigma`` (k, 3),
    the positions ``q_out`` (k, 3, n, 7) and body-frame velocities ``u_out`` (k, 3, n, 6)."""
    _sensitivity_moves(qs, vs, s0, ds, step, sigma, q_out, u_out)


@inner
def _sensitivity_moves(qs, vs, s0, ds, step, sigma, q_out, u_out):
    """:func:`sensitivity_moves` (its arguments), inside other kernels."""
    k, n = ds.shape[0], ds.shape[2]
    w = np.empty((3 * n, 12))
    for i in range(3):
        size = 0.0
        for b in range(n):
            for c in range(3):
                size = max(size, abs(qs[i, b, c]))
            for c in range(6):
                size = max(size, abs(vs[i, b, c]))
        for p in range(k):
            big = 0.0
            for b in range(n):
                for c in range(12):
                    big = max(big, abs(s0[p, b, c] + ds[p, i, b, c]))
            sigma[p, i] = step * (1.0 + size) / (big if big > 0.0 else 1.0)
    for p in range(k):
        for i in range(3):
            for b in range(n):
                for c in range(12):
                    w[i * n + b, c] = sigma[p, i] * (s0[p, b, c] + ds[p, i, b, c])
        _stage_bodies(qs.reshape(3 * n, 7), vs.reshape(3 * n, 6), w,
                      q_out[p].reshape(3 * n, 7), u_out[p].reshape(3 * n, 6))


@entry("void(f8[:, :, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1], "
       "f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8, f8, c16, f8[:, :, ::1], "
       "c16[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def sensitivity_residuals(udot, q, acc, vs, sigma, fp, s0, ds, h, mu_r, mu_c, b_r, b_c, a_mat,
                          ti_mat, bx, rv):
    """The first half of an iteration of the sensitivities' linear stage equations
    (:mod:`mbsim.sensitivity`): with ``S = s0 + ds`` (s0 (k, n, 12), ds (k, 3, n, 12)) the stage
    derivatives

        G = (η_r, η_ω + ω × ξ_φ, (A(q) u̇ − V̇)/σ + f_p)

    (``u̇`` (k, 3, n, 6) the body-frame accelerations at the moved states ``q`` (k, 3, n, 7) of
    :func:`sensitivity_moves` with their ``sigma`` (k, 3); ``V̇`` = ``acc`` (3, n, 6) and ``ω``
    (from ``vs`` (3, n, 6)) global at the stages; ``f_p`` (k, 3, n, 6) the global ``∂V̇/∂ln p``),
    the residuals ``r = ds − h (A ⊗ I) G``, their transform ``T⁻¹ r`` into the right-hand sides
    ``−μ_r (T⁻¹r)_1`` of the real and ``−μ_c ((T⁻¹r)_2 + i (T⁻¹r)_3)`` of the complex reduced
    system (:func:`reduced_solve`, ``μ_r = γ/h``, ``μ_c = (α − iβ)/h``), and of each the parts
    ``B r_X`` into ``bx`` and ``r_V`` into ``rv``, both (3k, 6n): rows ``p`` the real system's,
    ``k + p`` and ``2k + p`` the real and imaginary parts of the complex one's."""
    _sensitivity_residuals(udot, q, acc, vs, sigma, fp, s0, ds, h, mu_r, mu_c, b_r, b_c, a_mat,
                           ti_mat, bx, rv)


@inner
def _sensitivity_residuals(udot, q, acc, vs, sigma, fp, s0, ds, h, mu_r, mu_c, b_r, b_c, a_mat,
                           ti_mat, bx, rv):
    """:func:`sensitivity_residuals` (its arguments), inside other kernels."""
    k, n = ds.shape[0], ds.shape[2]
    g = np.empty((3, n, 12))
    xr, xc = np.empty((n, 6)), np.empty((n, 6), dtype=np.complex128)
    for p in range(k):
        for i in range(3):
            inv = 1.0 / sigma[p, i]
            for b in range(n):
                for c in range(3):
                    g[i, b, c] = s0[p, b, 6 + c] + ds[p, i, b, 6 + c]
                x0 = s0[p, b, 3] + ds[p, i, b, 3]
                x1 = s0[p, b, 4] + ds[p, i, b, 4]
                x2 = s0[p, b, 5] + ds[p, i, b, 5]
                w0, w1, w2 = vs[i, b, 3], vs[i, b, 4], vs[i, b, 5]
                g[i, b, 3] = s0[p, b, 9] + ds[p, i, b, 9] + w1 * x2 - w2 * x1
                g[i, b, 4] = s0[p, b, 10] + ds[p, i, b, 10] + w2 * x0 - w0 * x2
                g[i, b, 5] = s0[p, b, 11] + ds[p, i, b, 11] + w0 * x1 - w1 * x0
                a = _rotate(q[p, i, b, 3:], udot[p, i, b, 3:], False)
                for c in range(3):
                    g[i, b, 6 + c] = (udot[p, i, b, c] - acc[i, b, c]) * inv + fp[p, i, b, c]
                    g[i, b, 9 + c] = (a[c] - acc[i, b, 3 + c]) * inv + fp[p, i, b, 3 + c]
        for b in range(n):
            for c in range(12):
                r0 = ds[p, 0, b, c] - h * (a_mat[0, 0] * g[0, b, c] + a_mat[0, 1] * g[1, b, c]
                                           + a_mat[0, 2] * g[2, b, c])
                r1 = ds[p, 1, b, c] - h * (a_mat[1, 0] * g[0, b, c] + a_mat[1, 1] * g[1, b, c]
                                           + a_mat[1, 2] * g[2, b, c])
                r2 = ds[p, 2, b, c] - h * (a_mat[2, 0] * g[0, b, c] + a_mat[2, 1] * g[1, b, c]
                                           + a_mat[2, 2] * g[2, b, c])
                t0 = ti_mat[0, 0] * r0 + ti_mat[0, 1] * r1 + ti_mat[0, 2] * r2
                t1 = ti_mat[1, 0] * r0 + ti_mat[1, 1] * r1 + ti_mat[1, 2] * r2
                t2 = ti_mat[2, 0] * r0 + ti_mat[2, 1] * r1 + ti_mat[2, 2] * r2
                cplx = -mu_c * complex(t1, t2)
                if c < 6:
                    xr[b, c], xc[b, c] = -mu_r * t0, cplx
                else:
                    rv[p, 6 * b + c - 6] = -mu_r * t0
                    rv[k + p, 6 * b + c - 6] = cplx.real
                    rv[2 * k + p, 6 * b + c - 6] = cplx.imag
        for b in range(n):
            for i in range(6):
                sr, sc = 0.0, 0.0j
                for j in range(6):
                    sr += b_r[b, i, j] * xr[b, j]
                    sc += b_c[b, i, j] * xc[b, j]
                bx[p, 6 * b + i] = sr
                bx[k + p, 6 * b + i] = sc.real
                bx[2 * k + p, 6 * b + i] = sc.imag


@inner
def _sensitivity_iteration(table, scalars, elements, system, two_alpha, beta2, nc, qs, vs, s0, ds,
                           step, base, lam0, factors, acc, fp, h, mu_r, mu_c, b_r, b_c, a_mat, ti_mat,
                           bx, rv):
    """The first half of an iteration of the sensitivities' stage equations with the model
    evaluated in the same call: :func:`sensitivity_moves` of the stage states ``qs`` (3, n, 7),
    global velocities ``vs`` (3, n, 6) (relative step ``step``), the accelerations of the moved
    states near their stages (:func:`mbsim.kernels.fused.nearby_accelerations` of the model's plan
    ``table, scalars, elements, system`` with Baumgarte terms ``two_alpha``, ``beta2``; ``nc``
    constraint rows; ``base`` (3k,) the stage of each moved state, ``lam0`` (3, nc) and
    ``factors`` (3, nc, nc) the stages' multipliers and Schur factors), then
    :func:`sensitivity_residuals` (its other arguments and outputs ``bx``, ``rv``). The same
    numbers as those three calls one by one."""
    k, n = ds.shape[0], ds.shape[2]
    sigma = np.empty((k, 3))
    moved_q, moved_u = np.empty((k, 3, n, 7)), np.empty((k, 3, n, 6))
    _sensitivity_moves(qs, vs, s0, ds, step, sigma, moved_q, moved_u)
    udot = np.empty((3 * k, 6 * n))
    _nearby(table, scalars, elements, system, two_alpha, beta2, moved_q.reshape(3 * k, n, 7),
            moved_u.reshape(3 * k, n, 6), base, lam0, factors, udot)
    _sensitivity_residuals(udot.reshape(k, 3, n, 6), moved_q, acc, vs, sigma, fp, s0, ds, h, mu_r,
                           mu_c, b_r, b_c, a_mat, ti_mat, bx, rv)


@entry("i8(f8[:, ::1], f8[:, ::1], c16[:, ::1], f8[:, :, ::1], c16[:, :, ::1], f8[:, ::1], "
       "f8[:, :, ::1], f8[:, :, :, ::1], i8, i8[::1], f8[::1], f8[::1], f8[::1], f8, f8, f8)")
def sensitivity_update(bx, dv_r, dv_c, b_r, b_c, t_mat, s0, ds, it, active, previous, eta, floor,
                       tolerance, noise_floor, size_floor):
    """The second half of iteration ``it`` (from 0) of the sensitivities' stage equations, for
    the k' parameters ``active[:k']`` still iterating (k' = ``ds.shape[0]``), after
    :func:`sensitivity_residuals` and the solves of the velocity systems for ``δV`` (``dv_r``
    (k', 6n) real, ``dv_c`` (k', 6n) complex): ``δX = B r_X + B δV`` for each system, ``δ = T
    (δ_real, Re δ_complex, Im δ_complex)`` and ``ds += δ`` in place; then the convergence test.

    The change of parameter p is ``max|δ_p| / max(max|s0_p + ds_p|, floor)``, ``floor =
    size_floor ×`` the largest sensitivity of the first iteration (kept in ``floor`` (1,));
    after the first iteration its contraction estimate ``eta[p]`` (k, by parameter, in and out)
    becomes ``ρ/(1 − ρ)``, ``ρ`` the ratio to its ``previous`` change (k, by parameter,
    updated). It has converged when ``η × change ≤ tolerance``, the change is below ``1e-3
    tolerance``, or it is below ``noise_floor`` and no longer halving; the others stay, in
    order, at the start of ``active``. Returns their number, or −1 when a change is not finite
    or (from the third iteration) one grows above ``noise_floor``."""
    return _sensitivity_update(bx, dv_r, dv_c, b_r, b_c, t_mat, s0, ds, it, active, previous, eta,
                               floor, tolerance, noise_floor, size_floor)


@inner
def _sensitivity_update(bx, dv_r, dv_c, b_r, b_c, t_mat, s0, ds, it, active, previous, eta, floor,
                        tolerance, noise_floor, size_floor):
    """:func:`sensitivity_update` (its arguments), inside other kernels."""
    k, n = ds.shape[0], ds.shape[2]
    step, size = np.empty(k), np.empty(k)
    for p in range(k):
        biggest_step, biggest = 0.0, 0.0
        for b in range(n):
            for c in range(12):
                row = 6 * b + c % 6
                if c < 6:
                    sr, sc = bx[p, row], complex(bx[k + p, row], bx[2 * k + p, row])
                    for j in range(6):
                        sr += b_r[b, c, j] * dv_r[p, 6 * b + j]
                        sc += b_c[b, c, j] * dv_c[p, 6 * b + j]
                    z0, z1, z2 = sr, sc.real, sc.imag
                else:
                    z0, z1, z2 = dv_r[p, row], dv_c[p, row].real, dv_c[p, row].imag
                for i in range(3):
                    d = t_mat[i, 0] * z0 + t_mat[i, 1] * z1 + t_mat[i, 2] * z2
                    ds[p, i, b, c] += d
                    biggest_step = max(biggest_step, abs(d))
                    biggest = max(biggest, abs(s0[p, b, c] + ds[p, i, b, c]))
        step[p], size[p] = biggest_step, biggest
    if it == 0:
        biggest = 0.0
        for p in range(k):
            biggest = max(biggest, size[p])
        floor[0] = size_floor * biggest
    change = np.empty(k)
    for p in range(k):
        change[p] = step[p] / max(size[p], max(floor[0], 1e-300))
        if not math.isfinite(change[p]):
            return -1
    done = np.empty(k, dtype=np.bool_)
    for a in range(k):
        p = active[a]
        if it:
            rate = change[a] / previous[p]
            eta[p] = rate / max(1.0 - rate, 1e-300) if rate < 1.0 else math.inf
        done[a] = (eta[p] * change[a] <= tolerance or change[a] <= 1e-3 * tolerance
                   or (change[a] <= noise_floor and change[a] > 0.5 * previous[p]))
    if it >= 2:
        for a in range(k):
            if not done[a] and change[a] > noise_floor and change[a] > previous[active[a]]:
                return -1                      # diverging: the iteration matrix is too far off
    left = 0
    for a in range(k):
        if not done[a]:
            p = active[a]
            previous[p] = change[a]
            active[left] = p
            left += 1
    return left


@entry("void(f8[:, :, :, ::1], f8[:, :, :, ::1], i8[::1], i8[::1], i8, f8[::1], f8, "
       "f8[:, :, ::1], i8[::1], f8[:, :, ::1], i8[::1])")
def secant_step(before, part, now, active, left, change, floor, last, seen, pool, state):
    """The secant (Anderson) acceleration of an iteration of the sensitivities' stage equations
    (:mod:`mbsim.sensitivity`), after its update: ``before`` and ``part`` (r, 3, n, 12) the
    stage sensitivities of the parameters ``now`` (r,) before and after the update ``f = part
    − before``, ``active[:left]`` those still iterating, ``change`` (k,) their relative changes
    (:func:`sensitivity_update`'s ``previous``).

    The equations are linear with one iteration operator for every parameter, so any
    parameter's two successive iterates give a secant pair ``(Δx, Δf)`` of it: each update of a
    parameter seen in the previous iteration adds one to ``pool`` (P, 2, L), L = 3 · n · 12,
    normalised to ``|Δf| = 1``, the oldest replaced once P are held (``state`` (2,): pairs held,
    next slot; ``last`` (k, 2, L) and ``seen`` (k,) each parameter's last iterate and update).
    Each parameter still iterating then moves to ``x + f − (ΔX + ΔF) γ``, ``γ`` the least-squares
    solution of ``ΔF γ ≈ f`` (modified Gram–Schmidt, nearly dependent pairs left out): for a
    linear map the iterate that the pairs' span predicts (Anderson mixing, as GMRES). Only
    parameters still iterating with a change above ``floor`` give pairs and take the step:
    below it the updates are mostly the difference quotients' round-off, which the pairs
    would carry into every parameter's step (at tolerances below the noise floor the
    iteration then grew instead of settling)."""
    _secant_step(before, part, now, active, left, change, floor, last, seen, pool, state)


@inner
def _secant_step(before, part, now, active, left, change, floor, last, seen, pool, state):
    """:func:`secant_step` (its arguments), inside other kernels."""
    r, length, capacity = now.shape[0], last.shape[2], pool.shape[0]
    xb, xp = before.reshape((r, length)), part.reshape((r, length))
    row = np.full(last.shape[0], -1)
    moving = np.zeros(last.shape[0], dtype=np.bool_)
    for b in range(left):
        moving[active[b]] = change[active[b]] > floor
    for a in range(r):
        p = now[a]
        row[p] = a
        if seen[p] and moving[p]:
            norm = 0.0
            for j in range(length):
                d = (xp[a, j] - xb[a, j]) - last[p, 1, j]
                norm += d * d
            if norm > 0.0:
                scale, slot = 1.0 / math.sqrt(norm), state[1]
                for j in range(length):
                    pool[slot, 0, j] = (xb[a, j] - last[p, 0, j]) * scale
                    pool[slot, 1, j] = ((xp[a, j] - xb[a, j]) - last[p, 1, j]) * scale
                state[1] = (slot + 1) % capacity
                state[0] = min(state[0] + 1, capacity)
        for j in range(length):
            last[p, 0, j] = xb[a, j]
            last[p, 1, j] = xp[a, j] - xb[a, j]
        seen[p] = 1
    held = state[0]
    if held == 0 or left <= 0:
        return
    q, rr, kept = np.empty((held, length)), np.zeros((held, held)), np.zeros(held, dtype=np.bool_)
    for i in range(held):                      # ΔF = Q R over the pairs kept (each |Δf| = 1)
        for j in range(length):
            q[i, j] = pool[i, 1, j]
        for m in range(i):
            if kept[m]:
                dot = 0.0
                for j in range(length):
                    dot += q[m, j] * q[i, j]
                rr[m, i] = dot
                for j in range(length):
                    q[i, j] -= dot * q[m, j]
        norm = 0.0
        for j in range(length):
            norm += q[i, j] * q[i, j]
        norm = math.sqrt(norm)
        if norm > 1e-8:
            kept[i], rr[i, i] = True, norm
            for j in range(length):
                q[i, j] /= norm
    f, gamma = np.empty(length), np.zeros(held)
    for b in range(left):
        if not moving[active[b]]:
            continue
        a = row[active[b]]
        for j in range(length):
            f[j] = xp[a, j] - xb[a, j]
        for i in range(held - 1, -1, -1):     # γ = R⁻¹ Qᵀ f
            gamma[i] = 0.0
            if kept[i]:
                dot = 0.0
                for j in range(length):
                    dot += q[i, j] * f[j]
                for m in range(i + 1, held):
                    dot -= rr[i, m] * gamma[m]
                gamma[i] = dot / rr[i, i]
        for i in range(held):
            if gamma[i] != 0.0:
                for j in range(length):
                    xp[a, j] -= gamma[i] * (pool[i, 0, j] + pool[i, 1, j])


@entry("i8(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, i8, f8[:, :, ::1], f8[:, :, ::1], "
       "f8[:, :, ::1], f8[:, :, :, ::1], f8, f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], "
       "f8[:, :, :, ::1], f8, f8, c16, f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1, :], i4[::1], "
       "f8[:, ::1], f8[:, :, ::1], c16[::1, :], i4[::1], c16[:, :, ::1], i8[::1], i8, f8, f8, f8, "
       "i8, f8, f8[::1], i8[::1])")
def sensitivity_solve(table, scalars, elements, system, two_alpha, beta2, nc, qs, vs, s0, ds, step,
                      lam0, schur, acc, fp, h, mu_r, mu_c, a_mat, ti_mat, t_mat, lu_r, piv_r, kx, b_r,
                      lu_c, piv_c, b_c, routines, iterations, tolerance, noise_floor, size_floor, pairs,
                      secant_floor, eta, counts):
    """A step's whole iteration of the sensitivities' stage equations (:mod:`mbsim.sensitivity`)
    for a model evaluated in one call, from the predicted ``ds`` (k, 3, n, 12; the converged
    ``S_i − S_0`` on return): at most ``iterations`` times :func:`_sensitivity_iteration` (the
    moved stage states of the parameters still iterating, their accelerations near their stages
    ``lam0`` (3, nc), ``schur`` (3, nc, nc), the residuals), ``r_V + K_x B r_X`` (BLAS),
    the solves with the real and complex reduced iteration matrices (``lu_r, piv_r``, ``lu_c,
    piv_c``: :func:`mbsim.lapack.getrf`; LAPACK), :func:`sensitivity_update` and, with
    ``pairs`` > 0, :func:`secant_step` (a pool of that many pairs, above ``secant_floor``), as
    :meth:`mbsim.sensitivity.SensitivityReplay._iterate` does them one call each: the same
    numbers.
    ``routines``: :func:`mbsim.lapack.addresses`; ``eta`` (k,) the contraction estimates, in
    and out; ``counts`` (2,) gets the moved states evaluated and the iterations made added.
    Returns the iterations made when every parameter has converged, 0 when not in
    ``iterations``, −1 when a change is not finite or one diverges."""
    k, n = ds.shape[0], ds.shape[2]
    m = 6 * n
    active = np.arange(k)
    previous = np.full(k, np.inf)
    floor = np.zeros(1)
    base = np.empty(3 * k, dtype=np.int64)
    for a in range(3 * k):
        base[a] = a % 3
    length = 3 * n * 12
    last, seen = np.empty((k, 2, length)), np.zeros(k, dtype=np.int64)
    pool, state = np.empty((max(pairs, 1), 2, length)), np.zeros(2, dtype=np.int64)
    left = k
    for it in range(iterations):
        whole = left == k
        now = active[:left].copy()
        if whole:
            part, s0_part, fp_part = ds, s0, fp
        else:
            part, s0_part = np.empty((left, 3, n, 12)), np.empty((left, n, 12))
            fp_part = np.empty((left, 3, n, 6))
            for a in range(left):
                part[a], s0_part[a], fp_part[a] = ds[now[a]], s0[now[a]], fp[now[a]]
        bx, rv = np.empty((3 * left, m)), np.empty((3 * left, m))
        _sensitivity_iteration(table, scalars, elements, system, two_alpha, beta2, nc, qs, vs, s0_part,
                               part, step, base[:3 * left], lam0, schur, acc, fp_part, h, mu_r, mu_c,
                               b_r, b_c, a_mat, ti_mat, bx, rv)
        counts[0] += 3 * left
        add_product_transposed(routines[DGEMM], bx, kx, rv)           # r_V + K_x B r_X
        dv_r = rv[:left].copy()
        getrs(routines[DGETRS], lu_r, piv_r, dv_r)
        dv_c = np.empty((left, m), dtype=np.complex128)
        for p in range(left):
            for j in range(m):
                dv_c[p, j] = complex(rv[left + p, j], rv[2 * left + p, j])
        getrs(routines[ZGETRS], lu_c, piv_c, dv_c)
        before = part.copy()
        left = _sensitivity_update(bx, dv_r, dv_c, b_r, b_c, t_mat, s0_part, part, it, active, previous,
                                   eta, floor, tolerance, noise_floor, size_floor)
        if pairs > 0 and left > 0:
            _secant_step(before, part, now, active, left, previous, secant_floor, last, seen, pool,
                         state)
        if not whole:
            for a in range(now.shape[0]):
                ds[now[a]] = part[a]
        counts[1] += 1
        if left < 0:
            return -1
        if left == 0:
            return it + 1
    return 0


def velocity_matrix(mu, kx, ku, omega, blocks, out):
    """The reduced iteration matrix ``μ I − K_u − K_x B`` into ``out`` (6n, 6n, Fortran order:
    what LAPACK factors in place, :func:`mbsim.lapack.getrf`) and the blocks
    ``B = (μ I − D)⁻¹`` into ``blocks`` (n, 6, 6) (:func:`_velocity_matrix`): real ``mu``,
    ``blocks`` and ``out``, or all three complex (one compiled entry each)."""
    kernel = _complex_velocity_matrix if np.iscomplexobj(out) else _real_velocity_matrix
    kernel(mu, kx, ku, omega, blocks, out)


@entry("void(f8, f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[::1, :])")
def _real_velocity_matrix(mu, kx, ku, omega, blocks, out):
    _velocity_matrix(mu, kx, ku, omega, blocks, out)


@entry("void(c16, f8[:, ::1], f8[:, ::1], f8[:, ::1], c16[:, :, ::1], c16[::1, :])")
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
