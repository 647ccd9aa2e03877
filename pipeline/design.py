r"""Bushing design parameters in the ride: the law direction of a parameter (as a perturbed
table for finite differences, or as the law directions of the direct ride), and a bushing with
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

The direct ride (:func:`direct_parameters`) carries the same first-order change as a
sensitivity parameter: the law direction ``δF = p ∂F/∂p`` on the law's knots, with the slopes'
derivative ``δk = ∂k/∂ε`` of the fit along it (:func:`fecharac.fit.slope_derivative`), in every
component of every vehicle bushing the table feeds (both sides), all moved by one amplitude ε, so
that ``∂ψ/∂ε = ∂ψ/∂ln p``.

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
from fecharac.fit import fit_curve, slope_derivative
from fecharac.geometry_parameters import geometry_names, with_dimensions
from fecharac.material_parameters import with_value
from mbsim.bushings import table_key
from mbsim.laws import LawDirection
from mbsim.vehicle.build import SIDE_NAMES
from mbsim.vehicle.data import Vehicle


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


def with_parameters(spec: BushingSpec, values: dict[str, float]) -> BushingSpec:
    """``spec`` with each constant of its law or dimension named in ``values`` set to its value
    (SI), all at once (so that the geometry is checked with every new dimension in place); the
    mesh keeps its element counts."""
    names = geometry_names(spec.geometry)
    dimensions = {n: v for n, v in values.items() if n in names}
    material = spec.material
    for name, value in values.items():
        if name not in names:
            material = with_value(material, name, value)
    geometry = with_dimensions(spec.geometry, dimensions) if dimensions else spec.geometry
    return dataclasses.replace(spec, geometry=geometry, material=material)


def direct_parameters(car: Vehicle, tables: dict[str, StiffnessTable], variables: list
                      ) -> tuple[dict[str, tuple[str, ...]], dict[str, LawDirection]]:
    """The sensitivity parameters of the direct ride, one per design variable, labelled by its
    name.

    Parameters
    ----------
    car : the vehicle, its table-fed bushings on ``tables`` (:func:`pipeline.stages.vehicle_with_tables`).
    tables : vehicle bushing (``RB1``, …) → its stiffness table, carrying the knot derivatives
        of the design parameters of the FE bushing that feeds it.
    variables : ``[name, "scale", group, component]`` (a stiffness group: the parameter
        ``<group>.<component>.scale``) or ``[name, "direction", parameter, value, [vehicle
        bushings]]`` (a design parameter of value ``p`` (SI) whose table feeds those bushings).

    Returns
    -------
    ``(combined, directions)``: label → the parameter names it moves together
    (``mbsim.vehicle.ride.ride(sensitivity=…)``), and the law directions
    ``<bushing>_<side>.<component>.direction:<label>`` → ``LawDirection(x, p ∂f/∂p, δk)`` on
    the knots of that component's law (per ln p, so ``∂/∂ε = ∂/∂ln p``).
    """
    combined, directions = {}, {}
    for name, kind, *what in variables:
        if kind == "scale":
            group, component = what
            combined[name] = (f"{group}.{component}.scale",)
            continue
        parameter, value, targets = what
        members = []
        for bushing in targets:
            spec, table = car.bushings[bushing], tables[bushing]
            for component in spec.laws:
                case = table_key(spec.kind, component, table)
                law = table.laws[case]
                df = value * table.derivatives[case][parameter].df
                df[0] = 0.0                  # the law passes through 0 at every p
                direction = LawDirection(law.x, df, slope_derivative(law.x, law.f, df))
                for side in SIDE_NAMES:
                    members.append(f"{bushing}_{side}.{component}.direction:{name}")
                    directions[members[-1]] = direction
        combined[name] = tuple(members)
    return combined, directions
