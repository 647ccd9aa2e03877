"""Static equilibrium: positions at which all forces balance with the constraint reactions.

Unknowns: body positions (updated through ``(δr, δπ')``) and multipliers ``λ``; residual

    R = [ g(q, u) − Φ_qᵀ λ ;  Φ(q, t) ] = 0

with the velocities ``u`` held as given (zero by default: the rest state; a vehicle at speed holds
its forward velocity and wheel spins). Newton with the Jacobian ``[[K, −Φ_qᵀ], [Φ_q, 0]]``, ``K``
by central finite differences of ``g − Φ_qᵀ λ`` in ``(δr, δπ')`` (all displaced states evaluated
as one batch).

``fixed`` coordinates (indices into the flat ``(n, 6)`` displacement) are held by extra rows
``E δx = 0``: the neutral directions of a free-standing system (a car's x, y, yaw and wheel spins),
which have no stiffness and would otherwise wander. This is exact when the loads have no
resultant in those directions; what is left there is reported as ``fixed_residual``.

The step solves the KKT system after Ruiz equilibration (rows and columns scaled to unit largest
entry, so N/m, N m/rad and the dimensionless constraint rows weigh alike; a model mixing 10² and
10⁹ N/m is then well conditioned) in the least-squares sense (remaining neutral directions, e.g.
a free link spin, are left unchanged). A non-monotone backtracking line search works on
``max|g − Φ_qᵀλ| + k max|Φ|`` (``k`` the largest stiffness entry, so both parts are forces; a full
step may raise it up to 100× the best value, up to three times in a row, as Newton often does
far from the root). If Newton does not converge, damped dynamic relaxation (integrate, zero the
velocities, repeat; rest states only) brings the system near equilibrium and Newton is tried again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbsim.assembly import assemble
from mbsim.dynamics import Equations, as_equations
from mbsim.integrate import simulate
from mbsim.model import Model
from mbsim.state import State, kinematics
from mbsim.step_frames import displace
from mbsim.threads import single_threaded


class EquilibriumError(RuntimeError):
    """Static equilibrium not found."""


@dataclass(frozen=True)
class Equilibrium:
    """Result: the equilibrium ``state``, multipliers ``lam``, largest force residual of the free
    coordinates (N, N·m), largest residual left in the ``fixed`` ones (their reactions: ~0 when
    the loads are balanced), Newton iterations, and whether dynamic relaxation was needed."""

    state: State
    lam: np.ndarray
    residual: float
    fixed_residual: float
    iterations: int
    relaxed: bool


PHI_TOL = 1e-10
"""Largest position-constraint residual accepted at equilibrium (m or dimensionless)."""


def _residual(eq, q, u, lam, t):
    """``g − Φ_qᵀλ`` (..., 6n), Φ and Φ_q at positions ``q`` (..., n, 7) (a batch allowed)."""
    kin = kinematics(q, np.broadcast_to(u, q.shape[:-1] + (6,)))
    g = eq.generalized_forces(kin, t)
    g = g.reshape(g.shape[:-2] + (-1,))
    if eq.nc == 0:
        return g, np.zeros(q.shape[:-2] + (0,)), None
    c = eq.constraints(kin, t)
    return g - (np.swapaxes(c.jac, -1, -2) @ lam[:, None])[..., 0], c.phi, c.jac


def _stiffness(eq, q, u, lam, t, h=1e-7, chunk=64):
    """``K = ∂(g − Φ_qᵀλ)/∂(δr, δπ')`` by central differences, the displaced states in batches."""
    n = eq.n
    cols = np.arange(6 * n)
    shifts = np.zeros((6 * n, 2, 6 * n))
    shifts[cols, 0, cols], shifts[cols, 1, cols] = h, -h
    shifts = shifts.reshape(12 * n, n, 6)
    states = displace(q, shifts)
    res = np.concatenate([_residual(eq, states[lo:lo + chunk], u, lam, t)[0]
                          for lo in range(0, states.shape[0], chunk)])
    return ((res[0::2] - res[1::2]) / (2 * h)).T


def _equilibrate(a, sweeps=8):
    """Ruiz scaling ``D_r A D_c`` with rows and columns of unit largest entry; returns the scaled
    matrix and ``(d_r, d_c)``."""
    dr, dc = np.ones(a.shape[0]), np.ones(a.shape[1])
    for _ in range(sweeps):
        s = dr[:, None] * a * dc[None, :]
        r = np.sqrt(np.max(np.abs(s), axis=1))
        c = np.sqrt(np.max(np.abs(s), axis=0))
        dr /= np.where(r > 0, r, 1.0)
        dc /= np.where(c > 0, c, 1.0)
    return dr[:, None] * a * dc[None, :], (dr, dc)


def _newton(eq, q, u, t, fixed, force_tol, max_iter):
    n, nc = eq.n, eq.nc
    _, lam = eq.accelerations(q, u, t, stabilize=False) if nc else (None, np.zeros(0))
    free = np.ones(6 * n, dtype=bool)
    free[fixed] = False
    nf = len(fixed)
    pin = np.zeros((nf, 6 * n))
    pin[np.arange(nf), fixed] = 1.0
    best, grew = np.inf, 0
    for it in range(max_iter):
        rf, phi, jac = _residual(eq, q, u, lam, t)
        if np.max(np.abs(rf[free])) < force_tol and np.max(np.abs(phi), initial=0.0) < PHI_TOL:
            return q, lam, rf, free, it
        k = _stiffness(eq, q, u, lam, t)
        jac = np.zeros((0, 6 * n)) if jac is None else jac
        kkt = np.block([[k, -jac.T, pin.T], [jac, np.zeros((nc, nc + nf))],
                        [pin, np.zeros((nf, nc + nf))]])
        scaled, (dr, dc) = _equilibrate(kkt)
        rhs = -np.concatenate([rf, phi, np.zeros(nf)])
        step = dc * np.linalg.lstsq(scaled, dr * rhs, rcond=-1)[0]     # gelsd, cut-off: round-off
        dx, dlam = step[: 6 * n].reshape(n, 6), step[6 * n: 6 * n + nc]
        stiffness = max(np.max(np.abs(k)), 1.0)      # N/m: weighs Φ (m, rad) against forces
        norm = np.max(np.abs(rf[free])) + stiffness * np.max(np.abs(phi), initial=0.0)
        best = min(best, norm)
        alpha = 1.0
        while alpha > 1e-4:
            q_new, lam_new = displace(q, alpha * dx), lam + alpha * dlam
            rf2, phi2, _ = _residual(eq, q_new, u, lam_new, t)
            merit = np.max(np.abs(rf2[free])) + stiffness * np.max(np.abs(phi2), initial=0.0)
            # non-monotone (watchdog): full steps while the merit stays within 100× the best
            # value and has not grown three times in a row; otherwise backtrack
            if merit < norm or (alpha == 1.0 and merit < 100.0 * best and grew < 3):
                grew = grew + 1 if merit >= norm else 0
                break
            alpha *= 0.5
        else:
            grew = 0
        q, lam = q_new, lam_new
    worst = int(np.argmax(np.where(free, np.abs(rf), 0.0)))
    raise EquilibriumError(f"Newton did not converge in {max_iter} iterations (force residual "
                           f"{np.max(np.abs(rf[free])):.3g} at body {eq.model.body_names[worst // 6]!r} "
                           f"coordinate {worst % 6}, constraints {np.max(np.abs(phi), initial=0.0):.3g})")


def _relax(eq, state, rounds=20, window=0.2):
    for _ in range(rounds):
        res = simulate(eq, state.t + window, window, state=state, rtol=1e-6, atol=1e-8)
        if not res.success:
            raise EquilibriumError(f"dynamic relaxation failed: {res.message}")
        state = res.final.with_(u=np.zeros_like(res.final.u), t=state.t)
    return state


@single_threaded
def static_equilibrium(system: Model | Equations, state: State | None = None, *, fixed=(),
                       force_tol: float | None = None, max_iter: int = 30,
                       relax: bool = True) -> Equilibrium:
    """Equilibrium near ``state`` (default: the assembled initial state with zero velocities) of
    a model, or of its equations at their parameter values (:meth:`mbsim.dynamics.Equations.
    with_parameters`: another p, the same built model).

    ``fixed``: indices into the flat ``(n, 6)`` displacement ``(δr, δπ')`` held at zero (module
    docstring). ``force_tol`` (N, N·m) defaults to 1e-9 × the largest body weight (and at least
    1e-9). Velocities of ``state`` are held fixed (pass zeros for the rest state); dynamic
    relaxation (``relax``) is only tried from rest.
    """
    eq = as_equations(system)
    model = eq.model
    if state is None:
        state = State(0.0, model.q0.copy(), np.zeros_like(model.u0))
    state = assemble(model, state)
    fixed = np.asarray(fixed, dtype=int).reshape(-1)
    if force_tol is None:
        force_tol = max(1e-9, 1e-9 * float(np.max(model.masses)) * float(np.linalg.norm(model.gravity)))
    try:
        q, lam, rf, free, it = _newton(eq, state.q, state.u, state.t, fixed, force_tol, max_iter)
        relaxed = False
    except EquilibriumError:
        if not relax or np.any(state.u):
            raise
        start = _relax(eq, state)
        q, lam, rf, free, it = _newton(eq, start.q, state.u, state.t, fixed, force_tol, max_iter)
        relaxed = True
    return Equilibrium(State(state.t, q, state.u.copy()), lam, float(np.max(np.abs(rf[free]))),
                       float(np.max(np.abs(rf[~free]), initial=0.0)), it, relaxed)
