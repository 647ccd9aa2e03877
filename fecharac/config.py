"""Bushing files and material files (TOML, SI units) → validated, frozen objects.

Each file kind is described once, by the schemas below (:class:`BushingFile`,
:class:`MaterialFile`, with the ``[material]`` table :class:`MaterialTable`): keys, bounds,
defaults and meaning (with units). Validation, defaults, the key tables ``docs/keys/*.md`` and
the JSON Schemas ``docs/schemas/*.schema.json`` all come from them (:mod:`bushride.schema`).
Checks across keys (``inner_radius < outer_radius``, the load cases of a kind, the element
count of the mesh, a deflection smaller than the rubber's thickness) are in the schemas'
``__post_init__``. Every error is a :class:`ConfigError`: one line naming the file, the key
and the value.

Bounds, chosen so that refused input is physically meaningless or could not be computed here:
lengths ≤ 1 m; moduli |C_ij|, |μ_p| ≤ 1e10 Pa and the bulk modulus K = 2/D1 ≤ 1e10 Pa;
≤ :data:`MAX_ELEMENTS` hexahedra; ≤ :data:`MAX_STEPS` load steps per case; a radial or
spherical deflection below the rubber thickness b − a (at b − a the sleeve would touch the
inner part); an axial deflection below the rubber's length; torsion ≤ π/2 and tilt ≤ π/6.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import msgspec
import numpy as np
from msgspec import Meta

from bushride.schema import InputError, decode, field_error, read_toml
from fecharac.geometry import (CylindricalGeometry, Geometry, GeometryKind, MeshGeometry,
                               Sleeve, SphericalGeometry, Void, layout_problem)
from fecharac.curve import CASE_NAME_PATTERN, CASES, MAX_CASE_NAME, case_key
from fecharac.loadcases import CASES_OF_KIND, LoadCase
from fecharac.materials import (MooneyRivlin, NearlyIncompressible, NeoHooke, Ogden, Polynomial,
                                ReducedPolynomial, Volumetric)
from fecharac.mesh import BushingMesh, MeshError, MeshSpec, build_mesh, grid_counts
from fecharac.newton import NewtonOptions
from fecharac.usermesh import bonded_extent, read_mesh

MAX_LENGTH = 1.0
"""Largest length in a bushing file (m)."""
MAX_MODULUS = 1.0e10
"""Largest modulus (Pa): |C_ij|, |μ_p| and the bulk modulus K = 2/D1."""
MAX_ELEMENTS = 200_000
"""Most hexahedra of a mesh (a few GB of tangent on this project's 24 GB machines)."""
MAX_STEPS = 10_000
"""Most load steps of one case."""
MAX_TORSION = math.pi / 2
"""Largest torsion angle (rad)."""
MAX_TILT = math.pi / 6
"""Largest conical (tilt) angle (rad)."""
MIN_CIRCUMFERENTIAL = 8
DEFAULT_MESH = {GeometryKind.CYLINDRICAL: MeshSpec(10, 26, 9, axial_grading=0.8),
                GeometryKind.SPHERICAL: MeshSpec(4, 24, None)}
"""Mesh of a bushing file without ``[mesh]`` (or without some of its keys), by kind. The
cylindrical default's axial nodes are graded toward the end faces (β = 0.8); a file that states
``axial`` gets that many uniformly spaced (docs/bushing-file.md#mesh)."""


class ConfigError(InputError):
    """A bushing or material file that cannot be used; the message names file, key and value."""


# --- schema: the bushing file ----------------------------------------------------------------

Length = Annotated[float, Meta(gt=0, le=MAX_LENGTH, description="m")]


Vector = Annotated[tuple[float, float, float], Meta(description="x, y, z")]
GENERATED_KEYS = ("inner_radius", "outer_radius", "length")
CYLINDRICAL_KEYS = ("sleeve", "void", "inner_length")


class SleeveTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A rigid intermediate sleeve bonded to the rubber on both faces (docs/bushing-file.md)."""

    inner_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, radius of its inner bonded face; > the inner tube's radius (or the previous "
        "sleeve's outer_radius)"))]
    outer_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, radius of its outer bonded face; > inner_radius, < the next member's radius"))]


class VoidTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A void through the rubber's full length (a kidney), inside one rubber layer."""

    inner_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, inner radius of the void"))]
    outer_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, outer radius of the void; > inner_radius"))]
    span: Annotated[float, Meta(gt=0, lt=2 * math.pi, description=(
        "rad, angular width of the void; < π if mirrored"))]
    direction: Annotated[float, Meta(ge=-2 * math.pi, le=2 * math.pi, description=(
        "rad, angle of the void's centre about the axis from the bushing x axis"))]
    mirrored: Annotated[bool, Meta(description=(
        "a second void at direction + π (a pair of kidneys)"))] = True
    fillet: Annotated[float, Meta(ge=0, le=MAX_LENGTH, description=(
        "m, radius rounding the four corners where the void's end faces meet its arcs; 0 = "
        "straight ends; at most (outer_radius - inner_radius)/2, the void apart from the "
        "bonded members; a design parameter (void<k>_fillet) when > 0"))] = 0.0
MESH_KEYS = ("file", "units", "inner_set", "outer_set", "centre", "axis", "x_axis")


class GeometryTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The rubber between the fixed inner part and the moving outer sleeve: a shape meshed here
    (cylindrical, spherical) or the user's own mesh (docs/bushing-file.md#user-meshes)."""

    kind: Annotated[Literal["cylindrical", "spherical", "mesh"], Meta(description=(
        "cylindrical: annulus around the z axis; spherical: shell between a ball and a socket; "
        "mesh: a hexahedral mesh read from a file"))]
    inner_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, radius of the bonded inner tube or ball; cylindrical and spherical, required there"))] \
        | None = None
    outer_radius: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, radius of the bonded outer sleeve or socket; > inner_radius; cylindrical and "
        "spherical, required there"))] | None = None
    length: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, axial length of the rubber (-L/2 <= z <= L/2) at the outer sleeve; cylindrical "
        "only, required there"))] | None = None
    inner_length: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, bonded length of the inner tube; the rubber's end faces taper linearly between it "
        "and length; cylindrical only, default length"))] | None = None
    sleeve: Annotated[list[SleeveTable], Meta(max_length=10, description=(
        "[[geometry.sleeve]]: rigid intermediate sleeves, by increasing radius; cylindrical "
        "only"))] | None = None
    void: Annotated[list[VoidTable], Meta(max_length=10, description=(
        "[[geometry.void]]: voids through the full length; cylindrical only"))] | None = None
    file: Annotated[str, Meta(min_length=1, description=(
        "mesh: the mesh file (anything meshio reads: ABAQUS .inp, Gmsh .msh, VTU), relative to "
        "the bushing file; first-order hexahedra"))] | None = None
    units: Annotated[Literal["m", "mm"], Meta(description=(
        "mesh: the length unit of the file's coordinates (and of centre)"))] | None = None
    inner_set: Annotated[str, Meta(min_length=1, description=(
        "mesh: the node set (or point or cell set, or Gmsh physical group) bonded to the fixed "
        "inner part"))] | None = None
    outer_set: Annotated[str, Meta(min_length=1, description=(
        "mesh: the set bonded to the moving outer sleeve"))] | None = None
    centre: Annotated[Vector, Meta(description=(
        "mesh: origin of the bushing frame, in the file's units"))] | None = None
    axis: Annotated[Vector, Meta(description=(
        "mesh: the bushing frame's z axis (any length)"))] | None = None
    x_axis: Annotated[Vector, Meta(description=(
        "mesh: direction of the bushing frame's x axis (its part normal to axis); default: the "
        "file's x axis, or its y axis if axis is along x"))] | None = None

    def __post_init__(self):
        if self.kind == "mesh":
            self._check_mesh_keys()
            return
        for key in MESH_KEYS:
            if getattr(self, key) is not None:
                raise ValueError(field_error(key, "applies only to kind = \"mesh\""))
        for key in ("inner_radius", "outer_radius"):
            if getattr(self, key) is None:
                raise ValueError(field_error(key, f"is missing (a {self.kind} bushing needs it)"))
        if not self.inner_radius < self.outer_radius:
            raise ValueError(field_error("inner_radius", f"must be less than outer_radius "
                                         f"= {self.outer_radius!r}"))
        if self.kind == "cylindrical" and self.length is None:
            raise ValueError(field_error("length", "is missing (a cylindrical bushing needs it)"))
        if self.kind == "spherical":
            for key in ("length",) + CYLINDRICAL_KEYS:
                if getattr(self, key) is not None:
                    raise ValueError(field_error(key, "applies only to a cylindrical bushing"))
            return
        problem = layout_problem(self.inner_radius, self.outer_radius, self._sleeves(),
                                 self._voids())
        if problem is not None:
            raise ValueError(field_error(*problem))

    def _sleeves(self) -> tuple[Sleeve, ...]:
        return tuple(Sleeve(s.inner_radius, s.outer_radius) for s in self.sleeve or ())

    def _voids(self) -> tuple[Void, ...]:
        return tuple(Void(v.inner_radius, v.outer_radius, v.span, v.direction, v.mirrored,
                          v.fillet) for v in self.void or ())

    def cylinder(self) -> CylindricalGeometry:
        """The cylindrical geometry of this (checked) table."""
        return CylindricalGeometry(self.inner_radius, self.outer_radius, self.length,
                                   self._sleeves(), self._voids(), self.inner_length)

    def _check_mesh_keys(self):
        for key in GENERATED_KEYS + CYLINDRICAL_KEYS:
            if getattr(self, key) is not None:
                raise ValueError(field_error(key, "does not apply to kind = \"mesh\" (the mesh "
                                             "file gives the shape)"))
        for key in ("file", "units", "inner_set", "outer_set", "centre", "axis"):
            if getattr(self, key) is None:
                raise ValueError(field_error(key, "is missing (kind = \"mesh\" needs file, "
                                             "units, inner_set, outer_set, centre, axis)"))
        if self.inner_set == self.outer_set:
            raise ValueError(field_error("outer_set", f"names the same set as inner_set "
                                         f"({self.inner_set!r})"))
        axis = np.asarray(self.axis, dtype=float)
        if not np.linalg.norm(axis) > 0:
            raise ValueError(field_error("axis", "must not be zero"))
        if self.x_axis is not None:
            x = np.asarray(self.x_axis, dtype=float)
            normal = x - axis * (x @ axis) / (axis @ axis)
            if not np.linalg.norm(normal) > 1e-9 * max(np.linalg.norm(x), 1e-300):
                raise ValueError(field_error("x_axis", "must not be zero or along axis"))


class MeshTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """Element counts of the structured hexahedral mesh (each key optional)."""

    radial: Annotated[int, Meta(ge=1, le=100, description=(
        "elements through the rubber thickness (through each rubber layer, with sleeves); "
        "default 10 (cylindrical), 4 (spherical)"))] | None = None
    circumferential: Annotated[int, Meta(ge=MIN_CIRCUMFERENTIAL, le=1000, description=(
        "elements around the axis (cylindrical, default 26) or around a great circle "
        "(spherical: a multiple of 4, default 24)"))] | None = None
    axial: Annotated[int, Meta(ge=1, le=1000, description=(
        "elements along the axis; cylindrical only; default 9"))] | None = None
    axial_grading: Annotated[float, Meta(ge=0.0, le=0.95, description=(
        "β of the axial spacing ∝ 1 − β cos(2πk/axial), finest at the end faces; cylindrical "
        "only; default 0.8 with the default axial count, 0 (uniform) where axial is given"))] \
        | None = None


Steps = Annotated[int, Meta(ge=1, le=MAX_STEPS, description="load steps from 0 to max")]


class TranslationCase(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A case whose sleeve motion is a translation."""

    max: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description="m, largest deflection")]
    steps: Steps


class RadialCase(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The radial case: a translation normal to the axis, along x or a stated direction."""

    max: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description="m, largest deflection")]
    steps: Steps
    direction: Annotated[float, Meta(ge=-2 * math.pi, le=2 * math.pi, description=(
        "rad, direction of the motion about the axis from the bushing x axis; default 0 "
        "(along x). Along any other direction the curve is not the x component of a "
        "six-component table (docs/bushing-file.md#radial-cases-along-a-stated-direction)"))] \
        = 0.0


