r"""Mixed u–p–J̄ hexahedron (mean dilatation, Simo–Taylor–Pister 1985), condensed to u only.

The element is the three-field Hu–Washizu hexahedron that FElupe uses and that plays the role of
ABAQUS's hybrid C3D8H: trilinear displacement ``u`` (8 nodes, 2 × 2 × 2 Gauss points), and a
pressure ``p_e`` and a volume ratio ``J̄_e`` that are constant in each element.

Formulation
-----------
With the split ``W(F) = W̄(F) + U(J)`` of a nearly incompressible law (``W̄`` the isochoric
part, a function of ``F̄ = J^{-1/3} F``; ``U`` the volumetric part), the functional is, over
elements ``Ω_e`` of reference volume ``V_e`` (all integrals over the reference configuration)

.. math::

    Π(u, p, J̄) = \sum_e \Big[ \int_{Ω_e} W̄(F)\,dV + V_e U(J̄_e)
                 + p_e \big( v_e(u) − V_e J̄_e \big) \Big],
    \qquad v_e(u) = \int_{Ω_e} J\,dV ,

``v_e`` the deformed element volume. Stationarity with respect to the element-constant fields
gives, element by element and in closed form,

.. math::

    ∂Π/∂p_e = 0:\; J̄_e = v_e / V_e, \qquad ∂Π/∂J̄_e = 0:\; p_e = U'(J̄_e),

so both are condensed out *exactly*: the displacement-only potential is
``Π(u) = Σ_e [∫ W̄ dV + V_e U(v_e/V_e)]``.

Residual (internal minus external nodal forces; no body forces or tractions here), with
``P̄ = ∂W̄/∂F`` and ``∂J/∂F = J F^{-T}``:

.. math::

    r(u)·δu = \sum_e \int_{Ω_e} \big( P̄ + p_e\, J F^{-T} \big) : \operatorname{Grad} δu\,dV .

Linearisation (the consistent tangent). Linearising the three-field equations at a point where
the two element equations hold,

.. math::

    \begin{bmatrix} K_{uu} & g_e & 0 \\ g_e^T & 0 & −V_e \\ 0 & −V_e & U''(J̄_e) V_e \end{bmatrix}
    \begin{bmatrix} Δu \\ Δp_e \\ ΔJ̄_e \end{bmatrix}
    = −\begin{bmatrix} r \\ 0 \\ 0 \end{bmatrix},
    \qquad g_e·δu = \int_{Ω_e} J F^{-T} : \operatorname{Grad} δu\,dV ,

the last two rows give ``ΔJ̄_e = g_e·Δu / V_e`` and ``Δp_e = U''(J̄_e) ΔJ̄_e``; substituted in the
first row, the condensed element matrix is symmetric,

.. math::

    K_e = \int_{Ω_e} \operatorname{Grad} δu : \big( Ā + p_e\, ∂^2 J/∂F∂F \big)
          : \operatorname{Grad} Δu\,dV + \frac{U''(J̄_e)}{V_e}\, g_e ⊗ g_e ,

``Ā = ∂²W̄/∂F∂F``, and
``∂²J/∂F_{iJ}∂F_{kL} = J (F^{-1}_{Ji} F^{-1}_{Lk} − F^{-1}_{Li} F^{-1}_{Jk})`` (the geometric
pressure term). The rank-one ``g_e ⊗ g_e`` update carries the bulk stiffness
with a single constraint per element, which is why the element does not lock. ``K = ∂r/∂u``
is the Hessian of ``Π(u)``, so Newton converges quadratically.

Arrays and units
----------------
Nodal displacements ``u`` are (n_nodes, 3) in m, in the bushing frame; a global dof is
``3 · node + component``. Element arrays put elements first: shape-function gradients
``∂N_a/∂X_J`` are (n_el, n_qp, 8, 3) in 1/m and the quadrature weights ``dV`` (n_el, n_qp) in
m³. Material laws take F as (3, 3, n_qp, n_el). Stresses in Pa, forces in N, stiffness in N/m.

The point-by-point work (F and J, residual, ``K_e``, ``g_e``, shape derivatives) runs in the
compiled kernels of :mod:`fecharac.element_kernels`; for the polynomial family they also do the
chain rule of :mod:`fecharac.materials` from the law's ``W_a``, ``W_ab`` of ``(Ī₁, Ī₂)``, while
Ogden's stress and tangent come from its NumPy code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import CellBasis, ElementHex1

from fecharac import element_kernels
from fecharac.materials import NearlyIncompressible, PolynomialFamily
from fecharac.mesh import INTORDER, BushingMesh


class InvertedElementError(ArithmeticError):
    """A displacement field with ``J ≤ 0`` (or non-finite) at some quadrature point."""


@dataclass(frozen=True)
class ElementState:
    """Kinematics and condensed fields of every element at one displacement.

    Attributes
    ----------
    F : deformation gradient, (n_el, n_qp, 3, 3).
    J : ``det F`` at the quadrature points, (n_el, n_qp).
    J_bar : element volume ratio ``v_e / V_e``, (n_el,).
    pressure : ``p_e = U'(J̄_e)`` (Pa), (n_el,); positive in tension (``J̄ > 1``).
    """

    F: np.ndarray
    J: np.ndarray
    J_bar: np.ndarray
    pressure: np.ndarray

    @property
    def F_material(self) -> np.ndarray:
        """F in the materials' layout (3, 3, n_qp, n_el)."""
        return self.F.transpose(2, 3, 1, 0)


