"""Stiffness tables: the odd, monotone, C¹ elastic laws that join fecharac and mbsim.

The format is shared by the package that writes it (fecharac) and the one that reads it (mbsim),
so it lives here, in the package both import.

A table file holds, for one bushing, either one law per load case (``radial``, ``axial``,
``torsional``, ``conical``, ``spherical``, ...: the radial/axial/angular table of an
axisymmetric part, format version 1) or one law per component of the bushing frame (``x``,
``y``, ``z``, ``rx``, ``ry``, ``rz``: the six-component table of a part that is not
axisymmetric, version 2; :data:`COMPONENT_CASES` says which load case gives each). Each law is a cubic Hermite spline through
knots ``0 = x_0 < x_1 < … < x_n`` on the positive branch, with values ``f_i`` and
slopes ``k_i = dF/dx``; it is extended as an odd function, ``F(−x) = −F(x)`` (its slope
is then even, so the law is C¹ through zero), and linearly beyond the last knot,
``F(x) = f_n + k_n (x − x_n)`` for ``x > x_n``. The file format is documented in
``docs/stiffness-table.md``.

Units are SI: ``x`` in m (translations) or rad (rotations), ``F`` in N or N·m, ``k``
in N/m or N·m/rad.
"""

from __future__ import annotations

import enum
import json
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
import numpy as np
from msgspec import Meta

from bushride.atomic import write_text_atomic
from bushride.schema import InputError, decode, field_error, read_bytes

TRANSLATION_CASES = ("radial", "radial_y", "axial", "spherical")
"""Load cases whose motion is a translation: x in m, F in N."""
ROTATION_CASES = ("torsional", "conical", "conical_y")
"""Load cases whose motion is a rotation: x in rad, F in N·m."""

COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
"""Components of a six-component table, in the bushing frame (z the axis, x the radial
direction of the ``radial`` case): translations along and rotations about x, y, z."""
ROTATION_COMPONENTS = ("rx", "ry", "rz")
"""Components of a six-component table whose motion is a rotation: x in rad, F in N·m."""
COMPONENT_CASES = {"x": "radial", "y": "radial_y", "z": "axial",
                   "rx": "conical", "ry": "conical_y", "rz": "torsional"}
"""The FE load case that gives each component of a six-component table."""

FORMAT = "fecharac.stiffness-table"
VERSION = 1
"""Format version of a table by load case (what readers before six-component tables read)."""
SIX_VERSION = 2
"""Format version of a six-component table (key ``components``)."""


class TableKind(enum.Enum):
    """How a table's laws are keyed."""

    CASES = "cases"
    """By FE load case (radial, axial, torsional, ...): an axisymmetric part."""
    SIX = "components"
    """By component of the bushing frame (x, y, z, rx, ry, rz): any part."""

    @property
    def keys(self) -> tuple[str, ...]:
        """The law keys a table of this kind may hold."""
        return TRANSLATION_CASES + ROTATION_CASES if self is TableKind.CASES else COMPONENTS

    @property
    def rotations(self) -> tuple[str, ...]:
        """Its keys whose motion is a rotation (rad, N·m)."""
        return ROTATION_CASES if self is TableKind.CASES else ROTATION_COMPONENTS


class TableError(InputError):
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
class KnotDerivative:
    """The derivative of a law's knot values with respect to one design parameter θ.

    Parameters
    ----------
    unit : SI unit of θ (``Pa``, ``Pa^-1``, ``m``, ``rad``, ``1`` for dimensionless).
    df : ``∂f_i/∂θ`` at the law's knots (N or N·m per unit of θ), ``df[0] = 0``.
    """

    unit: str
    df: np.ndarray


