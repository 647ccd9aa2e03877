r"""Design derivatives of a load case's reaction, by the direct method at each converged state.

At a converged state of a load case the free dofs satisfy ``r_f(u_f, u_p; θ) = 0`` at the
prescribed sleeve motion ``u_p``, and the curve value is a linear functional of the
prescribed-dof forces, ``R = w · r_p`` (:meth:`fecharac.loadcases.BondedBushing.reaction_weights`:
``w = n`` on every sleeve node for a force, ``w = n × R(X − c)`` for a moment about the axis
``n``). For a material constant θ neither ``u_p`` nor ``w`` depends on θ, and

.. math::

    \frac{dR}{dθ} = w·\Big(\frac{∂r_p}{∂θ} + K_{pf}\frac{du_f}{dθ}\Big), \qquad
    K_{ff}\frac{du_f}{dθ} = −\frac{∂r_f}{∂θ},

with ``K = ∂r/∂u`` the condensed tangent of :mod:`fecharac.mixed` at the converged state.
The element pressure and volume ratio were condensed out exactly (``J̄_e = v_e(u)/V_e``,
``p_e = U'(J̄_e; θ)``), so the condensed residual is an ordinary function of ``(u, θ)``:
``∂r/∂θ`` holds ``J̄_e`` fixed and varies ``P̄`` and ``p_e`` only
(:meth:`fecharac.mixed.MixedHex.parameter_forces`), and the element fields' own derivatives
(``dJ̄_e/dθ = g_e·du/dθ / V_e``, ``dp_e/dθ = U'' dJ̄_e/dθ + ∂U'/∂θ``) are carried by ``K``'s
rank-one term. ``K`` is symmetric (a Hessian), so with the adjoint ``K_ff ψ = K_fp w``

.. math::

    \frac{dR}{dθ} = w·\frac{∂r_p}{∂θ} − ψ·\frac{∂r_f}{∂θ}

for all θ at the cost of one linear solve per converged state. The solution of a hyperelastic
path depends on the final sleeve motion only, so these are the exact derivatives of the
discrete curve at every point (to the Newton tolerance of the state; no re-solve of the path).

Dimensions. For a dimension θ of the bushing the mesh nodes move with the design velocity
``V = dX/dθ`` (:mod:`fecharac.geometry_parameters`), and three more things depend on θ: the
element integrals at fixed nodal ``u`` (``∂r/∂X·V``, :meth:`fecharac.mixed.MixedHex.shape_forces`),
the prescribed sleeve displacement ``u_p = R(X − c) + c + t − X`` (``u_p' = (R − I) V``) and the
moment arm in ``w`` (``w' = n × R V``). With ``s = ∂r/∂X·V + K [0; u_p']``,

.. math::

    \frac{dR}{dθ} = w·s_p − ψ·s_f + w'·r_p .

Rigid intermediate sleeves. With sleeves the unknowns are ``y`` (:mod:`fecharac.rigid`:
``δu_f = P δy``, the reduced residual ``r_y = Pᵀ r_f`` and its Hessian ``K_yy``, ``K_yp = Pᵀ K_fp``),
so the adjoint is ``K_yy ψ_y = K_yp w`` and ``ψ = P ψ_y`` over the free dofs. Where a sleeve's
nodes move with θ (its radii, the length), at a fixed rigid motion of the sleeve its nodes'
displacements change by ``m`` and the moment rows of ``r_y`` by ``e``
(:meth:`fecharac.rigid.RigidSleeves.design_terms`): ``s = ∂r/∂X·V + K [m; u_p']`` and

.. math::

    \frac{dR}{dθ} = w·s_p − ψ·s_f − ψ_y·e + w'·r_p .

Without sleeves ``P = I`` and ``m = e = 0``.

The linear solve. The Newton iteration factorised ``K_ff`` (``K_yy``) at the iterate *before*
the converged one (``M``); the converged state's tangent is assembled (one assembly, no
factorisation) and ``K_ff ψ = b`` is solved by iterative refinement preconditioned with ``M``,
``ψ ← ψ + M⁻¹(b − K_ff ψ)``, until the update is below :data:`REFINE_TOL` of ``ψ``. ``M``
differs from ``K_ff`` by the last Newton correction, so this takes few sweeps (two to four per
increment on data/bushings/rb1.toml at its default tolerance, measured); if it
does not converge in :data:`MAX_REFINE` sweeps (a state reached by the predictor alone, whose
``M`` is an increment old, may be slow) ``K_ff`` is factorised instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fecharac.geometry_parameters import GeometryParameter
from fecharac.linsolve import factorise
from fecharac.material_parameters import MaterialParameter

if TYPE_CHECKING:
    from fecharac.loadcases import BondedBushing, SleeveMotion

REFINE_TOL = 1e-10
"""Iterative refinement stops when ``‖Δψ‖ ≤ REFINE_TOL ‖ψ‖``."""
MAX_REFINE = 20
"""Refinement sweeps before the converged tangent is factorised instead."""


@dataclass
class ReactionDerivatives:
    """``(λ, u, r, solve) ↦ dR/dθ`` for one load case: the ``differentiate`` of
    :func:`fecharac.newton.solve_path`.

    Parameters
    ----------
    bushing : the bonded bushing.
    motion : the case's sleeve motion; ``amplitude`` its largest value (m or rad), so that the
        state at load factor λ has the motion ``λ · amplitude``.
    parameters : the design parameters θ: material constants and dimensions.

    Attributes
    ----------
    sweeps : refinement sweeps of each state's adjoint solve (0 at λ = 0; −1 where ``K_ff``
        was factorised instead).
    """

    bushing: BondedBushing
    motion: SleeveMotion
    amplitude: float
    parameters: tuple[MaterialParameter | GeometryParameter, ...]
    sweeps: list = field(default_factory=list)

    def __call__(self, lam: float, u: np.ndarray, r: np.ndarray, solve) -> np.ndarray:
        """``dR/dθ`` (N or N·m per unit of θ), (n_θ,), at the converged state ``u`` (n_nodes, 3).

        At ``u = 0`` the residual vanishes for every θ and stays the solution: the
        derivatives are zero.
        """
        if not np.any(u):
            self.sweeps.append(0)
            return np.zeros(len(self.parameters))
        model, assembler = self.bushing.model, self.bushing.assembler
        amplitude = lam * self.amplitude
        w = self.bushing.reaction_weights(self.motion, amplitude)
        geometric = [k for k, p in enumerate(self.parameters) if isinstance(p, GeometryParameter)]
        partial = np.zeros((len(self.parameters), model.n_dofs))
        if geometric:
            element_matrices, shape = model.stiffness_and_shape_forces(
                u, np.stack([self.parameters[k].velocity for k in geometric]))
            partial[geometric] = shape.reshape(len(geometric), -1)
        else:
            element_matrices = model.stiffness(u)
        unknowns, flat_u, flat_r = self.bushing.unknowns, u.ravel(), r.ravel()
        kyy, kyp = unknowns.tangent(*assembler.matrices(element_matrices), flat_u, flat_r)
        reduced = self._adjoint(kyy, solve, kyp @ w)
        adjoint = unknowns.expand(flat_u, reduced)
        explicit = np.zeros(len(self.parameters))
        material = [k for k, p in enumerate(self.parameters) if isinstance(p, MaterialParameter)]
        if material:
            partial[material] = model.parameter_forces(u, [
                (self.parameters[k].dstress, self.parameters[k].dpressure)
                for k in material]).reshape(len(material), -1)
        if geometric:
            for k in geometric:
                du, dw = self.bushing.design_velocity_terms(self.motion, amplitude,
                                                            self.parameters[k].velocity)
                sleeves, moments = unknowns.design_terms(flat_u, flat_r, self.parameters[k].velocity)
                motion = np.zeros(model.n_dofs)
                motion[assembler.prescribed] = du
                motion[assembler.free] = sleeves
                partial[k] += _element_product(element_matrices, model.dofs, motion)
                explicit[k] = dw @ flat_r[assembler.prescribed] - reduced @ moments
        return (partial[:, assembler.prescribed] @ w - partial[:, assembler.free] @ adjoint
                + explicit)

    def _adjoint(self, kff, precondition, b: np.ndarray) -> np.ndarray:
        x = precondition(b)
        for sweep in range(1, MAX_REFINE + 1):
            dx = precondition(b - kff @ x)
            x += dx
            if np.linalg.norm(dx) <= REFINE_TOL * np.linalg.norm(x):
                self.sweeps.append(sweep)
                return x
        self.sweeps.append(-1)
        return factorise(kff)(b)


def _element_product(element_matrices: np.ndarray, dofs: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``K v`` (n_dofs,) from the element matrices (n_el, 24, 24) and dof table (n_el, 24)."""
    products = np.einsum("eab,eb->ea", element_matrices, v[dofs])
    return np.bincount(dofs.ravel(), weights=products.ravel(), minlength=v.size)
