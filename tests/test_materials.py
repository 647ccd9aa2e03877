"""Hyperelastic laws: derivatives against finite differences, reference state, closed forms,
equivalences between laws, and the [material] table's error messages."""

from pathlib import Path

import numpy as np
import pytest

from fecharac.config import MODEL_KEYS, load_material, material_from_config
from fecharac.materials import (MooneyRivlin, NearlyIncompressible, NeoHooke, Ogden, Polynomial,
                                ReducedPolynomial, Volumetric, d2J_dF2, dJ_dF, determinant,
                                simple_shear_stress, uniaxial_nominal_stress)

DATA = Path(__file__).resolve().parents[1] / "data" / "materials"

ISOCHORIC = {
    "neo-hooke": NeoHooke(0.4e6),
    "mooney-rivlin": MooneyRivlin(0.4e6, 0.1e6),
    "polynomial": Polynomial({(1, 0): 0.3e6, (0, 1): 0.05e6, (2, 0): 0.02e6, (1, 1): 0.01e6,
                              (0, 2): 3e3, (3, 0): 1e3, (2, 1): 1e3, (1, 2): 2e3, (0, 3): 1e2}),
    "yeoh": ReducedPolynomial(0.4e6, -0.02e6, 0.005e6),
    "ogden-1": Ogden((0.5e6,), (3.0,)),
    "ogden-3": Ogden((0.4095e6, 0.003e6, 0.01e6), (1.3, 5.0, -2.0)),   # Treloar, ABAQUS form
}
LAWS = dict(ISOCHORIC)
LAWS["composite-ogden"] = NearlyIncompressible(ISOCHORIC["ogden-3"], Volumetric((1e-8, 1e-7)))
LAWS["composite-polynomial"] = NearlyIncompressible(ISOCHORIC["polynomial"],
                                                    Volumetric((2e-8, 1e-7, 1e-6)))


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.sign(np.linalg.det(q))


def generic_states(rng):
    """(3, 3, 4, 2) batch of random F with det F > 0 (distinct stretches)."""
    F = np.eye(3)[:, :, None, None] + 0.35 * rng.standard_normal((3, 3, 4, 2))
    F[:, 0] *= np.sign(determinant(F))
    return F


def special_states(rng):
    """Coincident stretches: F = I, equibiaxial and uniaxial (two equal) in rotated frames,
    isotropic dilatation (three equal), and two stretches 1e-9 apart."""
    R1, R2, R3 = (random_rotation(rng) for _ in range(3))
    mats = [np.eye(3), np.diag([1.3, 1.3, 0.8]) @ R1.T, R2 @ np.diag([0.7, 1.2, 1.2]) @ R3.T,
            1.1 * np.eye(3), np.diag([1.0, 1.0 + 1e-9, 1.25]) @ R1.T]
    return np.stack(mats, axis=-1)


def fd_stress(law, F, h=1e-6):
    P = np.zeros_like(F)
    for k in range(3):
        for L in range(3):
            E = np.zeros_like(F)
            E[k, L] = h
            P[k, L] = (law.energy(F + E) - law.energy(F - E)) / (2 * h)
    return P


def fd_tangent(law, F, h=1e-6):
    A = np.zeros((3, 3) + F.shape)
    for k in range(3):
        for L in range(3):
            E = np.zeros_like(F)
            E[k, L] = h
            A[:, :, k, L] = (law.stress(F + E) - law.stress(F - E)) / (2 * h)
    return A


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("name", LAWS)
def test_stress_is_derivative_of_energy(name):
    law = LAWS[name]
    F = generic_states(np.random.default_rng(1))
    P = law.stress(F)
    assert P.shape == F.shape and law.energy(F).shape == F.shape[2:]
    assert rel_err(P, fd_stress(law, F)) < 1e-7


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("states", [generic_states, special_states])
def test_tangent_is_derivative_of_stress(name, states):
    law = LAWS[name]
    F = states(np.random.default_rng(2))
    A = law.tangent(F)
    assert A.shape == (3, 3) + F.shape
    assert np.all(np.isfinite(A))
    assert rel_err(A, fd_tangent(law, F)) < 1e-7


@pytest.mark.parametrize("name", LAWS)
def test_tangent_has_major_symmetry(name):
    A = LAWS[name].tangent(generic_states(np.random.default_rng(3)))
    np.testing.assert_allclose(A, np.moveaxis(A, (0, 1), (2, 3)), rtol=0, atol=1e-12 * abs(A).max())


