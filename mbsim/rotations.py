"""Euler-parameter algebra (Nikravesh's conventions, docs/conventions.md §3). Pure, vectorised functions.

This is the only module that spells out the components ``e0, e1, e2, e3`` of an Euler-parameter
vector ``p``. Every function accepts leading batch dimensions ``(...)``.

Conventions
-----------
``p = (e0, e1, e2, e3)``, ``|p| = 1``, ``e = (e1, e2, e3)``; rotation body → global

    A(p) = (2 e0² − 1) I + 2 (e eᵀ + e0 ẽ)

``G(p) = [−e, ẽ + e0 I]`` and ``L(p) = [−e, −ẽ + e0 I]`` (both 3×4), global angular velocity
``ω = 2 G ṗ``, body-frame angular velocity ``ω' = 2 L ṗ`` and ``ṗ = ½ Lᵀ ω'``.
A small body-frame rotation ``δπ'`` changes a body-fixed vector ``a = A a'`` by ``δa = A (δπ' × a')``.
"""

from __future__ import annotations

import math

import numpy as np

from mbsim.kernels.compiled import entry, inner


_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over the last axis (faster than ``np.cross`` for small arrays)."""
    return a.take(_NEXT, axis=-1) * b.take(_PREV, axis=-1) - a.take(_PREV, axis=-1) * b.take(_NEXT, axis=-1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a · b`` over the last axis."""
    return (a * b).sum(axis=-1)


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix ``ṽ`` with ``ṽ w = v × w``; ``(..., 3) -> (..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def normalize(p: np.ndarray) -> np.ndarray:
    """``p / |p|``; ``(..., 4) -> (..., 4)``."""
    p = np.asarray(p, dtype=float)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def rotation_matrix(p: np.ndarray) -> np.ndarray:
    """``A(p)`` (body → global) for unit ``p``; ``(..., 4) -> (..., 3, 3)``.

    Component form of ``A = (2e0² − 1) I + 2 (e eᵀ + e0 ẽ)``.
    """
    p = np.asarray(p, dtype=float)
    e0, e1, e2, e3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    a = np.empty(p.shape[:-1] + (3, 3))
    d = 2.0 * e0 * e0 - 1.0
    a[..., 0, 0] = d + 2.0 * e1 * e1
    a[..., 1, 1] = d + 2.0 * e2 * e2
    a[..., 2, 2] = d + 2.0 * e3 * e3
    a[..., 0, 1] = 2.0 * (e1 * e2 - e0 * e3)
    a[..., 1, 0] = 2.0 * (e1 * e2 + e0 * e3)
    a[..., 0, 2] = 2.0 * (e1 * e3 + e0 * e2)
    a[..., 2, 0] = 2.0 * (e1 * e3 - e0 * e2)
    a[..., 1, 2] = 2.0 * (e2 * e3 - e0 * e1)
    a[..., 2, 1] = 2.0 * (e2 * e3 + e0 * e1)
    return a


def l_matrix(p: np.ndarray) -> np.ndarray:
    """``L(p) = [−e, −ẽ + e0 I]``; ``(..., 4) -> (..., 3, 4)``; ``ω' = 2 L ṗ``."""
    p = np.asarray(p, dtype=float)
    e0, e = p[..., 0], p[..., 1:]
    out = np.empty(p.shape[:-1] + (3, 4))
    out[..., :, 0] = -e
    out[..., :, 1:] = -skew(e) + e0[..., None, None] * np.eye(3)
    return out


def g_matrix(p: np.ndarray) -> np.ndarray:
    """``G(p) = [−e, ẽ + e0 I]``; ``(..., 4) -> (..., 3, 4)``; ``ω = 2 G ṗ``."""
    p = np.asarray(p, dtype=float)
    e0, e = p[..., 0], p[..., 1:]
    out = np.empty(p.shape[:-1] + (3, 4))
    out[..., :, 0] = -e
    out[..., :, 1:] = skew(e) + e0[..., None, None] * np.eye(3)
    return out


def p_dot(p: np.ndarray, w_body: np.ndarray) -> np.ndarray:
    """``ṗ = ½ Lᵀ ω'`` (1/s) from the body-frame angular velocity ``ω'`` (rad/s).

    ``(..., 4), (..., 3) -> (..., 4)``; written out as a quaternion product ``½ p ⊗ (0, ω')``.
    """
    return 0.5 * multiply(p, np.concatenate([np.zeros(np.shape(w_body)[:-1] + (1,)), w_body], axis=-1))


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Composition ``p ⊗ q`` with ``A(p ⊗ q) = A(p) A(q)``; ``(..., 4), (..., 4) -> (..., 4)``."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    p0, pv = p[..., :1], p[..., 1:]
    q0, qv = q[..., :1], q[..., 1:]
    s = p0 * q0 - np.sum(pv * qv, axis=-1, keepdims=True)
    v = p0 * qv + q0 * pv + cross(pv, qv)
    return np.concatenate([s, v], axis=-1)


def from_rotation_vector(phi: np.ndarray) -> np.ndarray:
    """Euler parameters of a rotation by ``|φ|`` about ``φ/|φ|`` (rad); ``(..., 3) -> (..., 4)``.

    ``p = (cos(|φ|/2), sin(|φ|/2) φ/|φ|)`` with the series limit ``(1, φ/2)`` at ``φ → 0``.
    """
    phi = np.asarray(phi, dtype=float)
    angle = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * angle
    small = angle < 1e-8
    ratio = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half), ratio * phi], axis=-1)


