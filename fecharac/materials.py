"""Hyperelastic laws for nearly incompressible rubber, in ABAQUS's conventions.

The strain energy per unit reference volume (J/m³) splits into an isochoric and a
volumetric part (docs/conventions.md §7),

    W(F) = W_iso(F̄) + U(J),   F̄ = J^(−1/3) F,   J = det F,

with the isochoric invariants Ī₁ = tr C̄ = J^(−2/3) I₁, Ī₂ = ½(Ī₁² − tr C̄²) = J^(−4/3) I₂
(C = FᵀF, C̄ = J^(−2/3) C) and the isochoric principal stretches λ̄_a = J^(−1/3) λ_a.

* Polynomial:  W_iso = Σ C_ij (Ī₁ − 3)^i (Ī₂ − 3)^j, i + j ≤ 3; Neo-Hooke (C10),
  Mooney–Rivlin (C10, C01) and the reduced polynomial/Yeoh (C10, C20, C30) are
  parametrisations of it. Initial shear modulus μ₀ = 2(C10 + C01).
* Ogden:       W_iso = Σ_p 2μ_p/α_p² (λ̄₁^α_p + λ̄₂^α_p + λ̄₃^α_p − 3); μ₀ = Σ μ_p; a term is
  stable for μ_p > 0 (any sign of α_p ≠ 0). This is ABAQUS's form; Ogden's own (1972) form
  W = Σ_p μ*_p/α_p (…) has the same law with μ_p = μ*_p α_p / 2 (stable there for μ*_p α_p > 0).
* Volumetric:  U = Σ_i (1/D_i)(J − 1)^(2i); bulk modulus K = 2/D1.

Every isochoric law takes the *full* deformation gradient F (the chain rule through
J^(−1/3) is inside) and returns, vectorised over any trailing batch shape ``b``
(typically ``(n_qp, n_el)``):

* ``energy(F)``  → W_iso, shape ``b`` (J/m³),
* ``stress(F)``  → P_iso = ∂W_iso/∂F, first Piola–Kirchhoff, shape ``(3, 3, *b)`` (Pa),
* ``tangent(F)`` → A_iso[i,J,k,L] = ∂P_iso[i,J]/∂F[k,L], shape ``(3, 3, 3, 3, *b)`` (Pa).

Index convention: the first index of F and P is spatial (i, k), the second material (J, L).

One chain rule serves every law. Each law is written as a function of "isochoric
scalars" X_a = J^(−m_a) I_a, where I_a is a scalar of C alone: I₁ = tr C (m = 2/3) and
I₂ (m = 4/3) for the polynomial family, S_p = tr C^(α_p/2) = Σ_a λ_a^α_p (m = α_p/3) for
Ogden. With G = F^(−T) = ∂ ln J/∂F,

    ∂X/∂F    = J^(−m) (∂I/∂F − m I G),
    ∂²X/∂F²  = J^(−m) [∂²I/∂F² − m (∂I/∂F ⊗ G + G ⊗ ∂I/∂F) + m² I G ⊗ G + m I G ⊙ G],

where (A ⊗ B)[iJkL] = A_iJ B_kL and (G ⊙ G)[iJkL] = G_iL G_kJ (from ∂G_iJ/∂F_kL = −G_iL G_kJ).
Then P = Σ_a W_a ∂X_a/∂F and A = Σ_a W_a ∂²X_a/∂F² + Σ_ab W_ab ∂X_a/∂F ⊗ ∂X_b/∂F with
W_a = ∂W/∂X_a, W_ab = ∂²W/∂X_a∂X_b.

For Ogden, ∂S/∂C = h(C) := Σ_a h(c_a) N_a N_aᵀ with h(c) = (α/2) c^(α/2 − 1) and c_a, N_a the
eigenvalues and eigenvectors of C (``np.linalg.eigh``, batched). Its derivative is the
Daleckii–Krein formula d h(C) = Σ_ab Γ_ab N_a (N_aᵀ dC N_b) N_bᵀ with the divided differences
Γ_ab = (h(c_a) − h(c_b))/(c_a − c_b), → h'(c_a) for c_a = c_b. Γ is evaluated in the form
Γ_ab = (α/2) c_b^(β−1) expm1(β t)/expm1(t), β = α/2 − 1, t = ln(c_a/c_b), which has no
cancellation and tends to h'(c) as t → 0, so the tangent is exact and smooth when two or
three stretches coincide (the reference state, equibiaxial states) and is insensitive to
the arbitrary eigenvectors eigh returns inside a repeated eigenspace.

This module does not import scikit-fem; the mixed formulation uses ``isochoric``, U', U''
and the helpers :func:`dJ_dF`, :func:`d2J_dF2`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

# --------------------------------------------------------------------------------------
# tensor helpers on (3, 3, *batch) arrays


def _eye(ndim_batch: int) -> np.ndarray:
    return np.eye(3).reshape((3, 3) + (1,) * ndim_batch)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Matrix product over the two leading axes: (a b)_ij = a_ik b_kj."""
    return np.einsum("ik...,kj...->ij...", a, b)


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(a ⊗ b)[i,J,k,L] = a_iJ b_kL."""
    return a[:, :, None, None] * b[None, None]


def _cross_outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(a ⊙ b)[i,J,k,L] = a_iL b_kJ."""
    return a[:, None, None, :] * np.swapaxes(b, 0, 1)[None, :, :, None]


