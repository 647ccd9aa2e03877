"""Stiffness tables: the odd, monotone, C¹ elastic laws that join fecharac and mbsim.

The format is shared by the package that writes it (fecharac) and the one that reads it (mbsim),
so it lives here, in the package both import.

A table file holds, for one bushing, one law per load case (``radial``, ``axial``,
``torsional``, ``conical``, ``spherical``). Each law is a cubic Hermite spline through
knots ``0 = x_0 < x_1 < … < x_n`` on the positive branch, with values ``f_i`` and
slopes ``k_i = dF/dx``; it is extended as an odd function, ``F(−x) = −F(x)`` (its slope
is then even, so the law is C¹ through zero), and linearly beyond the last knot,
``F(x) = f_n + k_n (x − x_n)`` for ``x > x_n``. The file format is documented in
``docs/stiffness-table.md``.

Units are SI: ``x`` in m (translations) or rad (rotations), ``F`` in N or N·m, ``k``
in N/m or N·m/rad.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from bushride.atomic import write_text_atomic

TRANSLATION_CASES = ("radial", "axial", "spherical")
"""Load cases whose motion is a translation: x in m, F in N."""
ROTATION_CASES = ("torsional", "conical")
"""Load cases whose motion is a rotation: x in rad, F in N·m."""

FORMAT = "fecharac.stiffness-table"
VERSION = 1


class TableError(ValueError):
    """A stiffness table that cannot be read or is not a valid law (names file and key)."""


@dataclass(frozen=True)
class StiffnessLaw:
    """Odd cubic-Hermite elastic law ``F(x)`` with linear extrapolation.

    Parameters
    ----------
    x : knots on the positive branch, ``x[0] == 0``, strictly increasing (m or rad).
    f : values at the knots, ``f[0] == 0`` (N or N·m).
    k : slopes ``dF/dx`` at the knots, all > 0 (N/m or N·m/rad).
    """

    x: np.ndarray
    f: np.ndarray
    k: np.ndarray

    def __post_init__(self):
        x, f, k = (np.asarray(a, dtype=float) for a in (self.x, self.f, self.k))
        if x.ndim != 1 or x.size < 2 or not (x.shape == f.shape == k.shape):
            raise ValueError("x, f, k must be 1-D arrays of equal length >= 2")
        if x[0] != 0.0 or f[0] != 0.0:
            raise ValueError("the first knot must be x = 0 with F = 0")
        if np.any(np.diff(x) <= 0):
            raise ValueError("knots x must be strictly increasing")
        if np.any(k <= 0):
            raise ValueError("slopes k must be positive (a monotone law)")
        for name, a in (("x", x), ("f", f), ("k", k)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @cached_property
    def _spline(self):
        # made on first evaluation in Python: the compiled kernels use the knots, and importing
        # scipy.interpolate costs a command that evaluates no law ~0.3 s
        from scipy.interpolate import CubicHermiteSpline
        xs = np.concatenate([-self.x[:0:-1], self.x])
        fs = np.concatenate([-self.f[:0:-1], self.f])
        ks = np.concatenate([self.k[:0:-1], self.k])
        return CubicHermiteSpline(xs, fs, ks, extrapolate=False)

    @cached_property
    def _antiderivative(self):
        return self._spline.antiderivative()

    @classmethod
    def linear(cls, stiffness: float, reach: float = 1.0) -> "StiffnessLaw":
        """A linear law ``F = stiffness · x`` (exact everywhere; ``reach`` only places the knot)."""
        return cls(np.array([0.0, reach]), np.array([0.0, stiffness * reach]),
                   np.array([stiffness, stiffness]))

    @property
    def initial_stiffness(self) -> float:
        """``K(0) = dF/dx`` at zero deformation."""
        return float(self.k[0])

    @property
    def reach(self) -> float:
        """Last tabulated deformation ``x_n``; beyond it the law is linear."""
        return float(self.x[-1])

    def scaled(self, factor: float) -> "StiffnessLaw":
        """The law with force and stiffness multiplied by ``factor`` (> 0)."""
        if not factor > 0:
            raise ValueError(f"scale factor must be positive, got {factor!r}")
        return StiffnessLaw(self.x, self.f * factor, self.k * factor)

    def force(self, x) -> np.ndarray:
        """``F(x)`` for any array of deformations (vectorised)."""
        x = np.asarray(x, dtype=float)
        a = np.abs(x)
        inside = self._spline(np.minimum(a, self.x[-1]))
        outside = self.f[-1] + self.k[-1] * (a - self.x[-1])
        return np.sign(x) * np.where(a <= self.x[-1], inside, outside)

    def tangent(self, x) -> np.ndarray:
        """``K(x) = dF/dx`` for any array of deformations (vectorised, even in x)."""
        a = np.abs(np.asarray(x, dtype=float))
        inside = self._spline(np.minimum(a, self.x[-1]), 1)
        return np.where(a <= self.x[-1], inside, self.k[-1])

    def energy(self, x) -> np.ndarray:
        """Stored energy ``V(x) = ∫_0^x F(s) ds`` (J), even in x (vectorised)."""
        a = np.abs(np.asarray(x, dtype=float))
        xn, fn, kn = self.x[-1], self.f[-1], self.k[-1]
        inside = self._antiderivative(np.minimum(a, xn)) - self._antiderivative(0.0)
        beyond = np.maximum(a - xn, 0.0)
        at_end = self._antiderivative(xn) - self._antiderivative(0.0)
        return np.where(a <= xn, inside, at_end + fn * beyond + 0.5 * kn * beyond**2)

    def secant(self, x) -> np.ndarray:
        """``F(x)/x``, with its limit ``K(0)`` at ``x = 0`` (no 0/0)."""
        x = np.asarray(x, dtype=float)
        safe = np.where(x == 0.0, 1.0, x)
        return np.where(x == 0.0, self.k[0], self.force(safe) / safe)


@dataclass(frozen=True)
class StiffnessTable:
    """The laws of one bushing, by load case, with provenance."""

    bushing: str
    laws: dict[str, StiffnessLaw]
    provenance: dict = field(default_factory=dict)
    fit_errors: dict[str, float] = field(default_factory=dict)

    def law(self, case: str) -> StiffnessLaw:
        try:
            return self.laws[case]
        except KeyError:
            raise KeyError(f"table of bushing {self.bushing!r} has no case {case!r}; "
                           f"it has {sorted(self.laws)}") from None


def write_table(table: StiffnessTable, path: str | os.PathLike) -> Path:
    """Write ``table`` as JSON atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    cases = {}
    for case, law in table.laws.items():
        cases[case] = {
            "unit_x": "rad" if case in ROTATION_CASES else "m",
            "unit_f": "N m" if case in ROTATION_CASES else "N",
            "x": law.x.tolist(), "f": law.f.tolist(), "k": law.k.tolist(),
            "max_fit_error": table.fit_errors.get(case),
        }
    doc = {"format": FORMAT, "version": VERSION, "bushing": table.bushing,
           "law": "odd cubic Hermite on knots x >= 0, linear beyond the last knot",
           "provenance": table.provenance, "cases": cases}
    write_text_atomic(path, json.dumps(doc, indent=1) + "\n")
    return path


