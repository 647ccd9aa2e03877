"""Compiled element kernels (fecharac.element_kernels) against the NumPy formulation.

The reference below is the mixed hexahedron's residual and condensed K_e written with the
laws' NumPy ``stress``/``tangent`` (the formulation the kernels replace); compiled and NumPy
must agree to round-off for every law family, and the compiled tangent must be the
derivative of the compiled residual.
"""

import numpy as np
import pytest

from fecharac import element_kernels
from fecharac.geometry import CylindricalGeometry
from fecharac.materials import (MooneyRivlin, NearlyIncompressible, NeoHooke, Ogden, Polynomial,
                                Volumetric, Yeoh)
from fecharac.mesh import MeshSpec, build_mesh
from fecharac.mixed import MixedHex

VOLUMETRIC = Volumetric((2.0e-8, 1.0e-7))
LAWS = {
    "neo-hooke": NeoHooke(0.5e6),
    "mooney-rivlin": MooneyRivlin(0.4e6, 0.1e6),
    "yeoh": Yeoh(0.4e6, -0.03e6, 0.004e6),
    # every term i + j <= 3, so each W_a and W_ab of (Ī₁, Ī₂) is nonzero
    "polynomial": Polynomial({(1, 0): 0.4e6, (0, 1): 0.1e6, (2, 0): 0.05e6, (1, 1): 0.02e6,
                              (0, 2): 0.01e6, (3, 0): 3e3, (2, 1): 2e3, (1, 2): 1e3,
                              (0, 3): 5e2}),
    "ogden": Ogden((0.3e6, 0.1e6), (2.5, -1.5)),
}


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(CylindricalGeometry(0.012, 0.030, 0.020), MeshSpec(2, 8, 2))


def deformation(model, seed):
    """A random displacement with strains of ~10 % (so that W_ab and p_e matter)."""
    return 5e-4 * np.random.default_rng(seed).standard_normal((model.n_nodes, 3))


def numpy_residual(model, u):
    """``r_e = Σ_q (P̄ + p_e J G) ∇_X N dV`` scattered, from the law's NumPy stress."""
    s = model.state(u)
    P = model.material.isochoric.stress(s.F_material).transpose(3, 2, 0, 1)     # (e, q, i, J)
    G = np.linalg.inv(s.F).transpose(0, 1, 3, 2)
    T = P + (s.pressure[:, None] * s.J)[:, :, None, None] * G
    forces = np.einsum("eqiJ,eqaJ,eq->eai", T, model.grad, model.dV)
    return model._scatter(forces)


def numpy_stiffness(model, u):
    """``K_e = ∫ n_a (Ā + p ∂²J/∂F²) n_b dV + (U''/V_e) g_e ⊗ g_e`` from the NumPy tangent."""
    s = model.state(u)
    A = model.material.isochoric.tangent(s.F_material).transpose(5, 4, 0, 1, 2, 3)
    G = np.linalg.inv(s.F).transpose(0, 1, 3, 2)
    d2J = (np.einsum("eqiJ,eqkL->eqiJkL", G, G) - np.einsum("eqiL,eqkJ->eqiJkL", G, G))
    A = A + (s.pressure[:, None] * s.J)[:, :, None, None, None, None] * d2J
    K = np.einsum("eqaJ,eqiJkL,eqbL,eq->eaibk", model.grad, A, model.grad, model.dV)
    g = np.einsum("eqiJ,eqaJ,eq->eai", G, model.grad, s.J * model.dV).reshape(-1, 24)
    bulk = model.material.volumetric.d2U(s.J_bar) / model.volume
    return K.reshape(-1, 24, 24) + bulk[:, None, None] * g[:, :, None] * g[:, None, :]


@pytest.mark.parametrize("law", LAWS)
def test_compiled_residual_and_tangent_equal_the_numpy_formulation(mesh, law):
    model = MixedHex.from_mesh(mesh, NearlyIncompressible(LAWS[law], VOLUMETRIC))
    u = deformation(model, 0)
    r, K = model.assemble(u)
    r_ref, K_ref = numpy_residual(model, u), numpy_stiffness(model, u)
    assert np.abs(model.state(u).pressure).max() > 1e4          # the pressure terms count
    np.testing.assert_allclose(r, r_ref, rtol=0, atol=1e-12 * np.abs(r_ref).max())
    np.testing.assert_allclose(K, K_ref, rtol=0, atol=1e-12 * np.abs(K_ref).max())
    np.testing.assert_array_equal(K, K.transpose(0, 2, 1))
    np.testing.assert_array_equal(model.residual(u), r)
    np.testing.assert_array_equal(model.stiffness(u), K)


@pytest.mark.parametrize("law", LAWS)
def test_compiled_tangent_is_the_derivative_of_the_compiled_residual(mesh, law):
    model = MixedHex.from_mesh(mesh, NearlyIncompressible(LAWS[law], VOLUMETRIC))
    rng = np.random.default_rng(1)
    u = deformation(model, 2)
    Ke = model.stiffness(u)
    v = rng.standard_normal(u.shape)
    h = 1e-9
    fd = (model.residual(u + h * v) - model.residual(u - h * v)).ravel() / (2 * h)
    Kv = np.bincount(model.dofs.ravel(), minlength=model.n_dofs,
                     weights=np.einsum("eab,eb->ea", Ke, v.ravel()[model.dofs]).ravel())
    np.testing.assert_allclose(Kv, fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_residual_is_the_gradient_of_the_numpy_energy(mesh):
    """The compiled residual against central differences of the NumPy stored energy."""
    model = MixedHex.from_mesh(mesh, NearlyIncompressible(LAWS["polynomial"], VOLUMETRIC))
    u = deformation(model, 3)
    v = np.random.default_rng(4).standard_normal(u.shape)
    h = 1e-8
    fd = (model.energy(u + h * v) - model.energy(u - h * v)) / (2 * h)
    assert fd == pytest.approx(np.sum(model.residual(u) * v), rel=1e-6)


@pytest.mark.parametrize("law", [k for k in LAWS if k != "ogden"])
def test_compiled_stress_and_tangent_product_equal_the_law(mesh, law):
    """P̄ and Ā : H of the shape derivatives against the law's NumPy stress and tangent."""
    model = MixedHex.from_mesh(mesh, NearlyIncompressible(LAWS[law], VOLUMETRIC))
    s = model.state(deformation(model, 5))
    H = np.random.default_rng(6).standard_normal((2,) + s.F.shape)
    dW, d2W = model._invariant_derivatives(s)
    P_ref = model.material.isochoric.stress(s.F_material).transpose(3, 2, 0, 1)
    A = model.material.isochoric.tangent(s.F_material).transpose(5, 4, 0, 1, 2, 3)
    AH_ref = np.einsum("eqiJkL,veqkL->veqiJ", A, H)
    P = element_kernels.polynomial_stresses(s.F, s.J, dW)
    AH = element_kernels.polynomial_tangent_products(s.F, s.J, dW, d2W, H)
    np.testing.assert_allclose(P, P_ref, rtol=0, atol=1e-12 * np.abs(P_ref).max())
    np.testing.assert_allclose(AH, AH_ref, rtol=0, atol=1e-12 * np.abs(AH_ref).max())