MAX_NAMED_RADIAL = 36
"""Most named radial cases of one file."""


class NamedRadialCase(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A radial case of its own along a stated direction, besides radial and radial_y
    (docs/bushing-file.md#named-radial-cases)."""

    name: Annotated[str, Meta(max_length=MAX_CASE_NAME, pattern=CASE_NAME_PATTERN,
                              description=(
        "the case's name (its curve file <name>.csv): lower-case letters, digits and _, from "
        "a letter; unique, and no built-in case name (radial, radial_y, axial, ...)"))]
    direction: Annotated[float, Meta(ge=-2 * math.pi, le=2 * math.pi, description=(
        "rad, direction of the motion about the axis from the bushing x axis"))]
    max: Annotated[float, Meta(gt=0, le=MAX_LENGTH, description=(
        "m, largest deflection; as radial"))]
    steps: Steps

    def __post_init__(self):
        if self.name in CASES:
            raise ValueError(field_error("name", f"is a built-in case name; give another (not "
                                         f"{', '.join(CASES)})"))


class TorsionCase(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The torsional case."""

    max: Annotated[float, Meta(gt=0, le=MAX_TORSION, description="rad, largest torsion angle")]
    steps: Steps


class TiltCase(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The conical (tilt) case."""

    max: Annotated[float, Meta(gt=0, le=MAX_TILT, description="rad, largest tilt angle")]
    steps: Steps


class CasesTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The load cases to compute (at least one; those of the geometry's kind)."""

    radial: Annotated[RadialCase | None, Meta(description=(
        "cylindrical: sleeve moved along x, or along direction; max < outer_radius - "
        "inner_radius"))] = None
    radial_y: Annotated[TranslationCase | None, Meta(description=(
        "cylindrical: sleeve moved along y (a part that is not axisymmetric); max as radial"))] \
        = None
    axial: Annotated[TranslationCase | None, Meta(description=(
        "cylindrical: sleeve moved along z; max < length"))] = None
    torsional: Annotated[TorsionCase | None, Meta(description=(
        "cylindrical: sleeve turned about z"))] = None
    conical: Annotated[TiltCase | None, Meta(description=(
        "cylindrical: sleeve tilted about x"))] = None
    conical_y: Annotated[TiltCase | None, Meta(description=(
        "cylindrical: sleeve tilted about y"))] = None
    spherical: Annotated[TranslationCase | None, Meta(description=(
        "spherical: socket moved along x; max < outer_radius - inner_radius"))] = None
    radial_along: Annotated[list[NamedRadialCase], Meta(max_length=MAX_NAMED_RADIAL, description=(
        "[[cases.radial_along]]: named radial cases along stated directions, each a curve of "
        "its own; cylindrical and mesh"))] | None = None

    def __post_init__(self):
        if not self.given() and not self.radial_along:
            raise ValueError(f"is empty; give any of {', '.join(c.value for c in LoadCase)} "
                             f"or radial_along")
        seen = set()
        for i, case in enumerate(self.radial_along or ()):
            if case.name in seen:
                raise ValueError(field_error(f"radial_along.{i}.name", (
                    "is the name of an earlier radial_along case; names must be unique")))
            seen.add(case.name)

    def given(self) -> dict[LoadCase, object]:
        """Load case → its table, for the cases the file gives."""
        return {c: getattr(self, c.value) for c in LoadCase if getattr(self, c.value) is not None}


_NEWTON = NewtonOptions()


class SolverTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """Newton iteration (optional; see fecharac.newton.NewtonOptions)."""

    rtol: Annotated[float, Meta(gt=0, le=0.1, description=(
        "converged when ‖r_free‖ ≤ rtol ‖reactions‖"))] = _NEWTON.rtol
    atol: Annotated[float, Meta(gt=0, le=1e3, description=(
        "N, or when ‖r_free‖ ≤ atol"))] = _NEWTON.atol
    max_iterations: Annotated[int, Meta(ge=1, le=100, description=(
        "Newton corrections per increment"))] = _NEWTON.max_iterations
    max_cutbacks: Annotated[int, Meta(ge=0, le=30, description=(
        "successive halvings of a failing increment"))] = _NEWTON.max_cutbacks


# --- schema: the [material] table --------------------------------------------------------------

Modulus = Annotated[float, Meta(ge=-MAX_MODULUS, le=MAX_MODULUS, description="Pa")]
_POLY_KEYS = ("C10", "C01", "C20", "C11", "C02", "C30", "C21", "C12", "C03")
MODEL_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "neo-hookean": (("C10",), ()),
    "mooney-rivlin": (("C10", "C01"), ()),
    "polynomial": ((), _POLY_KEYS),
    "yeoh": (("C10",), ("C20", "C30")),
    "ogden": (("mu", "alpha"), ()),
}
"""Model → (required, optional) constants, besides D1 (required) and D2, D3 (optional)."""


def _c(i: int, j: int, models: str):
    return Annotated[float, Meta(ge=-MAX_MODULUS, le=MAX_MODULUS, description=(
        f"Pa, coefficient of (I1b - 3)^{i} (I2b - 3)^{j}; {models}"))] | None


class MaterialTable(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A nearly incompressible hyperelastic law, W = W_iso + U(J), in ABAQUS's conventions
    (docs/bushing-file.md#material)."""

    model: Annotated[Literal["neo-hookean", "mooney-rivlin", "polynomial", "yeoh", "ogden"],
                     Meta(description="isochoric law")]
    C10: _c(1, 0, "neo-hookean, mooney-rivlin, yeoh (required), polynomial") = None
    C01: _c(0, 1, "mooney-rivlin (required), polynomial") = None
    C20: _c(2, 0, "yeoh, polynomial") = None
    C11: _c(1, 1, "polynomial") = None
    C02: _c(0, 2, "polynomial") = None
    C30: _c(3, 0, "yeoh, polynomial") = None
    C21: _c(2, 1, "polynomial") = None
    C12: _c(1, 2, "polynomial") = None
    C03: _c(0, 3, "polynomial") = None
    mu: Annotated[list[Annotated[float, Meta(gt=0, le=MAX_MODULUS)]], Meta(
        min_length=1, max_length=6, description=(
            "Pa, Ogden mu_p in ABAQUS's form W = sum 2 mu_p/alpha_p^2 (...); each > 0 (a "
            "stable term); initial shear modulus sum mu_p; ogden (required)"))] | None = None
    alpha: Annotated[list[Annotated[float, Meta(ge=-100, le=100)]], Meta(
        min_length=1, max_length=6, description=(
            "Ogden exponents alpha_p, nonzero, as many as mu; ogden (required)"))] | None = None
    D1: Annotated[float, Meta(ge=2 / MAX_MODULUS, le=1e-3, description=(
        "1/Pa, volumetric U = sum (1/D_i)(J - 1)^(2i); bulk modulus K = 2/D1"))]
    D2: Annotated[float, Meta(gt=0, le=1.0, description="1/Pa, optional")] | None = None
    D3: Annotated[float, Meta(gt=0, le=1.0, description="1/Pa, optional, with D2")] | None \
        = None

    def __post_init__(self):
        required, optional = MODEL_KEYS[self.model]
        for key in _POLY_KEYS + ("mu", "alpha"):
            if getattr(self, key) is not None and key not in required + optional:
                raise ValueError(field_error(key, f"is not a key of model {self.model!r}; valid: "
                                             f"{', '.join(required + optional + ('D1', 'D2', 'D3'))}"))
        for key in required:
            if getattr(self, key) is None:
                raise ValueError(field_error(key, f"is missing (model {self.model!r} needs "
                                             f"{', '.join(required + ('D1',))})"))
        if self.D3 is not None and self.D2 is None:
            raise ValueError(field_error("D3", "needs D2 (volumetric constants D1, D2, D3 "
                                         "are consecutive)"))
        if self.model == "ogden":
            self._check_ogden()
        else:
            mu0 = 2.0 * ((self.C10 or 0.0) + (self.C01 or 0.0))
            if not mu0 > 0:
                key = "C01" if (self.C01 or 0.0) < 0 else "C10"
                raise ValueError(field_error(key, f"gives the initial shear modulus "
                                             f"2(C10 + C01) = {mu0!r} Pa; it must be positive"))

    def _check_ogden(self):
        if len(self.alpha) != len(self.mu):
            raise ValueError(field_error("alpha", f"has {len(self.alpha)} values, mu has "
                                         f"{len(self.mu)}; they must have equal length"))
        for p, a in enumerate(self.alpha, start=1):
            if a == 0.0:
                raise ValueError(field_error("alpha", f"alpha[#{p}] = {a!r} must be nonzero"))

    def law(self) -> NearlyIncompressible:
        """The hyperelastic law of this table."""
        D = tuple(d for d in (self.D1, self.D2, self.D3) if d is not None)
        if self.model == "ogden":
            isochoric = Ogden(tuple(self.mu), tuple(self.alpha))
        elif self.model == "neo-hookean":
            isochoric = NeoHooke(self.C10)
        elif self.model == "mooney-rivlin":
            isochoric = MooneyRivlin(self.C10, self.C01)
        elif self.model == "yeoh":
            isochoric = ReducedPolynomial(self.C10, self.C20 or 0.0, self.C30 or 0.0)
        else:
            isochoric = Polynomial({(int(k[1]), int(k[2])): getattr(self, k)
                                    for k in _POLY_KEYS if getattr(self, k) is not None})
        return NearlyIncompressible(isochoric, Volumetric(D))


class BushingFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A bushing file (`fecharac curves` input)."""

    name: Annotated[str, Meta(min_length=1, max_length=100, description="bushing name")]
    description: Annotated[str, Meta(description="free text")] | None = None
    geometry: Annotated[GeometryTable, Meta(description="the rubber's shape")]
    mesh: Annotated[MeshTable, Meta(description=(
        f"optional; at most {MAX_ELEMENTS} hexahedra in all"))] = msgspec.field(
        default_factory=MeshTable)
    material: Annotated[MaterialTable, Meta(description="the rubber's law")]
    cases: Annotated[CasesTable, Meta(description="load cases")]
    solver: Annotated[SolverTable, Meta(description="optional")] = msgspec.field(
        default_factory=SolverTable)

    def __post_init__(self):
        kind = GeometryKind(self.geometry.kind)
        valid = [c.value for c in CASES_OF_KIND[kind]]
        for case in self.cases.given():
            if case.value not in valid:
                raise ValueError(field_error(f"cases.{case.value}", (
                    f"is not a load case of a {kind.value} bushing; valid: {', '.join(valid)}")))
        if self.cases.radial_along and kind is GeometryKind.SPHERICAL:
            raise ValueError(field_error("cases.radial_along", (
                f"is not a load case of a {kind.value} bushing; valid: {', '.join(valid)}")))
        self._check_mesh(kind)
        if kind is GeometryKind.MESH:
            return                   # the ranges are checked against the mesh once it is read
        g = self.geometry
        thickness = g.outer_radius - g.inner_radius - sum(
            s.outer_radius - s.inner_radius for s in g.sleeve or ())
        for case in (LoadCase.RADIAL, LoadCase.RADIAL_Y, LoadCase.SPHERICAL):
            entry = getattr(self.cases, case.value)
            if entry is not None and not entry.max < thickness:
                raise ValueError(field_error(f"cases.{case.value}.max", (
                    f"must be less than the rubber thickness (outer_radius - inner_radius, "
                    f"less the sleeves') = {thickness:.6g} m")))
        for i, entry in enumerate(self.cases.radial_along or ()):
            if not entry.max < thickness:
                raise ValueError(field_error(f"cases.radial_along.{i}.max", (
                    f"must be less than the rubber thickness (outer_radius - inner_radius, "
                    f"less the sleeves') = {thickness:.6g} m")))
        if self.cases.axial is None:
            return
        shortest = min(g.length, g.inner_length or g.length)
        if not self.cases.axial.max < shortest:
            raise ValueError(field_error("cases.axial.max", (
                f"must be less than the rubber's shortest length {shortest!r} m")))

    def _check_mesh(self, kind: GeometryKind) -> None:
        if kind is GeometryKind.MESH:
            given = [k for k in ("radial", "circumferential", "axial", "axial_grading")
                     if getattr(self.mesh, k) is not None]
            if given:
                raise ValueError(field_error(f"mesh.{given[0]}", "does not apply to "
                                             "geometry kind = \"mesh\" (the file is the mesh)"))
            return
        if kind is GeometryKind.SPHERICAL:
            for key in ("axial", "axial_grading"):
                if getattr(self.mesh, key) is not None:
                    raise ValueError(field_error(f"mesh.{key}", "applies only to a cylindrical "
                                                 "bushing"))
            if self.mesh.circumferential is not None and self.mesh.circumferential % 4:
                raise ValueError(field_error("mesh.circumferential", (
                    "must be a multiple of 4 for a spherical (cubed-sphere) mesh")))
        spec = self.mesh_spec()
        if kind is GeometryKind.SPHERICAL:
            count, formula = 6 * (spec.circumferential // 4) ** 2 * spec.radial, \
                "6 (circumferential/4)² radial"
        else:
            radial, around = grid_counts(self.geometry.cylinder(), spec)
            count, formula = radial * around * spec.axial, (
                "radial × circumferential × axial" if radial == spec.radial and
                around == spec.circumferential else
                f"{radial} radial (over the layers) × {around} around × axial")
        if count > MAX_ELEMENTS:
            raise ValueError(field_error("mesh", f"{formula} = {count} hexahedra; at most "
                                         f"{MAX_ELEMENTS}"))

    def mesh_spec(self) -> MeshSpec | None:
        """The element counts, the kind's defaults where the file gives none (None for a
        user mesh); the default axial grading only with the default axial count."""
        if self.geometry.kind == GeometryKind.MESH.value:
            return None
        default = DEFAULT_MESH[GeometryKind(self.geometry.kind)]
        if default.axial is None:
            axial, grading = None, default.axial_grading
        elif self.mesh.axial is None:
            axial, grading = default.axial, default.axial_grading
        else:
            axial, grading = self.mesh.axial, 0.0
        if self.mesh.axial_grading is not None:
            grading = self.mesh.axial_grading
        return MeshSpec(self.mesh.radial or default.radial,
                        self.mesh.circumferential or default.circumferential, axial, grading)


class MaterialFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A material file (data/materials): a named ``[material]`` table to copy into bushings."""

    name: Annotated[str, Meta(min_length=1, max_length=100, description="material name")]
    description: Annotated[str, Meta(description="free text")] | None = None
    material: Annotated[MaterialTable, Meta(description="the law")]


# --- validated objects -------------------------------------------------------------------------

@dataclass(frozen=True)
class CaseSpec:
    """One requested load case: move from 0 to ``maximum`` (m or rad) in ``steps`` increments
    (a radial case along ``direction``, :func:`fecharac.loadcases.case_motion`)."""

    case: LoadCase
    maximum: float
    steps: int
    direction: float = 0.0
    """rad, the radial case's direction about the axis from the x axis (0 for other cases)."""
    name: str = ""
    """The case's name: ``case.value``, or a named radial case's (``[[cases.radial_along]]``,
    whose ``case`` is radial)."""

    def __post_init__(self):
        if not self.name:
            object.__setattr__(self, "name", self.case.value)

    @property
    def key(self) -> str:
        """The file's key of this case (``cases.radial``, ``cases.radial_along["fore"]``)."""
        return case_key(self.name)


@dataclass(frozen=True)
class BushingSpec:
    """Everything a bushing file says, validated.

    Attributes
    ----------
    name : bushing name.
    source : the file it came from.
    sha256 : hex digest of the file's bytes (and of the mesh file's, for a user mesh).
    document : the parsed TOML (for run records).
    geometry, mesh, material, cases, solver : the validated parts (``mesh`` None for a user
        mesh).
    """

    name: str
    source: Path
    sha256: str
    document: dict
    geometry: Geometry
    mesh: MeshSpec | None
    material: NearlyIncompressible
    cases: tuple[CaseSpec, ...]
    solver: NewtonOptions


def _load(path: Path, schema: type):
    try:
        doc, raw = read_toml(path)
        return decode(doc, schema, path), doc, raw
    except ConfigError:
        raise
    except InputError as exc:
        raise ConfigError(str(exc)) from None


def load_bushing(path: str | os.PathLike) -> BushingSpec:
    """Read and validate a bushing file; raise :class:`ConfigError` on any bad content."""
    path = Path(path)
    checked, doc, raw = _load(path, BushingFile)
    g = checked.geometry
    if g.kind == GeometryKind.CYLINDRICAL.value:
        geometry = g.cylinder()
    elif g.kind == GeometryKind.MESH.value:
        file = path.parent / g.file
        if not file.is_file():
            raise ConfigError(f"{path}: key 'geometry.file' = {g.file!r}: no such file "
                              f"({file})")
        geometry = MeshGeometry.placed(file, g.units, g.inner_set, g.outer_set, g.centre, g.axis,
                                       g.x_axis)
    else:
        geometry = SphericalGeometry(g.inner_radius, g.outer_radius)
    cases = tuple(CaseSpec(case, entry.max, entry.steps, entry.direction if isinstance(entry, RadialCase) else 0.0)
                  for case, entry in checked.cases.given().items()) + tuple(
        CaseSpec(LoadCase.RADIAL, entry.max, entry.steps, entry.direction, entry.name)
        for entry in checked.cases.radial_along or ())
    s = checked.solver
    solver = NewtonOptions(s.rtol, s.atol, s.max_iterations, s.max_cutbacks)
    digest = hashlib.sha256(raw)
    if isinstance(geometry, MeshGeometry):           # the mesh file is part of the input
        digest.update(Path(geometry.file).read_bytes())
    return BushingSpec(checked.name, path, digest.hexdigest(), doc, geometry,
                       checked.mesh_spec(), checked.material.law(), cases, solver)


def load_material(path: str | os.PathLike) -> NearlyIncompressible:
    """Read and validate a material file; raise :class:`ConfigError` on any bad content."""
    return _load(Path(path), MaterialFile)[0].material.law()


class _MaterialOnly(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    material: MaterialTable


def material_from_config(table: dict, source: str | os.PathLike) -> NearlyIncompressible:
    """The law of a ``[material]`` table already parsed (errors name ``source``, key, value)."""
    try:
        return decode({"material": table}, _MaterialOnly, source).material.law()
    except InputError as exc:
        raise ConfigError(str(exc)) from None


def mesh_bushing(spec: BushingSpec) -> BushingMesh:
    """Build the spec's mesh (or read the user's); a mesh that cannot be used, or load ranges it
    cannot carry, are a :class:`ConfigError` naming the file and key."""
    if isinstance(spec.geometry, MeshGeometry):
        try:
            mesh = read_mesh(spec.geometry)
        except MeshError as exc:
            raise ConfigError(f"{spec.source}: key 'geometry.file' = {spec.document['geometry']['file']!r}: "
                              f"{exc}") from None
        _check_ranges(spec, mesh)
        return mesh
    try:
        return build_mesh(spec.geometry, spec.mesh)
    except MeshError as exc:
        shown = {"radial": spec.mesh.radial, "circumferential": spec.mesh.circumferential}
        if spec.mesh.axial is not None:
            shown["axial"] = spec.mesh.axial
        raise ConfigError(f"{spec.source}: key 'mesh' = {shown!r}: {exc}") from None


def _check_ranges(spec: BushingSpec, mesh: BushingMesh) -> None:
    """A user mesh's load ranges: a radial deflection below the smallest gap between the bonded
    sets (the sleeve would reach the inner part), an axial one below the rubber's length along
    the axis."""
    extent = bonded_extent(mesh)
    gap, length = extent.gap, extent.length
    for case in spec.cases:
        if case.case in (LoadCase.RADIAL, LoadCase.RADIAL_Y) and not case.maximum < gap:
            raise ConfigError(f"{spec.source}: key '{case.key}.max' = {case.maximum!r}: must be "
                              f"less than the smallest gap between inner_set and outer_set, "
                              f"{gap:.6g} m")
        if case.case is LoadCase.AXIAL and not case.maximum < length:
            raise ConfigError(f"{spec.source}: key 'cases.axial.max' = {case.maximum!r}: must be "
                              f"less than the rubber's length along the axis, {length:.6g} m")
