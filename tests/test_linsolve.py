"""The sparse factorisation of the FE tangent: solves, refactorisation on demand, fallback."""

import numpy as np
import pytest
import scipy.sparse as sp

from fecharac import linsolve
from fecharac.geometry import CylindricalGeometry
from fecharac.linsolve import Factoriser, SingularTangent, factorise
from fecharac.loadcases import MOTIONS, BondedBushing, LoadCase
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import MeshSpec, build_mesh

LAW = NearlyIncompressible(MooneyRivlin(0.5e6, 0.125e6), Volumetric((2.0e-9,)))
BACKENDS = ["pardiso", "superlu"]


@pytest.fixture(scope="module")
def tangents():
    """``K_ff`` of a coarse bushing at rest and with the sleeve moved radially by 1 mm."""
    bushing = BondedBushing.build(build_mesh(CylindricalGeometry(0.012, 0.030, 0.050),
                                             MeshSpec(2, 8, 2)), LAW)
    model, assembler = bushing.model, bushing.assembler
    u = np.zeros(model.n_dofs)
    rest, _ = assembler.matrices(model.stiffness(u.reshape(-1, 3)))
    u[assembler.prescribed] = bushing.prescribed_values(MOTIONS[LoadCase.RADIAL], 0.001)
    moved, _ = assembler.matrices(model.stiffness(u.reshape(-1, 3)))
    return rest, moved


@pytest.fixture(params=BACKENDS)
def backend(request, monkeypatch):
    if request.param == "superlu":
        monkeypatch.setattr(linsolve, "pypardiso", None)
    elif linsolve.pypardiso is None:
        pytest.skip("pypardiso is not installed")
    return request.param


def _relative_residual(k, x, b):
    return np.linalg.norm(k @ x - b) / np.linalg.norm(b)


def test_solves_the_tangent(tangents, backend):
    rest, _ = tangents
    b = np.random.default_rng(1).standard_normal(rest.shape[0])
    assert _relative_residual(rest, factorise(rest)(b), b) < 1e-12


def test_an_earlier_factor_still_solves_its_own_matrix(tangents, backend):
    """Two tangents of one pattern through one Factoriser: each solve answers for its matrix
    (with PARDISO the first is factorised again after the second replaced it)."""
    rest, moved = tangents
    assert np.array_equal(rest.indices, moved.indices)
    factorise_path = Factoriser()
    b = np.random.default_rng(2).standard_normal(rest.shape[0])
    solve_rest = factorise_path(rest)
    solve_moved = factorise_path(moved)
    for k, solve in [(rest, solve_rest), (moved, solve_moved), (rest, solve_rest)]:
        assert _relative_residual(k, solve(b), b) < 1e-12
    assert np.linalg.norm(solve_rest(b) - solve_moved(b)) > 1e-6 * np.linalg.norm(solve_rest(b))


def test_a_singular_tangent_raises(backend):
    k = sp.csc_matrix(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 2.0]]))
    with pytest.raises(SingularTangent):
        factorise(k)(np.ones(3))


def test_pardiso_and_superlu_agree(tangents, monkeypatch):
    if linsolve.pypardiso is None:
        pytest.skip("pypardiso is not installed")
    _, moved = tangents
    b = np.random.default_rng(3).standard_normal(moved.shape[0])
    x = factorise(moved)(b)
    monkeypatch.setattr(linsolve, "pypardiso", None)
    np.testing.assert_allclose(factorise(moved)(b), x, rtol=1e-10, atol=1e-12 * np.abs(x).max())


def test_pardiso_finds_mkl_once_per_process(tangents, monkeypatch):
    """After the first PARDISO solver the MKL runtime's path is in ``PYPARDISO_MKL_RT`` (so
    later solvers skip pypardiso's search of the file tree), and a solver built from it solves
    the tangent as the first did."""
    if linsolve.pypardiso is None:
        pytest.skip("pypardiso is not installed")
    monkeypatch.delenv("PYPARDISO_MKL_RT", raising=False)
    rest, _ = tangents
    b = np.random.default_rng(4).standard_normal(rest.shape[0])
    first = factorise(rest)(b)
    path = linsolve.os.environ["PYPARDISO_MKL_RT"]
    assert "mkl_rt" in path
    assert linsolve._pardiso_solver().libmkl._name == path
    np.testing.assert_allclose(factorise(rest)(b), first, rtol=1e-12, atol=1e-14 * np.abs(first).max())
