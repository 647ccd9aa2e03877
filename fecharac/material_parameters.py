r"""The constants of a hyperelastic law as design parameters, with their partial derivatives.

For a constant θ of the law ``W = W_iso(F̄; θ) + U(J; θ)``, the mixed element's internal
forces (:mod:`fecharac.mixed`) depend on θ at fixed displacements through the isochoric
stress ``P̄`` and the element pressure ``p_e = U'(J̄_e)`` (``J̄_e = v_e/V_e`` depends on the
displacements only). A :class:`MaterialParameter` gives

* ``dstress(F)`` = ∂P̄/∂θ (Pa per unit of θ), shape (3, 3, *batch), or ``None`` if P̄ does not
  depend on θ,
* ``dpressure(J̄)`` = ∂U'(J̄)/∂θ, or ``None`` if U does not depend on θ.

How each is obtained:

* Polynomial family ``W_iso = Σ C_ij (Ī₁ − 3)^i (Ī₂ − 3)^j`` (Neo-Hooke, Mooney–Rivlin, Yeoh,
  polynomial): W is linear in ``C_ij``, so ∂P̄/∂C_ij is the stress of the single-term law
  ``(Ī₁ − 3)^i (Ī₂ − 3)^j`` with unit coefficient: exact.
* Ogden ``W_iso = Σ_p 2μ_p/α_p² (S̄_p − 3)``, ``S̄_p = J^(−α_p/3) Σ_a λ_a^α_p``: linear in
  ``μ_p`` (∂P̄/∂μ_p is the stress of the term with μ = 1); for ``α_p`` the analytic
  derivative of that term's stress
  ``P_p = (2μ/α²) J^(−α/3) (2 F h(C) − (α/3) S G)``, ``h(C) = Σ_a (α/2) c_a^(α/2−1) N_a N_aᵀ``,
  ``S = Σ_a c_a^(α/2)``, ``G = F^(−T)`` (``c_a``, ``N_a`` eigenvalues and eigenvectors of C):

  .. math::

      \frac{∂P_p}{∂α} = −\Big(\frac{2}{α} + \frac{\ln J}{3}\Big) P_p + \frac{2μ}{α^2}
      J^{−α/3}\Big(2 F h_α(C) − \frac{S}{3} G − \frac{α}{3} S_α G\Big),

  ``h_α(c) = c^(α/2−1) (1/2 + (α/4) ln c)``, ``S_α = ½ Σ_a c_a^(α/2) ln c_a``: exact.
* Volumetric ``U = Σ_i (1/D_i)(J − 1)^(2i)``: ∂U'/∂D_i = −(2i/D_i²)(J − 1)^(2i−1): exact.

Names: ``C10``, ``C01``, … (Pa) for the polynomial family (those of the law: Neo-Hooke C10;
Mooney–Rivlin C10, C01; Yeoh C10, C20, C30; polynomial the coefficients it has); ``mu_1``,
``alpha_1``, ``mu_2``, … for Ogden (Pa and dimensionless, numbered from 1 as in the file's
lists); ``D1``, ``D2``, ``D3`` (1/Pa) as the law has them. This module does not import
scikit-fem.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fecharac.materials import (MooneyRivlin, NearlyIncompressible, NeoHooke, Ogden, Polynomial,
                                ReducedPolynomial, Volumetric, _cofactor, determinant)

_FIELDS = {NeoHooke: {"C10": (1, 0)},
           MooneyRivlin: {"C10": (1, 0), "C01": (0, 1)},
           ReducedPolynomial: {"C10": (1, 0), "C20": (2, 0), "C30": (3, 0)}}
"""Polynomial laws with named fields: field name → (i, j) of its term."""


@dataclass(frozen=True)
class MaterialParameter:
    """One constant θ of a law and the partial derivatives of the mixed element's fields.

    Attributes
    ----------
    name : the constant's name (``C10``, ``mu_1``, ``alpha_1``, ``D1``, …).
    unit : its SI unit (``Pa``, ``1`` for dimensionless, ``Pa^-1``).
    value : its value in the law.
    dstress : F (3, 3, *batch) ↦ ∂P̄/∂θ, or ``None``.
    dpressure : J̄ ↦ ∂U'(J̄)/∂θ, or ``None``.
    """

    name: str
    unit: str
    value: float
    dstress: Callable[[np.ndarray], np.ndarray] | None
    dpressure: Callable[[np.ndarray], np.ndarray] | None


def material_parameters(law: NearlyIncompressible) -> dict[str, MaterialParameter]:
    """Every constant of ``law``, by name, in the order of the law's own definition."""
    return {**_isochoric_parameters(law.isochoric), **_volumetric_parameters(law.volumetric)}