def test_ogden_tangent_is_continuous_where_stretches_merge():
    law = ISOCHORIC["ogden-3"]
    R = random_rotation(np.random.default_rng(4))
    exact = law.tangent((np.diag([1.2, 1.2, 0.9]) @ R.T)[:, :, None])
    for eps in (1e-4, 1e-7, 1e-10, 1e-13):
        near = law.tangent((np.diag([1.2, 1.2 + eps, 0.9]) @ R.T)[:, :, None])
        assert rel_err(near, exact) < 20 * eps + 1e-12


@pytest.mark.parametrize("name", LAWS)
def test_reference_state_is_stress_free(name):
    law = LAWS[name]
    eye = np.eye(3)[:, :, None]
    assert abs(law.energy(eye)).max() < 1e-9
    assert abs(law.stress(eye)).max() < 1e-9 * law.initial_shear_modulus


@pytest.mark.parametrize("name", LAWS)
def test_small_strain_limit_is_isotropic_elasticity(name):
    """A(I) = μ₀ (δ_ik δ_JL + δ_iL δ_Jk − ⅔ δ_iJ δ_kL) + K δ_iJ δ_kL (K = 0 for isochoric)."""
    law = LAWS[name]
    d = np.eye(3)
    expected_mu = {"ogden-1": 0.5e6, "ogden-3": 0.4225e6}.get(name.removeprefix("composite-"))
    mu = law.initial_shear_modulus
    if expected_mu is not None:
        assert mu == pytest.approx(expected_mu, rel=1e-12)
    K = law.volumetric.bulk_modulus if hasattr(law, "volumetric") else 0.0
    A = law.tangent(d[:, :, None])[..., 0]
    expected = (mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
                      - 2.0 / 3.0 * np.einsum("ij,kl->ijkl", d, d))
                + K * np.einsum("ij,kl->ijkl", d, d))
    np.testing.assert_allclose(A, expected, rtol=0, atol=1e-9 * mu)