@dataclass(frozen=True)
class StiffnessTable:
    """The laws of one bushing, by load case or by component, with provenance.

    ``laws`` is keyed by load case (``kind`` :attr:`TableKind.CASES`) or by component
    ``x, y, z, rx, ry, rz`` of the bushing frame (:attr:`TableKind.SIX`, all six).
    ``derivatives``: by the same keys, by design parameter, the derivatives of the law's knot
    values (optional; from ``fecharac curves --derivatives``).
    """

    bushing: str
    laws: dict[str, StiffnessLaw]
    provenance: dict = field(default_factory=dict)
    fit_errors: dict[str, float] = field(default_factory=dict)
    source: str = ""
    """The file the table was read from ("" for a table made in memory)."""
    derivatives: dict[str, dict[str, KnotDerivative]] = field(default_factory=dict)
    kind: TableKind = TableKind.CASES

    def __post_init__(self):
        wrong = sorted(set(self.laws) - set(self.kind.keys))
        if wrong:
            raise ValueError(f"a table by {self.kind.value} has no key {wrong[0]!r}; valid: "
                             f"{', '.join(self.kind.keys)}")
        if self.kind is TableKind.SIX and set(self.laws) != set(COMPONENTS):
            missing = [c for c in COMPONENTS if c not in self.laws]
            raise ValueError(f"a six-component table needs all of {', '.join(COMPONENTS)}; "
                             f"missing {', '.join(missing)}")

    @property
    def six_component(self) -> bool:
        """True for a table by component of the bushing frame (x, y, z, rx, ry, rz)."""
        return self.kind is TableKind.SIX

    def law(self, case: str) -> StiffnessLaw:
        """The law of ``case``; KeyError (listing the cases there are) if the table has none."""
        try:
            return self.laws[case]
        except KeyError:
            raise KeyError(f"table of bushing {self.bushing!r} has no case {case!r}; "
                           f"it has {sorted(self.laws)}") from None

    def component_law(self, case: str, *, rotation: bool) -> StiffnessLaw:
        """The law of ``case`` for a bushing component whose motion is a rotation or not.

        Parameters
        ----------
        case : load case of a table by case (``radial``, ``axial``, ``torsional``,
            ``conical``, ``spherical``, ...), or component of a six-component table (``x``,
            ``y``, ``z``, ``rx``, ``ry``, ``rz``).
        rotation : True for a rotational component (x in rad, F in N·m), False for a
            translational one (x in m, F in N).

        Raises
        ------
        TableError
            naming the file and the case: the table has no such case (or component), or its
            motion is not the component's (a torsional, conical or r* law on a translational
            component, a radial, axial, spherical, x, y or z law on a rotational one).
        """
        where = f"{self.source}: " if self.source else ""
        what = "component" if self.six_component else "case"
        if case not in self.laws:
            kind = " six-component" if self.six_component else ""
            raise TableError(f"{where}{what} {case!r}: the{kind} table of bushing "
                             f"{self.bushing!r} has no such {what}; it has "
                             f"{', '.join(sorted(self.laws))}")
        rotations = self.kind.rotations
        if (case in rotations) != rotation:
            have = "a rotation (rad, N m)" if case in rotations else "a translation (m, N)"
            want = "rotational" if rotation else "translational"
            fits = [c for c in self.kind.keys if (c in rotations) == rotation and c in self.laws]
            raise TableError(f"{where}{what} {case!r} is {have}, but the component is {want}; "
                             f"valid {what}s: {', '.join(fits)}")
        return self.laws[case]


# --- the file's schema --------------------------------------------------------------------

MAX_KNOTS = 100_000
"""Most knots per case (the increments of a load path, with its cut-back sub-increments)."""

Metres = Annotated[float, Meta(ge=0, le=1.0, description="knot, m")]
Radians = Annotated[float, Meta(ge=0, le=math.pi, description="knot, rad")]
Newtons = Annotated[float, Meta(ge=0, le=1e8, description="force at a knot, N")]
NewtonMetres = Annotated[float, Meta(ge=0, le=1e7, description="moment at a knot, N m")]
NewtonsPerMetre = Annotated[float, Meta(gt=0, le=1e12, description="slope at a knot, N/m")]
NewtonMetresPerRadian = Annotated[float, Meta(gt=0, le=1e10,
                                              description="slope at a knot, N m/rad")]
FitDeviation = Annotated[float, Meta(ge=0, le=1.0, description=(
    "largest abs(F(x_FE) - F_FE) / max abs(F_FE) over the FE points the law was fitted to"))]


def _knots(description: str, item):
    return Annotated[list[item], Meta(min_length=2, max_length=MAX_KNOTS,
                                      description=description)]


