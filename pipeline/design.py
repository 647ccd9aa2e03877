r"""Bushing design parameters in the ride: the law direction of a parameter, and a bushing with
a parameter changed (for the validation rerun).

A design parameter ``p`` of an FE bushing (a constant of its rubber law, or a dimension) moves
every law of its stiffness table. The FE gives the exact derivatives ``∂f_i/∂p`` of the law's
knot values (:mod:`fecharac.derivatives`, carried by the table: :class:`bushride.table.KnotDerivative`),
so the law at ``p (1 + h)`` is, to first order in ``h``,

.. math::

    F_h(x_i) = f_i + h\, p\, \frac{∂f_i}{∂p},

on the same knots ``x_i`` (the FE's prescribed motions, which do not depend on ``p``). The
slopes of ``F_h`` at the knots are those the fit gives such knot values (PCHIP on the
odd-mirrored points, :func:`fecharac.fit.fit_curve`), so that ``F_h`` is the law that fitting the
curve ``f + h p ∂f/∂p`` would give. PCHIP slopes are homogeneous of degree one in the values, so
a law direction proportional to the law (``∂f/∂p = f/p``, e.g. the modulus of a law whose
forces are linear in it) is exactly the scaled law ``(1 + h) F``.

A ride on ``F_h`` in place of ``F`` (every other law unchanged) is the ride at ``p (1 + h)`` to
first order, and its finite difference with the reference ride (:mod:`pipeline.sensitivity`,
with ``ln(1 ± h)`` as the step in ``ln p``) is the ride's sensitivity to ``ln p``: exact in the FE,
finite differences only in the ride.
"""

from __future__ import annotations

import dataclasses

from bushride.table import StiffnessTable
from fecharac.config import BushingSpec
from fecharac.curve import Curve
from fecharac.fit import fit_curve
from fecharac.geometry_parameters import geometry_names
from fecharac.material_parameters import with_value


def law_direction(table: StiffnessTable, parameter: str, value: float,
                  step: float) -> StiffnessTable:
    """The table whose every law is ``F + step · value · ∂F/∂parameter`` on its knots.

    Parameters
    ----------
    table : a fitted table carrying the knot derivatives of ``parameter`` for every case.
    parameter : the design parameter (``C10``, ``inner_radius``, …).
    value : its value ``p`` (SI unit of the parameter).
    step : ``h`` (dimensionless): the perturbed law stands for the parameter at ``p (1 + h)``.

    Returns
    -------
    The perturbed table (no derivatives; provenance says what it is).

    Raises
    ------
    ValueError
        a case of the table without the derivative of ``parameter``, or a perturbed law that
        is not monotone (a step too large for the derivative).
    """
    laws, errors = {}, {}
    for case, law in table.laws.items():
        derivative = table.derivatives.get(case, {}).get(parameter)
        if derivative is None:
            raise ValueError(f"{table.source or table.bushing}: case {case!r} carries no "
                             f"derivative with respect to {parameter!r}")
        curve = Curve(case, law.x, law.f + step * value * derivative.df)
        laws[case], errors[case] = fit_curve(curve)
    provenance = {"law_direction": {"table": table.source, "parameter": parameter,
                                    "value": value, "step": step}}
    return StiffnessTable(table.bushing, laws, provenance, errors)


def with_parameter(spec: BushingSpec, parameter: str, value: float) -> BushingSpec:
    """``spec`` with the constant of its law or its dimension ``parameter`` set to ``value``
    (SI); the mesh keeps its element counts."""
    if parameter in geometry_names(spec.geometry):
        return dataclasses.replace(spec, geometry=dataclasses.replace(
            spec.geometry, **{parameter: value}))
    return dataclasses.replace(spec, material=with_value(spec.material, parameter, value))