def test_initial_shear_and_bulk_moduli():
    assert MooneyRivlin(0.5e6, 0.125e6).initial_shear_modulus == pytest.approx(1.25e6)
    assert Polynomial({(1, 0): 0.3e6, (0, 1): 0.1e6, (2, 0): 5e4}).initial_shear_modulus == \
        pytest.approx(0.8e6)
    v = Volumetric((2e-9, 1e-7))
    assert v.bulk_modulus == pytest.approx(1e9)
    J = np.array([0.9, 1.0, 1.05])
    h = 1e-7
    np.testing.assert_allclose(v.dU(J), (v.U(J + h) - v.U(J - h)) / (2 * h), rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(v.d2U(J), (v.dU(J + h) - v.dU(J - h)) / (2 * h), rtol=1e-6)
    assert v.d2U(1.0) == pytest.approx(v.bulk_modulus)


def test_jacobian_derivatives():
    F = generic_states(np.random.default_rng(5))

    class Det:  # J as an "energy", to reuse the finite-difference helpers
        energy = staticmethod(determinant)
        stress = staticmethod(dJ_dF)

    assert rel_err(dJ_dF(F), fd_stress(Det, F)) < 1e-8
    assert rel_err(d2J_dF2(F), fd_tangent(Det, F)) < 1e-8
    np.testing.assert_allclose(np.einsum("iJ...,iK...->JK...", dJ_dF(F), F)[0, 0],
                               determinant(F), rtol=1e-12)


@pytest.mark.parametrize("name", ISOCHORIC)
def test_incompressible_uniaxial_tension_matches_closed_form(name):
    """F = diag(λ, λ^-½, λ^-½), P = P_iso − p F^-T with p from P₂₂ = 0; compare P₁₁."""
    law = ISOCHORIC[name]
    lam = np.array([0.5, 0.8, 1.0 + 1e-3, 1.5, 2.5, 4.0])
    F = np.zeros((3, 3, lam.size))
    F[0, 0], F[1, 1], F[2, 2] = lam, lam ** -0.5, lam ** -0.5
    P = law.stress(F)
    p = P[1, 1] * lam ** -0.5
    np.testing.assert_allclose(P[2, 2] - p * lam ** 0.5, 0.0, atol=1e-9 * law.initial_shear_modulus)
    closed = uniaxial_nominal_stress(law, lam)
    np.testing.assert_allclose(P[0, 0] - p / lam, closed, rtol=1e-12)
    # the closed form itself is dW/dλ along the incompressible path (independent of P)
    h = 1e-6
    W = lambda s: law.energy(np.stack([np.diag([x, x ** -0.5, x ** -0.5]) for x in s], axis=-1))
    np.testing.assert_allclose(closed, (W(lam + h) - W(lam - h)) / (2 * h), rtol=1e-6)
    # small strain: nominal stress slope is Young's modulus 3 μ₀
    assert uniaxial_nominal_stress(law, 1.0 + 1e-7) / 1e-7 == pytest.approx(
        3 * law.initial_shear_modulus, rel=1e-5)


@pytest.mark.parametrize("name", ISOCHORIC)
def test_simple_shear_matches_closed_form(name):
    """F = I + γ e₁⊗e₂ (J = 1); σ = P_iso Fᵀ − p I with p from σ₃₃ = 0; compare σ₁₂."""
    law = ISOCHORIC[name]
    gamma = np.array([1e-3, 0.3, 1.0, 2.0])
    F = np.repeat(np.eye(3)[:, :, None], gamma.size, axis=2)
    F[0, 1] = gamma
    sigma = np.einsum("iK...,jK...->ij...", law.stress(F), F)
    p = sigma[2, 2]
    sigma = sigma - p * np.eye(3)[:, :, None]
    closed = simple_shear_stress(law, gamma)
    np.testing.assert_allclose(sigma[0, 1], closed, rtol=1e-12)
    np.testing.assert_allclose(sigma[1, 0], closed, rtol=1e-12)
    h = 1e-6
    W = lambda g: law.energy(np.stack([np.eye(3) + x * np.outer([1, 0, 0], [0, 1, 0]) for x in g],
                                      axis=-1))
    np.testing.assert_allclose(closed, (W(gamma + h) - W(gamma - h)) / (2 * h), rtol=1e-6)
    assert simple_shear_stress(law, 1e-7) / 1e-7 == pytest.approx(law.initial_shear_modulus,
                                                                  rel=1e-6)


def test_one_term_ogden_alpha_two_is_neo_hooke():
    F = np.concatenate([generic_states(np.random.default_rng(6)).reshape(3, 3, -1),
                        special_states(np.random.default_rng(7))], axis=-1)
    og, nh = Ogden((0.8e6,), (2.0,)), NeoHooke(0.4e6)
    np.testing.assert_allclose(og.energy(F), nh.energy(F), rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(og.stress(F), nh.stress(F), rtol=0, atol=1e-9 * 0.8e6)
    np.testing.assert_allclose(og.tangent(F), nh.tangent(F), rtol=0, atol=1e-9 * 0.8e6)


def test_polynomial_with_c10_c01_is_mooney_rivlin():
    F = generic_states(np.random.default_rng(8))
    poly, mr = Polynomial({(1, 0): 0.4e6, (0, 1): 0.1e6}), MooneyRivlin(0.4e6, 0.1e6)
    for method in ("energy", "stress", "tangent"):
        np.testing.assert_allclose(getattr(poly, method)(F), getattr(mr, method)(F),
                                   rtol=1e-14, atol=1e-8)


# ----- [material] tables


def test_config_builds_each_model():
    cases = {
        "neo-hookean": ({"C10": 0.4e6}, NeoHooke(0.4e6)),
        "mooney-rivlin": ({"C10": 0.5e6, "C01": 0.125e6}, MooneyRivlin(0.5e6, 0.125e6)),
        "polynomial": ({"C10": 0.3e6, "C01": 0.1e6, "C11": 1e3, "C03": 10.0},
                       Polynomial({(1, 0): 0.3e6, (0, 1): 0.1e6, (1, 1): 1e3, (0, 3): 10.0})),
        "yeoh": ({"C10": 0.4e6, "C30": 1e3}, ReducedPolynomial(0.4e6, 0.0, 1e3)),
        "ogden": ({"mu": [0.63e6, 1.2e3], "alpha": [1.3, 5]}, Ogden((0.63e6, 1.2e3), (1.3, 5.0))),
    }
    assert set(cases) == set(MODEL_KEYS)
    F = generic_states(np.random.default_rng(9))
    for model, (keys, expected) in cases.items():
        law = material_from_config({"model": model, "D1": 2e-9, "D2": 1e-7, **keys}, "b.toml")
        assert law.volumetric == Volumetric((2e-9, 1e-7))
        np.testing.assert_allclose(law.isochoric.stress(F), expected.stress(F), rtol=1e-14)
        assert law.bulk_modulus == pytest.approx(1e9)


@pytest.mark.parametrize("path", sorted(DATA.glob("*.toml")))
def test_shipped_material_files_load(path):
    law = load_material(path)
    assert 0.2e6 < law.initial_shear_modulus < 3e6          # rubber: μ₀ of order 1 MPa
    assert law.bulk_modulus / law.initial_shear_modulus > 1000  # nearly incompressible


def test_shipped_materials_exist():
    assert len(list(DATA.glob("*.toml"))) >= 2


# ----- Ogden: ABAQUS's form against Ogden's own

OGDEN_1972 = ((0.63e6, 0.0012e6, -0.01e6), (1.3, 5.0, -2.0))
"""Ogden's (1972) constants for Treloar's rubber in his form W = Σ μ*_p/α_p (λ₁^α_p + … − 3)."""


def ogden_form_stress(stretch, mode):
    """Nominal stress along the stretch (Pa) of Ogden's own form with his constants, incompressible,
    from the closed form: with principal stretches (λ, λ₂, λ₃) and face 3 traction free,
    P₁ = (σ₁ − σ₃)/λ, σ_a = Σ μ*_p λ_a^α_p. Uniaxial: λ₂ = λ₃ = λ^(−1/2); equibiaxial:
    λ₂ = λ, λ₃ = λ^(−2); pure shear: λ₂ = 1, λ₃ = 1/λ."""
    lam = np.asarray(stretch, dtype=float)
    third = {"uniaxial": lam ** -0.5, "equibiaxial": lam ** -2.0, "pure shear": 1.0 / lam}[mode]
    return sum(m * (lam ** a - third ** a) for m, a in zip(*OGDEN_1972)) / lam


def law_stress(law, stretch, mode):
    """The same nominal stress from the tensor code of an isochoric law: P_iso at the
    isochoric F, Cauchy σ = P Fᵀ (J = 1), P₁ = (σ₁₁ − σ₃₃)/λ (the pressure cancels)."""
    lam = np.asarray(stretch, dtype=float)
    second = {"uniaxial": lam ** -0.5, "equibiaxial": lam, "pure shear": np.ones_like(lam)}[mode]
    F = np.zeros((3, 3, lam.size))
    F[0, 0], F[1, 1], F[2, 2] = lam, second, 1.0 / (lam * second)
    P = law.stress(F)
    sigma = np.einsum("iJ...,kJ...->ik...", P, F)
    return (sigma[0, 0] - sigma[2, 2]) / lam


@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "pure shear"])
def test_converted_treloar_constants_give_ogdens_stresses(mode):
    """data/materials/nr_treloar_ogden3.toml holds μ_p = μ*_p α_p/2 (ABAQUS's form): its law
    gives exactly the stresses of Ogden's form with his printed constants."""
    law = load_material(DATA / "nr_treloar_ogden3.toml")
    mu, alpha = law.isochoric.mu, law.isochoric.alpha
    np.testing.assert_allclose(mu, [m * a / 2 for m, a in zip(*OGDEN_1972)], rtol=1e-15)
    assert alpha == OGDEN_1972[1]
    assert law.initial_shear_modulus == pytest.approx(0.4225e6, rel=1e-12)
    stretch = np.array([0.6, 0.9, 1.0 + 1e-3, 1.5, 2.5, 4.0, 7.0])
    np.testing.assert_allclose(law_stress(law.isochoric, stretch, mode),
                               ogden_form_stress(stretch, mode), rtol=1e-11)


