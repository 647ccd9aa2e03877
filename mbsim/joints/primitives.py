"""Compiled constraint primitives (Nikravesh) and the kernel that evaluates all joints at once.

All vectors are global 3-vectors; ``w_i, w_j`` are global angular velocities. A primitive gives
one scalar constraint: ``phi``, the gradients with respect to the virtual displacement ``δr`` and
the *global* virtual rotation ``δπ`` of body i and body j, and ``gamma``, the part of ``Φ̈`` not
proportional to accelerations, with the sign of Eq. (1): ``Φ_q u̇ = γ``. Conversion to
body-frame rotations ``δπ'`` (``δπ = A δπ'``, so the gradient becomes ``Aᵀ ∂Φ/∂π``) is done by
:func:`joint_terms`. Identities used: ``δa = δπ × a`` for a body-fixed vector,
``ä = ω̇ × a + ω × (ω × a)``, and ``ω̇ = A ω̇'``.

A joint type is a short *program*: one row code per equation with two frame-axis indices
(``ROW_*`` below; axes 0, 1, 2 are ``f, g, h`` of the joint frame on body i or j).
"""

from __future__ import annotations

import math

import numpy as np

from mbsim.kernels.compiled import entry, inner
from mbsim.kernels.vec3 import add, cross, dot, matvec, matvec_t, neg, row, scale, sub

ROW_SPHERICAL = 0
"""``Φ = d_k`` (component k of ``d``, k = first index)."""
ROW_DOT1 = 1
"""``Φ = a_i · a_j`` (axis a of frame i, axis b of frame j)."""
ROW_DOT2 = 2
"""``Φ = a_i · d`` (axis a of frame i)."""
ROW_DISTANCE = 3
"""``Φ = ½ (d·d − L²)``."""
ROW_DRIVE_TRANSLATION = 4
"""``Φ = h_i · d − f(t)``."""
ROW_DRIVE_ROTATION = 5
"""``Φ = θ − f(t)`` wrapped to (−π, π], θ the twist of ``f_j`` about ``h_i``."""

_ZERO = (0.0, 0.0, 0.0)


@inner
def _wwx(w, a):
    """``ω × (ω × a)``."""
    return cross(w, cross(w, a))


@inner
def spherical(k, d, s_i, s_j, w_i, w_j):
    """``Φ = d_k`` (component k = x, y, z of ``d = P_j − P_i``).

    ``δd = δr_j + δπ_j × s_j − δr_i − δπ_i × s_i``: ``δr`` gradients ``∓e_k``, rotation gradients
    ``e_k × s_i`` (body i; row k of ``s̃_i``) and ``−e_k × s_j`` (body j);
    ``γ = −[ω_j×(ω_j×s_j) − ω_i×(ω_i×s_i)]_k``.
    """
    e = (1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0, 1.0 if k == 2 else 0.0)
    gamma = -sub(_wwx(w_j, s_j), _wwx(w_i, s_i))[k]
    return d[k], neg(e), cross(e, s_i), e, neg(cross(e, s_j)), gamma


@inner
def dot1(a_i, a_j, w_i, w_j):
    """``Φ = a_i · a_j`` for unit vectors fixed in body i and body j.

    ``δΦ = δπ_i·(a_i × a_j) + δπ_j·(a_j × a_i)``;
    ``γ = −[(ω_i×(ω_i×a_i))·a_j + 2 (ω_i×a_i)·(ω_j×a_j) + a_i·(ω_j×(ω_j×a_j))]``.
    """
    c = cross(a_i, a_j)
    wa_i, wa_j = cross(w_i, a_i), cross(w_j, a_j)
    gamma = -(dot(cross(w_i, wa_i), a_j) + 2.0 * dot(wa_i, wa_j) + dot(a_i, cross(w_j, wa_j)))
    return dot(a_i, a_j), _ZERO, c, _ZERO, neg(c), gamma


@inner
def dot2(a_i, d, ddot, s_i, s_j, w_i, w_j):
    """``Φ = a_i · d`` with ``d = P_j − P_i = r_j + s_j − r_i − s_i``.

    ``δΦ = −a_i·δr_i + δπ_i·(a_i × (d + s_i)) + a_i·δr_j + δπ_j·(s_j × a_i)``;
    ``γ = −[(ω_i×(ω_i×a_i))·d + 2 (ω_i×a_i)·ḋ + a_i·(ω_j×(ω_j×s_j) − ω_i×(ω_i×s_i))]``.
    """
    wa_i = cross(w_i, a_i)
    gamma = -(dot(cross(w_i, wa_i), d) + 2.0 * dot(wa_i, ddot)
              + dot(a_i, sub(_wwx(w_j, s_j), _wwx(w_i, s_i))))
    return dot(a_i, d), neg(a_i), cross(a_i, add(d, s_i)), a_i, cross(s_j, a_i), gamma