def _delta_ik(b: np.ndarray) -> np.ndarray:
    """[i,J,k,L] = δ_ik b_JL."""
    return _eye(b.ndim - 2)[:, None, :, None] * b[None, :, None, :]


def _delta_jl(b: np.ndarray) -> np.ndarray:
    """[i,J,k,L] = b_ik δ_JL."""
    return b[:, None, :, None] * _eye(b.ndim - 2)[None, :, None, :]


def determinant(F: np.ndarray) -> np.ndarray:
    """J = det F for F shaped (3, 3, *batch); result shaped batch."""
    return (F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1])
            - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
            + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]))


def _cofactor(F: np.ndarray) -> np.ndarray:
    """cof F = J F^(−T) (the derivative of det F), shaped like F."""
    c = np.empty_like(F)
    for i in range(3):
        for j in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            c[i, j] = F[i1, j1] * F[i2, j2] - F[i1, j2] * F[i2, j1]
    return c


def dJ_dF(F: np.ndarray) -> np.ndarray:
    """∂J/∂F = J F^(−T) (the cofactor of F), shape (3, 3, *batch), dimensionless."""
    return _cofactor(F)


def d2J_dF2(F: np.ndarray) -> np.ndarray:
    """∂²J/∂F∂F [i,J,k,L] = J (G_iJ G_kL − G_iL G_kJ), G = F^(−T); shape (3, 3, 3, 3, *batch)."""
    J = determinant(F)
    G = _cofactor(F) / J
    return J * (_outer(G, G) - _cross_outer(G, G))


# --------------------------------------------------------------------------------------
# the one chain rule from isochoric scalars X_a = J^(−m_a) I_a(C) to W, P and A


@dataclass(frozen=True)
class _Scalars:
    """Scalars I_a of C at F with their F-derivatives.

    values, grads : I_a (batch) and ∂I_a/∂F ((3, 3, *batch)).
    exponents : m_a in X_a = J^(−m_a) I_a.
    weighted_hessian : callable(c) → Σ_a c_a ∂²I_a/∂F² for weights c_a (batch arrays).
    """

    values: tuple
    grads: tuple
    exponents: tuple
    weighted_hessian: Callable


class _IsochoricLaw:
    """Energy, stress and tangent of W_iso(X_1, …, X_n) with X_a = J^(−m_a) I_a.

    A law supplies ``_scalars(F)`` (its I_a, ∂I_a/∂F, m_a and Σ c_a ∂²I_a/∂F²) and
    ``_potential(X)`` returning W, (W_a) and (W_ab) (``None`` if W is linear in X).
    """

    def _isochoric(self, F):
        s = self._scalars(F)
        J = determinant(F)
        G = _cofactor(F) / J
        scale = tuple(J ** (-m) for m in s.exponents)
        X = tuple(q * I for q, I in zip(scale, s.values))
        return s, G, scale, X

    def energy(self, F: np.ndarray) -> np.ndarray:
        """W_iso(F) in J/m³, shape batch."""
        return self._potential(self._isochoric(F)[3])[0]

    def stress(self, F: np.ndarray) -> np.ndarray:
        """P_iso = ∂W_iso/∂F (first Piola–Kirchhoff, Pa), shape (3, 3, *batch)."""
        s, G, scale, X = self._isochoric(F)
        _, dW, _ = self._potential(X)
        return sum(w * q * (dI - m * I * G)
                   for w, q, m, I, dI in zip(dW, scale, s.exponents, s.values, s.grads))

    def tangent(self, F: np.ndarray) -> np.ndarray:
        """A_iso[i,J,k,L] = ∂P_iso[i,J]/∂F[k,L] (Pa), shape (3, 3, 3, 3, *batch)."""
        s, G, scale, X = self._isochoric(F)
        _, dW, d2W = self._potential(X)
        c = tuple(w * q for w, q in zip(dW, scale))
        A = s.weighted_hessian(c)
        lin = sum(ca * m * dI for ca, m, dI in zip(c, s.exponents, s.grads))
        A = A - _outer(lin, G) - _outer(G, lin)
        A = A + _outer(G, G) * sum(ca * m * m * I for ca, m, I in zip(c, s.exponents, s.values))
        A = A + _cross_outer(G, G) * sum(ca * m * I for ca, m, I in zip(c, s.exponents, s.values))
        if d2W is not None:
            dX = [q * (dI - m * I * G) for q, m, I, dI in zip(scale, s.exponents, s.values, s.grads)]
            for a, row in enumerate(d2W):
                for b, wab in enumerate(row):
                    A = A + wab * _outer(dX[a], dX[b])
        return A