def with_value(law: NearlyIncompressible, name: str, value: float) -> NearlyIncompressible:
    """``law`` with its constant ``name`` set to ``value`` (the others unchanged)."""
    iso, vol = law.isochoric, law.volumetric
    if name.startswith("D") and name[1:].isdigit():
        D = list(vol.D)
        D[int(name[1:]) - 1] = value
        return NearlyIncompressible(iso, Volumetric(tuple(D)))
    if isinstance(iso, Ogden):
        kind, p = name.split("_")
        values = list(getattr(iso, kind))
        values[int(p) - 1] = value
        return NearlyIncompressible(dataclasses.replace(iso, **{kind: tuple(values)}), vol)
    if isinstance(iso, Polynomial):
        coefficients = dict(iso.coefficients)
        coefficients[(int(name[1]), int(name[2]))] = value
        return NearlyIncompressible(Polynomial(coefficients), vol)
    return NearlyIncompressible(dataclasses.replace(iso, **{name: value}), vol)


def _isochoric_parameters(iso) -> dict[str, MaterialParameter]:
    if isinstance(iso, Ogden):
        found = {}
        for p, (mu, alpha) in enumerate(zip(iso.mu, iso.alpha), start=1):
            found[f"mu_{p}"] = MaterialParameter(f"mu_{p}", "Pa", mu,
                                                 Ogden((1.0,), (alpha,)).stress, None)
            found[f"alpha_{p}"] = MaterialParameter(
                f"alpha_{p}", "1", alpha, _ogden_alpha_derivative(mu, alpha), None)
        return found
    if isinstance(iso, Polynomial):
        terms = {f"C{i}{j}": (i, j) for (i, j) in iso.coefficients}
    else:
        terms = _FIELDS[type(iso)]
    return {name: MaterialParameter(name, "Pa", iso.terms[ij], Polynomial({ij: 1.0}).stress,
                                    None)
            for name, ij in terms.items()}


def _volumetric_parameters(vol: Volumetric) -> dict[str, MaterialParameter]:
    def dpressure(i, d):
        return lambda J_bar: -(2 * i / d ** 2) * (np.asarray(J_bar) - 1.0) ** (2 * i - 1)
    return {f"D{i}": MaterialParameter(f"D{i}", "Pa^-1", d, None, dpressure(i, d))
            for i, d in enumerate(vol.D, start=1)}


def _ogden_alpha_derivative(mu: float, alpha: float) -> Callable[[np.ndarray], np.ndarray]:
    """F (3, 3, *batch) ↦ ∂P_p/∂α of the Ogden term (μ, α) (module docstring)."""
    def dstress(F: np.ndarray) -> np.ndarray:
        J = determinant(F)
        G = _cofactor(F) / J
        Fb = np.moveaxis(F, (0, 1), (-2, -1))                       # (*b, 3, 3)
        c, Q = np.linalg.eigh(np.swapaxes(Fb, -1, -2) @ Fb)
        logc = np.log(c)
        power = np.exp((0.5 * alpha - 1.0) * logc)                  # c^(α/2 − 1)
        S = np.sum(c * power, axis=-1)
        S_alpha = 0.5 * np.sum(c * power * logc, axis=-1)

        def matrix_function(values):                                # 2 F Q diag(values) Qᵀ
            m = 2.0 * Fb @ ((Q * values[..., None, :]) @ np.swapaxes(Q, -1, -2))
            return np.moveaxis(m, (-2, -1), (0, 1))

        scale = 2.0 * mu / alpha ** 2 * J ** (-alpha / 3.0)
        P = scale * (matrix_function(0.5 * alpha * power) - alpha / 3.0 * S * G)
        dP = scale * (matrix_function(power * (0.5 + 0.25 * alpha * logc))
                      - (S / 3.0 + alpha / 3.0 * S_alpha) * G)
        return dP - (2.0 / alpha + np.log(J) / 3.0) * P
    return dstress