@inner
def distance(d, ddot, s_i, s_j, w_i, w_j, length):
    """``Φ = ½ (d·d − L²)``: ``δΦ = d·δd``; ``γ = −[ḋ·ḋ + d·(ω_j×(ω_j×s_j) − ω_i×(ω_i×s_i))]``."""
    gamma = -(dot(ddot, ddot) + dot(d, sub(_wwx(w_j, s_j), _wwx(w_i, s_i))))
    phi = 0.5 * (dot(d, d) - length * length)
    return phi, neg(d), cross(d, s_i), d, cross(s_j, d), gamma


@inner
def twist(f_i, g_i, f_j, w_i, w_j):
    """``Φ = θ = atan2(f_j·g_i, f_j·f_i)``, the angle of body j about ``h_i``.

    With ``s = f_j·g_i``, ``c = f_j·f_i``, ``ρ = s² + c²``: ``δθ = (c δs − s δc)/ρ`` with
    ``δ(a·b) = δπ_a·(a × b) + δπ_b·(b × a)``, so ``∂θ/∂π_i = (c g_i×f_j − s f_i×f_j)/ρ`` and
    ``∂θ/∂π_j = −∂θ/∂π_i`` (as :func:`mbsim.rotations.twist_angle`). With ``q_s, q_c`` the
    velocity-quadratic parts of ``s̈, c̈`` (as in :func:`dot1`):
    ``γ = −[(c q_s − s q_c)/ρ − 2 θ̇ (c ċ + s ṡ)/ρ]``.
    """
    s = dot(f_j, g_i)
    c = dot(f_j, f_i)
    rho = s * s + c * c
    theta = math.atan2(s, c)
    grad_i = sub(scale(c / rho, cross(g_i, f_j)), scale(s / rho, cross(f_i, f_j)))
    wf_j, wg_i, wf_i = cross(w_j, f_j), cross(w_i, g_i), cross(w_i, f_i)
    s_dot = dot(wf_j, g_i) + dot(f_j, wg_i)
    c_dot = dot(wf_j, f_i) + dot(f_j, wf_i)
    wwf_j = cross(w_j, wf_j)
    q_s = dot(wwf_j, g_i) + 2.0 * dot(wf_j, wg_i) + dot(f_j, cross(w_i, wg_i))
    q_c = dot(wwf_j, f_i) + 2.0 * dot(wf_j, wf_i) + dot(f_j, cross(w_i, wf_i))
    theta_dot = (c * s_dot - s * c_dot) / rho
    gamma = -((c * q_s - s * q_c) / rho - 2.0 * theta_dot * (c * c_dot + s * s_dot) / rho)
    return theta, _ZERO, grad_i, _ZERO, neg(grad_i), gamma


@entry("void(f8[:, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, ::1], i8[::1], i8[::1], "
       "f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], i8[:, :, ::1], f8[::1], f8[:, :, "
       "::1], i8[::1], i8[::1], i8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1])")
