"""Voids through the rubber and a tapered rubber (inner and outer members of unequal length):
the mesh against the exact volume, the soft void direction, symmetry (± equal, no x–y
coupling, the void's direction as the frame's angle) and the bounds of a taper."""

import dataclasses

import numpy as np
import pytest
from skfem import Basis, ElementHex1

from bushride.table import TableKind, read_table
from fecharac.cli import main
from fecharac.geometry import CylindricalGeometry, Sleeve, Void
from fecharac.geometry_parameters import geometry_names, geometry_parameter, with_dimensions
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import INTORDER, MeshSpec, build_mesh
from fecharac.newton import NewtonOptions
from fecharac.symmetry import is_axisymmetric

RUBBER = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
KIDNEY = Void(0.017, 0.025, 1.6, 0.0)                 # a mirrored pair along the x axis
VOIDED = CylindricalGeometry(0.012, 0.030, 0.040, voids=(KIDNEY,))
SPEC = MeshSpec(6, 26, 4)
SMALL = 1e-5                                          # m, a small-strain deflection


def reactions(geometry, case, amplitude, spec=SPEC):
    """``[F, M]`` on the outer sleeve after one increment to ``amplitude`` (N, N·m)."""
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), case,
                      amplitude, 1)
    assert result.success
    return result.reactions[1]


def _volume(mesh):
    return Basis(mesh.mesh, ElementHex1(), intorder=INTORDER).dx.sum()


@pytest.mark.parametrize("geometry", [
    VOIDED,
    CylindricalGeometry(0.012, 0.030, 0.040, sleeves=(Sleeve(0.015, 0.016),),
                        voids=(Void(0.020, 0.027, 1.0, 0.7, mirrored=False),
                               Void(0.0125, 0.014, 0.5, 0.3))),
    CylindricalGeometry(0.012, 0.030, 0.040, inner_length=0.055),
], ids=["kidneys", "sleeve-and-two-voids", "taper"])
def test_mesh_volume_converges_to_the_exact_one_at_second_order(geometry):
    """The polygonal (chordal) error of the circumference is O(h²): doubling the
    circumferential count quarters it; no cell lies in a void."""
    errors = []
    for n in (24, 48, 96):
        mesh = build_mesh(geometry, MeshSpec(4, n, 2))
        errors.append(abs(_volume(mesh) / geometry.volume - 1.0))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.15)


def test_void_edges_are_grid_lines_and_void_faces_are_free():
    mesh = build_mesh(VOIDED, SPEC)
    p = mesh.mesh.p
    r, theta = np.hypot(p[0], p[1]), np.arctan2(p[1], p[0])
    for radius in (KIDNEY.inner_radius, KIDNEY.outer_radius):
        assert np.isclose(r, radius, rtol=1e-12).any()
    for edge in (0.8, np.pi - 0.8):
        assert np.isclose(np.abs(theta), edge, atol=1e-12).any()
    centre = p[:, mesh.mesh.t].mean(axis=1)            # element centroids
    rc, tc = np.hypot(centre[0], centre[1]), np.abs(np.arctan2(centre[1], centre[0]))
    in_void = ((KIDNEY.inner_radius < rc) & (rc < KIDNEY.outer_radius)
               & ((tc < 0.8) | (tc > np.pi - 0.8)))
    assert not in_void.any()
    # radial 2 + 3 + 2 (5, 8, 5 mm of 18 mm, × 6), angular 7 per void (1.6 rad × 26/2π) and 6
    # per solid sector: 7 × 26 × 4 cells less 3 × 7 × 4 in each void
    assert mesh.n_elements == 7 * 26 * 4 - 2 * 3 * 7 * 4


def test_void_direction_is_soft_symmetric_and_uncoupled():
    """Radial stiffness along the kidneys (x) below that across them (y); the part is
    symmetric under y → −y and under the half turn, so ±x give equal and opposite forces and
    a deflection along x or y pulls no force across (checked below 1 % of the diagonal)."""
    along, back, across = (reactions(VOIDED, c, a) for c, a in (
        (LoadCase.RADIAL, SMALL), (LoadCase.RADIAL, -SMALL), (LoadCase.RADIAL_Y, SMALL)))
    assert along[0] < 0.5 * across[1]
    np.testing.assert_allclose(back[0], -along[0], rtol=1e-6)
    assert abs(along[1]) < 0.01 * along[0] and abs(across[0]) < 0.01 * across[1]
    assert np.abs(along[3:]).max() < 1e-6 * along[0] * VOIDED.outer_radius


