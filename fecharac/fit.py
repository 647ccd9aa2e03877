"""Fit FE force–displacement curves into the stiffness laws of :mod:`bushride.table`.

The law of one load case is the odd cubic Hermite spline of :class:`StiffnessLaw` with

* knots at the FE points, 0 = x_0 < x_1 < … < x_n, values F_i (so the law interpolates
  them: the fit error is round-off),
* slopes k_i = dF/dx from the monotone piecewise-cubic (PCHIP, Fritsch–Carlson) scheme of
  ``scipy.interpolate.PchipInterpolator`` applied to the odd-mirrored points
  (−x_n … −x_1, 0, x_1 … x_n; −F_n … −F_1, 0, F_1 … F_n). Mirroring makes the slope at 0
  the symmetric one, so the law is C¹ through zero (the two secants at 0 are equal, so
  K(0) = F_1/x_1, a central difference of the odd law); PCHIP keeps every slope positive for
  increasing data, so the law is monotone (no overshoot between knots),
* linear extrapolation beyond x_n with the last slope (see docs/stiffness-table.md).

Units follow the curve: m and N for translations, rad and N·m for rotations.
The fit error reported per case is ``max |F(x_FE) − F_FE| / max |F_FE|``.

A folder is fitted into a table by load case (an axisymmetric part) or a six-component table
(x, y, z, rx, ry, rz in the bushing frame, from the cases of
:data:`bushride.table.COMPONENT_CASES`): :func:`fit_directory`, whose default is what
``run.json`` records about the part (:func:`fecharac.symmetry.is_axisymmetric`).
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from bushride.schema import InputError
from bushride.table import (COMPONENT_CASES, KnotDerivative, StiffnessLaw, StiffnessTable,
                            TableKind)
from fecharac.curve import Curve, is_named_radial, read_curve_csv
from fecharac.curve_derivatives import read_derivatives_csv
from fecharac.directional_check import directional_check
from fecharac.runindex import RunMismatch, converged_curves

START_TOLERANCE = 1e-9
"""A curve must start at (0, 0) within this fraction of its largest |x| and |F|."""

FIT_METHOD = "PCHIP slopes on the odd-mirrored FE points (scipy.interpolate.PchipInterpolator)"


class FitError(InputError):
    """A curve that cannot be turned into an odd, monotone, C¹ law (names the case and point)."""


def _where(curve: Curve) -> str:
    source = curve.provenance.get("file")
    return f"{source}: case {curve.case!r}" if source else f"case {curve.case!r}"


def _check(curve: Curve) -> None:
    x, f = curve.abscissa, curve.values
    where = _where(curve)
    if x.size < 3:
        raise FitError(f"{where}: {x.size} points; need the start (0, 0) and at least 2 increments")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(f))):
        bad = int(np.flatnonzero(~(np.isfinite(x) & np.isfinite(f)))[0])
        raise FitError(f"{where}: point {bad} is not finite (x = {x[bad]!r}, F = {f[bad]!r})")
    xscale, fscale = np.abs(x).max(), np.abs(f).max()
    if abs(x[0]) > START_TOLERANCE * xscale or abs(f[0]) > START_TOLERANCE * fscale:
        raise FitError(f"{where}: the curve must start at (0, 0) within {START_TOLERANCE:g} of its "
                       f"scale, got point 0 = ({x[0]!r}, {f[0]!r})")
    for name, a in (("abscissa", x), ("force", f)):
        steps = np.flatnonzero(np.diff(a) <= 0)
        if steps.size:
            i = int(steps[0]) + 1
            raise FitError(f"{where}: {name} is not increasing at point {i} (x = {x[i]!r}, "
                           f"F = {f[i]!r} after x = {x[i - 1]!r}, F = {f[i - 1]!r}); "
                           f"a stiffness law must be monotone")


def fit_curve(curve: Curve) -> tuple[StiffnessLaw, float]:
    """Fit one FE curve.

    Parameters
    ----------
    curve : abscissa from 0 strictly increasing (m or rad), values strictly increasing from
        0 (N or N·m); the first point must be (0, 0) within ``START_TOLERANCE`` of the scale.

    Returns
    -------
    law : the odd, monotone, C¹ law with knots at the FE points and PCHIP slopes.
    error : ``max |F(x_FE) − F_FE| / max |F_FE|`` over the FE points (dimensionless).

    Raises
    ------
    FitError
        fewer than 2 increments, non-finite points, a start away from (0, 0), or a
        non-increasing abscissa or force (naming the case and the first offending point).
    """
    _check(curve)
    x, f = curve.abscissa.copy(), curve.values.copy()
    x[0] = f[0] = 0.0
    k = pchip_slopes(x, f)
    if np.any(k <= 0):
        i = int(np.flatnonzero(k <= 0)[0])
        raise FitError(f"{_where(curve)}: the curve softens so abruptly at point {i} "
                       f"(x = {x[i]!r}) that its monotone slope is {k[i]!r}, not positive")
    law = StiffnessLaw(x, f, k)
    error = float(np.abs(law.force(curve.abscissa) - curve.values).max()
                  / np.abs(curve.values).max())
    return law, error


def pchip_slopes(x: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The fit's slopes ``k_i = dF/dx`` at the knots: PCHIP on the odd-mirrored points.

    Parameters
    ----------
    x : knots, ``x_0 = 0 < x_1 < … < x_n`` (m or rad).
    f : values at the knots, ``f_0 = 0`` (N or N·m).

    Returns
    -------
    The slopes (N/m or N·m/rad), shape of ``x``.
    """
    mirrored = PchipInterpolator(np.concatenate([-x[:0:-1], x]), np.concatenate([-f[:0:-1], f]))
    return mirrored(x, 1)


