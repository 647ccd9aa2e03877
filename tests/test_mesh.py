"""Structured bushing meshes: exact surfaces, volume convergence rates, orientation checks."""

import meshio
import numpy as np
import pytest
from skfem import Basis, ElementHex1
from skfem.io.meshio import to_meshio
from skfem.quadrature import get_quadrature

from fecharac.geometry import CylindricalGeometry, SphericalGeometry
from fecharac.mesh import INTORDER, MeshError, MeshSpec, build_mesh, check_jacobians, jacobians

CYL = CylindricalGeometry(0.012, 0.030, 0.050)
SPH = SphericalGeometry(0.015, 0.025)


def _volume(bushing_mesh):
    return Basis(bushing_mesh.mesh, ElementHex1(), intorder=INTORDER).dx.sum()


def test_default_annulus_counts_and_bonded_surfaces():
    m = build_mesh(CYL, MeshSpec(6, 26, 9))
    assert m.n_elements == 1404
    assert m.n_nodes == 7 * 26 * 10
    r = np.hypot(*m.mesh.p[:2])
    np.testing.assert_allclose(r[m.inner], CYL.inner_radius, rtol=1e-14)
    np.testing.assert_allclose(r[m.outer], CYL.outer_radius, rtol=1e-14)
    assert m.inner.size == m.outer.size == 26 * 10
    assert np.unique(m.mesh.t).size == m.n_nodes          # no orphan or duplicate nodes
    np.testing.assert_allclose(np.ptp(m.mesh.p[2]), CYL.length)


@pytest.mark.parametrize("geometry, specs", [
    (CYL, [MeshSpec(2, 12, 2), MeshSpec(2, 24, 2), MeshSpec(2, 48, 2)]),
    (SPH, [MeshSpec(1, 16), MeshSpec(1, 32), MeshSpec(1, 64)]),
])
def test_volume_converges_at_second_order(geometry, specs):
    """Chordal (polygonal/faceted) volume error is O(h²): halving h divides it by ≈ 4."""
    errors = [abs(_volume(build_mesh(geometry, s)) / geometry.volume - 1.0) for s in specs]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.1)


def test_cubed_sphere_surfaces_and_conformity():
    m = build_mesh(SPH, MeshSpec(3, 16))
    assert m.n_elements == 6 * 4 * 4 * 3
    radius = np.linalg.norm(m.mesh.p, axis=0)
    np.testing.assert_allclose(radius[m.inner], SPH.inner_radius, rtol=1e-14)
    np.testing.assert_allclose(radius[m.outer], SPH.outer_radius, rtol=1e-14)
    # conforming: every interior facet is shared by exactly two elements, and the boundary
    # consists of the two spheres only (a closed shell has no other boundary).
    boundary_nodes = np.unique(m.mesh.facets[:, m.mesh.boundary_facets()])
    np.testing.assert_array_equal(boundary_nodes, np.union1d(m.inner, m.outer))


@pytest.mark.parametrize("geometry, spec", [(CYL, MeshSpec(3, 10, 2)), (SPH, MeshSpec(2, 12))])
def test_jacobians_positive_and_vtk_cells_right_handed(geometry, spec):
    m = build_mesh(geometry, spec)
    gauss_and_corners = np.hstack([np.full((3, 1), 0.5), np.eye(3)])
    assert np.all(jacobians(m.mesh, gauss_and_corners) > 0)
    mio = to_meshio(m.mesh, encode_cell_data=False)
    cells = mio.points[mio.cells[0].data]                          # VTK hexahedron order
    e1, e3, e4 = (cells[:, k] - cells[:, 0] for k in (1, 3, 4))
    assert np.all(np.einsum("ei,ei->e", np.cross(e1, e3), e4) > 0)
    assert isinstance(mio, meshio.Mesh)


def test_inverted_element_is_reported_as_too_coarse():
    m = build_mesh(CYL, MeshSpec(2, 8, 2)).mesh
    t = m.t.copy()
    t[[0, 3], 5] = t[[3, 0], 5]                                    # fold element 5
    with pytest.raises(MeshError, match="mesh too coarse.*element 5"):
        check_jacobians(type(m)(m.p, t, validate=False))


def test_quadrature_is_two_point_gauss_per_direction():
    """INTORDER gives the 2 × 2 × 2 Gauss rule: 8 points, exact for cubics per direction."""
    points, weights = get_quadrature(ElementHex1().refdom, INTORDER)
    assert points.shape == (3, 8) and weights.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(np.unique(points.round(12)), 0.5 + np.array([-1, 1]) / (2 * 3**0.5))


def test_refined_spec_keeps_sphere_counts_multiple_of_four():
    assert MeshSpec(6, 26, 9).refined(1.5) == MeshSpec(9, 39, 14)
    assert MeshSpec(6, 26, 9).refined(2) == MeshSpec(12, 52, 18)
    assert MeshSpec(4, 24).refined(1.5) == MeshSpec(6, 36, None)
    assert MeshSpec(3, 16).refined(1.5).circumferential % 4 == 0


def test_axial_grading_shortens_the_end_elements_and_keeps_the_volume():
    """g(ξ) = ξ − β sin(2πξ)/(2π): the axial planes of the graded mesh are g(k/n)·L − L/2, the
    end spacing over the middle one tends to (1 − β)/(1 + β), and moving nodes along the
    axis changes no element's cross-section, so the volume is the uniform mesh's to round-off."""
    beta, n = 0.8, 80
    uniform, graded = (build_mesh(CYL, MeshSpec(2, 12, n, b)) for b in (0.0, beta))
    z = np.unique(np.round(graded.mesh.p[2], 15))
    xi = np.arange(n + 1) / n
    np.testing.assert_allclose(z, CYL.length * (xi - beta * np.sin(2 * np.pi * xi) / (2 * np.pi))
                               - CYL.length / 2, atol=1e-15)
    spacing = np.diff(z)
    np.testing.assert_allclose(spacing[0] / spacing[n // 2], (1 - beta) / (1 + beta), rtol=0.01)
    np.testing.assert_allclose(_volume(graded), _volume(uniform), rtol=1e-12)
    assert MeshSpec(2, 12, n, beta).refined(2.0).axial_grading == beta