def test_void_direction_is_the_angle_from_the_x_axis():
    """Voids turned to direction π/2 give the radial_y reactions the voids along x give in
    radial (x) and the other way round, to round-off (the grids are turned copies)."""
    turned = CylindricalGeometry(0.012, 0.030, 0.040, voids=(Void(0.017, 0.025, 1.6, np.pi / 2),))
    spec = MeshSpec(3, 16, 2)
    kx, ky = (reactions(VOIDED, c, SMALL, spec) for c in (LoadCase.RADIAL, LoadCase.RADIAL_Y))
    tx, ty = (reactions(turned, c, SMALL, spec) for c in (LoadCase.RADIAL, LoadCase.RADIAL_Y))
    np.testing.assert_allclose([ty[1], tx[0]], [kx[0], ky[1]], rtol=1e-8)


def test_tapered_rubber_lies_between_the_uniform_ones():
    """Bonded to the same members, more rubber is stiffer (the restriction of the larger
    body's minimiser is admissible for the smaller one): the axial and radial stiffness of a
    rubber tapering from a 30 mm tube to a 40 mm sleeve lie strictly between those of uniform
    30 mm and 40 mm bushings; the end faces span the two lengths."""
    spec = MeshSpec(3, 12, 4)
    short, long_ = (CylindricalGeometry(0.012, 0.030, L) for L in (0.030, 0.040))
    tapered = CylindricalGeometry(0.012, 0.030, 0.040, inner_length=0.030)
    mesh = build_mesh(tapered, spec)
    np.testing.assert_allclose([np.ptp(mesh.mesh.p[2, mesh.inner]),
                                np.ptp(mesh.mesh.p[2, mesh.outer])], [0.030, 0.040])
    for case, i in ((LoadCase.AXIAL, 2), (LoadCase.RADIAL, 0)):
        k = [reactions(g, case, SMALL, spec)[i] for g in (short, tapered, long_)]
        assert k[0] < k[1] < k[2], (case, k)


