"""PNG plots of FE curves, in the layout of the paper's Fig. 5 (one panel per load case).

Curves and laws are in SI units (m, N, rad, N·m); this module is the edge where they are
shown in engineering units: force in kN against displacement in mm, moment in N·m against
angle in degrees. Uses matplotlib's object API with the Agg canvas (no pyplot state).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from bushride.atomic import atomic_path
from fecharac.curve import Curve, is_rotation
from bushride.table import StiffnessLaw


@dataclass(frozen=True)
class _Units:
    """Display units of one kind of curve: names, unit labels and factors from SI."""

    x_name: str
    x_unit: str
    x_factor: float
    y_name: str
    y_unit: str
    y_factor: float
    k_unit: str

    @property
    def k_factor(self) -> float:
        return self.y_factor / self.x_factor


TRANSLATION_UNITS = _Units("displacement", "mm", 1e3, "force", "kN", 1e-3, "kN/mm")
ROTATION_UNITS = _Units("angle", "deg", 180.0 / math.pi, "moment", "N·m", 1.0, "N·m/deg")


def units_of(case: str) -> _Units:
    """Display units for a load case (rotations: torsional, conical)."""
    return ROTATION_UNITS if is_rotation(case) else TRANSLATION_UNITS


def curves_figure(curves: Sequence[Curve], title: str | None = None,
                  laws: Mapping[str, StiffnessLaw] | None = None) -> Figure:
    """A figure with one panel per curve: FE points, and if ``laws`` has the case, the
    fitted law (solid) and its initial tangent ``K(0) x`` (dashed)."""
    if not curves:
        raise ValueError("plot_curves needs at least one curve")
    laws = laws or {}
    ncols = 1 if len(curves) == 1 else 2
    nrows = math.ceil(len(curves) / ncols)
    fig = Figure(figsize=(5.0 * ncols, 3.8 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for index, (ax, curve) in enumerate(zip(axes, curves)):
        u = units_of(curve.case)
        ax.plot(curve.abscissa * u.x_factor, curve.values * u.y_factor, "o", ms=4, label="FE")
        law = laws.get(curve.case)
        if law is not None:
            x = np.linspace(0.0, curve.abscissa.max(), 200)
            ax.plot(x * u.x_factor, law.force(x) * u.y_factor, "-", lw=1.2, label="fitted law")
            k0 = law.initial_stiffness * u.k_factor
            ax.plot(x * u.x_factor, law.initial_stiffness * x * u.y_factor, "--", lw=1.0,
                    label=f"K(0) = {k0:.4g} {u.k_unit}")
        ax.set_title(f"({chr(ord('a') + index)}) {curve.case}")
        ax.set_xlabel(f"{u.x_name} [{u.x_unit}]")
        ax.set_ylabel(f"{u.y_name} [{u.y_unit}]")
        ax.grid(True, alpha=0.4)
        ax.legend(loc="upper left", fontsize="small")
    for ax in axes[len(curves):]:
        ax.remove()
    if title:
        fig.suptitle(title)
    return fig


def plot_curves(curves: Sequence[Curve], path: str | os.PathLike, title: str | None = None,
                laws: Mapping[str, StiffnessLaw] | None = None) -> Path:
    """Write the curves' figure (see :func:`curves_figure`) as a PNG, atomically; return the path."""
    fig = curves_figure(curves, title, laws)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    return Path(path)
