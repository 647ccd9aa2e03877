"""The dimensions of a bushing as design parameters: the mesh's design velocity dX/dθ.

The structured meshes of :mod:`fecharac.mesh` keep their topology when a dimension changes and
their node coordinates are *linear* in each dimension: ``r_i = a + (b − a) i/n_r`` (both
kinds) and ``z_k = −L/2 + L k/n_z`` (cylindrical), the angles fixed. So the design velocity
``V = dX/dθ`` (n_nodes, 3) (m/m) is the central difference of two meshes at θ(1 ± h), exact up
to round-off for a map linear in θ (checked by the tests against two step sizes), and
independent of θ. Nothing is re-meshed in the derivatives: ``V`` enters the shape derivative
of the element integrals (:meth:`fecharac.mixed.MixedHex.shape_forces`) and the sleeve's
prescribed motion and moment arm (:mod:`fecharac.derivatives`).

Names: ``inner_radius``, ``outer_radius`` (both kinds) and ``length`` (cylindrical), in m; for
the k-th ``[[geometry.void]]`` of a cylindrical bushing (k from 1) ``void<k>_inner_radius``,
``void<k>_outer_radius``, ``void<k>_fillet`` (m) and ``void<k>_span`` (rad), and for the k-th
``[[geometry.sleeve]]`` ``sleeve<k>_inner_radius`` and ``sleeve<k>_outer_radius`` (m). The
grid's radii between two radial cuts (the layers' faces, the voids' radii) are
``r_0 + (r_1 − r_0) i/n`` and its angles between two void edges ``θ_0 + (θ_1 − θ_0) j/n``, with
``n`` fixed and every cut and edge linear in the sleeves' and voids' radii and the voids' span
(the edges at ``direction ± span/2``): the node coordinates are linear in every radius (``V``
exact), and their angles linear in a span, so that ``V`` of a span is the central difference of
``(r cos θ, r sin θ)`` with its O(STEP²) ≈ 1e-7 relative error. A void's ``direction`` is no
parameter (an angle of 0 has no relative step; it is the mounting, not the part). The element
counts between cuts are rounded from the cut positions, so a step that moved a count would
change the topology: that raises, and :data:`STEP` is far from it for any sensible mesh. A
rubber whose end faces taper (``inner_length`` ≠ ``length``) has ``z ∝ (r − a)/(b − a)``,
rational in the radii: ``V`` of ``inner_radius`` and ``outer_radius`` is then the central
difference with its O(STEP²) ≈ 1e-6 relative error, and so is it where rounded void ends
(``fillet`` > 0) move the nodes near a void's corners onto circles (:mod:`fecharac.fillets`).

A void's fillet radius ``void<k>_fillet`` (m) is a parameter too. Its design velocity is the
derivative of the deterministic node map at fixed topology, by central differences: the grid
of the straight void is the same at every fillet (its cuts do not depend on it), and only the
void's boundary nodes between a fillet's tangent points move, by the projection onto the fillet
circle ``P ↦ c + f (P − c)/|P − c|`` (centre ``c`` and tangent points smooth in ``f``), so
``V`` is the difference of the two meshes at ``f (1 ± STEP)`` with its O(STEP²) relative
error; it is zero on every other node. Nothing is re-meshed: the cells are the same and no
node changes its place in the grid. The map is smooth in ``f`` only while no grid node crosses
a tangent point (a node on the end face or the arc enters the moved set when the tangent point
passes it: there the map has a kink); :func:`geometry_parameter` raises if the two meshes move
different sets of nodes. At ``fillet = 0`` (straight ends) the map starts (``f ≥ 0``): its
derivative there is only one-sided, and the relative step and the logarithmic sensitivities
``p ∂/∂p`` of the pipeline are void; :func:`parameter_problem` refuses it (give a fillet > 0).
Where the nodes of a rigid intermediate
sleeve move with θ (its radii, the length) the sleeve's rigid motion and moment arms change
too (:meth:`fecharac.rigid.RigidSleeves.design_terms`, :mod:`fecharac.derivatives`).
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


MEMBER_FIELDS = {"void": {"inner_radius": "m", "outer_radius": "m", "span": "rad",
                          "fillet": "m"},
                 "sleeve": {"inner_radius": "m", "outer_radius": "m"}}
"""The fields of a :class:`fecharac.geometry.Void` and a :class:`fecharac.geometry.Sleeve` that
are design parameters, and their units."""
_MEMBERS = {"void": "voids", "sleeve": "sleeves"}
_MEMBER_NAME = re.compile(r"^(void|sleeve)([1-9][0-9]*)_(inner_radius|outer_radius|span|fillet)$")


def _member(name: str):
    """``(kind, index from 0, field)`` of a void's or sleeve's parameter name, or None."""
    found = _MEMBER_NAME.match(name)
    if found is None or found.group(3) not in MEMBER_FIELDS[found.group(1)]:
        return None
    return found.group(1), int(found.group(2)) - 1, found.group(3)


def geometry_names(geometry: Geometry) -> tuple[str, ...]:
    """The dimensions of ``geometry`` that are design parameters."""
    if isinstance(geometry, CylindricalGeometry):
        return ("inner_radius", "outer_radius", "length") + tuple(
            f"{kind}{k}_{f}" for kind, fields in MEMBER_FIELDS.items()
            for k in range(1, len(getattr(geometry, _MEMBERS[kind])) + 1) for f in fields)
    if isinstance(geometry, MeshGeometry):
        return ()                         # a user mesh has no dimensions as parameters
    return ("inner_radius", "outer_radius")


def dimension(geometry: Geometry, name: str) -> tuple[float, str]:
    """``(value, SI unit)`` of the design parameter ``name`` of ``geometry`` (m or rad)."""
    member = _member(name)
    if member is None:
        return float(getattr(geometry, name)), "m"
    kind, k, field = member
    return float(getattr(getattr(geometry, _MEMBERS[kind])[k], field)), MEMBER_FIELDS[kind][field]


def parameter_problem(geometry: Geometry, name: str) -> str | None:
    """Why the dimension ``name`` of ``geometry`` cannot be a design parameter here, or None:
    a void's fillet of 0 (straight ends), where the rounded-end map starts and its derivative
    is one-sided (module docstring)."""
    member = _member(name)
    if member is None or member[2] != "fillet" or dimension(geometry, name)[0] > 0.0:
        return None
    return (f"{name} = 0 m (straight ends): a fillet is a design parameter only when > 0 (at 0 "
            f"the rounded-end map starts, its derivative is one-sided and a relative step is "
            f"none); give the void a fillet > 0")


def with_dimensions(geometry: Geometry, values: dict[str, float]) -> Geometry:
    """``geometry`` with the design parameters named in ``values`` set (m or rad), all at once
    (the new geometry's checks see every change together).

    Raises ValueError if the result is no valid geometry (e.g. a void outside the rubber).
    """
    changes = {n: v for n, v in values.items() if _member(n) is None}
    members = {kind: list(getattr(geometry, attribute, ())) for kind, attribute in _MEMBERS.items()}
    for name, value in values.items():
        member = _member(name)
        if member is not None:
            kind, k, field = member
            members[kind][k] = dataclasses.replace(members[kind][k], **{field: value})
            changes[_MEMBERS[kind]] = tuple(members[kind])
    return dataclasses.replace(geometry, **changes) if changes else geometry


def geometry_parameter(geometry: Geometry, spec: MeshSpec, name: str,
                       step: float = STEP) -> GeometryParameter:
    """The design velocity of dimension ``name`` for the mesh of ``geometry`` and ``spec``.

    Raises ValueError if ``name`` cannot be a parameter (:func:`parameter_problem`), if the
    geometry at θ(1 ± step) is none (a fillet at its bound), if the two meshes differ in
    topology (an element count between two grid cuts that the step moves across a rounding
    boundary) or, for a fillet, if they move different nodes onto the fillet circles (a grid
    node at a tangent point, where the node map has a kink).
    """
    problem = parameter_problem(geometry, name)
    if problem is not None:
        raise ValueError(problem)
    value, unit = dimension(geometry, name)
    plus, minus = (build_mesh(with_dimensions(geometry, {name: value * f}), spec)
                   for f in (1.0 + step, 1.0 - step))
    if not np.array_equal(plus.mesh.t, minus.mesh.t):
        raise ValueError(f"the mesh topology changes with {name}")
    if _member(name) is not None and _member(name)[2] == "fillet":
        _check_rounded_nodes(geometry, spec, name, plus.mesh.p, minus.mesh.p)
    velocity = (plus.mesh.p - minus.mesh.p).T / (2.0 * step * value)
    return GeometryParameter(name, unit, value, np.ascontiguousarray(velocity))


def _check_rounded_nodes(geometry: Geometry, spec: MeshSpec, name: str, plus: np.ndarray,
                         minus: np.ndarray) -> None:
    """Raise ValueError unless the meshes at fillet ``f (1 ± step)`` (node coordinates (3, n),
    m) move the same nodes off the straight void's grid (the same nodes onto the circles)."""
    straight = build_mesh(with_dimensions(geometry, {name: 0.0}), spec).mesh.p
    tolerance = 1e-9 * float(np.abs(straight).max())
    moved_plus, moved_minus = (np.abs(p - straight).max(axis=0) > tolerance
                               for p in (plus, minus))
    if not np.array_equal(moved_plus, moved_minus):
        raise ValueError(f"a grid node lies at a tangent point of the fillet {name} (the "
                         f"rounded-end map has a kink there); change the fillet or the mesh "
                         f"slightly")