class DerivativeEntry(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The derivatives of the knot values f with respect to one design parameter."""

    unit: Annotated[Literal["Pa", "Pa^-1", "m", "rad", "1"], Meta(description=(
        "SI unit of the parameter (1: dimensionless); df is in unit_f per this unit"))]
    df: _knots("df_i/dparameter at the knots, df[0] = 0", Annotated[float, Meta(
        ge=-1e30, le=1e30, description="derivative of f at a knot")])


Derivatives = Annotated[dict[Annotated[str, Meta(pattern="^[A-Za-z][A-Za-z0-9_]*$")],
                             DerivativeEntry], Meta(description=(
    "optional; by design parameter (C10, mu_1, D1, inner_radius, ...), the derivatives of f "
    "at the same knots (fecharac curves --derivatives)"))]


class _Law(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """Checks shared by both kinds of case: a monotone law through zero."""

    def __post_init__(self):
        x, f, k = self.x, self.f, self.k
        for name, values in (("f", f), ("k", k)):
            if len(values) != len(x):
                raise ValueError(field_error(name, f"has {len(values)} values, x has {len(x)}"))
        if x[0] != 0.0:
            raise ValueError(field_error("x", f"must start at 0, starts at {x[0]!r}"))
        if f[0] != 0.0:
            raise ValueError(field_error("f", f"must start at F(0) = 0, starts at {f[0]!r}"))
        for name, values in (("x", x), ("f", f)):
            for i in range(1, len(values)):
                if not values[i] > values[i - 1]:
                    what = "knots" if name == "x" else "forces (a monotone law)"
                    raise ValueError(field_error(name, (
                        f"{what} must increase strictly; {name}[#{i + 1}] = {values[i]!r} "
                        f"after {values[i - 1]!r}")))
        for name, entry in (self.derivatives or {}).items():
            if len(entry.df) != len(x):
                raise ValueError(field_error(f"derivatives.{name}.df", (
                    f"has {len(entry.df)} values, x has {len(x)}")))
            if entry.df[0] != 0.0:
                raise ValueError(field_error(f"derivatives.{name}.df", (
                    f"must start at 0 (F(0) = 0 for every parameter), starts at "
                    f"{entry.df[0]!r}")))


class TranslationLaw(_Law):
    """A case whose motion is a translation (radial, axial, spherical)."""

    unit_x: Annotated[Literal["m"], Meta(description="unit of x")]
    unit_f: Annotated[Literal["N"], Meta(description="unit of f")]
    x: _knots("knots 0 = x_0 < x_1 < ... (m)", Metres)
    f: _knots("forces at the knots, F(0) = 0, increasing (N)", Newtons)
    k: _knots("slopes dF/dx at the knots, > 0 (N/m)", NewtonsPerMetre)
    max_fit_error: FitDeviation | None = None
    derivatives: Derivatives | None = None


class RotationLaw(_Law):
    """A case whose motion is a rotation (torsional, conical)."""

    unit_x: Annotated[Literal["rad"], Meta(description="unit of x")]
    unit_f: Annotated[Literal["N m"], Meta(description="unit of f")]
    x: _knots("knots 0 = x_0 < x_1 < ... (rad)", Radians)
    f: _knots("moments at the knots, M(0) = 0, increasing (N m)", NewtonMetres)
    k: _knots("slopes dM/dx at the knots, > 0 (N m/rad)", NewtonMetresPerRadian)
    max_fit_error: FitDeviation | None = None
    derivatives: Derivatives | None = None


class TableCases(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The laws by load case; at least one."""

    radial: Annotated[TranslationLaw, Meta(description="radial translation (m, N)")] | None = None
    radial_y: Annotated[TranslationLaw, Meta(description=(
        "radial translation along the bushing's y axis (m, N)"))] | None = None
    axial: Annotated[TranslationLaw, Meta(description="axial translation (m, N)")] | None = None
    torsional: Annotated[RotationLaw,
                         Meta(description="rotation about the axis (rad, N m)")] | None = None
    conical: Annotated[RotationLaw,
                       Meta(description="tilt about a diameter (rad, N m)")] | None = None
    conical_y: Annotated[RotationLaw, Meta(description=(
        "tilt about the bushing's y axis (rad, N m)"))] | None = None
    spherical: Annotated[TranslationLaw,
                         Meta(description="translation of the socket (m, N)")] | None = None

    def __post_init__(self):
        if all(getattr(self, c) is None for c in TRANSLATION_CASES + ROTATION_CASES):
            raise ValueError(f"holds no law; give any of "
                             f"{', '.join(TRANSLATION_CASES + ROTATION_CASES)}")


class TableComponents(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The laws by component of the bushing frame (z the axis, x the radial direction of the
    ``radial`` case, y = z × x); all six. Each is the force (moment) the rubber puts on the outer
    member against its motion along (about) that axis, the inner member held."""

    x: Annotated[TranslationLaw, Meta(description="translation along x, case radial (m, N)")]
    y: Annotated[TranslationLaw, Meta(description="translation along y, case radial_y (m, N)")]
    z: Annotated[TranslationLaw, Meta(description="translation along the axis z, case axial "
                                                  "(m, N)")]
    rx: Annotated[RotationLaw, Meta(description="rotation about x, case conical (rad, N m)")]
    ry: Annotated[RotationLaw, Meta(description="rotation about y, case conical_y (rad, N m)")]
    rz: Annotated[RotationLaw, Meta(description="rotation about the axis z, case torsional "
                                                "(rad, N m)")]


class TableFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A stiffness-table file (JSON): the laws of one bushing, by load case (``cases``) or by
    component of the bushing frame (``components``, format version 2)."""

    format: Annotated[Literal["fecharac.stiffness-table"], Meta(description="file format")]
    version: Annotated[Literal[1, 2], Meta(description=(
        "format version: 1 a table by load case; 2 also allows components"))]
    bushing: Annotated[str, Meta(min_length=1, description="bushing name")]
    law: Annotated[str, Meta(description="the law's form, in words")] = (
        "odd cubic Hermite on knots x >= 0, linear beyond the last knot")
    provenance: Annotated[dict[str, Any], Meta(description=(
        "where the laws came from: curve files and their sha256, input_hash, fit method"))] = {}
    cases: Annotated[TableCases, Meta(description=(
        "the laws by load case (an axisymmetric part); give cases or components"))] | None = None
    components: Annotated[TableComponents, Meta(description=(
        "the laws by component x, y, z, rx, ry, rz of the bushing frame (six-component table, "
        "version 2); give cases or components"))] | None = None

    def __post_init__(self):
        if self.cases is None and self.components is None:
            raise ValueError(field_error("cases", "is missing; give 'cases' (a table by load "
                                         "case) or 'components' (a six-component table)"))
        if self.cases is not None and self.components is not None:
            raise ValueError(field_error("components", "give either 'cases' (a table by load "
                                         "case) or 'components' (a six-component table), not "
                                         "both"))
        if self.components is not None and self.version < SIX_VERSION:
            raise ValueError(field_error("version", f"is {self.version}; a table with "
                                         f"'components' is version {SIX_VERSION}"))


def write_table(table: StiffnessTable, path: str | os.PathLike) -> Path:
    """Write ``table`` as JSON atomically (temporary file in the same folder, then rename):
    version 1 with ``cases`` for a table by case, version 2 with ``components`` for a
    six-component table."""
    path = Path(path)
    cases = {}
    rotations = table.kind.rotations
    for case, law in table.laws.items():
        cases[case] = {
            "unit_x": "rad" if case in rotations else "m",
            "unit_f": "N m" if case in rotations else "N",
            "x": law.x.tolist(), "f": law.f.tolist(), "k": law.k.tolist(),
            "max_fit_error": table.fit_errors.get(case),
        }
        if table.derivatives.get(case):
            cases[case]["derivatives"] = {name: {"unit": d.unit, "df": d.df.tolist()}
                                          for name, d in table.derivatives[case].items()}
    six = table.six_component
    doc = {"format": FORMAT, "version": SIX_VERSION if six else VERSION, "bushing": table.bushing,
           "law": "odd cubic Hermite on knots x >= 0, linear beyond the last knot",
           "provenance": table.provenance, ("components" if six else "cases"): cases}
    write_text_atomic(path, json.dumps(doc, indent=1) + "\n")
    return path


def read_table(path: str | os.PathLike) -> StiffnessTable:
    """Read and check a table file (schema :class:`TableFile`), or a ``.bus`` bushing property
    file (:func:`bushride.busfile.read_bus`, converted to SI).

    Raises
    ------
    TableError
        one line naming the file, the key and the value: unreadable file or JSON, wrong
        format or version, unknown or missing key, a non-finite or out-of-range number, knots
        not strictly increasing from 0, F(0) != 0, a force not increasing, a slope <= 0,
        arrays of unequal length, the unit of a case or component wrong for its motion (a
        rotation law, rad and N m, on x, y or z; a translation law on rx, ry or rz), both or
        neither of ``cases`` and ``components``.
    """
    path = Path(path)
    if path.suffix.lower() == ".bus":      # a bushing property file (docs/bus-files.md)
        from bushride.busfile import read_bus  # builds on this module: imported when used
        return read_bus(path)
    raw = read_bytes(path, "stiffness table", TableError)
    try:
        doc = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TableError(f"{path}: not a JSON stiffness table ({exc})") from None
    try:
        checked = decode(doc, TableFile, path)
    except InputError as exc:
        raise TableError(str(exc)) from None
    laws, errors, derivatives = {}, {}, {}
    kind = TableKind.CASES if checked.components is None else TableKind.SIX
    entries = checked.cases if kind is TableKind.CASES else checked.components
    for case in kind.keys:
        entry = getattr(entries, case)
        if entry is None:
            continue
        laws[case] = StiffnessLaw(np.array(entry.x), np.array(entry.f), np.array(entry.k))
        if entry.max_fit_error is not None:
            errors[case] = entry.max_fit_error
        if entry.derivatives:
            derivatives[case] = {name: KnotDerivative(d.unit, np.array(d.df))
                                 for name, d in entry.derivatives.items()}
    return StiffnessTable(checked.bushing, laws, checked.provenance, errors, str(path),
                          derivatives, kind)
