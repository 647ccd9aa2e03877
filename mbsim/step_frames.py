"""Compiled maps between the integrators' local step coordinates and the body state.

Positions of ``n`` bodies ``q`` (..., n, 7) = CoM ``r`` and Euler parameters ``p`` (body → global);
a local displacement ``X`` (..., n, 6) = ``(Δr, Θ)`` with ``Θ`` a *global* rotation vector about
the step start ``q_0``: ``q_0 ⊕ X = (r_0 + Δr, exp(Θ) ⊗ p_0)``. Velocities are carried globally,
``v = (ṙ, ω)``, and converted to the body-frame ``u = (ṙ, ω')`` of :mod:`mbsim.state` with
``ω' = Aᵀ(p) ω``. These run on every Newton iteration of :mod:`mbsim.stepper` and
:mod:`mbsim.radau`: compiled (numba), any number of leading batch axes.
"""

from __future__ import annotations

import math

import numpy as np

from mbsim.kernels.compiled import entry, inner


@inner
def _rotate(p, x, transpose):
    """``A(p) x`` (or ``Aᵀ(p) x``) for unit ``p`` without forming A:
    ``x + 2 e0 (e × x) + 2 e × (e × x)`` (sign of ``e`` flipped for the transpose)."""
    e0 = p[0]
    s = -1.0 if transpose else 1.0
    e1, e2, e3 = s * p[1], s * p[2], s * p[3]
    t1 = 2.0 * (e2 * x[2] - e3 * x[1])
    t2 = 2.0 * (e3 * x[0] - e1 * x[2])
    t3 = 2.0 * (e1 * x[1] - e2 * x[0])
    return (x[0] + e0 * t1 + (e2 * t3 - e3 * t2),
            x[1] + e0 * t2 + (e3 * t1 - e1 * t3),
            x[2] + e0 * t3 + (e1 * t2 - e2 * t1))


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1], b1)")
def _rotate_rows(q, u, out, transpose):
    """Rows of ``u`` rotated by the rows of ``q``, repeated cyclically (one set of bodies for a
    batch of states, or one row per state)."""
    nq = q.shape[0]
    for k in range(u.shape[0]):
        r = _rotate(q[k % nq, 3:], u[k, 3:], transpose)
        out[k, 0], out[k, 1], out[k, 2] = u[k, 0], u[k, 1], u[k, 2]
        out[k, 3], out[k, 4], out[k, 5] = r[0], r[1], r[2]


def _rows(a, width):
    return np.ascontiguousarray(a, dtype=float).reshape(-1, width)


