"""Force–displacement curves as data.

A :class:`Curve` is what one FE load case produces: the prescribed sleeve motion
(displacement in m, or rotation angle in rad), starting at zero, and the reaction on
the moving sleeve (force in N, or moment in N·m) along that motion. Plotting and
fitting take curves; they never recompute FE.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bushride.atomic import write_text_atomic
from bushride.table import ROTATION_CASES, TRANSLATION_CASES

CASES = ("radial", "radial_y", "axial", "torsional", "conical", "conical_y", "spherical")
"""The built-in load cases."""
CASE_NAME_PATTERN = "^[a-z][a-z0-9_]*$"
"""A named radial case's name (``[[cases.radial_along]]``): lower-case letters, digits and
``_``, from a letter; it names the files ``<name>.csv``, ``<name>.vtu``,
``<name>.derivatives.csv``."""
MAX_CASE_NAME = 40
"""Longest name of a named radial case."""
TRANSLATION_HEADER = ("displacement_m", "force_N")
ROTATION_HEADER = ("angle_rad", "moment_Nm")


def is_named_radial(case: str) -> bool:
    """True for the name of a named radial case: a valid name that is no built-in case."""
    return (case not in CASES and len(case) <= MAX_CASE_NAME
            and re.fullmatch(CASE_NAME_PATTERN, case) is not None)


def case_key(case: str) -> str:
    """The bushing file's key of a case: ``cases.radial``, or ``cases.radial_along["name"]``
    for a named radial case."""
    return f"cases.{case}" if case in CASES else f'cases.radial_along["{case}"]'


def is_rotation(case: str) -> bool:
    """True for the load cases whose motion is a rotation (torsional, conical); a named radial
    case is a translation."""
    if case in CASES:
        return case in ROTATION_CASES
    if is_named_radial(case):
        return False
    raise ValueError(f"unknown load case {case!r}; valid: {', '.join(CASES)}, or the name of a "
                     f"named radial case")


@dataclass(frozen=True)
class Curve:
    """One load case's curve.

    Attributes
    ----------
    case : load case name, one of :data:`CASES` or a named radial case's name.
    abscissa : prescribed motion per converged increment, from 0 (m or rad).
    values : reaction along the motion on the moving sleeve (N or N·m).
    provenance : free-form facts about where the curve came from (bushing, input hash, ...).
    """

    case: str
    abscissa: np.ndarray
    values: np.ndarray
    provenance: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        is_rotation(self.case)
        a = np.asarray(self.abscissa, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if a.ndim != 1 or a.shape != v.shape:
            raise ValueError("abscissa and values must be 1-D arrays of equal length")
        object.__setattr__(self, "abscissa", a)
        object.__setattr__(self, "values", v)

    @property
    def header(self) -> tuple[str, str]:
        """CSV column names, with units."""
        return ROTATION_HEADER if is_rotation(self.case) else TRANSLATION_HEADER


def write_curve_csv(curve: Curve, path: str | os.PathLike) -> Path:
    """Write ``curve`` to ``path`` as a two-column CSV, atomically."""
    buf = io.StringIO()
    buf.write(",".join(curve.header) + "\n")
    np.savetxt(buf, np.column_stack([curve.abscissa, curve.values]), delimiter=",", fmt="%.10e")
    return write_text_atomic(path, buf.getvalue())


def read_curve_csv(path: str | os.PathLike, case: str | None = None) -> Curve:
    """Read a curve CSV; the case defaults to the file's stem (``radial.csv`` → radial)."""
    path = Path(path)
    case = case or path.stem
    with open(path) as fh:
        header = tuple(fh.readline().strip().split(","))
    expected = ROTATION_HEADER if is_rotation(case) else TRANSLATION_HEADER
    if header != expected:
        raise ValueError(f"{path}: header {','.join(header)!r}, expected {','.join(expected)!r}")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Curve(case, data[:, 0], data[:, 1], {"file": str(path)})