SLOPE_STEP = 1e-6
"""Relative step of :func:`slope_derivative` (of the largest |f|)."""


def slope_derivative(x: np.ndarray, f: np.ndarray, df: np.ndarray,
                     step: float = SLOPE_STEP) -> np.ndarray:
    r"""Derivative of the fit's slopes along a change ``df`` of the knot values.

    The law fitted to the values ``f + ε df`` on the same knots has the slopes
    ``k(f + ε df)`` (:func:`pchip_slopes`); this returns ``dk = ∂k/∂ε`` at ``ε = 0`` by the
    central difference

    .. math::

        dk ≈ \frac{k(f + σ\,df) − k(f − σ\,df)}{2σ},
        \qquad σ = \mathrm{step} \cdot \frac{\max|f|}{\max|df|},

    so the values move by ``step`` of their scale. PCHIP slopes are smooth functions of the
    values while every secant stays positive (a monotone law), with the error of the
    difference O(σ²) and round-off about ``1e-16 / step`` relative. They are homogeneous of
    degree one in the values, so ``df = f`` gives ``dk = k``. With ``df`` = ``p ∂f/∂p``, the
    pair ``(df, dk)`` is the law direction of the design parameter ``p`` per ln p
    (:class:`mbsim.laws.LawDirection`).

    Parameters
    ----------
    x : knots, ``x_0 = 0 < x_1 < … < x_n`` (m or rad).
    f : values at the knots of a monotone law, ``f_0 = 0`` (N or N·m).
    df : the change of the values (N or N·m), ``df_0 = 0``.
    step : σ relative to the scale of ``f`` (dimensionless).

    Returns
    -------
    ``dk`` (N/m or N·m/rad), shape of ``x``; zeros if ``df`` is zero.
    """
    x, f, df = (np.asarray(a, dtype=float) for a in (x, f, df))
    size = np.abs(df).max()
    if size == 0.0:
        return np.zeros_like(x)
    sigma = step * np.abs(f).max() / size
    return (pchip_slopes(x, f + sigma * df) - pchip_slopes(x, f - sigma * df)) / (2.0 * sigma)


def fit_directory(curve_dir: str | os.PathLike, bushing_name: str | None = None,
                  kind: TableKind | None = None) -> StiffnessTable:
    """Fit the converged cases of a ``fecharac curves`` folder into one :class:`StiffnessTable`.

    Parameters
    ----------
    curve_dir : a folder written by ``fecharac curves`` (``<case>.csv``, ``run.json``); it must
        be one complete run (:func:`fecharac.runindex.converged_curves`).
    bushing_name : name stored in the table; default ``run.json``'s ``bushing``.
    kind : :attr:`TableKind.CASES`, a law per converged case (a radial case along a stated
        direction gives the radial law: on an axisymmetric part every direction's is the
        same; the provenance records the direction); :attr:`TableKind.SIX`, a law per
        component x, y, z, rx, ry, rz from the cases radial, radial_y, axial, conical,
        conical_y, torsional (all six must have converged, radial along x). Default: the six-component table
        if ``run.json`` records the part as not axisymmetric (``axisymmetric = false``), else a
        table by case (also for a record written before the key existed).

    The table's provenance records the folder, each fitted curve file's sha256 and number of
    points, a combined ``curves_hash``, the bushing file's ``input_hash`` and the cases left
    out because they failed. Named radial cases (``[[cases.radial_along]]``) are no laws of
    either kind of table: ``named_radial_cases`` lists the converged ones (file, sha256,
    direction) and, for a six-component table, ``table_check``: how well its x and y laws
    predict each (:func:`fecharac.directional_check.directional_check`). A case with a derivatives file (``curves --derivatives``) carries
    its derivatives into the table on the same knots (the law's knots are the curve's points),
    and the provenance records that file's sha256.

    Raises
    ------
    FitError
        the folder is not one complete run (see ``converged_curves``), a curve cannot be
        fitted (see :func:`fit_curve`), or a six-component table lacks a converged case
        (naming it) or has its radial case along a stated direction other than x.
    """
    curve_dir = Path(curve_dir)
    if not curve_dir.is_dir():
        what = "is a file" if curve_dir.exists() else "does not exist"
        raise FitError(f"{curve_dir}: {what}; a folder written by 'fecharac curves' is wanted")
    try:
        index, _, paths = converged_curves(curve_dir)
    except RunMismatch as exc:
        raise FitError(str(exc)) from None
    if kind is None:
        kind = TableKind.SIX if index.axisymmetric is False else TableKind.CASES
    named = {c: p for c, p in paths.items() if is_named_radial(c)}
    paths = {c: p for c, p in paths.items() if c not in named}
    if kind is TableKind.SIX:
        paths = _six_cases(curve_dir, index, paths)
    elif not paths:
        raise FitError(f"{curve_dir}: only named radial cases ({', '.join(named)}) converged; "
                       f"they are no laws of a table")
    laws, errors, curves, derivatives = {}, {}, {}, {}
    for case, path in paths.items():
        try:
            curve = read_curve_csv(path, case)
        except ValueError as exc:
            raise _file_error(path, exc) from None
        laws[case], errors[case] = fit_curve(curve)
        curves[case] = {"file": path.name, "sha256": index.cases[case].csv.sha256,
                        "points": int(curve.abscissa.size)}
        if index.cases[case].direction_rad:
            curves[case]["direction_rad"] = index.cases[case].direction_rad
        listed = index.cases[case].derivatives
        if listed is not None:
            derivatives[case] = _knot_derivatives(curve_dir / listed.file, curve, case)
            curves[case]["derivatives"] = {"file": listed.file, "sha256": listed.sha256}
    combined = hashlib.sha256("".join(f"{c}:{v['sha256']}\n" for c, v in curves.items()).encode())
    provenance = {"curve_dir": str(curve_dir), "curves": curves,
                  "curves_hash": combined.hexdigest(), "fit": FIT_METHOD,
                  "input_hash": index.input_hash,
                  "failed_cases": sorted(c for c, e in index.cases.items() if not e.success)}
    if named:
        provenance["named_radial_cases"] = _named_cases(curve_dir, index, named, laws, kind)
    if kind is TableKind.SIX:
        provenance["components"] = dict(COMPONENT_CASES)
        by_case = {case: component for component, case in COMPONENT_CASES.items()}
        laws, errors, derivatives = ({by_case[c]: v for c, v in d.items()}
                                     for d in (laws, errors, derivatives))
    return StiffnessTable(bushing_name or index.bushing, laws, provenance, errors,
                          derivatives=derivatives, kind=kind)