def to_rotation_vector(p: np.ndarray) -> np.ndarray:
    """Rotation vector ``φ`` (|φ| ≤ π) of unit Euler parameters; ``(..., 4) -> (..., 3)``.

    ``φ = 2 atan2(|e|, e0) e/|e|`` after choosing the sign with ``e0 ≥ 0``; series ``2 e/e0``
    near the identity.
    """
    p = np.asarray(p, dtype=float)
    p = p * np.where(p[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(p[..., 1:], axis=-1, keepdims=True)
    small = s < 1e-8
    factor = np.where(small, 2.0 / np.maximum(p[..., :1], 1e-300),
                      2.0 * np.arctan2(s, p[..., :1]) / np.where(small, 1.0, s))
    return factor * p[..., 1:]


def conjugate(p: np.ndarray) -> np.ndarray:
    """Inverse rotation ``p⁻¹ = (e0, −e)`` of unit Euler parameters."""
    p = np.asarray(p, dtype=float)
    return np.concatenate([p[..., :1], -p[..., 1:]], axis=-1)


def rotate_body(p: np.ndarray, dpi_body: np.ndarray) -> np.ndarray:
    """Apply a finite body-frame rotation ``δπ'``: ``p ⊗ exp(δπ')``, renormalised."""
    return normalize(multiply(p, from_rotation_vector(dpi_body)))


def from_rotation_matrix(a: np.ndarray) -> np.ndarray:
    """Unit Euler parameters with ``e0 ≥ 0`` of a rotation matrix; ``(..., 3, 3) -> (..., 4)``.

    Shepperd's method: the largest of ``e0², e1², e2², e3²`` is taken from the trace and
    diagonal, the others from the off-diagonal sums and differences (well conditioned).
    """
    a = np.asarray(a, dtype=float)
    tr = np.trace(a, axis1=-2, axis2=-1)
    diag = np.stack([tr, a[..., 0, 0], a[..., 1, 1], a[..., 2, 2]], axis=-1)
    k = np.argmax(diag, axis=-1)
    squares = np.stack([1.0 + tr, 1.0 + 2.0 * a[..., 0, 0] - tr,
                        1.0 + 2.0 * a[..., 1, 1] - tr, 1.0 + 2.0 * a[..., 2, 2] - tr], axis=-1) / 4.0
    pairs = np.stack([
        np.stack([squares[..., 0], (a[..., 2, 1] - a[..., 1, 2]) / 4, (a[..., 0, 2] - a[..., 2, 0]) / 4,
                  (a[..., 1, 0] - a[..., 0, 1]) / 4], axis=-1),
        np.stack([(a[..., 2, 1] - a[..., 1, 2]) / 4, squares[..., 1], (a[..., 0, 1] + a[..., 1, 0]) / 4,
                  (a[..., 0, 2] + a[..., 2, 0]) / 4], axis=-1),
        np.stack([(a[..., 0, 2] - a[..., 2, 0]) / 4, (a[..., 0, 1] + a[..., 1, 0]) / 4, squares[..., 2],
                  (a[..., 1, 2] + a[..., 2, 1]) / 4], axis=-1),
        np.stack([(a[..., 1, 0] - a[..., 0, 1]) / 4, (a[..., 0, 2] + a[..., 2, 0]) / 4,
                  (a[..., 1, 2] + a[..., 2, 1]) / 4, squares[..., 3]], axis=-1),
    ], axis=-2)
    chosen = np.take_along_axis(pairs, k[..., None, None], axis=-2)[..., 0, :]
    p = chosen / np.sqrt(np.take_along_axis(squares, k[..., None], axis=-1))
    return normalize(p * np.where(p[..., :1] < 0, -1.0, 1.0))


def from_axis_angle(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Euler parameters of a rotation by ``angle`` (rad) about the unit ``axis``."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return from_rotation_vector(axis * np.asarray(angle, dtype=float)[..., None])


def perpendicular_frame(axis: np.ndarray, x_axis: np.ndarray | None = None) -> np.ndarray:
    """Orthonormal frames ``[f, g, h]`` (columns) with ``h = axis/|axis|``; ``(..., 3) -> (..., 3, 3)``.

    ``f`` is ``x_axis`` made orthogonal to ``h`` when given, else the global axis least aligned
    with ``h`` made orthogonal to it; ``g = h × f`` completes a right-handed frame.
    """
    h = np.asarray(axis, dtype=float)
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    if x_axis is None:
        trial = np.eye(3)[np.argmin(np.abs(h), axis=-1)]
    else:
        trial = np.broadcast_to(np.asarray(x_axis, dtype=float), h.shape)
    f = trial - np.sum(trial * h, axis=-1, keepdims=True) * h
    f = f / np.linalg.norm(f, axis=-1, keepdims=True)
    g = cross(h, f)
    return np.stack([f, g, h], axis=-1)


def twist_angle(f_i: np.ndarray, g_i: np.ndarray, f_j: np.ndarray):
    """Angle ``θ`` of ``f_j`` about ``h_i = f_i × g_i`` measured from ``f_i``, and its gradients.

    ``θ = atan2(f_j·g_i, f_j·f_i)`` (rad) with global unit vectors ``f_i, g_i`` fixed in body i and
    ``f_j`` fixed in body j, all ``(..., 3)``. Returns ``θ`` (...), and ``∂θ/∂π_i``, ``∂θ/∂π_j``
    (..., 3) with respect to small *global* rotations of the two bodies: with ``s = f_j·g_i``,
    ``c = f_j·f_i``, ``ρ = s² + c²``: ``δθ = (c δs − s δc)/ρ``, ``δ(a·b) = δπ_a·(a × b) + δπ_b·(b × a)``.
    """
    s = dot(f_j, g_i)
    c = dot(f_j, f_i)
    rho = s * s + c * c
    theta = np.arctan2(s, c)
    cs = (c / rho)[..., None]
    sn = (s / rho)[..., None]
    grad_i = cs * cross(g_i, f_j) - sn * cross(f_i, f_j)
    grad_j = -grad_i
    return theta, grad_i, grad_j


@inner
def log_map(r):
    """Rotation vector ``φ`` of a rotation matrix ``r = exp([φ]×)`` and the inverse right Jacobian
    ``J_r⁻¹(φ) = I + ½[φ]× + β [φ]×²`` (compiled; ``r`` and ``J_r⁻¹`` as tuples of rows).

    ``(sin θ/θ) φ = vee(r − rᵀ)/2``, ``cos θ = (tr r − 1)/2``, ``θ = atan2(sin θ, cos θ)``
    (accurate for ``θ`` well below π). With ``ratio = θ/sin θ``,
    ``β = 1/θ² − (1 + cos θ)/(2 θ sin θ) = (1 − ratio (1 + cos θ)/2)/θ²``; below ``θ = 10⁻²``
    its series ``1/12 + θ²/720`` (the omitted ``θ⁴/30240`` changes ``β θ²`` by less than 10⁻¹⁶).
    ``φ̇ = J_r⁻¹(φ) ω_rel`` for a relative angular velocity ``ω_rel`` in the rotated frame.
    """
    w0 = 0.5 * (r[2][1] - r[1][2])
    w1 = 0.5 * (r[0][2] - r[2][0])
    w2 = 0.5 * (r[1][0] - r[0][1])
    cos_theta = 0.5 * (r[0][0] + r[1][1] + r[2][2]) - 0.5
    sin_theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(sin_theta, cos_theta)
    ratio = theta / (sin_theta if sin_theta > 0.0 else 1.0)   # w = 0 where sin θ = 0: φ = 0
    x, y, z = ratio * w0, ratio * w1, ratio * w2
    theta2 = theta * theta
    if theta < 1e-2:
        beta = 1.0 / 12.0 + theta2 / 720.0
    else:
        beta = (1.0 - 0.5 * (1.0 + cos_theta) * ratio) / theta2
    # [φ]× = ((0, −z, y), (z, 0, −x), (−y, x, 0)); [φ]×² = φ φᵀ − |φ|² I
    n2 = x * x + y * y + z * z
    j_inv = ((1.0 + beta * (x * x - n2), -0.5 * z + beta * x * y, 0.5 * y + beta * x * z),
             (0.5 * z + beta * y * x, 1.0 + beta * (y * y - n2), -0.5 * x + beta * y * z),
             (-0.5 * y + beta * z * x, 0.5 * x + beta * z * y, 1.0 + beta * (z * z - n2)))
    return (x, y, z), j_inv


@entry("void(f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, "
       ":, ::1], f8[:, :, ::1])")
def body_kinematics(q, u, r, a, v, w, w_body):
    """Per-body kinematics of B states (compiled): from ``q`` (B, n, 7) and ``u`` (B, n, 6) fill
    ``r, v, w, w_body`` (B, n + 1, 3) and ``a`` (B, n + 1, 3, 3) — CoM, rotation ``A(p/|p|)``
    (component form of :func:`rotation_matrix`), CoM velocity, global ``ω = A ω'`` and ``ω'``;
    row n is the ground (identity rotation, zero position and velocities)."""
    n = q.shape[1]
    for b in range(q.shape[0]):
        for k in range(n):
            size = math.sqrt(q[b, k, 3] ** 2 + q[b, k, 4] ** 2 + q[b, k, 5] ** 2 + q[b, k, 6] ** 2)
            e0, e1, e2, e3 = q[b, k, 3] / size, q[b, k, 4] / size, q[b, k, 5] / size, q[b, k, 6] / size
            d = 2.0 * e0 * e0 - 1.0
            a[b, k, 0, 0] = d + 2.0 * e1 * e1
            a[b, k, 1, 1] = d + 2.0 * e2 * e2
            a[b, k, 2, 2] = d + 2.0 * e3 * e3
            a[b, k, 0, 1] = 2.0 * (e1 * e2 - e0 * e3)
            a[b, k, 1, 0] = 2.0 * (e1 * e2 + e0 * e3)
            a[b, k, 0, 2] = 2.0 * (e1 * e3 + e0 * e2)
            a[b, k, 2, 0] = 2.0 * (e1 * e3 - e0 * e2)
            a[b, k, 1, 2] = 2.0 * (e2 * e3 - e0 * e1)
            a[b, k, 2, 1] = 2.0 * (e2 * e3 + e0 * e1)
            for c in range(3):
                r[b, k, c] = q[b, k, c]
                v[b, k, c] = u[b, k, c]
                w_body[b, k, c] = u[b, k, 3 + c]
            for c in range(3):
                w[b, k, c] = a[b, k, c, 0] * u[b, k, 3] + a[b, k, c, 1] * u[b, k, 4] + a[b, k, c, 2] * u[b, k, 5]
        for c in range(3):
            r[b, n, c] = 0.0
            v[b, n, c] = 0.0
            w[b, n, c] = 0.0
            w_body[b, n, c] = 0.0
            for c2 in range(3):
                a[b, n, c, c2] = 1.0 if c == c2 else 0.0
