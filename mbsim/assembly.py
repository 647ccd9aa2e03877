"""Kinematic assembly: positions onto ``Φ(q, t) = 0`` and velocities onto ``Φ_q u = ν``.

Positions: Newton with least-norm steps in the body coordinates ``(δr, δπ')``,
``Δx = −Φ_q⁺ Φ`` (SVD pseudo-inverse; ``δπ'`` applied as a finite rotation ``p ⊗ exp(δπ')``).
Velocities: the correction with least kinetic-energy change,
``Δu = −M⁻¹ Φ_qᵀ (Φ_q M⁻¹ Φ_qᵀ)⁻¹ (Φ_q u − ν)``. Only the independent joint equations take part
(redundant ones were removed when the model was built, :mod:`mbsim.redundancy`). Constraints
that cannot be satisfied, and equations that become dependent at the assembled configuration
(a singular configuration, e.g. a linkage at a dead point), are errors naming the joint.
"""

from __future__ import annotations

import numpy as np

from mbsim import redundancy, rotations
from mbsim.dynamics import Equations, equations
from mbsim.model import Model
from mbsim.state import State, kinematics
from mbsim.step_frames import displace


class AssemblyError(ValueError):
    """Constraints that cannot be satisfied or are dependent where assembled; names the joint."""


def row_names(eq: Equations) -> list[str]:
    """Joint name of every constraint row of ``eq``."""
    return [r.joint for r in eq.rows]


def correct_positions(eq: Equations, q: np.ndarray, t: float, tol: float = 1e-12,
                      max_iter: int = 50) -> np.ndarray:
    """Newton on Φ from ``q`` (n, 7); returns assembled positions or raises AssemblyError."""
    q = q.copy()
    q[:, 3:] = rotations.normalize(q[:, 3:])
    zero_u = np.zeros((eq.n, 6))
    if eq.nc == 0:
        return q
    best = np.inf
    for _ in range(max_iter):
        c = eq.constraints(kinematics(q, zero_u), t)
        res = np.max(np.abs(c.phi))
        if res <= tol:
            return q
        if res > 10 * best and best < np.inf:
            break
        best = min(best, res)
        dx = -np.linalg.lstsq(c.jac, c.phi, rcond=1e-12)[0].reshape(eq.n, 6)     # LAPACK gelsd
        q = displace(q, dx)
    c = eq.constraints(kinematics(q, zero_u), t)
    k = int(np.argmax(np.abs(c.phi)))
    raise AssemblyError(f"joint {row_names(eq)[k]!r}: constraints cannot be satisfied "
                        f"(residual {abs(c.phi[k]):.3g} after {max_iter} Newton iterations)")


def check_independent(eq: Equations, q: np.ndarray, t: float) -> None:
    """Raise AssemblyError naming a joint whose equations depend on the others at ``q``
    (tolerance :data:`mbsim.redundancy.TOLERANCE`, as when the model was built)."""
    if eq.nc == 0:
        return
    jac = eq.constraints(kinematics(q, np.zeros((eq.n, 6))), t).jac
    bad = redundancy.dependent(jac, redundancy.drivers_last(eq.rows))
    rows = [eq.rows[k] for k in bad]
    driver = next((r for r in rows if r.driven), None)
    if driver is not None:
        raise AssemblyError(f"joint {driver.joint!r}: the driver's equation ({driver.meaning}) "
                            f"depends on the other joints: it drives a coordinate they already fix")
    if rows:
        raise AssemblyError(f"joint {rows[0].joint!r}: joint equations dependent at the assembled "
                            f"configuration (rank {eq.nc - bad.size} of {eq.nc}; "
                            f"{redundancy.listing(rows)}): a singular configuration")


def check_removed(eq: Equations, q: np.ndarray, t: float, tol: float = 1e-9) -> None:
    """Raise AssemblyError naming a joint whose equation removed as redundant is violated by
    more than ``tol`` at ``q``: redundant equations must be consistent with the others."""
    if not eq.model.removed_constraints:
        return
    phi = np.abs(eq.removed_residuals(q, t))
    k = int(np.argmax(phi))
    if phi[k] > tol:
        row = eq.model.removed_constraints[k]
        raise AssemblyError(f"joint {row.joint!r}: constraints cannot be satisfied (equation "
                            f"{row.index} ({row.meaning}), removed as redundant, has residual "
                            f"{phi[k]:.3g} where the others hold: inconsistent joints)")


def correct_velocities(eq: Equations, q: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    """Least kinetic-energy change ``u`` satisfying ``Φ_q u = ν``."""
    if eq.nc == 0:
        return u.copy()
    c = eq.constraints(kinematics(q, u), t)
    jm = eq.inverse_mass_times(c.jac.reshape(eq.nc, eq.n, 6)).reshape(eq.nc, -1)
    lam = np.linalg.solve(jm @ c.jac.T, c.jac @ u.ravel() - c.nu)
    return u - (jm.T @ lam).reshape(eq.n, 6)


def assemble(model: Model, state: State | None = None, tol: float = 1e-12) -> State:
    """Consistent initial state: positions (Newton), independence of the equations and
    consistency of the removed redundant ones, velocities."""
    eq = equations(model)
    if state is None:
        state = State(0.0, model.q0.copy(), model.u0.copy())
    q = correct_positions(eq, state.q, state.t, tol)
    check_independent(eq, q, state.t)
    check_removed(eq, q, state.t)
    return State(state.t, q, correct_velocities(eq, q, state.u, state.t))