@dataclass(frozen=True)
class MixedHex:
    """The condensed mixed hexahedra of one mesh and one nearly incompressible material.

    Build with :meth:`from_mesh`. All methods take nodal displacements ``u`` (n_nodes, 3).
    """

    material: NearlyIncompressible
    elements: np.ndarray   # (n_el, 8) node indices
    grad: np.ndarray       # (n_el, n_qp, 8, 3) ∂N_a/∂X_J in the reference configuration
    dV: np.ndarray         # (n_el, n_qp) quadrature weights × |det ∂X/∂ξ| (m³)
    volume: np.ndarray     # (n_el,) reference element volumes V_e (m³)
    dofs: np.ndarray       # (n_el, 24) global dofs, local order 3 a + i
    n_nodes: int

    @classmethod
    def from_mesh(cls, bushing_mesh: BushingMesh, material: NearlyIncompressible) -> "MixedHex":
        """Precompute reference gradients and weights with skfem (2 × 2 × 2 Gauss)."""
        mesh = bushing_mesh.mesh
        basis = CellBasis(mesh, ElementHex1(), intorder=INTORDER)
        grad = np.stack([phi[0].grad for phi in basis.basis])     # (8, 3, n_el, n_qp)
        grad = np.ascontiguousarray(grad.transpose(2, 3, 0, 1))
        dV = np.ascontiguousarray(basis.dx)
        elements = np.ascontiguousarray(basis.element_dofs.T)
        dofs = (3 * elements[:, :, None] + np.arange(3)).reshape(-1, 24)
        return cls(material, elements, grad, dV, dV.sum(axis=1), dofs, mesh.p.shape[1])

    @property
    def n_dofs(self) -> int:
        return 3 * self.n_nodes

    def state(self, u: np.ndarray) -> ElementState:
        """Deformation gradients and condensed ``J̄_e``, ``p_e``; raise on inverted elements.

        ``F_{iJ} = δ_{iJ} + Σ_a u_{a i} ∂N_a/∂X_J``, ``J̄_e = Σ_q J dV / V_e``, ``p_e = U'(J̄_e)``.
        """
        F, J = element_kernels.deformation_gradients(np.ascontiguousarray(u, dtype=float),
                                                     self.elements, self.grad)
        if not (np.all(np.isfinite(J)) and J.min() > 0.0):
            raise InvertedElementError(f"inverted element: min det F = {np.nanmin(J):.3e}")
        J_bar = np.einsum("eq,eq->e", J, self.dV) / self.volume
        return ElementState(F, J, J_bar, self.material.volumetric.dU(J_bar))

    def energy(self, u: np.ndarray) -> float:
        """Stored energy ``Π(u) = Σ_e [∫ W̄ dV + V_e U(J̄_e)]`` (J)."""
        s = self.state(u)
        w_iso = self.material.isochoric.energy(s.F_material).T         # (e, q)
        return float(np.sum(w_iso * self.dV)
                     + np.sum(self.volume * self.material.volumetric.U(s.J_bar)))

    def residual(self, u: np.ndarray) -> np.ndarray:
        """Nodal internal forces ``r = ∂Π/∂u`` (N), (n_nodes, 3)."""
        return self._scatter(self._element_forces(self.state(u)))

    def stiffness(self, u: np.ndarray) -> np.ndarray:
        """Condensed element matrices ``K_e[3a+i, 3b+k] = ∂r_{ai}/∂u_{bk}`` (N/m), (n_el, 24, 24).

        ``K_e = ∫ ∇_X N_a Ā ∇_X N_b dV + ∫ p J (∇N_a ⊗ ∇N_b − ∇N_b ⊗ ∇N_a)ᵀ dV
        + (U''/V_e) g_e ⊗ g_e``, with ``∇N_a = F^{-T} ∇_X N_a`` the spatial gradients: the
        geometric pressure term ``p ∂²J/∂F∂F`` contracted with the shape functions.
        Integrated point by point in :mod:`fecharac.element_kernels`.
        """
        return self._element_matrices(self.state(u))

    def assemble(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residual (n_nodes, 3) and condensed element matrices (n_el, 24, 24) at ``u``."""
        s = self.state(u)
        derivatives = self._invariant_derivatives(s) if self._compiled_law else None
        return (self._scatter(self._element_forces(s, derivatives)),
                self._element_matrices(s, derivatives=derivatives))

    @property
    def _compiled_law(self) -> bool:
        """Whether the isochoric law's chain rule runs compiled (the polynomial family)."""
        return isinstance(self.material.isochoric, PolynomialFamily)

    def _invariant_derivatives(self, s: ElementState) -> tuple[np.ndarray, np.ndarray]:
        """``W_a`` (e, q, 2) and ``(W₁₁, W₁₂, W₂₂)`` (e, q, 3) of a polynomial-family law (Pa)."""
        i1, i2 = element_kernels.isochoric_invariants(s.F, s.J)
        _, dW, ((w11, w12), (_, w22)) = self.material.isochoric.invariant_derivatives(i1, i2)
        return np.stack(dW, axis=-1), np.stack((w11, w12, w22), axis=-1)

    def _element_matrices(self, s: ElementState, tangent: np.ndarray | None = None,
                          derivatives: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Condensed element matrices at ``s``. Polynomial family: the compiled chain rule from
        ``W_a``, ``W_ab`` (``derivatives`` if already known, :meth:`_invariant_derivatives`);
        other laws (Ogden): their NumPy tangent ``Ā`` (3, 3, 3, 3, q, e), ``tangent`` if already
        known, contracted by the compiled kernel."""
        bulk = self.material.volumetric.d2U(s.J_bar) / self.volume
        if self._compiled_law:
            dW, d2W = derivatives or self._invariant_derivatives(s)
            return element_kernels.polynomial_element_matrices(
                s.F, s.J, self.grad, self.dV, s.pressure, bulk, dW, d2W)
        if tangent is None:
            tangent = self.material.isochoric.tangent(s.F_material)
        tangent = np.ascontiguousarray(tangent.transpose(5, 4, 0, 1, 2, 3))
        return element_kernels.tangent_element_matrices(
            s.F, s.J, self.grad, self.dV, s.pressure, bulk, tangent)

    def _volume_gradients(self, s: ElementState) -> np.ndarray:
        """``g_e = Σ_q J ∇N_a dV`` (e, a, i), ``∇N_a = F^{-T} ∇_X N_a`` (m²)."""
        return element_kernels.volume_gradients(s.F, s.J, self.grad, self.dV)

    def parameter_forces(self, u: np.ndarray, partials) -> np.ndarray:
        """∂r/∂θ at fixed ``u`` for material constants θ (N per unit of θ), (n_θ, n_nodes, 3).

        ``partials``: per θ a pair ``(dstress, dpressure)`` (see
        :class:`fecharac.material_parameters.MaterialParameter`), ``dstress(F)`` = ∂P̄/∂θ on F
        in the materials' layout, ``dpressure(J̄)`` = ∂U'(J̄)/∂θ, either ``None`` if zero. From
        the residual above, with ``J̄_e = v_e(u)/V_e`` independent of θ,

        ``∂r/∂θ·δu = Σ_e ∫ ∂P̄/∂θ : Grad δu dV + (∂U'(J̄_e)/∂θ) g_e·δu``.
        """
        s = self.state(u)
        g = self._volume_gradients(s)
        out = np.zeros((len(partials), self.n_nodes, 3))
        for k, (dstress, dpressure) in enumerate(partials):
            forces = np.zeros_like(g)
            if dstress is not None:
                forces += self._stress_forces(dstress(s.F_material))
            if dpressure is not None:
                forces += dpressure(s.J_bar)[:, None, None] * g
            out[k] = self._scatter(forces)
        return out

    def shape_forces(self, u: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        r"""∂r/∂X · V at fixed nodal ``u``: the shape derivative of the residual (N/m),
        (n_θ, n_nodes, 3), for design velocities ``V`` = dX/dθ (n_θ, n_nodes, 3) (m/m).

        Moving the reference nodes by ``ε V`` with the nodal displacements held, at each
        quadrature point ``L = Σ_a V_a ⊗ ∇_X N_a`` (the gradient of the velocity field) and

        .. math::

            (∇_X N_a)' = −L^T ∇_X N_a, \quad dV' = \operatorname{tr} L\,dV, \quad
            F' = −(F − I) L, \quad \bar P' = \bar A : F', \quad
            (J F^{-T})' = J\,[(G : F') G − G F'^T G],\; G = F^{-T},

        ``v_e' = Σ_q (J G : F' + J tr L) dV``, ``V_e' = Σ_q tr L dV``,
        ``J̄_e' = (v_e' − J̄_e V_e')/V_e``, ``p_e' = U''(J̄_e) J̄_e'``; then the derivative of
        ``r_e = Σ_q P̄ ∇_X N dV + p_e g_e`` follows term by term. Exact (no differences).
        """
        s = self.state(u)
        g = self._volume_gradients(s)
        return self._shape_forces(s, g, *self._stress_and_tangent_product(s), velocities)

    def stiffness_and_shape_forces(self, u: np.ndarray,
                                   velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`stiffness` and :meth:`shape_forces` at ``u``, sharing the state (and, for laws
        without a compiled chain rule, the material tangent)."""
        s = self.state(u)
        g = self._volume_gradients(s)
        if self._compiled_law:
            derivatives = self._invariant_derivatives(s)
            K = self._element_matrices(s, derivatives=derivatives)
            return K, self._shape_forces(
                s, g, *self._stress_and_tangent_product(s, derivatives=derivatives), velocities)
        A = self.material.isochoric.tangent(s.F_material)
        K = self._element_matrices(s, A)
        return K, self._shape_forces(s, g, *self._stress_and_tangent_product(s, A), velocities)

    def _stress_and_tangent_product(self, s: ElementState, tangent: np.ndarray | None = None,
                                    derivatives: tuple[np.ndarray, np.ndarray] | None = None):
        """``P̄`` (e, q, i, J) and the map ``H ↦ Ā : H`` on (v, e, q, 3, 3) fields, compiled for the
        polynomial family (``derivatives`` = ``W_a``, ``W_ab`` if known); otherwise from the NumPy
        stress and tangent (``tangent`` if known)."""
        if self._compiled_law:
            dW, d2W = derivatives or self._invariant_derivatives(s)
            P = element_kernels.polynomial_stresses(s.F, s.J, dW)
            return P, lambda H: element_kernels.polynomial_tangent_products(s.F, s.J, dW, d2W, H)
        n_el, n_qp = self.dV.shape
        if tangent is None:
            tangent = self.material.isochoric.tangent(s.F_material)
        A = np.ascontiguousarray(tangent.transpose(5, 4, 0, 1, 2, 3)).reshape(n_el, n_qp, 9, 9)
        P = self.material.isochoric.stress(s.F_material).transpose(3, 2, 0, 1)
        return P, lambda H: np.matmul(A, H.reshape(-1, n_el, n_qp, 9, 1)).reshape(H.shape)

    def _shape_forces(self, s: ElementState, g: np.ndarray, P: np.ndarray, tangent_product,
                      velocities: np.ndarray) -> np.ndarray:
        """With ``T = P̄ + p_e J G`` (the integrand of ``r``), the integrand's derivative is
        ``P̄' + p_e (JG)' + T tr L − T Lᵀ`` (the last from ``(∇_X N)'``) plus ``p_e' g_e``;
        ``P̄`` (e, q, i, J) and ``tangent_product(F') = Ā : F'``
        (:func:`fecharac.element_kernels.shape_derivative_forces`)."""
        out = np.zeros((len(velocities), self.n_nodes, 3))
        if not len(velocities):
            return out
        d2U = self.material.volumetric.d2U(s.J_bar)
        P = np.ascontiguousarray(P)
        L, F_d = zip(*(element_kernels.design_velocity_gradients(
            np.ascontiguousarray(V, dtype=float), self.elements, self.grad, s.F)
            for V in velocities))
        P_d = np.ascontiguousarray(tangent_product(np.stack(F_d)))
        for k in range(len(velocities)):
            forces, v_d, V_d = element_kernels.shape_derivative_forces(
                s.F, s.J, self.grad, self.dV, s.pressure, P, L[k], F_d[k], P_d[k])
            J_bar_d = (v_d - s.J_bar * V_d) / self.volume
            out[k] = self._scatter(forces + (d2U * J_bar_d)[:, None, None] * g)
        return out

    def _element_forces(self, s: ElementState,
                        derivatives: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """``r_e[e, a, i] = Σ_q P̄_{iJ} ∂N_a/∂X_J dV + p_e g_e[a, i]``, compiled for the
        polynomial family (``derivatives`` = ``W_a``, ``W_ab`` if known)."""
        if self._compiled_law:
            dW, _ = derivatives or self._invariant_derivatives(s)
            return element_kernels.polynomial_element_forces(s.F, s.J, self.grad, self.dV,
                                                             s.pressure, dW)
        g = self._volume_gradients(s)
        P = self.material.isochoric.stress(s.F_material)                  # (3, 3, q, e)
        return self._stress_forces(P) + s.pressure[:, None, None] * g

    def _stress_forces(self, P: np.ndarray) -> np.ndarray:
        """``Σ_q P_{iJ} ∂N_a/∂X_J dV`` (e, a, i) for a stress field P (3, 3, q, e)."""
        return self._point_forces(P.transpose(3, 2, 0, 1))

    def _point_forces(self, T: np.ndarray) -> np.ndarray:
        """``Σ_q T_{iJ} ∂N_a/∂X_J dV`` (e, a, i) for a field T (e, q, i, J)."""
        n_el, n_qp = self.dV.shape
        per_point = np.matmul(self.grad, T.transpose(0, 1, 3, 2))       # (e, q, a, i)
        forces = np.matmul(self.dV[:, None, :], per_point.reshape(n_el, n_qp, 24))
        return forces.reshape(n_el, 8, 3)

    def _scatter(self, element_forces: np.ndarray) -> np.ndarray:
        r = np.bincount(self.dofs.ravel(), weights=element_forces.ravel(), minlength=self.n_dofs)
        return r.reshape(self.n_nodes, 3)

    def cauchy_von_mises(self, u: np.ndarray) -> np.ndarray:
        """Per-element von Mises stress of the Cauchy stress (Pa), volume-averaged, (n_el,).

        ``σ = P F^T / J``; only its deviator counts, so the pressure term drops out:
        ``σ_vM = sqrt(3/2 dev σ̄ : dev σ̄)`` with ``σ̄ = P̄ F^T / J``.
        """
        s = self.state(u)
        P = self.material.isochoric.stress(s.F_material).transpose(3, 2, 0, 1)   # (e, q, i, J)
        sigma = np.einsum("eqiJ,eqkJ->eqik", P, s.F) / s.J[:, :, None, None]
        dev = sigma - np.trace(sigma, axis1=2, axis2=3)[:, :, None, None] * np.eye(3) / 3.0
        vm = np.sqrt(1.5 * np.einsum("eqik,eqik->eq", dev, dev))
        return np.einsum("eq,eq->e", vm, self.dV) / self.volume
