r"""Newton–Raphson with load stepping and automatic cut-back, for prescribed-displacement paths.

The only loading is a prescribed motion of some dofs, ``u_p = û_p(λ)`` for a load factor
``λ ∈ [0, 1]``; the free dofs ``u_f`` solve ``r_f(u_f, u_p) = 0``.

Increment ``λ_n → λ_{n+1}``:

1. Predictor: the linearised response to the increment of the prescribed motion,

   .. math::

       K_{ff} Δu_f = −\big(r_f + K_{fp}\,[û_p(λ_{n+1}) − û_p(λ_n)]\big),

   with the factorised tangent of the last Newton iteration of increment ``n`` (at the state
   just before the converged one: a start value only, so reusing it costs one triangular solve
   instead of an assembly and a factorisation).
2. Newton corrections at fixed ``u_p``: evaluate ``r_f`` (cheap, no tangent); stop when
   ``‖r_f‖₂ ≤ max(rtol ‖r_p‖₂, atol)`` (``r_p`` the reactions, N); else assemble the
   consistent tangent, factorise ``K_ff`` and solve ``K_ff Δu_f = −r_f``.

With rigid intermediate sleeves the unknowns are the free dofs reduced by each sleeve's rigid
motion, ``y`` with ``δu_f = P δy`` (:mod:`fecharac.rigid`): ``r_f``, ``K_ff``, ``K_fp`` above then
stand for ``r_y``, ``K_yy`` and ``K_yp``, and the update of ``u_f`` moves each sleeve exactly
rigidly.

``K_ff`` is factorised by one :class:`fecharac.linsolve.Factoriser` per path (MKL PARDISO where
installed, analysing the fixed sparsity pattern once; else SuperLU).

Cut-back: an increment that does not converge in ``max_iterations`` corrections, meets an
inverted element or a non-finite residual, or whose tangent cannot be factorised, restarts from
the last converged state with half the load step, at most ``max_cutbacks`` times in a row;
after a converged increment the step doubles again up to the nominal ``1/steps``. The nominal
levels ``k/steps`` are always hit, so curves with and without cut-backs share their points. A
path that gives up keeps every converged increment in its :class:`PathResult`; so does one that
``stop`` ends at a converged state that is not physical (that state is left out).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from fecharac.assembly import PartitionedAssembler
from fecharac.linsolve import Factoriser, SingularTangent
from fecharac.mixed import InvertedElementError, MixedHex
from fecharac.rigid import FreeDofs, RigidSleeves


@dataclass(frozen=True)
class NewtonOptions:
    """Tolerances and limits of the Newton iteration (the optional ``[solver]`` table).

    Parameters
    ----------
    rtol : relative tolerance on ``‖r_f‖ / ‖r_p‖`` (free-dof residual over reaction norm). The
        default 1e-5 changed the bushing curves by < 1e-6 relative against 1e-11 (measured), and
        lies far above the round-off floor of the residual (~1e-14 ‖r_p‖).
    atol : absolute tolerance on ``‖r_f‖`` (N), used when the reactions are tiny.
    max_iterations : Newton corrections allowed per increment (after the predictor).
    max_cutbacks : successive halvings of one increment before the path gives up.
    """

    rtol: float = 1e-5
    atol: float = 1e-9
    max_iterations: int = 12
    max_cutbacks: int = 6

    def __post_init__(self):
        for name in ("rtol", "atol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        if not (isinstance(self.max_cutbacks, int) and self.max_cutbacks >= 0):
            raise ValueError(f"max_cutbacks must be an integer >= 0, got {self.max_cutbacks!r}")


@dataclass(frozen=True)
class PathResult:
    """Outcome of a load path, in the manner of ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    success : whether ``λ = 1`` was reached.
    message : what happened; on failure the increment, load factors and residual.
    load_factors : ``λ`` of every converged state, from 0, (n_inc + 1,).
    iterations : Newton corrections (tangent assemblies and factorisations) of each converged
        increment, (n_inc,).
    residuals : per converged increment, ``‖r_f‖`` (N) after the predictor and after each
        correction (``iterations + 1`` values; the last one met the tolerance).
    observations : ``observe(λ, u, r)`` at each converged state, (n_inc + 1, ...).
    u : nodal displacements of the last converged state (n_nodes, 3) (m).
    cutbacks : number of increments that were halved.
    n_residuals, n_assemblies, n_solves : counts of residual evaluations, tangent assemblies
        (element matrices and sparse scatter) and linear solves (factorisations; the predictor's
        triangular solves are not counted).
    t_residual, t_assembly, t_solve : their total wall times (s).
    derivatives : ``differentiate(λ, u, r, solve)`` at each converged state, (n_inc + 1, ...),
        if :func:`solve_path` was given ``differentiate``; else ``None``.
    stopped : True if ``stop`` ended the path at a converged state that is not physical
        (``message`` says why), False if it reached the full load or an increment failed.
    """

    success: bool
    message: str
    load_factors: np.ndarray
    iterations: np.ndarray
    residuals: tuple
    observations: np.ndarray
    u: np.ndarray
    cutbacks: int
    n_residuals: int
    n_assemblies: int
    n_solves: int
    t_residual: float
    t_assembly: float
    t_solve: float
    derivatives: np.ndarray | None = None
    stopped: bool = False


class _IncrementFailed(Exception):
    def __init__(self, reason: str, residual: float):
        super().__init__(reason)
        self.reason, self.residual = reason, residual


@dataclass(frozen=True)
class _Converged:
    """A converged state and the linearisation kept for the next predictor."""

    u: np.ndarray          # (n_dofs,)
    r: np.ndarray          # (n_dofs,) residual, reactions at the prescribed dofs
    solve: Callable        # K_ff⁻¹ of the last factorised tangent
    kfp: object            # K_fp of the same tangent


@dataclass
class _Counters:
    n_residuals: int = 0
    n_assemblies: int = 0
    n_solves: int = 0
    t_residual: float = 0.0
    t_assembly: float = 0.0
    t_solve: float = 0.0


def solve_path(model: MixedHex, assembler: PartitionedAssembler,
               prescribed: Callable[[float], np.ndarray], steps: int,
               observe: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
               options: NewtonOptions = NewtonOptions(),
               on_increment: Callable[[float, int, float], None] | None = None,
               differentiate: Callable | None = None,
               unknowns: FreeDofs | RigidSleeves | None = None,
               stop: Callable[[float, np.ndarray], str | None] | None = None) -> PathResult:
    """Follow ``u_p = prescribed(λ)`` from ``λ = 0`` to 1 in ``steps`` nominal increments.

    Parameters
    ----------
    model : the condensed mixed element model.
    assembler : free/prescribed split and sparsity patterns of ``model``'s dofs.
    prescribed : ``λ ↦ û_p(λ)``, values of ``assembler.prescribed`` dofs (m); ``û_p(0) = 0``.
    steps : number of nominal increments.
    observe : ``(λ, u, r) ↦`` quantity recorded at each converged state (``u`` (n_nodes, 3),
        ``r`` nodal residual forces (n_nodes, 3) in N, whose prescribed entries are reactions).
    options : tolerances and limits.
    on_increment : called after each converged increment with ``(λ, iterations, ‖r_f‖)``.
    differentiate : ``(λ, u, r, solve) ↦`` quantity recorded at each converged state, with
        ``u``, ``r`` as for ``observe`` and ``solve`` the K_ff⁻¹ of the last factorised tangent
        (at the converged state for λ = 0, else at the Newton iterate before it; a
        preconditioner for the converged state's own tangent, see
        :mod:`fecharac.derivatives`).
    unknowns : the reduction of the free dofs to the unknowns (:mod:`fecharac.rigid`); default
        every free dof of ``assembler``.
    stop : ``(λ, u) ↦`` None, or why the state just converged at ``λ`` (``u`` (n_nodes, 3), m)
        is not physical: the path then ends before it (not recorded, ``success`` False, the
        reason as ``message``), e.g. void faces that touch (:mod:`fecharac.void_closure`).
    """
    unknowns = FreeDofs(assembler.free) if unknowns is None else unknowns
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    counters = _Counters()
    factorise = Factoriser()
    u = np.zeros(model.n_dofs)
    r = _residual(model, u, counters)
    kff, kfp = _tangent(model, assembler, unknowns, u, r, counters)
    state = _Converged(u, r, _factorise(factorise, kff, counters, 0.0), kfp)
    lam, nominal = 0.0, 1.0 / steps
    step, halvings, cutbacks = nominal, 0, 0
    load_factors, iterations, residuals = [0.0], [], []
    observations = [observe(0.0, u.reshape(-1, 3), r.reshape(-1, 3))]
    derivatives = [] if differentiate is None else [
        differentiate(0.0, u.reshape(-1, 3), r.reshape(-1, 3), state.solve)]
    message, stopped = "converged to the full load", False
    while lam < 1.0:
        next_level = min(1.0, (np.floor(lam / nominal + 1e-9) + 1.0) * nominal)
        target = min(lam + step, next_level)
        if next_level - target < 1e-9 * nominal:
            target = next_level
        try:
            state_new, history = _increment(model, assembler, state, prescribed(lam),
                                            prescribed(target), options, counters, factorise,
                                            unknowns)
        except _IncrementFailed as fail:
            if halvings >= options.max_cutbacks:
                message = (f"increment {len(load_factors)} from load factor {lam:.6g} to "
                           f"{target:.6g} failed after {halvings} cut-backs: {fail.reason} "
                           f"(residual {fail.residual:.3e} N)")
                break
            halvings += 1
            cutbacks += 1
            step = 0.5 * (target - lam)
            continue
        reason = None if stop is None else stop(float(target), state_new.u.reshape(-1, 3))
        if reason is not None:
            message, stopped = reason, True
            break
        state, lam = state_new, float(target)
        halvings = 0
        step = min(2.0 * step, nominal)
        load_factors.append(lam)
        iterations.append(len(history) - 1)
        residuals.append(tuple(history))
        observations.append(observe(lam, state.u.reshape(-1, 3), state.r.reshape(-1, 3)))
        if differentiate is not None:
            derivatives.append(differentiate(lam, state.u.reshape(-1, 3),
                                             state.r.reshape(-1, 3), state.solve))
        if on_increment is not None:
            on_increment(lam, len(history) - 1, history[-1])
    return PathResult(bool(lam >= 1.0), message, np.array(load_factors),
                      np.array(iterations, dtype=int), tuple(residuals), np.array(observations),
                      state.u.reshape(-1, 3).copy(), cutbacks, counters.n_residuals,
                      counters.n_assemblies, counters.n_solves, counters.t_residual,
                      counters.t_assembly, counters.t_solve,
                      None if differentiate is None else np.array(derivatives), stopped)


def _residual(model, u, counters):
    t0 = time.perf_counter()
    try:
        return model.residual(u.reshape(-1, 3)).ravel()
    finally:
        counters.n_residuals += 1
        counters.t_residual += time.perf_counter() - t0


def _tangent(model, assembler, unknowns, u, r, counters):
    t0 = time.perf_counter()
    kff, kfp = unknowns.tangent(*assembler.matrices(model.stiffness(u.reshape(-1, 3))), u, r)
    counters.n_assemblies += 1
    counters.t_assembly += time.perf_counter() - t0
    return kff, kfp


def _factorise(factorise, kff, counters, residual_norm):
    t0 = time.perf_counter()
    try:
        return factorise(kff)
    except SingularTangent as exc:
        raise _IncrementFailed(f"tangent not factorisable ({exc})", residual_norm) from None
    finally:
        counters.n_solves += 1
        counters.t_solve += time.perf_counter() - t0


def _increment(model, assembler, state: _Converged, up_old, up_new, options, counters,
               factorise, unknowns):
    """One increment from a converged state; return the new one and ``‖r_f‖`` history."""
    presc = assembler.prescribed
    u = state.u
    solve, kfp = state.solve, state.kfp
    rf = unknowns.residual(state.u, state.r)
    rhs = -(rf + kfp @ (up_new - up_old))
    history = []
    norm = float(np.linalg.norm(rf))
    for _ in range(options.max_iterations + 1):
        du = solve(rhs)
        if not np.all(np.isfinite(du)):
            raise _IncrementFailed("non-finite Newton correction", norm)
        u = unknowns.advance(u, du)
        u[presc] = up_new
        try:
            r = _residual(model, u, counters)
        except InvertedElementError as exc:
            raise _IncrementFailed(str(exc), norm) from None
        rf = unknowns.residual(u, r)
        norm = float(np.linalg.norm(rf))
        history.append(norm)
        if not np.isfinite(norm):
            raise _IncrementFailed("non-finite residual", norm)
        if norm <= max(options.rtol * float(np.linalg.norm(r[presc])), options.atol):
            return _Converged(u, r, solve, kfp), history
        if len(history) > options.max_iterations:
            break
        kff, kfp = _tangent(model, assembler, unknowns, u, r, counters)
        solve = _factorise(factorise, kff, counters, norm)
        rhs = -rf
    raise _IncrementFailed(f"no convergence in {options.max_iterations} iterations", norm)
