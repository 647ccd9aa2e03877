"""The dimensions of a bushing as design parameters: the mesh's design velocity dX/dθ.

The structured meshes of :mod:`fecharac.mesh` keep their topology when a dimension changes and
their node coordinates are *linear* in each dimension: ``r_i = a + (b − a) i/n_r`` (both
kinds) and ``z_k = −L/2 + L k/n_z`` (cylindrical), the angles fixed. So the design velocity
``V = dX/dθ`` (n_nodes, 3) (m/m) is the central difference of two meshes at θ(1 ± h), exact up
to round-off for a map linear in θ (checked by the tests against two step sizes), and
independent of θ. Nothing is re-meshed in the derivatives: ``V`` enters the shape derivative
of the element integrals (:meth:`fecharac.mixed.MixedHex.shape_forces`) and the sleeve's
prescribed motion and moment arm (:mod:`fecharac.derivatives`).

Names: ``inner_radius``, ``outer_radius`` (both kinds) and ``length`` (cylindrical), in m; and
for the k-th ``[[geometry.void]]`` of a cylindrical bushing (k from 1) ``void<k>_inner_radius``,
``void<k>_outer_radius`` (m) and ``void<k>_span`` (rad). The grid's radii between two radial
cuts (the layer's faces, the voids' radii) are ``r_0 + (r_1 − r_0) i/n`` and its angles between
two void edges ``θ_0 + (θ_1 − θ_0) j/n``, with ``n`` fixed and every cut and edge linear in the
void's radii and span (the edges at ``direction ± span/2``): the node coordinates are linear in
the void's radii (``V`` exact), and their angles linear in its span, so that ``V`` of a span is
the central difference of ``(r cos θ, r sin θ)`` with its O(STEP²) ≈ 1e-7 relative error. A
void's ``direction`` is no parameter (an angle of 0 has no relative step; it is the mounting,
not the part). The element counts between cuts are rounded from the cut positions, so a step
that moved a count would change the topology: that raises, and :data:`STEP` is far from it for
any sensible mesh. A rubber whose end faces taper
(``inner_length`` ≠ ``length``) has ``z ∝ (r − a)/(b − a)``, rational in the radii: ``V`` of
``inner_radius`` and ``outer_radius`` is then the central difference with its O(STEP²) ≈ 1e-6
relative error. A bushing with rigid intermediate sleeves has no design parameters (the
derivatives of :mod:`fecharac.derivatives` do not reduce the sleeves' rigid motions).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np

from fecharac.geometry import CylindricalGeometry, Geometry, MeshGeometry
from fecharac.mesh import MeshSpec, build_mesh

STEP = 1e-3
"""Relative step of the mesh difference (any step gives the same V for a linear map)."""


@dataclass(frozen=True)
class GeometryParameter:
    """One dimension θ of the bushing and the velocity of the mesh nodes.

    Attributes
    ----------
    name : ``inner_radius``, ``outer_radius``, ``length`` or a void's ``void<k>_<field>``.
    unit : ``m`` (``rad`` for a void's span).
    value : the dimension (m or rad).
    velocity : dX/dθ of every node, (n_nodes, 3) (m per unit of θ).
    """

    name: str
    unit: str
    value: float
    velocity: np.ndarray


VOID_FIELDS = {"inner_radius": "m", "outer_radius": "m", "span": "rad"}
"""The fields of a :class:`fecharac.geometry.Void` that are design parameters, and their units."""
_VOID_NAME = re.compile(r"^void([1-9][0-9]*)_(" + "|".join(VOID_FIELDS) + r")$")


def geometry_names(geometry: Geometry) -> tuple[str, ...]:
    """The dimensions of ``geometry`` that are design parameters."""
    if isinstance(geometry, CylindricalGeometry):
        if geometry.sleeves:
            return ()
        return ("inner_radius", "outer_radius", "length") + tuple(
            f"void{k}_{f}" for k in range(1, len(geometry.voids) + 1) for f in VOID_FIELDS)
    if isinstance(geometry, MeshGeometry):
        return ()                         # a user mesh has no dimensions as parameters
    return ("inner_radius", "outer_radius")


def dimension(geometry: Geometry, name: str) -> tuple[float, str]:
    """``(value, SI unit)`` of the design parameter ``name`` of ``geometry`` (m or rad)."""
    found = _VOID_NAME.match(name)
    if found is None:
        return float(getattr(geometry, name)), "m"
    k, field = int(found.group(1)), found.group(2)
    return float(getattr(geometry.voids[k - 1], field)), VOID_FIELDS[field]


def with_dimensions(geometry: Geometry, values: dict[str, float]) -> Geometry:
    """``geometry`` with the design parameters named in ``values`` set (m or rad), all at once
    (the new geometry's checks see every change together).

    Raises ValueError if the result is no valid geometry (e.g. a void outside the rubber).
    """
    plain = {n: v for n, v in values.items() if _VOID_NAME.match(n) is None}
    voids = list(getattr(geometry, "voids", ()))
    for name, value in values.items():
        found = _VOID_NAME.match(name)
        if found is not None:
            k = int(found.group(1)) - 1
            voids[k] = dataclasses.replace(voids[k], **{found.group(2): value})
    if len(plain) < len(values):
        plain["voids"] = tuple(voids)
    return dataclasses.replace(geometry, **plain) if plain else geometry


def geometry_parameter(geometry: Geometry, spec: MeshSpec, name: str,
                       step: float = STEP) -> GeometryParameter:
    """The design velocity of dimension ``name`` for the mesh of ``geometry`` and ``spec``.

    Raises ValueError if the two meshes differ in topology (an element count between two
    grid cuts that the step moves across a rounding boundary).
    """
    value, unit = dimension(geometry, name)
    plus, minus = (build_mesh(with_dimensions(geometry, {name: value * f}), spec)
                   for f in (1.0 + step, 1.0 - step))
    if not np.array_equal(plus.mesh.t, minus.mesh.t):
        raise ValueError(f"the mesh topology changes with {name}")
    velocity = (plus.mesh.p - minus.mesh.p).T / (2.0 * step * value)
    return GeometryParameter(name, unit, value, np.ascontiguousarray(velocity))
