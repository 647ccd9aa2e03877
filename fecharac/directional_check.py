r"""How well a six-component table predicts a named radial case (``[[cases.radial_along]]``).

A six-component table holds uncoupled laws ``F_x(u_x)`` and ``F_y(u_y)`` in the bushing frame
(from the cases ``radial`` and ``radial_y``). For the sleeve moved by ``s n``,
``n = (cos φ, sin φ, 0)``, it predicts the force along the motion

.. math::

    F_n(s) = F_x(s \cos φ) \cos φ + F_y(s \sin φ) \sin φ ,

and at small load the stiffness ``k_n = k_x cos²φ + k_y sin²φ`` (``k_x``, ``k_y`` the laws'
``K(0)``). The FE curve along ``n`` gives both directly: its small-load stiffness is the secant
``F_1/s_1`` of its first increment (the ``K(0)`` its own fit would have,
:mod:`fecharac.fit`). The check reports the relative error of the table's ``k_n`` and the
largest deviation of the table's ``F_n`` from the FE points over the curve, relative to the
curve's largest |F|. A part whose x and y are principal directions of its small-strain
stiffness (voids along x or y, symmetric) has ``k_n`` exact at small load; the curve-wide
deviation measures the coupling between x and y that an uncoupled table leaves out.
"""

from __future__ import annotations

import math

import numpy as np

from bushride.table import StiffnessLaw
from fecharac.curve import Curve


def directional_check(law_x: StiffnessLaw, law_y: StiffnessLaw, curve: Curve,
                      direction: float) -> dict:
    """The table's prediction of a radial curve along ``direction`` (rad from the x axis).

    Parameters
    ----------
    law_x, law_y : the table's x and y laws (m → N).
    curve : the FE curve along ``n`` (m, N), from (0, 0), at least one increment.
    direction : φ, rad.

    Returns
    -------
    ``direction_rad``; ``stiffness_fe_N_per_m`` (``F_1/s_1`` of the FE curve);
    ``stiffness_table_N_per_m`` (``k_x cos²φ + k_y sin²φ``); ``stiffness_error`` (table/FE − 1);
    ``curve_error`` (max |F_n,table − F_n,FE| / max |F_n,FE| over the FE points);
    ``points`` (of the FE curve).
    """
    c, s = math.cos(direction), math.sin(direction)
    x, f = curve.abscissa, curve.values
    k_fe = float(f[1] / x[1])
    k_table = law_x.initial_stiffness * c * c + law_y.initial_stiffness * s * s
    predicted = law_x.force(x * c) * c + law_y.force(x * s) * s
    return {"direction_rad": float(direction),
            "stiffness_fe_N_per_m": k_fe,
            "stiffness_table_N_per_m": float(k_table),
            "stiffness_error": float(k_table / k_fe - 1.0),
            "curve_error": float(np.abs(predicted - f).max() / np.abs(f).max()),
            "points": int(x.size)}