# --------------------------------------------------------------------------------------
# polynomial family


def _power(x: np.ndarray, n: int) -> np.ndarray:
    """x**n with x**n := 0 for n < 0 (so derivative terms of absent powers vanish, no 0·inf)."""
    return x ** n if n >= 0 else np.zeros_like(x)


class PolynomialFamily(_IsochoricLaw):
    """W_iso = Σ C_ij (Ī₁ − 3)^i (Ī₂ − 3)^j; a subclass provides ``terms`` {(i, j): C_ij}."""

    terms: Mapping

    @property
    def initial_shear_modulus(self) -> float:
        """μ₀ = 2(C10 + C01) (Pa)."""
        return 2.0 * (self.terms.get((1, 0), 0.0) + self.terms.get((0, 1), 0.0))

    @property
    def _uses_i2(self) -> bool:
        return any(j > 0 for (_, j) in self.terms)

    def invariant_derivatives(self, i1, i2):
        """W_iso and its partial derivatives in the isochoric invariants.

        Parameters
        ----------
        i1, i2 : Ī₁, Ī₂ (arrays of equal shape).

        Returns
        -------
        W, (∂W/∂Ī₁, ∂W/∂Ī₂), ((∂²W/∂Ī₁², ∂²W/∂Ī₁∂Ī₂), (∂²W/∂Ī₂∂Ī₁, ∂²W/∂Ī₂²)) in Pa.
        """
        x, y = np.asarray(i1, dtype=float) - 3.0, np.asarray(i2, dtype=float) - 3.0
        W = w1 = w2 = w11 = w12 = w22 = np.zeros_like(x)
        for (i, j), cij in self.terms.items():
            W = W + cij * _power(x, i) * _power(y, j)
            w1 = w1 + cij * i * _power(x, i - 1) * _power(y, j)
            w2 = w2 + cij * j * _power(x, i) * _power(y, j - 1)
            w11 = w11 + cij * i * (i - 1) * _power(x, i - 2) * _power(y, j)
            w12 = w12 + cij * i * j * _power(x, i - 1) * _power(y, j - 1)
            w22 = w22 + cij * j * (j - 1) * _power(x, i) * _power(y, j - 2)
        return W, (w1, w2), ((w11, w12), (w12, w22))

    def _potential(self, X):
        i2 = X[1] if self._uses_i2 else np.full_like(X[0], 3.0)
        W, (w1, w2), ((w11, w12), (_, w22)) = self.invariant_derivatives(X[0], i2)
        second_order = any(i + j >= 2 for (i, j) in self.terms)
        if not self._uses_i2:
            return W, (w1,), (((w11,),) if second_order else None)
        return W, (w1, w2), (((w11, w12), (w12, w22)) if second_order else None)

    def _scalars(self, F):
        """I₁ = F:F (m = 2/3) and, if any C_ij with j > 0, I₂ = ½(I₁² − C:C) (m = 4/3).

        ∂I₁/∂F = 2F, ∂²I₁/∂F² = 2 δ_ik δ_JL;
        ∂I₂/∂F = 2(I₁ F − F C),
        ∂²I₂/∂F² = 4 F ⊗ F + 2 I₁ δ_ik δ_JL − 2(δ_ik C_JL + F_iL F_kJ + b_ik δ_JL), b = F Fᵀ.
        """
        I1 = np.einsum("ij...,ij...->...", F, F)
        eye = _eye(F.ndim - 2)
        if not self._uses_i2:
            return _Scalars((I1,), (2.0 * F,), (2.0 / 3.0,),
                            lambda c: 2.0 * c[0] * _delta_ik(eye))
        C = _dot(np.swapaxes(F, 0, 1), F)
        I2 = 0.5 * (I1 ** 2 - np.einsum("ij...,ij...->...", C, C))
        dI2 = 2.0 * (I1 * F - _dot(F, C))

        def weighted_hessian(c):
            b = _dot(F, np.swapaxes(F, 0, 1))
            d2I2 = (4.0 * _outer(F, F) + 2.0 * I1 * _delta_ik(eye)
                    - 2.0 * (_delta_ik(C) + _cross_outer(F, F) + _delta_jl(b)))
            return 2.0 * c[0] * _delta_ik(eye) + c[1] * d2I2

        return _Scalars((I1, I2), (2.0 * F, dI2), (2.0 / 3.0, 4.0 / 3.0), weighted_hessian)


