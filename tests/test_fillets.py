"""Rounded void ends (``fillet``): the rubber the fillets add against the exact rounded kidney,
the mesh's void boundary on the fillet circles, stiffness between the straight void and no void,
the symmetry of test_voids.py kept, and bad fillets as one-line errors."""

import dataclasses
import math

import numpy as np
import pytest
from skfem import Basis, ElementHex1

from fecharac.cli import main
from fecharac.fillets import corner_integral, corners
from fecharac.geometry import CylindricalGeometry, Void
from fecharac.geometry_parameters import geometry_parameter, with_dimensions
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import INTORDER, MeshSpec, build_mesh
from fecharac.newton import NewtonOptions

RUBBER = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
STRAIGHT = Void(0.017, 0.025, 1.6, 0.0)
ROUNDED = Void(0.017, 0.025, 1.6, 0.0, fillet=0.003)
LENGTH = 0.040


def kidney_area(v: Void) -> float:
    """Exact area of one rounded kidney (m²): the annular sector less, at each of its four
    corners, the sector of the arc's circle out to the tangent point minus the triangle (axis,
    end-face tangent point, fillet centre) and the fillet circle's sector between them; an
    independent formula from the quadrature of fecharac.fillets.corner_integral."""
    f = v.fillet

    def outer(R):
        x_c = math.sqrt((R - f) ** 2 - f ** 2)
        alpha = math.atan2(f, x_c)
        return 0.5 * R * R * alpha - 0.5 * x_c * f - 0.5 * f * f * (math.pi / 2 + alpha)

    def inner(R):
        x_c = math.sqrt((R + f) ** 2 - f ** 2)
        beta = math.atan2(f, x_c)
        return 0.5 * x_c * f - 0.5 * R * R * beta - 0.5 * f * f * (math.pi / 2 - beta)

    return 0.5 * v.span * (v.outer_radius ** 2 - v.inner_radius ** 2) - 2.0 * (
        outer(v.outer_radius) + inner(v.inner_radius))


def _area(geometry, spec):
    return Basis(build_mesh(geometry, spec).mesh, ElementHex1(), intorder=INTORDER).dx.sum() / LENGTH


def test_the_corner_quadrature_is_the_exact_area():
    added = sum(corner_integral(c, 1.0, 0.0) for c in corners(ROUNDED)) / 2   # one kidney
    straight = 0.5 * ROUNDED.span * (ROUNDED.outer_radius ** 2 - ROUNDED.inner_radius ** 2)
    np.testing.assert_allclose(straight - added, kidney_area(ROUNDED), rtol=1e-13)
    geometry = CylindricalGeometry(0.012, 0.030, LENGTH, voids=(ROUNDED,))
    np.testing.assert_allclose(geometry.volume / LENGTH, math.pi * (0.030 ** 2 - 0.012 ** 2)
                               - 2 * kidney_area(ROUNDED), rtol=1e-13)


def test_rounded_void_area_converges_to_the_exact_kidney():
    """The rubber a fillet adds, measured as the filleted mesh's area less the straight one's on
    the same grid (so the arcs' own chordal error cancels), tends to the exact corners at second
    order (the fillet's polygon through nodes on its circle); the moved boundary nodes lie on
    the fillet circles to round-off."""
    rounded, straight = (CylindricalGeometry(0.012, 0.030, LENGTH, voids=(v,))
                         for v in (ROUNDED, STRAIGHT))
    exact = 2 * (kidney_area(STRAIGHT) - kidney_area(ROUNDED))
    errors = []
    for n in (48, 96, 192):
        spec = MeshSpec(n // 6, n, 1)
        errors.append(abs((_area(rounded, spec) - _area(straight, spec)) / exact - 1.0))
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.03, errors
    np.testing.assert_allclose(np.log2(errors[1] / errors[2]), 2.0, atol=0.3)
    p = build_mesh(rounded, MeshSpec(8, 48, 1)).mesh.p
    moved = ~np.isin(np.round(p[:2].T, 12), np.round(build_mesh(
        straight, MeshSpec(8, 48, 1)).mesh.p[:2].T, 12)).all(axis=1)
    assert moved.sum() >= 8 * 2                        # every corner, both end planes
    distance = np.full(moved.sum(), np.inf)
    for c in corners(ROUNDED):
        centre = c.to_frame(np.array(c.tangent_radius), np.array(c.fillet))
        distance = np.minimum(distance, np.hypot(p[0, moved] - centre[0], p[1, moved] - centre[1]))
    np.testing.assert_allclose(distance, ROUNDED.fillet, rtol=1e-12)


def _reactions(geometry, case, amplitude, spec=MeshSpec(6, 26, 4)):
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), case, amplitude, 1)
    assert result.success
    return result.reactions[1]


