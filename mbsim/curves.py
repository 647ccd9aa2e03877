"""Packed piecewise-linear force laws for springs, dampers and bump stops (vectorised over elements).

Law m is given by knots ``x_m`` (strictly increasing) and values ``f_m``; it is linear between knots
and extrapolated linearly with the end slopes. A linear law ``F = k x`` is the two-knot table
``x = (−1, 1)``, ``f = (−k, k)``. Tables of different length are padded with ``+inf`` knots so that
all n laws evaluate at once: interval index = (number of knots ≤ x) − 1, clipped per law (compiled lookup, the knots being sorted).
``energy(x) = ∫_0^x F(s) ds`` (exact for the piecewise-linear law).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbsim.kernels.compiled import entry, inner


@dataclass(frozen=True, eq=False)
class Curves:
    """n packed piecewise-linear laws; ``x`` (n, K) padded knots, ``f`` (n, K), ``last`` (n,) index
    of the last real knot, ``cum`` (n, K) ∫ from knot 0 to knot k, ``zero`` (n,) ∫ from knot 0 to 0."""

    x: np.ndarray
    f: np.ndarray
    last: np.ndarray
    cum: np.ndarray
    zero: np.ndarray

    @classmethod
    def from_tables(cls, tables) -> "Curves":
        """``tables``: sequence of ``(x, f)`` pairs (each ≥ 2 knots, x strictly increasing)."""
        tables = [(np.asarray(x, dtype=float), np.asarray(f, dtype=float)) for x, f in tables]
        for x, f in tables:
            if x.ndim != 1 or x.shape != f.shape or x.size < 2:
                raise ValueError("a curve needs equal-length x and f with at least 2 points")
            if np.any(np.diff(x) <= 0) or not np.all(np.isfinite(x)) or not np.all(np.isfinite(f)):
                raise ValueError("curve abscissae must be finite and strictly increasing")
        n = len(tables)
        k = max((x.size for x, _ in tables), default=2)
        xs = np.full((n, k), np.inf)
        fs = np.zeros((n, k))
        cum = np.zeros((n, k))
        last = np.zeros(n, dtype=np.int64)
        for m, (x, f) in enumerate(tables):
            xs[m, : x.size], fs[m, : x.size] = x, f
            fs[m, x.size:] = f[-1]
            c = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(x))])
            cum[m, : x.size] = c
            cum[m, x.size:] = c[-1]
            last[m] = x.size - 1
        curves = cls(xs, fs, last, cum, np.zeros(n))
        object.__setattr__(curves, "zero", curves.energy(np.zeros(n)))
        return curves

    @classmethod
    def linear(cls, slopes) -> "Curves":
        return cls.from_tables([((-1.0, 1.0), (-s, s)) for s in np.atleast_1d(slopes)])

    @property
    def packed(self) -> tuple:
        """``(x, f, last, cum, zero)``: the arrays :func:`curve_at` takes."""
        return self.x, self.f, self.last, self.cum, self.zero

    def _evaluate(self, x):
        """``(F, dF/dx, ∫_0^x F)`` at x of shape (..., n) (compiled, :func:`_curve_values`)."""
        x = np.asarray(x, dtype=float)
        xf = np.ascontiguousarray(np.broadcast_to(x, np.broadcast_shapes(x.shape, self.last.shape)))
        flat = xf.reshape(-1)
        f, k, v = np.empty_like(flat), np.empty_like(flat), np.empty_like(flat)
        _curve_values(self.packed, flat, f, k, v)
        return f.reshape(xf.shape), k.reshape(xf.shape), v.reshape(xf.shape)

    def force(self, x: np.ndarray) -> np.ndarray:
        """``F_m(x_m)`` for x of shape (..., n) (leading axes: a batch of states)."""
        return self._evaluate(x)[0]

    def tangent(self, x: np.ndarray) -> np.ndarray:
        """``dF_m/dx`` at x (the slope of the segment; right slope at a knot)."""
        return self._evaluate(x)[1]

    def energy(self, x: np.ndarray) -> np.ndarray:
        """``∫_0^x F_m(s) ds`` (J)."""
        return self._evaluate(x)[2]


@inner
def curve_at(curve, m, x):
    """``(F, dF/dx, ∫_0^x F)`` of law m at x (compiled, callable from other kernels; ``curve``
    is :attr:`Curves.packed`, knots, values, last, cum, zero): segment
    ``i = clip(#{knots ≤ x} − 1, 0, last − 1)``, slope ``k = (f_{i+1} − f_i)/(x_{i+1} − x_i)``,
    ``F = f_i + k (x − x_i)`` and ``∫_0^x F = cum_i + f_i (x − x_i) + ½ k (x − x_i)² − zero``
    (``zero`` = ∫ from knot 0 to 0, 0 while it is being computed)."""
    knots, values, last, cum, zero = curve
    i = 0
    while i < knots.shape[1] and x >= knots[m, i]:
        i += 1
    i = min(max(i - 1, 0), last[m] - 1)
    slope = (values[m, i + 1] - values[m, i]) / (knots[m, i + 1] - knots[m, i])
    dx = x - knots[m, i]
    return (values[m, i] + slope * dx, slope,
            cum[m, i] + values[m, i] * dx + 0.5 * slope * dx * dx - zero[m])


@entry("void(Tuple((f8[:, ::1], f8[:, ::1], i8[::1], f8[:, ::1], f8[::1])), f8[::1], f8[::1], "
       "f8[::1], f8[::1])")
def _curve_values(curve, x, f, k, v):
    """:func:`curve_at` for entry e with law ``m = e mod n``."""
    n = curve[2].shape[0]
    for e in range(x.shape[0]):
        f[e], k[e], v[e] = curve_at(curve, e % n, x[e])