@dataclass(frozen=True)
class Polynomial(PolynomialFamily):
    """General polynomial law W_iso = Σ C_ij (Ī₁ − 3)^i (Ī₂ − 3)^j, 1 ≤ i + j ≤ 3.

    Parameters
    ----------
    coefficients : mapping (i, j) → C_ij in Pa.
    """

    coefficients: Mapping

    def __post_init__(self):
        coeffs = {}
        for (i, j), c in dict(self.coefficients).items():
            if not (isinstance(i, int) and isinstance(j, int) and i >= 0 and j >= 0
                    and 1 <= i + j <= 3):
                raise ValueError(f"polynomial term C{i}{j}: need integers i, j >= 0, 1 <= i + j <= 3")
            coeffs[(i, j)] = float(c)
        object.__setattr__(self, "coefficients", MappingProxyType(coeffs))

    @property
    def terms(self) -> Mapping:
        return self.coefficients


@dataclass(frozen=True)
class NeoHooke(PolynomialFamily):
    """Neo-Hooke, W_iso = C10 (Ī₁ − 3); μ₀ = 2 C10 (C10 in Pa)."""

    C10: float

    @property
    def terms(self) -> Mapping:
        return {(1, 0): float(self.C10)}


@dataclass(frozen=True)
class MooneyRivlin(PolynomialFamily):
    """Mooney–Rivlin, W_iso = C10 (Ī₁ − 3) + C01 (Ī₂ − 3); μ₀ = 2(C10 + C01) (Pa)."""

    C10: float
    C01: float

    @property
    def terms(self) -> Mapping:
        return {(1, 0): float(self.C10), (0, 1): float(self.C01)}


@dataclass(frozen=True)
class ReducedPolynomial(PolynomialFamily):
    """Reduced polynomial (Yeoh), W_iso = C10 (Ī₁ − 3) + C20 (Ī₁ − 3)² + C30 (Ī₁ − 3)³ (Pa)."""

    C10: float
    C20: float = 0.0
    C30: float = 0.0

    @property
    def terms(self) -> Mapping:
        return {(1, 0): float(self.C10), (2, 0): float(self.C20), (3, 0): float(self.C30)}


Yeoh = ReducedPolynomial


# --------------------------------------------------------------------------------------
# Ogden


def _ratio_expm1(beta: float, t: np.ndarray) -> np.ndarray:
    """expm1(β t)/expm1(t), with its limit β at t = 0 (no cancellation for small t)."""
    zero = t == 0.0
    safe = np.where(zero, 1.0, t)
    return np.where(zero, beta, np.expm1(beta * safe) / np.expm1(safe))