def test_rounded_voids_lie_between_straight_voids_and_none_and_keep_the_symmetry():
    """Rounding gives rubber back to the corners (the filleted part holds the straight-voided
    part's rubber and more, bonded to the same members), so along the voids (x) its radial
    stiffness exceeds the straight voids' and stays below the solid annulus's; the rounded part
    keeps the symmetries of test_voids.py: ±x equal and opposite, no x–y coupling (below 1 %
    of the diagonal), along x softer than across."""
    small = 1e-5
    k = [_reactions(CylindricalGeometry(0.012, 0.030, LENGTH, voids=voids), LoadCase.RADIAL,
                    small)[0] for voids in ((STRAIGHT,), (ROUNDED,), ())]
    assert k[0] < k[1] < k[2], k
    rounded = CylindricalGeometry(0.012, 0.030, LENGTH, voids=(ROUNDED,))
    along, back, across = (_reactions(rounded, c, a) for c, a in (
        (LoadCase.RADIAL, small), (LoadCase.RADIAL, -small), (LoadCase.RADIAL_Y, small)))
    assert along[0] < 0.5 * across[1]
    np.testing.assert_allclose(back[0], -along[0], rtol=1e-6)
    assert abs(along[1]) < 0.01 * along[0] and abs(across[0]) < 0.01 * across[1]


BASE = """\
name = "f"
[geometry]
kind = "cylindrical"
inner_radius = 0.012
outer_radius = 0.030
length = 0.03
[[geometry.void]]
inner_radius = {0}
outer_radius = {1}
span = {2}
direction = 0.0
fillet = {3}
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2e-9
[cases]
radial = {{ max = 0.002, steps = 1 }}
"""