def _six_cases(curve_dir: Path, index, paths: dict[str, Path]) -> dict[str, Path]:
    """The curve files of the six cases a six-component table is fitted from (in component
    order); a :class:`FitError` naming the cases that are missing or failed."""
    wanted = tuple(COMPONENT_CASES.values())
    missing = [c + ("" if c not in index.cases else " (failed)") for c in wanted if c not in paths]
    if missing:
        raise FitError(f"{curve_dir}: a six-component table needs the converged cases "
                       f"{', '.join(wanted)}; missing {', '.join(missing)} (run them, or fit a "
                       f"table by case with --components cases)")
    turned = index.cases["radial"].direction_rad
    if not is_x_direction(turned):
        raise FitError(f"{curve_dir}: case radial runs along direction {turned!r} rad, not x: a "
                       f"six-component table takes x from radial along x (direction 0); a "
                       f"stated direction is a curve of its own (run it in another folder, or "
                       f"fit a table by case with --components cases)")
    return {c: paths[c] for c in wanted}


def _named_cases(curve_dir: Path, index, named: dict[str, Path], laws: dict, kind: TableKind
                 ) -> dict[str, dict]:
    """Named radial case → its curve file (name, sha256, direction) and, for a six-component
    table, how well the table's x and y laws predict it (:func:`directional_check`). They are
    no laws of the table."""
    out = {}
    for case, path in named.items():
        entry = index.cases[case]
        out[case] = {"file": path.name, "sha256": entry.csv.sha256,
                     "direction_rad": entry.direction_rad}
        if kind is TableKind.SIX:
            try:
                curve = read_curve_csv(path, case)
            except ValueError as exc:
                raise _file_error(path, exc) from None
            _check(curve)
            out[case]["table_check"] = directional_check(laws["radial"], laws["radial_y"],
                                                         curve, entry.direction_rad)
    return out


DIRECTION_TOLERANCE = 1e-12
"""rad: a radial direction this close to a multiple of 2π is the x axis."""


def is_x_direction(direction: float) -> bool:
    """True if a radial case along ``direction`` (rad from the x axis) is the x axis's."""
    return abs(math.remainder(direction, 2.0 * math.pi)) <= DIRECTION_TOLERANCE


def _file_error(path: Path, exc: ValueError) -> FitError:
    """A reader's error as a :class:`FitError` whose message starts with the file's path."""
    message = str(exc)
    return FitError(message if message.startswith(str(path)) else f"{path}: {message}")


def _knot_derivatives(path: Path, curve: Curve, case: str) -> dict[str, KnotDerivative]:
    """The derivatives file of ``case`` as knot derivatives of its law (same abscissa)."""
    try:
        found = read_derivatives_csv(path, case)
    except ValueError as exc:
        raise _file_error(path, exc) from None
    if not np.array_equal(found.abscissa, curve.abscissa):
        raise FitError(f"{path}: its abscissa is not that of the curve {case}.csv")
    return {name: KnotDerivative(unit, found.column(name))
            for name, unit in zip(found.names, found.units)}