@dataclass(frozen=True)
class Ogden(_IsochoricLaw):
    """N-term Ogden law, W_iso = Σ_p 2μ_p/α_p² (λ̄₁^α_p + λ̄₂^α_p + λ̄₃^α_p − 3).

    Parameters
    ----------
    mu : μ_p in Pa, in ABAQUS's form (μ_p = μ*_p α_p / 2 from Ogden's own constants μ*_p);
        μ₀ = Σ μ_p.
    alpha : α_p (dimensionless, nonzero, either sign), same length as ``mu``.
    """

    mu: tuple
    alpha: tuple

    def __post_init__(self):
        mu = tuple(float(m) for m in self.mu)
        alpha = tuple(float(a) for a in self.alpha)
        if not mu or len(mu) != len(alpha) or any(a == 0.0 for a in alpha):
            raise ValueError("Ogden needs equally many mu and alpha, at least one, all alpha != 0")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "alpha", alpha)

    @property
    def initial_shear_modulus(self) -> float:
        """μ₀ = Σ μ_p (Pa)."""
        return float(sum(self.mu))

    def _potential(self, X):
        w = tuple(2.0 * m / a ** 2 for m, a in zip(self.mu, self.alpha))
        W = sum(wp * (x - 3.0) for wp, x in zip(w, X))
        return W, tuple(np.full_like(X[0], wp) for wp in w), None

    def _scalars(self, F):
        """S_p = Σ_a c_a^(α_p/2) (c_a eigenvalues of C), m_p = α_p/3.

        ∂S/∂F = 2 F h(C); Σ_p c_p ∂²S_p/∂F²[iJkL] = 2 δ_ik H_JL
        + 2 Σ_ab Γ_ab f_ia Q_Jb (Q_La f_kb + f_ka Q_Lb), with H = Σ_p c_p h_p(C),
        Γ = Σ_p c_p Γ_p, Q the eigenvectors of C (columns) and f = F Q.
        """
        # batch-first layout (*b, 3, 3) inside, for batched eigh and matmul
        Fb = np.moveaxis(F, (0, 1), (-2, -1))
        lam2, Q = np.linalg.eigh(np.swapaxes(Fb, -1, -2) @ Fb)     # c_a (*b, 3); Q[..., M, a]
        logc = np.log(lam2)
        half = tuple(0.5 * a for a in self.alpha)
        S = tuple(np.exp(h * logc).sum(axis=-1) for h in half)
        hvals = tuple(h * np.exp((h - 1.0) * logc) for h in half)     # h_p(c_a), (*b, 3)

        def matrix_function(values):                                   # Q diag(values) Qᵀ
            return (Q * values[..., None, :]) @ np.swapaxes(Q, -1, -2)

        def leading(a):                                                # back to (.., *b)
            return np.moveaxis(a, (-2, -1), (0, 1))

        grads = tuple(leading(2.0 * Fb @ matrix_function(hv)) for hv in hvals)

        def weighted_hessian(c):
            t = logc[..., :, None] - logc[..., None, :]                 # ln c_a − ln c_b
            H = matrix_function(sum(cp[..., None] * hv for cp, hv in zip(c, hvals)))
            gamma = sum(cp[..., None, None] * h * np.exp((h - 2.0) * logc)[..., None, :]
                        * _ratio_expm1(h - 1.0, t) for cp, h in zip(c, half))
            f = Fb @ Q                                                  # f[..., i, a]
            batch = f.shape[:-2]
            tt = (f[..., :, None, :, None] * Q[..., None, :, None, :]
                  * gamma[..., None, None, :, :]).reshape(batch + (9, 9))
            ww = (Q[..., None, :, :, None] * f[..., :, None, None, :]
                  + f[..., :, None, :, None] * Q[..., None, :, None, :]).reshape(batch + (9, 9))
            pairs = (tt @ np.swapaxes(ww, -1, -2)).reshape(batch + (3, 3, 3, 3))
            pairs = np.ascontiguousarray(np.moveaxis(pairs, (-4, -3, -2, -1), (0, 1, 2, 3)))
            return 2.0 * _delta_ik(np.ascontiguousarray(leading(H))) + 2.0 * pairs

        return _Scalars(S, grads, tuple(a / 3.0 for a in self.alpha), weighted_hessian)


# --------------------------------------------------------------------------------------
# volumetric part and the composite


@dataclass(frozen=True)
class Volumetric:
    """U(J) = Σ_i (1/D_i)(J − 1)^(2i) (J/m³), D_i in 1/Pa, all > 0; K = 2/D1."""

    D: tuple

    def __post_init__(self):
        D = tuple(float(d) for d in self.D)
        if not D or any(not d > 0 for d in D):
            raise ValueError(f"volumetric D_i must be positive and at least D1, got {D}")
        object.__setattr__(self, "D", D)

    @property
    def bulk_modulus(self) -> float:
        """K = U''(1) = 2/D1 (Pa)."""
        return 2.0 / self.D[0]

    def U(self, J):
        """U(J) = Σ (1/D_i)(J − 1)^(2i) (J/m³)."""
        e = np.asarray(J, dtype=float) - 1.0
        return sum(e ** (2 * i) / d for i, d in enumerate(self.D, start=1))

    def dU(self, J):
        """U'(J) = Σ (2i/D_i)(J − 1)^(2i−1) (Pa)."""
        e = np.asarray(J, dtype=float) - 1.0
        return sum(2 * i * e ** (2 * i - 1) / d for i, d in enumerate(self.D, start=1))

    def d2U(self, J):
        """U''(J) = Σ (2i(2i−1)/D_i)(J − 1)^(2i−2) (Pa)."""
        e = np.asarray(J, dtype=float) - 1.0
        return sum(2 * i * (2 * i - 1) * e ** (2 * i - 2) / d
                   for i, d in enumerate(self.D, start=1))


