"""Packed elastic laws: n stiffness laws evaluated at once, entry m with law m.

Every law is a :class:`bushride.table.StiffnessLaw`: on the positive branch a cubic
Hermite spline through knots ``0 = x_0 < … < x_N`` (values ``f_i``, slopes ``k_i``),
continued linearly beyond the last knot, ``F(x) = f_N + k_N (x − x_N)``, and extended
as an odd function, ``F(−x) = −F(x)``. The same semantics here, in power form: the
positive branch of law m is cut into pieces starting at ``x_0, …, x_N`` (the last piece,
from ``x_N`` on, is the linear extrapolation), and on a piece starting at ``b`` with
``s = |x| − b``

    F = c0 + c1 s + c2 s² + c3 s³,        K = dF/dx = c1 + 2 c2 s + 3 c3 s²,
    V = V(b) + c0 s + c1 s²/2 + c2 s³/3 + c3 s⁴/4,

with, on the Hermite interval ``[x_i, x_{i+1}]`` of length ``h`` and ``Δ = (f_{i+1} − f_i)/h``,
``c0 = f_i, c1 = k_i, c2 = (3Δ − 2k_i − k_{i+1})/h, c3 = (k_i + k_{i+1} − 2Δ)/h²`` and, on the
extrapolation piece, ``c0 = f_N, c1 = k_N, c2 = c3 = 0``. ``V(b)`` accumulates the exact
interval integrals ``h (f_i + f_{i+1})/2 + h² (k_i − k_{i+1})/12``.

For speed (this runs at every right-hand-side evaluation) the pieces of all laws are stored
in one padded table, and :func:`law_at` — compiled, callable from other compiled kernels —
locates the piece of a deformation among the sorted piece starts of its law and evaluates the
three polynomials of ``(1, s, s², s³, s⁴)``.

Units are those of the laws: x in m or rad, F in N or N·m, K in N/m or N·m/rad, V in J.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bushride.table import StiffnessLaw
from mbsim.kernels.compiled import entry, inner


@inner(inline="always")
def law_at(m, x, starts, piece_start, blocks, first_row):
    """``(F, K, V)`` of law m at ``x`` (see the module docstring; arrays of a :class:`LawSet`).

    The piece is ``j = #{starts[m] ≤ |x|}`` (the starts are sorted, padding +inf); with
    ``s = |x| − piece_start[row]`` each of F, K, V is ``Σ_p blocks[row, ·, p] s^p``;
    ``F`` is odd (times the sign of x; a direction's F may be negative), K and V are even.
    """
    a = abs(x)
    j = 0
    while j < starts.shape[1] and a >= starts[m, j]:
        j += 1
    row = first_row[m] + j
    s = a - piece_start[row]
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    c = blocks[row]
    f = c[0, 0] + c[0, 1] * s + c[0, 2] * s2 + c[0, 3] * s3 + c[0, 4] * s4
    k = c[1, 0] + c[1, 1] * s + c[1, 2] * s2 + c[1, 3] * s3 + c[1, 4] * s4
    v = c[2, 0] + c[2, 1] * s + c[2, 2] * s2 + c[2, 3] * s3 + c[2, 4] * s4
    return math.copysign(1.0, x) * f, k, v


@entry("void(f8[::1], f8[:, ::1], f8[::1], f8[:, :, ::1], i8[::1], f8[::1], f8[::1], f8[::1])")
def _values(x, starts, piece_start, blocks, first_row, f, k, v):
    for m in range(x.shape[0]):
        f[m], k[m], v[m] = law_at(m, x[m], starts, piece_start, blocks, first_row)


@dataclass(frozen=True)
class LawValues:
    """Values of n laws at n deformations (all ``(n,)``).

    Attributes
    ----------
    deformation : ``x`` (m or rad).
    force : ``F(x)`` (N or N·m), odd in x.
    tangent : ``K(x) = dF/dx`` (N/m or N·m/rad), even in x.
    energy : ``V(x) = ∫_0^x F ds`` (J), even in x.
    """

    deformation: np.ndarray
    force: np.ndarray
    tangent: np.ndarray
    energy: np.ndarray

    @property
    def secant(self) -> np.ndarray:
        """``F(x)/x`` with its limit ``K(0)`` at ``x = 0`` (N/m or N·m/rad)."""
        x = self.deformation
        nonzero = x != 0.0
        return np.where(nonzero, self.force / np.where(nonzero, x, 1.0), self.tangent)


@dataclass(frozen=True)
class LawSet:
    """n elastic laws packed for vectorised evaluation.

    Build with :meth:`from_laws` or :meth:`concatenate`. Attributes are read-only arrays;
    ``P`` is the largest number of pieces of a law (its knots; padding rows are never used).

    Attributes
    ----------
    starts : ``(n, P − 1)`` starts of pieces 1…P−1 of each law's positive branch
        (m or rad), padded with +inf.
    piece_start : ``(n·P,)`` start of every piece (row ``m·P + j`` is piece j of law m).
    blocks : ``(n·P, 3, 5)`` coefficients of ``(F, K, V)`` in powers ``s⁰…s⁴`` per piece
        (scaled units of the law).
    reach : ``(n,)`` last tabulated deformation of each law (m or rad).
    first_row : ``(n,)`` row of piece 0 of each law (``m·P``).
    """

    starts: np.ndarray
    piece_start: np.ndarray
    blocks: np.ndarray
    reach: np.ndarray
    first_row: np.ndarray

    @classmethod
    def from_laws(cls, laws: Sequence[StiffnessLaw | LawDirection]) -> "LawSet":
        """Pack ``laws`` (stiffness laws or law directions, the same piece semantics).

        A law is scaled at evaluation time, by its parameter (:mod:`mbsim.parameters`), never
        here: this is the one way to scale a law.

        Raises
        ------
        ValueError
            if there are no laws.
        """
        laws = tuple(laws)
        if not laws:
            raise ValueError("a LawSet needs at least one law")
        return cls._pack([(law.x, _piece_blocks(law)) for law in laws],
                         np.array([law.reach for law in laws]))

    @classmethod
    def concatenate(cls, sets: Sequence["LawSet"]) -> "LawSet":
        """One LawSet holding the laws of ``sets`` in order."""
        sets = tuple(sets)
        if not sets:
            raise ValueError("nothing to concatenate")
        pieces = []
        for s in sets:
            own = s.starts.shape[1] + 1
            for m, row in enumerate(s.first_row):
                count = own - int(np.isinf(s.starts[m]).sum())
                pieces.append((s.piece_start[row:row + count], s.blocks[row:row + count]))
        return cls._pack(pieces, np.concatenate([s.reach for s in sets]))

    @classmethod
    def _pack(cls, pieces, reach) -> "LawSet":
        """From per-law (piece starts, blocks), padded to a common piece count."""
        width = max(start.size for start, _ in pieces)
        starts = np.full((len(pieces), width - 1), np.inf)
        piece_start = np.full((len(pieces), width), np.inf)
        blocks = np.full((len(pieces), width, 3, 5), np.nan)
        for m, (start, block) in enumerate(pieces):
            starts[m, :start.size - 1] = start[1:]
            piece_start[m, :start.size] = start
            blocks[m, :start.size] = block
        first_row = np.arange(len(pieces)) * width
        arrays = (starts, piece_start.ravel(), blocks.reshape(-1, 3, 5), reach, first_row)
        for array in arrays:
            array.setflags(write=False)
        return cls(*arrays)

    def __len__(self) -> int:
        return self.reach.size

    @property
    def initial_stiffness(self) -> np.ndarray:
        """``K(0)`` of every law, ``(n,)`` (scaled)."""
        return self.blocks[self.first_row, 1, 0]

    def values(self, x) -> LawValues:
        """Force, tangent and energy of law m at ``x[m]``, ``x`` of shape ``(n,)``."""
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != self.reach.shape:
            raise ValueError(f"need one deformation per law, shape {self.reach.shape}, got {x.shape}")
        f, k, v = np.empty_like(x), np.empty_like(x), np.empty_like(x)
        _values(x, self.starts, self.piece_start, self.blocks, self.first_row, f, k, v)
        return LawValues(x, f, k, v)

    def force(self, x) -> np.ndarray:
        """``F_m(x_m)`` for ``x`` of shape ``(n,)``."""
        return self.values(x).force

    def tangent(self, x) -> np.ndarray:
        """``K_m(x_m) = dF_m/dx`` for ``x`` of shape ``(n,)``."""
        return self.values(x).tangent

    def energy(self, x) -> np.ndarray:
        """``V_m(x_m) = ∫_0^x F_m`` (J) for ``x`` of shape ``(n,)``."""
        return self.values(x).energy

    def secant(self, x) -> np.ndarray:
        """``F_m(x_m)/x_m``, with the limit ``K_m(0)`` at ``x_m = 0``."""
        return self.values(x).secant

    def beyond_reach(self, x) -> np.ndarray:
        """True where ``|x_m|`` exceeds the tabulated range of law m (linear extrapolation)."""
        return np.abs(np.asarray(x, dtype=float)) > self.reach


@dataclass(frozen=True, eq=False)
class LawDirection:
    """A perturbation δF of a tabulated law, given on knots ``0 = x_0 < … < x_N`` by its values
    ``f`` (δF(x_i), N or N·m; ``f[0] = 0``) and slopes ``k`` (dδF/dx at x_i): the same cubic
    Hermite pieces, linear continuation and odd extension as a
    :class:`bushride.table.StiffnessLaw`, but of either sign. A law F with direction amplitude ε
    is ``F + ε δF`` (:mod:`mbsim.parameters`); ``LawDirection.of(law)`` is the law itself.
    """

    x: np.ndarray
    f: np.ndarray
    k: np.ndarray

    def __post_init__(self):
        x, f, k = (np.array(a, dtype=float) for a in (self.x, self.f, self.k))
        if x.ndim != 1 or x.size < 2 or not (x.shape == f.shape == k.shape):
            raise ValueError("a law direction needs 1-D x, f, k of equal length >= 2")
        if x[0] != 0.0 or f[0] != 0.0:
            raise ValueError("a law direction's first knot must be x = 0 with δF = 0")
        if np.any(np.diff(x) <= 0) or not np.all(np.isfinite(np.concatenate([x, f, k]))):
            raise ValueError("a law direction's knots must be finite and strictly increasing")
        for name, a in (("x", x), ("f", f), ("k", k)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def of(cls, law: StiffnessLaw) -> "LawDirection":
        """The direction equal to ``law`` (ε then acts as the law's scale less one)."""
        return cls(law.x, law.f, law.k)

    @property
    def reach(self) -> float:
        """Last knot (m or rad)."""
        return float(self.x[-1])


def _piece_blocks(law: StiffnessLaw | LawDirection) -> np.ndarray:
    """``(N + 1, 3, 5)`` coefficient blocks of the N Hermite pieces and the linear one."""
    x, f, k = law.x, law.f, law.k
    h = np.diff(x)
    slope = np.diff(f) / h
    c2 = np.append((3.0 * slope - 2.0 * k[:-1] - k[1:]) / h, 0.0)
    c3 = np.append((k[:-1] + k[1:] - 2.0 * slope) / h**2, 0.0)
    interval_energy = h * 0.5 * (f[:-1] + f[1:]) + h**2 * (k[:-1] - k[1:]) / 12.0
    v0 = np.concatenate([[0.0], np.cumsum(interval_energy)])
    blocks = np.zeros((x.size, 3, 5))
    blocks[:, 0, :4] = np.column_stack([f, k, c2, c3])
    blocks[:, 1, :3] = np.column_stack([k, 2.0 * c2, 3.0 * c3])
    blocks[:, 2, :] = np.column_stack([v0, f, k / 2.0, c2 / 3.0, c3 / 4.0])
    return blocks