def test_dimension_derivatives_of_a_voided_tapered_bushing_match_central_differences():
    """The design velocity of a dimension with voids (fixed) and tapered ends, through the
    adjoint, against full runs on meshes at θ(1 ± 1e-4) (radial_y: across the voids); the
    taper makes z rational in the radii, so the velocity is a central difference itself
    (geometry_parameters.py), still far inside the tolerance."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(KIDNEY,), inner_length=0.036)
    spec, tight = MeshSpec(2, 12, 2), NewtonOptions(rtol=1e-11, atol=1e-12)
    assert geometry_names(geometry)[:3] == ("inner_radius", "outer_radius", "length")
    parameters = tuple(geometry_parameter(geometry, spec, n) for n in ("inner_radius", "length"))
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), LoadCase.RADIAL_Y,
                      0.003, 1, tight, parameters=parameters)
    for p in parameters:
        runs = [run_case(BondedBushing.build(build_mesh(dataclasses.replace(
            geometry, **{p.name: p.value * f}), spec), RUBBER), LoadCase.RADIAL_Y, 0.003, 1,
            tight).curve.values for f in (1 + 1e-4, 1 - 1e-4)]
        fd = (runs[0] - runs[1]) / (2e-4 * p.value)
        np.testing.assert_allclose(result.derivatives.column(p.name), fd, rtol=0,
                                   atol=1e-4 * np.abs(fd).max())


def test_a_voided_part_gets_a_six_component_table(tmp_path):
    """Voids make the part not axisymmetric (sleeves, being rings, do not): run.json says so and
    ``fecharac fit`` makes a six-component table whose x (into the voids) is softer than y."""
    assert not is_axisymmetric(VOIDED)
    assert is_axisymmetric(CylindricalGeometry(0.012, 0.030, 0.04, sleeves=(Sleeve(0.02, 0.021),)))
    six = "".join(f"{c} = {{ max = {m}, steps = 2 }}\n" for c, m in (
        ("radial", 0.002), ("radial_y", 0.002), ("axial", 0.002), ("torsional", 0.1),
        ("conical", 0.05), ("conical_y", 0.05)))
    path = tmp_path / "voided.toml"
    path.write_text(BASE.format(extra=VOID.format(0.017, 0.025, 1.6, 0.0)
                                + "[mesh]\nradial = 3\ncircumferential = 12\naxial = 2", cases=six))
    assert main(["curves", str(path), "--out", str(tmp_path / "curves")]) == 0
    assert main(["fit", str(tmp_path / "curves"), "--out", str(tmp_path / "table.json")]) == 0
    table = read_table(tmp_path / "table.json")
    assert table.kind is TableKind.SIX
    x, y = (table.laws[c] for c in ("x", "y"))
    assert x.force(0.001) < 0.5 * y.force(0.001)


BASE = """\
name = "v"
[geometry]
kind = "cylindrical"
inner_radius = 0.012
outer_radius = 0.030
length = 0.03
{extra}
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2e-9
[cases]
{cases}
"""
VOID = "[[geometry.void]]\ninner_radius = {0}\nouter_radius = {1}\nspan = {2}\ndirection = {3}\n"


@pytest.mark.parametrize("extra, cases, expected", [
    (VOID.format(0.010, 0.02, 1.0, 0.0), "", "void #1: radii 0.01..0.02 must lie inside one "
     "rubber layer 0.012..0.03"),
    ("[[geometry.sleeve]]\ninner_radius = 0.02\nouter_radius = 0.021\n"
     + VOID.format(0.015, 0.025, 1.0, 0.0), "", "not across a sleeve"),
    (VOID.format(0.015, 0.02, 3.2, 0.0), "", "void #1: span 3.2 rad must be positive and less "
     "than π (a mirrored pair)"),
    (VOID.format(0.015, 0.02, 1.0, 0.0) + VOID.format(0.018, 0.025, 1.0, 0.9), "",
     "void #2 overlaps void #1"),
    (VOID.format(0.015, 0.02, 1.0, 0.0) + "fillet = 0.003\n", "",
     "void #1: fillet 0.003 m must be at most half the void's radial thickness"),
    ("inner_length = 0.02", "axial = { max = 0.025, steps = 1 }",
     "key 'cases.axial.max' = 0.025: must be less than the rubber's shortest length 0.02 m"),
])
def test_bad_voids_and_lengths_are_one_line_errors(tmp_path, capsys, extra, cases, expected):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(extra=extra, cases=cases or "radial = { max = 0.002, steps = 1 }"))
    assert main(["curves", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


def test_void_dimensions_are_design_parameters_with_a_linear_mesh_map():
    """The void's radii and span are design parameters (m, m, rad); the mesh is linear in the
    radii (the velocity the same at two step sizes), nodes on the tubes do not move with them,
    and a span change turns the void edges by ± half of it (the node angles are linear in the
    span, their coordinates not: its velocity at a step of 0.05 is off by about 0.05²/6)."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(KIDNEY,))
    spec = MeshSpec(2, 12, 2)
    names = geometry_names(geometry)
    assert names[3:] == ("void1_inner_radius", "void1_outer_radius", "void1_span",
                         "void1_fillet")             # the fillet (0 here): tests/test_fillets.py
    for name in names[3:6]:
        p = geometry_parameter(geometry, spec, name)
        assert p.unit == ("rad" if name.endswith("span") else "m")
        error = 1e-9 if p.unit == "m" else 0.05**2 / 6.0 * 1.1
        np.testing.assert_allclose(geometry_parameter(geometry, spec, name, step=0.05).velocity,
                                   p.velocity, rtol=0, atol=error * np.abs(p.velocity).max())
    X = build_mesh(geometry, spec).mesh.p.T
    r, theta = np.hypot(X[:, 0], X[:, 1]), np.arctan2(X[:, 1], X[:, 0])
    v = geometry_parameter(geometry, spec, "void1_inner_radius").velocity
    np.testing.assert_allclose(v[np.isclose(r, KIDNEY.inner_radius)],
                               X[np.isclose(r, KIDNEY.inner_radius)] * [1, 1, 0] / KIDNEY.inner_radius,
                               atol=1e-9)
    assert not v[np.isclose(r, 0.012) | np.isclose(r, 0.030)].any()
    edge = np.isclose(np.abs(np.sin(theta)), np.sin(0.5 * KIDNEY.span)) & (r > 0.0121)
    v = geometry_parameter(geometry, spec, "void1_span").velocity
    tangential = np.abs(-np.sin(theta) * v[:, 0] + np.cos(theta) * v[:, 1]) / r
    np.testing.assert_allclose(tangential[edge], 0.5, rtol=1e-6)


@pytest.mark.parametrize("case", [LoadCase.RADIAL, LoadCase.RADIAL_Y])
def test_void_dimension_derivatives_match_central_differences(case):
    """dF/dθ of the void's radii and span through the adjoint against full runs on meshes at
    θ(1 ± 1e-4), into the voids (radial) and across them (radial_y)."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(KIDNEY,))
    spec, tight = MeshSpec(2, 12, 2), NewtonOptions(rtol=1e-11, atol=1e-12)
    names = ("void1_inner_radius", "void1_outer_radius", "void1_span")
    parameters = tuple(geometry_parameter(geometry, spec, n) for n in names)
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), case, 0.003, 1,
                      tight, parameters=parameters)
    for p in parameters:
        runs = [run_case(BondedBushing.build(build_mesh(with_dimensions(
            geometry, {p.name: p.value * f}), spec), RUBBER), case, 0.003, 1,
            tight).curve.values for f in (1 + 1e-4, 1 - 1e-4)]
        fd = (runs[0] - runs[1]) / (2e-4 * p.value)
        assert np.abs(fd).max() > 0.0
        np.testing.assert_allclose(result.derivatives.column(p.name), fd, rtol=0,
                                   atol=1e-4 * np.abs(fd).max())