def joint_terms(r, A, v, w, body_i, body_j, sp_i, sp_j, frame_i, frame_j, program, length,
                drive, row0, col_i, col_j, phi, jac, gamma, nu):
    """Φ, Φ_q, γ and ν of joints k = 0…nj−1 at B states, written into preallocated arrays.

    Parameters
    ----------
    r, v, w : ``(B, n + 1, 3)`` CoMs (m), CoM velocities (m/s), global angular velocities
        (rad/s); ``A`` ``(B, n + 1, 3, 3)`` body → global; row n is the ground.
    body_i, body_j : ``(nj,)`` body rows (``-1`` = ground).
    sp_i, sp_j : ``(nj, 3)`` attachment points from the CoMs, body axes (m).
    frame_i, frame_j : ``(nj, 3, 3)`` joint frames ``[f, g, h]`` (columns) in body axes.
    program : ``(nj, m_max, 3)`` row code and two axis indices per equation (``-1`` code: none).
    length : ``(nj,)`` distance-joint lengths L (m).
    drive : ``(Bd, nj, 3)`` driver value, rate and acceleration ``f, ḟ, f̈`` (Bd = 1 or B).
    row0 : ``(nj,)`` first row of joint k; ``col_i, col_j`` ``(nj,)`` first column of the six
        of body i / j (``(δr, δπ')``), ``-1``: not written (the ground).
    phi, gamma, nu : ``(B, rows)`` out; ``jac`` ``(B, rows, cols)`` out (zeroed by the caller).
    """
    n_ground = r.shape[1] - 1
    for b in range(r.shape[0]):
        bd = b if drive.shape[0] > 1 else 0
        for k in range(body_i.shape[0]):
            bi = body_i[k] if body_i[k] >= 0 else n_ground
            bj = body_j[k] if body_j[k] >= 0 else n_ground
            a_i = ((A[b, bi, 0, 0], A[b, bi, 0, 1], A[b, bi, 0, 2]),
                   (A[b, bi, 1, 0], A[b, bi, 1, 1], A[b, bi, 1, 2]),
                   (A[b, bi, 2, 0], A[b, bi, 2, 1], A[b, bi, 2, 2]))
            a_j = ((A[b, bj, 0, 0], A[b, bj, 0, 1], A[b, bj, 0, 2]),
                   (A[b, bj, 1, 0], A[b, bj, 1, 1], A[b, bj, 1, 2]),
                   (A[b, bj, 2, 0], A[b, bj, 2, 1], A[b, bj, 2, 2]))
            s_i = matvec(a_i, row(sp_i, k))
            s_j = matvec(a_j, row(sp_j, k))
            w_i = (w[b, bi, 0], w[b, bi, 1], w[b, bi, 2])
            w_j = (w[b, bj, 0], w[b, bj, 1], w[b, bj, 2])
            r_i = (r[b, bi, 0], r[b, bi, 1], r[b, bi, 2])
            r_j = (r[b, bj, 0], r[b, bj, 1], r[b, bj, 2])
            v_i = (v[b, bi, 0], v[b, bi, 1], v[b, bi, 2])
            v_j = (v[b, bj, 0], v[b, bj, 1], v[b, bj, 2])
            d = sub(add(r_j, s_j), add(r_i, s_i))
            ddot = sub(add(v_j, cross(w_j, s_j)), add(v_i, cross(w_i, s_i)))
            for e in range(program.shape[1]):
                code = program[k, e, 0]
                if code < 0:
                    break
                x, y = program[k, e, 1], program[k, e, 2]
                fi_x = matvec(a_i, (frame_i[k, 0, x], frame_i[k, 1, x], frame_i[k, 2, x]))
                fj_y = matvec(a_j, (frame_j[k, 0, y], frame_j[k, 1, y], frame_j[k, 2, y]))
                extra_nu = 0.0
                if code == ROW_SPHERICAL:
                    f, gri, gpi, grj, gpj, gam = spherical(x, d, s_i, s_j, w_i, w_j)
                elif code == ROW_DOT1:
                    f, gri, gpi, grj, gpj, gam = dot1(fi_x, fj_y, w_i, w_j)
                elif code == ROW_DOT2:
                    f, gri, gpi, grj, gpj, gam = dot2(fi_x, d, ddot, s_i, s_j, w_i, w_j)
                elif code == ROW_DISTANCE:
                    f, gri, gpi, grj, gpj, gam = distance(d, ddot, s_i, s_j, w_i, w_j, length[k])
                elif code == ROW_DRIVE_TRANSLATION:
                    f, gri, gpi, grj, gpj, gam = dot2(fi_x, d, ddot, s_i, s_j, w_i, w_j)
                    f = f - drive[bd, k, 0]
                    gam = gam + drive[bd, k, 2]
                    extra_nu = drive[bd, k, 1]
                else:
                    f_i = matvec(a_i, (frame_i[k, 0, 0], frame_i[k, 1, 0], frame_i[k, 2, 0]))
                    g_i = matvec(a_i, (frame_i[k, 0, 1], frame_i[k, 1, 1], frame_i[k, 2, 1]))
                    f_j = matvec(a_j, (frame_j[k, 0, 0], frame_j[k, 1, 0], frame_j[k, 2, 0]))
                    f, gri, gpi, grj, gpj, gam = twist(f_i, g_i, f_j, w_i, w_j)
                    f = (f - drive[bd, k, 0] + np.pi) % (2.0 * np.pi) - np.pi
                    gam = gam + drive[bd, k, 2]
                    extra_nu = drive[bd, k, 1]
                q = row0[k] + e
                phi[b, q] = f
                gamma[b, q] = gam
                nu[b, q] = extra_nu
                if col_i[k] >= 0:
                    bpi = matvec_t(a_i, gpi)
                    c = col_i[k]
                    for m in range(3):
                        jac[b, q, c + m] = gri[m]
                        jac[b, q, c + 3 + m] = bpi[m]
                if col_j[k] >= 0:
                    bpj = matvec_t(a_j, gpj)
                    c = col_j[k]
                    for m in range(3):
                        jac[b, q, c + m] = grj[m]
                        jac[b, q, c + 3 + m] = bpj[m]