def test_ogden_with_negative_alpha_is_valid_input():
    """In ABAQUS's form a term is stable for μ_p > 0 whatever the sign of α_p."""
    law = material_from_config({"model": "ogden", "mu": [0.4e6, 0.01e6], "alpha": [1.3, -2.0],
                                "D1": 1e-9}, "b.toml")
    assert law.initial_shear_modulus == pytest.approx(0.41e6)
    assert law.isochoric.alpha == (1.3, -2.0)


@pytest.mark.parametrize("name", LAWS)
def test_laws_are_objective(name):
    """W(RF) = W(F), P(RF) = R P(F), A(RF)[iJkL] = R_ia R_kb A(F)[aJbL] for a rotation R."""
    law = LAWS[name]
    rng = np.random.default_rng(10)
    F, R = generic_states(rng), random_rotation(rng)
    RF = np.einsum("ia,aJ...->iJ...", R, F)
    scale = law.initial_shear_modulus
    np.testing.assert_allclose(law.energy(RF), law.energy(F), rtol=1e-10, atol=1e-9 * scale)
    np.testing.assert_allclose(law.stress(RF), np.einsum("ia,aJ...->iJ...", R, law.stress(F)),
                               rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(law.tangent(RF),
                               np.einsum("ia,kb,aJbL...->iJkL...", R, R, law.tangent(F)),
                               rtol=0, atol=1e-9 * abs(law.tangent(F)).max())
