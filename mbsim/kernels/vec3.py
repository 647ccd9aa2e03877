"""3-vector algebra on tuples ``(x, y, z)`` for compiled kernels (:mod:`mbsim.kernels.compiled`).

Tuples stay in registers: no array is allocated per scalar operation. ``row(a, i)`` reads the
vector ``a[i, :]``, ``mat(a, i)`` the 3×3 matrix ``a[i]`` as a tuple of rows, and
``matvec``/``matvec_t`` give ``A x`` and ``Aᵀ x``.
"""

from __future__ import annotations

import math

from mbsim.kernels.compiled import inner


@inner
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@inner
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@inner
def scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@inner
def neg(a):
    return (-a[0], -a[1], -a[2])


@inner
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@inner
def cross(a, b):
    """``a × b``."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@inner
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@inner
def positive(x):
    """``x``, or 1 where ``x`` is not positive (safe denominator of a vanishing unit vector)."""
    return x if x > 0.0 else 1.0


@inner
def row(a, i):
    """``a[i, :]`` of a 2-D array as a tuple."""
    return (a[i, 0], a[i, 1], a[i, 2])


@inner
def mat(a, i):
    """``a[i]`` of an (n, 3, 3) array as a tuple of rows."""
    return ((a[i, 0, 0], a[i, 0, 1], a[i, 0, 2]), (a[i, 1, 0], a[i, 1, 1], a[i, 1, 2]),
            (a[i, 2, 0], a[i, 2, 1], a[i, 2, 2]))


@inner
def matvec(m, x):
    """``M x`` for M a tuple of rows."""
    return (dot(m[0], x), dot(m[1], x), dot(m[2], x))


@inner
def matvec_t(m, x):
    """``Mᵀ x`` for M a tuple of rows."""
    return (m[0][0] * x[0] + m[1][0] * x[1] + m[2][0] * x[2],
            m[0][1] * x[0] + m[1][1] * x[1] + m[2][1] * x[2],
            m[0][2] * x[0] + m[1][2] * x[1] + m[2][2] * x[2])


@inner
def matmul(a, b):
    """``A B`` for tuples of rows."""
    return (matvec_t(b, a[0]), matvec_t(b, a[1]), matvec_t(b, a[2]))


@inner
def transpose(a):
    return ((a[0][0], a[1][0], a[2][0]), (a[0][1], a[1][1], a[2][1]), (a[0][2], a[1][2], a[2][2]))


@inner
def column(a, k):
    """Column k of a tuple-of-rows matrix."""
    return (a[0][k], a[1][k], a[2][k])


@inner
def store(out, i, a):
    """``out[i, :] = a``."""
    out[i, 0] = a[0]
    out[i, 1] = a[1]
    out[i, 2] = a[2]