def to_global(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Body-frame ``(ṙ, ω')`` (or ``(r̈, ω̇')``) → global ``(ṙ, A ω')``; q (..., n, 7), u (..., n, 6)."""
    out = np.empty(u.shape)
    _rotate_rows(_rows(q, 7), _rows(u, 6), out.reshape(-1, 6), False)
    return out


def to_body(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Global ``(ṙ, ω)`` → body-frame ``(ṙ, Aᵀ ω)``; q (..., n, 7), v (..., n, 6)."""
    out = np.empty(v.shape)
    _rotate_rows(_rows(q, 7), _rows(v, 6), out.reshape(-1, 6), True)
    return out


@inner
def _product(a0, a1, a2, a3, b0, b1, b2, b3):
    """Quaternion product ``a ⊗ b`` of Euler parameters, as a tuple."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
            a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
            a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1)


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def _compose(q0, x, out):
    n = q0.shape[0]
    for k in range(x.shape[0]):
        b = k % n
        out[k, 0] = q0[b, 0] + x[k, 0]
        out[k, 1] = q0[b, 1] + x[k, 1]
        out[k, 2] = q0[b, 2] + x[k, 2]
        t1, t2, t3 = x[k, 3], x[k, 4], x[k, 5]
        angle = math.sqrt(t1 * t1 + t2 * t2 + t3 * t3)
        c = math.cos(0.5 * angle)
        s = 0.5 - angle * angle / 48.0 if angle < 1e-8 else math.sin(0.5 * angle) / angle
        a0, a1, a2, a3 = c, s * t1, s * t2, s * t3              # exp(Θ)
        b0, b1, b2, b3 = q0[b, 3], q0[b, 4], q0[b, 5], q0[b, 6]
        p0, p1, p2, p3 = _product(a0, a1, a2, a3, b0, b1, b2, b3)
        norm = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
        out[k, 3], out[k, 4], out[k, 5], out[k, 6] = p0 / norm, p1 / norm, p2 / norm, p3 / norm


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def _stage_bodies(q0, v0, w, q_out, u_out):
    _compose(q0, w[:, :6], q_out)
    n = q0.shape[0]
    v = np.empty(6)
    for k in range(w.shape[0]):
        b = k % n
        for c in range(6):
            v[c] = v0[b, c] + w[k, 6 + c]
        r = _rotate(q_out[k, 3:], v[3:], True)
        u_out[k, 0], u_out[k, 1], u_out[k, 2] = v[0], v[1], v[2]
        u_out[k, 3], u_out[k, 4], u_out[k, 5] = r[0], r[1], r[2]


def stage_bodies(q0: np.ndarray, v0: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``q_0 ⊕ X`` (..., n, 7) and body-frame velocities ``to_body(q, v_0 + ΔV)``
    (..., n, 6) of stage increments ``w = (X, ΔV)`` (..., n, 12) about ``(q_0, v_0)`` (n, 7),
    (n, 6): :func:`compose` and :func:`to_body` in one compiled pass."""
    q = np.empty(w.shape[:-1] + (7,))
    u = np.empty(w.shape[:-1] + (6,))
    _stage_bodies(_rows(q0, 7), _rows(v0, 6), _rows(w, 12), q.reshape(-1, 7), u.reshape(-1, 6))
    return q, u


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, "
       "::1])")
def _polynomial_bodies(q0, v0, coeff, s1, s2, s3, q_out, u_out):
    n = q0.shape[0]
    w = np.empty((s1.shape[0] * n, 12))
    for t in range(s1.shape[0]):
        for b in range(n):
            for c in range(12):
                w[t * n + b, c] = s1[t] * coeff[0, b, c] + s2[t] * coeff[1, b, c] + s3[t] * coeff[2, b, c]
    _stage_bodies(q0, v0, w, q_out, u_out)


def polynomial_bodies(q0: np.ndarray, v0: np.ndarray, coeff: np.ndarray, s) -> tuple[np.ndarray, np.ndarray]:
    """:func:`stage_bodies` of the increments ``w(s) = s c_1 + s² c_2 + s³ c_3`` of a cubic
    without constant term (``coeff`` (3, n, 12)) at ``s`` (a scalar or (k,): then (k, n, ·)), in
    one compiled pass; ``s²`` and ``s³`` are formed as ``s * s`` and ``s ** 3`` by NumPy, so the
    values are those of the same NumPy expression."""
    s1 = np.atleast_1d(np.asarray(s, dtype=float))
    shape = np.shape(s) + coeff.shape[1:2]
    q = np.empty(shape + (7,))
    u = np.empty(shape + (6,))
    _polynomial_bodies(_rows(q0, 7), _rows(v0, 6), np.ascontiguousarray(coeff, dtype=float), s1,
                       s1 * s1, s1**3, q.reshape(-1, 7), u.reshape(-1, 6))
    return q, u


def compose(q0: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Positions ``q_0 ⊕ X``: ``r_0 + Δr`` and ``exp(Θ) ⊗ p_0`` (renormalised), X (..., n, 6)."""
    out = np.empty(x.shape[:-1] + (7,))
    _compose(_rows(q0, 7), _rows(x, 6), out.reshape(-1, 7))
    return out


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def _local(q0, q, out):
    n = q0.shape[0]
    for k in range(q.shape[0]):
        b = k % n
        out[k, 0] = q[k, 0] - q0[b, 0]
        out[k, 1] = q[k, 1] - q0[b, 1]
        out[k, 2] = q[k, 2] - q0[b, 2]
        a0, a1, a2, a3 = q[k, 3], q[k, 4], q[k, 5], q[k, 6]
        b0, b1, b2, b3 = q0[b, 3], -q0[b, 4], -q0[b, 5], -q0[b, 6]   # p ⊗ p_0⁻¹
        p0, p1, p2, p3 = _product(a0, a1, a2, a3, b0, b1, b2, b3)
        if p0 < 0.0:
            p0, p1, p2, p3 = -p0, -p1, -p2, -p3
        s = math.sqrt(p1 * p1 + p2 * p2 + p3 * p3)
        f = 2.0 / max(p0, 1e-300) if s < 1e-8 else 2.0 * math.atan2(s, p0) / s
        out[k, 3], out[k, 4], out[k, 5] = f * p1, f * p2, f * p3


def local(q0: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``X`` with ``q_0 ⊕ X = q`` (|Θ| ≤ π); q (..., n, 7) → (..., n, 6)."""
    out = np.empty(q.shape[:-1] + (6,))
    _local(_rows(q0, 7), _rows(q, 7), out.reshape(-1, 6))
    return out


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def _displace(q, dx, out):
    for k in range(q.shape[0]):
        out[k, 0] = q[k, 0] + dx[k, 0]
        out[k, 1] = q[k, 1] + dx[k, 1]
        out[k, 2] = q[k, 2] + dx[k, 2]
        t1, t2, t3 = dx[k, 3], dx[k, 4], dx[k, 5]
        angle = math.sqrt(t1 * t1 + t2 * t2 + t3 * t3)
        half = 0.5 * angle
        s = 0.5 - angle * angle / 48.0 if angle < 1e-8 else math.sin(half) / angle
        b0, b1, b2, b3 = math.cos(half), s * t1, s * t2, s * t3      # exp(δπ')
        a0, a1, a2, a3 = q[k, 3], q[k, 4], q[k, 5], q[k, 6]
        p0 = a0 * b0 - (a1 * b1 + a2 * b2 + a3 * b3)
        p1 = a0 * b1 + b0 * a1 + (a2 * b3 - a3 * b2)
        p2 = a0 * b2 + b0 * a2 + (a3 * b1 - a1 * b3)
        p3 = a0 * b3 + b0 * a3 + (a1 * b2 - a2 * b1)
        norm = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
        out[k, 3], out[k, 4], out[k, 5], out[k, 6] = p0 / norm, p1 / norm, p2 / norm, p3 / norm


def displace(q: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Positions ``q`` (..., n, 7) moved by ``dx`` (..., n, 6) = ``(δr, δπ')`` with the rotation
    in body axes: ``(r + δr, p ⊗ exp(δπ'))`` (renormalised; leading axes broadcast, e.g. one
    state moved along a batch of ``dx``), the operations of :func:`mbsim.rotations.rotate_body`
    in the same order (equal bit for bit, ``tests/test_step_frames.py``)."""
    shape = np.broadcast_shapes(q.shape[:-1], dx.shape[:-1])
    out = np.empty(shape + (7,))
    _displace(_rows(np.broadcast_to(q, shape + (7,)), 7), _rows(np.broadcast_to(dx, shape + (6,)), 6),
              out.reshape(-1, 7))
    return out
