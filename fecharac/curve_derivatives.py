"""Design derivatives of a force–displacement curve as data, and their CSV file.

A :class:`CurveDerivatives` holds, on the abscissa of one load case's curve, the derivative of
the curve's value (force in N or moment in N·m) with respect to each design parameter, in SI
units per SI unit of the parameter (N/Pa, N·m/Pa, N/m, N·Pa, …).

CSV (``<case>.derivatives.csv``): the curve's abscissa column (``displacement_m`` or
``angle_rad``), then one column per parameter named ``d<value column>/d<name>_<unit>``, e.g.
``displacement_m,dforce_N/dC10_Pa,dforce_N/dD1_Pa^-1`` or ``angle_rad,dmoment_Nm/dalpha_1_1``
(unit ``1``: dimensionless); one row per converged increment from zero.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushride.atomic import write_text_atomic
from fecharac.curve import ROTATION_HEADER, TRANSLATION_HEADER, is_rotation


@dataclass(frozen=True)
class CurveDerivatives:
    """∂(curve value)/∂θ of one load case.

    Attributes
    ----------
    case : load case name.
    abscissa : prescribed motion per converged increment, from 0 (m or rad), (n,).
    names, units : the parameters θ and their SI units (``1`` for dimensionless), (n_θ,).
    values : ∂value/∂θ (N or N·m per unit of θ), (n, n_θ).
    """

    case: str
    abscissa: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray

    def __post_init__(self):
        a = np.asarray(self.abscissa, dtype=float)
        v = np.asarray(self.values, dtype=float).reshape(a.size, -1)
        if a.ndim != 1 or v.shape[1] != len(self.names) or len(self.names) != len(self.units):
            raise ValueError("need abscissa (n,), values (n, n_θ) and n_θ names and units")
        object.__setattr__(self, "abscissa", a)
        object.__setattr__(self, "values", v)

    @property
    def header(self) -> tuple[str, ...]:
        """CSV column names, with units."""
        x, y = ROTATION_HEADER if is_rotation(self.case) else TRANSLATION_HEADER
        return (x,) + tuple(f"d{y}/d{n}_{u}" for n, u in zip(self.names, self.units))

    def column(self, name: str) -> np.ndarray:
        """∂value/∂θ of the parameter ``name``, (n,)."""
        return self.values[:, self.names.index(name)]


def write_derivatives_csv(derivatives: CurveDerivatives, path: str | os.PathLike) -> Path:
    """Write ``derivatives`` to ``path`` as CSV, atomically."""
    buf = io.StringIO()
    buf.write(",".join(derivatives.header) + "\n")
    np.savetxt(buf, np.column_stack([derivatives.abscissa, derivatives.values]), delimiter=",",
               fmt="%.10e")
    return write_text_atomic(path, buf.getvalue())


def read_derivatives_csv(path: str | os.PathLike, case: str | None = None) -> CurveDerivatives:
    """Read a derivatives CSV; the case defaults to the file name (``radial.derivatives.csv``)."""
    path = Path(path)
    case = case or path.name.split(".")[0]
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    x, y = ROTATION_HEADER if is_rotation(case) else TRANSLATION_HEADER
    prefix = f"d{y}/d"
    if header[0] != x or len(header) < 2 or not all(h.startswith(prefix) and "_" in h
                                                    for h in header[1:]):
        raise ValueError(f"{path}: header {','.join(header)!r}, expected "
                         f"'{x},{prefix}<name>_<unit>,...'")
    names, units = zip(*(h[len(prefix):].rsplit("_", 1) for h in header[1:]))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return CurveDerivatives(case, data[:, 0], tuple(names), tuple(units), data[:, 1:])