@dataclass(frozen=True)
class NearlyIncompressible:
    """W(F) = W_iso(F) + U(J): any isochoric law composed with a volumetric term.

    P = P_iso + U'(J) J F^(−T);  A = A_iso + U''(J) (J G) ⊗ (J G) + U'(J) ∂²J/∂F²  (Pa).
    The mixed u–p formulation uses ``isochoric`` and ``volumetric`` separately.
    """

    isochoric: _IsochoricLaw
    volumetric: Volumetric

    @property
    def initial_shear_modulus(self) -> float:
        return self.isochoric.initial_shear_modulus

    @property
    def bulk_modulus(self) -> float:
        return self.volumetric.bulk_modulus

    def energy(self, F):
        """W in J/m³, shape batch."""
        return self.isochoric.energy(F) + self.volumetric.U(determinant(F))

    def stress(self, F):
        """P = ∂W/∂F (Pa), shape (3, 3, *batch)."""
        return self.isochoric.stress(F) + self.volumetric.dU(determinant(F)) * dJ_dF(F)

    def tangent(self, F):
        """A = ∂²W/∂F∂F (Pa), shape (3, 3, 3, 3, *batch)."""
        J = determinant(F)
        dJ = dJ_dF(F)
        return (self.isochoric.tangent(F) + self.volumetric.d2U(J) * _outer(dJ, dJ)
                + self.volumetric.dU(J) * d2J_dF2(F))


# --------------------------------------------------------------------------------------
# closed forms for incompressible homogeneous tests (independent of the tensor code)


def uniaxial_nominal_stress(law, stretch):
    """Nominal (first Piola–Kirchhoff) stress of incompressible uniaxial tension (Pa).

    F = diag(λ, λ^(−1/2), λ^(−1/2)), lateral faces traction free:
    polynomial family  P = 2 (λ − λ^(−2)) (∂W/∂Ī₁ + λ^(−1) ∂W/∂Ī₂) at Ī₁ = λ² + 2/λ,
    Ī₂ = 2λ + 1/λ²;  Ogden  P = Σ 2μ_p/α_p (λ^(α_p−1) − λ^(−α_p/2−1)).
    ``law`` is an isochoric law or a :class:`NearlyIncompressible` (its isochoric part).
    """
    law = getattr(law, "isochoric", law)
    lam = np.asarray(stretch, dtype=float)
    if isinstance(law, Ogden):
        return sum(2.0 * m / a * (lam ** (a - 1.0) - lam ** (-0.5 * a - 1.0))
                   for m, a in zip(law.mu, law.alpha))
    _, (w1, w2), _ = law.invariant_derivatives(lam ** 2 + 2.0 / lam, 2.0 * lam + lam ** -2)
    return 2.0 * (lam - lam ** -2) * (w1 + w2 / lam)


def simple_shear_stress(law, gamma):
    """Shear stress σ₁₂ of incompressible simple shear F = I + γ e₁ ⊗ e₂ (Pa).

    σ₁₂ = dW/dγ: polynomial family σ₁₂ = 2γ (∂W/∂Ī₁ + ∂W/∂Ī₂) at Ī₁ = Ī₂ = 3 + γ²;
    Ogden, with principal stretch λ = γ/2 + √(1 + γ²/4) (others 1/λ and 1),
    σ₁₂ = Σ 2μ_p/α_p (λ^α_p − λ^(−α_p))/(λ + 1/λ).
    """
    law = getattr(law, "isochoric", law)
    g = np.asarray(gamma, dtype=float)
    if isinstance(law, Ogden):
        lam = 0.5 * g + np.sqrt(1.0 + 0.25 * g ** 2)
        return sum(2.0 * m / a * (lam ** a - lam ** -a) / (lam + 1.0 / lam)
                   for m, a in zip(law.mu, law.alpha))
    _, (w1, w2), _ = law.invariant_derivatives(3.0 + g ** 2, 3.0 + g ** 2)
    return 2.0 * g * (w1 + w2)