def read_table(path: str | os.PathLike) -> StiffnessTable:
    """Read a table file; raise :class:`TableError` naming the file and key on bad content."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise TableError(f"{path}: stiffness table not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise TableError(f"{path}: not a readable JSON stiffness table ({exc})") from None
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise TableError(f"{path}: key 'format'/'version' must be {FORMAT!r}/{VERSION}, "
                         f"got {doc.get('format')!r}/{doc.get('version')!r}")
    laws, errors = {}, {}
    for case, entry in doc.get("cases", {}).items():
        if case not in TRANSLATION_CASES + ROTATION_CASES:
            raise TableError(f"{path}: key 'cases.{case}' is not a load case; valid: "
                             f"{', '.join(TRANSLATION_CASES + ROTATION_CASES)}")
        try:
            laws[case] = StiffnessLaw(np.array(entry["x"]), np.array(entry["f"]),
                                      np.array(entry["k"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise TableError(f"{path}: key 'cases.{case}' is not a valid law ({exc})") from None
        if entry.get("max_fit_error") is not None:
            errors[case] = float(entry["max_fit_error"])
    if not laws:
        raise TableError(f"{path}: key 'cases' holds no law")
    return StiffnessTable(str(doc.get("bushing", path.stem)), laws,
                          doc.get("provenance", {}), errors)