@pytest.mark.parametrize("values, expected", [
    ((0.015, 0.02, 1.0, 0.003), "void #1: fillet 0.003 m must be at most half the void's radial "
     "thickness (outer_radius - inner_radius)/2 = 0.0025 m"),
    ((0.015, 0.02, 0.1, 0.002), "is too large for the span 0.1 rad"),
    ((0.012, 0.02, 1.0, 0.002), "a rounded void must not touch a bonded member"),
    ((0.015, 0.02, 1.0, -0.001), "key 'geometry.void[#1].fillet' = -0.001"),
])
def test_bad_fillets_are_one_line_errors(tmp_path, capsys, values, expected):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(*values))
    assert main(["curves", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("fillet, name, expected", [
    (0.0, "void1_fillet", "void1_fillet = 0 m (straight ends): a fillet is a design parameter "
     "only when > 0"),
    (0.002, "fillet", "'fillet' is not a constant of the law or a dimension"),
    (0.0025, "void1_fillet", "fillet 0.0025025 m must be at most half the void's radial "
     "thickness"),                                    # at its bound: no geometry at f(1 + h)
])
def test_a_fillet_parameter_that_cannot_be_is_one_line(tmp_path, capsys, fillet, name, expected):
    path = tmp_path / "f.toml"
    path.write_text(BASE.format(0.015, 0.02, 1.0, fillet))
    assert main(["curves", str(path), "--out", str(tmp_path / "out"), "--derivatives",
                 name]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


WIDE = Void(0.016, 0.026, 1.6, 0.0, fillet=0.004)
"""A kidney whose fillets hold grid nodes of the 6 × 48 mesh besides the corners (on the end
faces and the arcs: 48 nodes move with the fillet, not only the 8 corners × 2 layers)."""


def test_the_fillet_velocity_moves_only_the_rounded_nodes_and_is_the_map_derivative():
    """V of void1_fillet is zero off the void's boundary near its corners, and the central
    difference of the node map at two steps agrees to O(step²) (measured 6.5e-5 between the
    relative steps 1e-3 and 1e-2, the 1e-2 step's own error)."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(WIDE,))
    spec = MeshSpec(6, 48, 1)
    p = geometry_parameter(geometry, spec, "void1_fillet")
    assert p.unit == "m" and p.value == 0.004
    moving = np.abs(p.velocity).max(axis=1) > 0
    assert moving.sum() == 48
    X = build_mesh(geometry, spec).mesh.p.T[moving]
    r = np.hypot(X[:, 0], X[:, 1])
    assert np.all((r >= WIDE.inner_radius - 1e-12) & (r <= WIDE.outer_radius + 1e-12))
    assert np.all(np.abs(p.velocity[:, 2]) == 0.0)              # untapered: z stays
    coarse = geometry_parameter(geometry, spec, "void1_fillet", step=1e-2).velocity
    assert np.abs(coarse - p.velocity).max() < 1e-4 * np.abs(p.velocity).max()


@pytest.mark.parametrize("case, amplitude", [(LoadCase.RADIAL, 0.003), (LoadCase.TORSIONAL, 0.1)])
def test_fillet_derivatives_match_central_differences_of_full_runs(case, amplitude):
    """dF/df through the adjoint with the fillet's design velocity against full FE runs on
    meshes at f (1 ± 1e-4), into the voids and in torsion: within 1e-4 (measured 9.6e-7 and
    4.6e-7: the O(step²) of the node map's difference); the fillet raises the stiffness
    (f/F dF/df ≈ 0.13 radially, 0.08 in torsion)."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(WIDE,))
    spec, tight = MeshSpec(6, 48, 1), NewtonOptions(rtol=1e-11, atol=1e-12)
    parameter = geometry_parameter(geometry, spec, "void1_fillet")
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), case, amplitude, 1,
                      tight, parameters=(parameter,))
    runs = [run_case(BondedBushing.build(build_mesh(with_dimensions(
        geometry, {"void1_fillet": parameter.value * f}), spec), RUBBER), case, amplitude, 1,
        tight).curve.values for f in (1 + 1e-4, 1 - 1e-4)]
    fd = (runs[0] - runs[1]) / (2e-4 * parameter.value)
    assert fd[-1] > 0.05 * result.curve.values[-1] / parameter.value
    np.testing.assert_allclose(result.derivatives.column("void1_fillet")[1:], fd[1:], rtol=1e-4)


def test_a_grid_node_at_a_tangent_point_is_refused():
    """At f = (R² − r²)/2R the outer fillet touches the end face at the grid radius r: the node
    there moves at f(1 + h) and not at f(1 − h), a kink of the node map."""
    r, R = 0.016 + 0.010 * 2 / 3, 0.026                  # a grid radius of the 6 × 48 mesh
    kinked = dataclasses.replace(WIDE, fillet=(R * R - r * r) / (2 * R))
    with pytest.raises(ValueError, match="tangent point"):
        geometry_parameter(CylindricalGeometry(0.012, 0.030, 0.030, voids=(kinked,)),
                           MeshSpec(6, 48, 1), "void1_fillet")


def test_a_tapered_rounded_part_has_the_exact_volume_in_the_limit():
    """Tapered ends scale a moved node's z to the half-length at its new radius; the mesh volume
    tends to CylindricalGeometry.volume (whose corners integrate 2h(r) exactly)."""
    geometry = CylindricalGeometry(0.012, 0.030, LENGTH, voids=(Void(0.016, 0.026, 1.745, 0.3,
                                                                    fillet=0.004),),
                                   inner_length=0.055)
    errors = [abs(_area(geometry, MeshSpec(n // 6, n, 2)) * LENGTH / geometry.volume - 1.0)
              for n in (48, 192)]
    assert errors[1] < 0.1 * errors[0] and errors[1] < 2e-5, errors


def test_dimension_derivatives_hold_with_rounded_voids():
    """The fillet nodes depend on the void alone (fixed), so the design velocity of a dimension
    stays the mesh difference and the adjoint derivative matches full runs at θ(1 ± 1e-4)."""
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, voids=(ROUNDED,))
    spec, tight = MeshSpec(3, 16, 2), NewtonOptions(rtol=1e-11, atol=1e-12)
    parameter = geometry_parameter(geometry, spec, "inner_radius")
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), RUBBER), LoadCase.RADIAL,
                      0.003, 1, tight, parameters=(parameter,))
    runs = [run_case(BondedBushing.build(build_mesh(dataclasses.replace(
        geometry, inner_radius=parameter.value * f), spec), RUBBER), LoadCase.RADIAL, 0.003, 1,
        tight).curve.values for f in (1 + 1e-4, 1 - 1e-4)]
    fd = (runs[0] - runs[1]) / (2e-4 * parameter.value)
    np.testing.assert_allclose(result.derivatives.column("inner_radius"), fd, rtol=0,
                               atol=1e-5 * np.abs(fd).max())
