"""Direct differentiation of a radau5 run with respect to model parameters (staggered direct
method, as CVODES's).

What is computed. For each parameter ``p`` the sensitivity ``S = ∂y/∂ln p`` of the continuous
solution, to within the integration tolerance: the variational equations

    ξ̇ = (η_r, η_ω + ω × ξ_φ),   η̇ = ∂V̇/∂(q, v) · (ξ, η) + ∂V̇/∂ln p,

(``ξ = (δr, δφ)``: global position change and global rotation vector, ``p → exp(δφ) ⊗ p``;
``η = (δṙ, δω)``: global velocities; each (k, n, 6) for k parameters) are collocated with the
same Radau IIA formula on the run's own steps and stage states. The sensitivities take no part
in the error control: the run, its steps and its results are exactly those without them, and S
carries the discretisation error of those steps (order 5 like the states; measured against
central differences on the frozen step sequence in the tests).

Per step, the linear stage equations ``S_i = S_0 + h Σ_j a_ij (𝒜(Z_j) S_j + b_j)`` are iterated
against ``I − h A ⊗ 𝒜_0`` (real and complex factorised systems as in the radau5 Newton, from the
latest Jacobian: the states', with their factorisations, or the sensitivities' own, re-evaluated
after a slow step, :meth:`SensitivityReplay._factors`; a step whose iteration
does not converge, or diverges, is retried without the secant step below, then once with a
Jacobian at that step) until the error
left, estimated from the contraction rate, is below ``0.05 rtol`` of each parameter's own S (as
the states' Newton iteration, :data:`TOLERANCE_FACTOR`; a parameter whose sensitivities are
small beside the others' is converged as closely, relative to its own, and leaves the batch
when it is), starting from the previous step's polynomial; after each update the parameters
still iterating are moved to the iterate predicted by the secant pairs of the last iterations of
all of them (Anderson mixing, :data:`SECANT_PAIRS`: the equations are linear and share one
iteration operator). The kinematic rows are exact;
``∂V̇/∂(q, v) · (ξ, η)`` are
difference quotients of the compiled model along each sensitivity (relative step 1e-7, all
parameters and stages in one batch); ``∂V̇/∂ln p`` comes from a :class:`SensitivityParameters`. After
the step the sensitivities are mapped through the derivative of the constraint projection
(:meth:`mbsim.dynamics.Equations.projection_derivative`), so they satisfy the linearised
position and velocity constraints. Between steps they follow the collocation polynomial (the
dense output).

The sensitivities read nothing of the run but its accepted steps: a
:class:`SensitivityReplay` carries them over each step's record
(:class:`mbsim.sensitivity_runs.StepRecord`), in the run's process or in a helper process
pipelined with it (:mod:`mbsim.sensitivity_runs`), with the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mbsim import rotations
from mbsim.dynamics import SINGULAR, Equations, SingularConstraints
from mbsim.integrate import outputs_reached
from mbsim.kernels.fused import projected_sensitivities
from mbsim.kernels.newton import (secant_step, sensitivity_moves, sensitivity_prediction,
                                  sensitivity_residuals, sensitivity_solve, sensitivity_update)
from mbsim.lapack import addresses, getrs
from mbsim.radau import A, ALPHA_BETA, C, GAMMA, T, TI, VANDER_INV, RadauStepper
from mbsim.results import column_table
from mbsim.step_frames import compose, to_body, to_global
from mbsim.threads import single_threaded

JVP_STEP = 1e-7
"""Relative step of the difference quotients of the accelerations (states of unit size move by
this)."""
JOINT_FLOOR = 1e-2
"""Below this largest sensitivity entry a parameter's output quotients are taken apart
(:func:`column_sensitivities`): the joint quotient's step moves the states by ``JVP_STEP`` times
the entry, so its round-off (the model's, ~1e-12 of an acceleration here) grows as the entry
shrinks (rear.angular, 3e-4: 2 % of its a_z sensitivity; front.angular, 1.5e-2: 0.1 %)."""
PARAMETER_STEP = 1e-6
"""Step in ``ln p`` (or ``p`` where its value is zero) of the output columns' difference
quotients in each parameter, states held (:func:`column_sensitivities`)."""
SOLVE_TOLERANCE = 1e-9
TOLERANCE_FACTOR = 0.05
"""Stage sensitivities are converged when the error left, estimated from the last increment
and the contraction rate (``η |δ|``, ``η = ρ/(1 − ρ)``, as the states' Newton iteration and
RADAU5 do), is below the larger of ``SOLVE_TOLERANCE`` and ``TOLERANCE_FACTOR × rtol`` of
them (the states' own criterion, :attr:`mbsim.stepper.LocalStepper.kappa` = 0.05 of the tolerance;
measured on the 90 km/h ride with the 7 groups: 9 % less time than at 0.01, the same agreement
with central differences to three digits, the discretisation error being the larger), """
NOISE_FLOOR = 1e-5
"""or below this fraction and no longer halving: the residual has reached the round-off of the
difference quotients (about 1e-6 of the sensitivity in the vehicle, whose spinning wheels
set the step)."""
SIZE_FLOOR = 1e-6
"""A parameter's stage sensitivities converge against the larger of their own largest entry
and this fraction of the largest entry of all parameters' (one whose sensitivities are zero, or
round-off beside the others', is converged to that precision)."""
SOLVE_ITERATIONS = 30
"""Most iterations of one attempt at a step's stage sensitivities."""
SECANT_FLOOR = 10 * NOISE_FLOOR
"""Below this change a parameter neither gives secant pairs nor takes the secant step
(:func:`mbsim.kernels.newton.secant_step`): its updates are then mostly round-off."""
SECANT_PAIRS = 7
"""Secant pairs the stage iteration keeps (:func:`mbsim.kernels.newton.secant_step`; 0: plain
iteration). On the 90 km/h ride with the seven groups (t ≤ 2 s): 49 819 model evaluations
against 55 309 without (most of the saving in Jacobians: 73 instead of 103, the slow steps that
call for them being fewer; before :data:`SECANT_FLOOR`, in a first version outside the compiled
loop, 4 / 7 / 10 pairs gave 50 758 / 49 474 / 49 117), the same agreement with central
differences at rtol 1e-4 and 1e-3 (``benchmarks/sensitivity.py``). A step whose iteration with
the secant step does not converge is solved again without it, then, as before, with a Jacobian
at that step. In ``make pipeline``'s rides with 14 parameters (seven of them law directions) at
rtol 1e-4 and 1e-5, where the iteration tolerance lies below :data:`NOISE_FLOOR`, the secant
step failed in 77 of 14 338 steps while it took pairs of any size, and in 5 with
:data:`SECANT_FLOOR` (the 7-group ride: 8.744 against 8.732 G instructions to t = 1.5 s)."""
REFRESH_PAYBACK = 7.0
"""A step whose sensitivity solve takes more than ``2 + round(J / (REFRESH_PAYBACK (k + 1)))``
iterations (:func:`refresh_after`) makes the next step re-evaluate the sensitivities'
Jacobian: ``J = 12 × colours`` model evaluations (:meth:`mbsim.stepper.LocalStepper.
difference_jacobian`) against iterations of about ``3 (k + 1)`` evaluations each for k
parameters (their moved states, and the solves and calls of the iteration). Fitted on the
90 km/h ride (13 colours; instructions over t ≤ 1.5 s): 5 iterations for the seven groups (4 / 6 / 8:
+1.4 / +0.5 / +1.7 %), 3 for 30 parameters (2 / 4 / 5: +4.6 / +0.3 / +2.3 %), 13 for one
(5: +3.0 %; 8 and 15 the same)."""


@dataclass(frozen=True)
class SensitivityParameters:
    """The parameters or groups ``names`` of the equations ``eq`` (``docs/parameters.md``) as
    sensitivity parameters: each is ``ln p`` (a group: every member's ``ln p`` together), or ``p``
    itself where its value is zero (a law direction's amplitude ε), so that sensitivities are
    ``∂y/∂ln p`` or ``∂y/∂ε``."""

    eq: Equations
    names: tuple[str, ...]
    followers: tuple[tuple[str, tuple[float, ...]], ...] = ()
    combined: tuple[tuple[str, tuple[str, ...]], ...] = ()
    """Further names: ``(label, members)``, a sensitivity parameter that moves all ``members``
    (parameters or groups) together, each in its own measure (e.g. the law directions of every
    bushing an FE design parameter feeds)."""
    """Parameters that move with the sensitivity parameters: ``(name, (∂p/∂θ_k for each k))``
    (e.g. the drive torque that keeps a steady state steady, :func:`equilibrium_sensitivity`)."""
    members: tuple[str, ...] = field(init=False)
    weights: np.ndarray = field(init=False)
    """(k, len(members)): ∂p_member/∂(sensitivity parameter)."""

    def __post_init__(self):
        combined = dict(self.combined)
        slots = [np.unique(np.concatenate([self.eq.parameters.slots(m) for m in combined[name]]))
                 if name in combined else self.eq.parameters.slots(name) for name in self.names]
        follow = [self.eq.parameters.slots(name) for name, _ in self.followers]
        used = np.unique(np.concatenate(slots + follow)) if slots else np.zeros(0, int)
        weights = np.zeros((len(self.names), used.size))
        for k, s in enumerate(slots):
            p = self.eq.p[s]
            weights[k, np.searchsorted(used, s)] = np.where(p != 0.0, p, 1.0)
        for s, (_, rates) in zip(follow, self.followers):
            weights[:, np.searchsorted(used, s)] += np.asarray(rates, dtype=float)[:, None]
        object.__setattr__(self, "members", tuple(self.eq.parameters.names[i] for i in used))
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "_slots", used)
        object.__setattr__(self, "_moved", {})

    def __call__(self, q, u, t, factors=None) -> np.ndarray:
        """``∂u̇/∂(parameter)`` (k, ..., n, 6) at a state or a batch of states, positions and
        velocities held (body-frame accelerations, :meth:`mbsim.dynamics.Equations.
        parameter_derivatives`; ``factors`` the states' Schur factors where known)."""
        d = self.eq.parameter_derivatives(q, u, t, self.members, weights=self.weights, factors=factors)
        return np.moveaxis(d, -3, 0)                                         # (k, ..., n, 6)

    def at_stages(self, q, u, t):
        """``(u̇, λ, nearby, ∂u̇/∂(parameter))`` at a flat batch of states (B, n, 7), (B, n, 6):
        their accelerations, :class:`mbsim.dynamics.NearbyStates` (None for a model not
        evaluated in one call) and the parameter derivatives (k, B, n, 6) at their Schur
        factors, in one compiled call where the model allows
        (:meth:`mbsim.dynamics.Equations.stage_terms`)."""
        udot, lam, near, d = self.eq.stage_terms(q, u, t, self.members, weights=self.weights)
        return udot, lam, near, np.moveaxis(d, -3, 0)

    def subset(self, rows: slice) -> "SensitivityParameters":
        """The sensitivity parameters ``names[rows]`` alone (with their followers' rates)."""
        followers = tuple((name, tuple(np.asarray(rates, dtype=float)[rows]))
                          for name, rates in self.followers)
        return SensitivityParameters(self.eq, self.names[rows], followers, self.combined)

    def moved(self, k: int, step: float) -> Equations:
        """The equations with parameter ``k`` moved by ``step`` (in its own measure; kept, with
        their compiled model, for the next batch of output states that moves it as far)."""
        key = (k, float(step))
        if key not in self._moved:
            p = self.eq.p.copy()
            p[self._slots] += step * self.weights[k]
            self._moved[key] = self.eq.with_parameters(p)
        return self._moved[key]


class SensitivityReplay(RadauStepper):
    """``∂y/∂ln p`` for the parameters of ``rates`` along a radau5 run, replayed from its
    accepted steps (:class:`mbsim.sensitivity_runs.StepRecord`, module docstring), one
    :meth:`advance` per step.

    It never steps itself: it holds each recorded step start as its state, for the Jacobian,
    factorisation and model-evaluation machinery it shares with the states' stepper, and adopts
    the states' Jacobians and factorisations the records carry. ``xi0``, ``eta0`` (k, n, 6):
    the sensitivities at ``t0`` (default zero: parameters that do not move the initial state);
    it keeps those at the output times ``t_out`` (:meth:`output_rows`)."""

    def __init__(self, eq: Equations, t0, y0, rates: SensitivityParameters, xi0=None, eta0=None,
                 t_out=(), rtol=1e-6, atol=1e-8):
        t_out = np.asarray(t_out, dtype=float)
        super().__init__(eq, t0, y0, t_out[-1] if t_out.size else t0 + 1.0, rtol=rtol, atol=atol)
        k, n = len(rates.names), self.n
        self.rates = rates
        self.xi = np.zeros((k, n, 6)) if xi0 is None else np.array(xi0, dtype=float).reshape(k, n, 6)
        self.eta = np.zeros((k, n, 6)) if eta0 is None else np.array(eta0, dtype=float).reshape(k, n, 6)
        self.nfev = 0                        # the model evaluations of the sensitivities only
        self.steps = 0
        self._sens_poly = None
        self._sens_jac = None
        self._sens_factors = None
        self._slow = False
        self._tolerance = max(SOLVE_TOLERANCE, TOLERANCE_FACTOR * self.rtol)
        self._eta_sens = np.ones(k)          # contraction estimates η = ρ/(1 − ρ), carried over
        self._refresh_after = refresh_after(12 * self._coloring[0], k)
        self._t_out = t_out
        self._row_xi, self._row_eta = np.empty((2, k, t_out.size, n, 6))
        self._next_row = 0                   # output times reached
        if t_out.size:
            self._row_xi[:, 0], self._row_eta[:, 0] = self.xi, self.eta
            self._next_row = 1

    def advance(self, step):
        """Carry the sensitivities over the accepted ``step``: its stage sensitivities, then
        the projection's derivative at its end; keeps the output times' within it."""
        if step.jac is not None:         # the states' fresh Jacobian serves the sensitivities too
            self._jac = step.jac
            self._sens_jac, self._sens_factors, self._slow = step.jac, None, False
        if step.factors is not None:
            lu_r, b_r, lu_c, b_c, self._lu_h = step.factors
            self._lu, self._lu_c = (lu_r, self._jac[0], b_r), (lu_c, self._jac[0], b_c)
        self.t, self.q, self.v, self.a0 = step.t0, step.q0, step.v0, step.a0
        self._jac_current = step.jac_current
        h, w = step.h, step.w
        s0 = np.concatenate([self.xi, self.eta], axis=-1)
        ds = self._stage_sensitivities(h, w, s0)
        q1, v1 = compose(self.q, w[2, :, :6]), self.v + w[2, :, 6:]
        self.t, self.q, self.v = step.t1, step.q1, step.v1
        k = ds.shape[0]
        self._sens_poly = (step.t0, h, s0, (VANDER_INV @ ds.reshape(k, 3, -1)).reshape(ds.shape))
        end = s0 + ds[:, 2]
        self.xi, self.eta = self._projected(q1, v1, end[..., :6], end[..., 6:])
        self.steps += 1
        self._keep_rows()

    def _keep_rows(self):
        """The sensitivities at the output times up to the step end (the dense output inside
        the step, the projected end values at it: as the states' output rows)."""
        first = self._next_row
        inner, k_end = outputs_reached(self._t_out, first, self.t)
        if inner > first:
            self._row_xi[:, first:inner], self._row_eta[:, first:inner] = \
                self.dense_sensitivity(self._t_out[first:inner])
        self._row_xi[:, inner:k_end] = self.xi[:, None]
        self._row_eta[:, inner:k_end] = self.eta[:, None]
        self._next_row = k_end

    @property
    def rows_kept(self) -> int:
        """Output times reached so far."""
        return self._next_row

    def output_rows(self, rows: slice):
        """``(ξ, η)`` (k, m, n, 6) at the output times ``rows`` (views)."""
        return self._row_xi[:, rows], self._row_eta[:, rows]

    # -- the stage equations -------------------------------------------------------------------
    def _factors(self, h):
        """The real and complex iteration matrices ``μ I − 𝒜_0`` of the variational equations at
        step size ``h``, from the latest Jacobian, the states' or the sensitivities' own
        (re-evaluated at the step start when the last step's iteration was slow,
        :data:`REFRESH_PAYBACK`, unless the states' is already current there); kept while ``h``
        and the Jacobian stay.

        With the states' Jacobian, the states' own factorisations at this step size serve
        (no factorisation of its own): their rotation block is ``D = ½ ω̃`` (the states' local
        rotation increments) where the variational equations have ``ω̃`` (``δφ̇ = δω + ω ×
        δφ``), an approximation of the same kind as the states' iteration makes (their ``½ ω̃``
        holds at the step start only). The residuals are exact, so only the contraction
        changes: on the 90 km/h ride with the seven groups 1.2 % more iterations, 1256 fewer
        factorisations of 78 × 78 matrices. With their own Jacobian the sensitivities factor
        ``ω̃`` exactly."""
        if self._sens_jac is None or self._slow:
            self._sens_jac = self._jac if self._jac_current else self.difference_jacobian()
            self._sens_factors = None
            self._slow = False
        if self._sens_jac is self._jac and self._lu is not None and self._lu_h == h:
            return self._lu, self._lu_c
        if self._sens_factors is None or self._sens_factors[0] != h:
            self._sens_factors = (h, self._velocity_matrix(GAMMA / h, 2.0, self._sens_jac),
                                  self._velocity_matrix(ALPHA_BETA.conjugate() / h, 2.0, self._sens_jac))
        return self._sens_factors[1:]

    def _stage_sensitivities(self, h, w, s0):
        """Stage sensitivities ``S_i − S_0`` (k, 3, n, 12) of the step of size ``h`` with stage
        increments ``w`` from ``S_0`` = ``s0`` (k, n, 12) (module docstring)."""
        q0, v0, t0 = self.q, self.v, self.t
        times = t0 + C * h
        qs, vs = compose(q0, w[..., :6]), v0 + w[..., 6:]
        us = to_body(qs, vs)
        udot, lam, near, rates = self.rates.at_stages(qs, us, times)
        acc = to_global(qs, udot)
        self.nfev += 3
        fp = np.ascontiguousarray(to_global(qs[None], rates))                    # (k, 3, n, 6)
        attempts = ((False, 0), (True, 0))       # (fresh Jacobian, secant pairs)
        if SECANT_PAIRS:
            attempts = ((False, SECANT_PAIRS),) + attempts
        for fresh, pairs in attempts:    # no convergence: without the secant step, then also with
            if fresh:                    # a Jacobian at this step, once
                self._slow = True
            ds = self._iterate(h, qs, vs, acc, fp, s0, times, near, pairs)
            if ds is not None:
                return ds
        raise RuntimeError(f"sensitivity stage equations did not converge in {SOLVE_ITERATIONS} "
                           f"iterations at t = {t0:.9g} s (step {h:.3g} s), with a fresh Jacobian")

    def _iterate(self, h, qs, vs, acc, fp, s0, times, near, pairs):
        """The stage iteration (module docstring) from the predicted sensitivities, with a
        secant step from a pool of ``pairs`` secant pairs after each update (0: none); the
        converged ``S_i − S_0``, or None when it has not converged in :data:`SOLVE_ITERATIONS`
        or stops contracting above :data:`NOISE_FLOOR`.

        An iteration: the stage states moved along the stage sensitivities of every parameter
        still iterating (compiled, :func:`mbsim.kernels.newton.sensitivity_moves`), their
        accelerations (those parameters and the stages in one batch of the model), the residuals
        (:func:`mbsim.kernels.newton.sensitivity_residuals`), then :func:`solved_update` and the
        secant step (:func:`mbsim.kernels.newton.secant_step`). Each
        parameter is converged on its own (its error estimate against its own largest
        sensitivity, :data:`SIZE_FLOOR`) and leaves the batch when it is. Where the model is
        evaluated in one call, the whole iteration is one compiled call
        (:func:`mbsim.kernels.newton.sensitivity_solve`: the same operations, with each stage's
        multipliers corrected instead of its Schur complement factored again,
        :meth:`mbsim.dynamics.Equations.nearby`)."""
        factors = self._factors(h)
        ds = np.ascontiguousarray(self._predicted(times))
        k = ds.shape[0]
        eta = self._eta_sens.copy()
        if near is not None:
            ((lu_r, piv_r), kx, b_r), ((lu_c, piv_c), _, b_c) = factors
            counts = np.zeros(2, dtype=np.int64)
            made = sensitivity_solve(*near.plan.arguments, qs, vs, s0, ds, JVP_STEP, near.lam, near.factors,
                                     acc, fp, h, GAMMA / h, ALPHA_BETA.conjugate() / h, A, TI, T, lu_r,
                                     piv_r, kx, b_r, lu_c, piv_c, b_c, addresses(), SOLVE_ITERATIONS,
                                     self._tolerance, NOISE_FLOOR, SIZE_FLOOR, pairs, SECANT_FLOOR, eta,
                                     counts)
            self.nfev += int(counts[0])
            return self._converged(ds, made, eta) if made > 0 else None
        n, m = self.n, 6 * self.n
        active, previous, floor = np.arange(k), np.full(k, np.inf), np.zeros(1)
        length = ds[0].size                                 # one parameter's stage sensitivities
        last, seen = np.empty((k, 2, length)), np.zeros(k, dtype=np.int64)
        pool, held = np.empty((max(pairs, 1), 2, length)), np.zeros(2, dtype=np.int64)
        left = k
        solve = (h, GAMMA / h, ALPHA_BETA.conjugate() / h, factors[0][2], factors[1][2], A, TI)
        for it in range(SOLVE_ITERATIONS):
            whole = left == k
            now = active[:left].copy()
            part, s0_part, fp_part = (ds, s0, fp) if whole else (ds[now], s0[now], fp[now])
            bx, rv = np.empty((3 * left, m)), np.empty((3 * left, m))
            sigma = np.empty((left, 3))
            moved_q, moved_u = np.empty((left, 3, n, 7)), np.empty((left, 3, n, 6))
            sensitivity_moves(qs, vs, s0_part, part, JVP_STEP, sigma, moved_q, moved_u)
            udot = self.eq.accelerations(moved_q.reshape(-1, n, 7), moved_u.reshape(-1, n, 6),
                                         np.tile(times, left))[0]
            sensitivity_residuals(udot.reshape(left, 3, n, 6), moved_q, acc, vs, sigma, fp_part,
                                  s0_part, part, *solve, bx, rv)
            self.nfev += 3 * left
            before = part.copy() if pairs else part
            left = solved_update(factors, bx, rv, s0_part, part, it, active, previous, eta, floor,
                                 self._tolerance)
            if pairs and left > 0:
                secant_step(before, part, now, active, left, previous, SECANT_FLOOR, last, seen, pool,
                            held)
            if not whole:
                ds[now] = part
            if left < 0:
                return None
            if not left:
                return self._converged(ds, it + 1, eta)
        return None

    def _converged(self, ds, iterations, eta):
        """``ds`` after a solve that converged in ``iterations``: the next step re-evaluates
        the Jacobian if it was slow, and starts from these contraction estimates ``eta``."""
        self._slow = iterations > self._refresh_after
        self._eta_sens = np.where(np.isfinite(eta), np.maximum(eta, 1e-3), 1.0)
        return ds

    def _predicted(self, times):
        """Initial stage sensitivities: the previous step's polynomial continued to the stage
        times (its local coordinates are the new step's to first order), else zero."""
        k = self.xi.shape[0]
        out = np.zeros((k, 3, self.n, 12))
        if self._sens_poly is not None:
            t0, h, s0, coeff = self._sens_poly
            s = (times - t0) / h
            sensitivity_prediction(s0, coeff, np.stack([s, s * s, s**3]), self.xi, self.eta, out)
        return out

    def _projected(self, q1, v1, xi, eta):
        """Sensitivities at the unprojected step end ``(q1, v1)`` mapped through the derivative
        of the projection, at the projected end ``(self.q, self.v)`` (in one compiled call for a
        model evaluated in one, :func:`mbsim.kernels.fused.projected_sensitivities`: the same
        numbers)."""
        plan = self.eq.fused_plan()
        if plan:
            xi, eta = np.ascontiguousarray(xi, dtype=float), np.ascontiguousarray(eta, dtype=float)
            xi_out, eta_out = np.empty_like(xi), np.empty_like(eta)
            if not projected_sensitivities(*plan.arguments, np.ascontiguousarray(q1, dtype=float),
                                           np.ascontiguousarray(v1, dtype=float), self.q, self.v, xi,
                                           eta, xi_out, eta_out):
                raise SingularConstraints(SINGULAR)
            return xi_out, eta_out
        u1 = to_body(q1, v1)
        xb = to_body(q1[None], xi)
        ub = to_body(q1[None], eta)
        ub[..., 3:] -= rotations.cross(xb[..., 3:], u1[None, :, 3:])
        xb, ub = self.eq.projection_derivative(q1, u1, self.t, xb, ub)
        xi = to_global(self.q[None], xb)
        eta = to_global(self.q[None], ub)
        eta[..., 3:] += rotations.cross(xi[..., 3:], self.v[None, :, 3:])
        return xi, eta

    def dense_sensitivity(self, t):
        """``(ξ, η)`` (k, m, n, 6) on the last step's collocation polynomial at the times ``t``
        (m,) (not projected, as the states of the dense output)."""
        t0, h, s0, coeff = self._sens_poly
        s = (np.asarray(t, dtype=float) - t0) / h
        powers = np.stack([s, s * s, s**3])                         # (3, m)
        k, m = coeff.shape[0], powers.shape[1]
        sens = s0[:, None] + (powers.T @ coeff.reshape(k, 3, -1)).reshape((k, m) + coeff.shape[2:])
        return sens[..., :6], sens[..., 6:]


def refresh_after(jacobian_evaluations: int, k: int) -> int:
    """Iterations of a step's sensitivity solve beyond which the next step re-evaluates the
    sensitivities' Jacobian, for k parameters and a Jacobian of ``jacobian_evaluations`` model
    evaluations (:data:`REFRESH_PAYBACK`)."""
    return 2 + round(jacobian_evaluations / (REFRESH_PAYBACK * (k + 1)))


def solved_update(factors, bx, rv, s0, ds, it, active, previous, eta, floor, tolerance) -> int:
    """The second half of iteration ``it`` of the sensitivities' linear stage equations (module
    docstring), after the residuals of the k' parameters ``active[:k']`` still iterating (stage
    sensitivities ``s0 + ds``, s0 (k', n, 12), ds (k', 3, n, 12)) and their transform into the
    parts ``B r_X`` (``bx``) and ``r_V`` (``rv``), both (3k', 6n), of the right-hand sides of the
    real and the complex reduced system of the radau5 Newton
    (:func:`mbsim.kernels.newton.sensitivity_residuals`): ``(I − h A ⊗ 𝒜_0) δ = −r`` solved
    through those systems (``factors``: both factorised, :meth:`SensitivityReplay._factors`),
    each as one matrix product and one LAPACK solve for all k' parameters, then ``δ = (T ⊗ I)
    ζ``, ``ds += δ`` in place and the convergence test of each parameter against ``tolerance``
    (:func:`mbsim.kernels.newton.sensitivity_update`, with ``previous``, ``eta`` and ``floor``,
    :data:`NOISE_FLOOR`, :data:`SIZE_FLOOR`). Returns the number of parameters still iterating
    (now first in ``active``), or −1 when one is not finite or diverges."""
    ((lu_r, piv_r), kx, b_r), ((lu_c, piv_c), _, b_c) = factors
    k = ds.shape[0]
    rv += bx @ kx.T                                                       # r_V + K_x B r_X
    dv_r = np.ascontiguousarray(getrs(lu_r, piv_r, rv[:k].T).T)
    dv_c = np.ascontiguousarray(getrs(lu_c, piv_c, (rv[k:2 * k] + 1j * rv[2 * k:]).T).T)
    return sensitivity_update(bx, dv_r, dv_c, b_r, b_c, T, s0, ds, it, active, previous, eta, floor,
                              tolerance, NOISE_FLOOR, SIZE_FLOOR)


@dataclass(frozen=True)
class Sensitivities:
    """Sensitivities of a run's output columns: ``values`` (m, len(columns), len(names)) at the
    run's output times, ``∂(column)/∂ln p`` (``∂(column)/∂ε`` for a parameter whose value is
    zero, :class:`SensitivityParameters`), in the unit of each column."""

    names: tuple[str, ...]
    columns: tuple[str, ...]
    values: np.ndarray
    final: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    """``(ξ, η)`` (k, n, 6) at the run's final state, to continue it (``initial_sensitivity``)."""

    def joined(self, later: "Sensitivities") -> "Sensitivities":
        """These and those of a run that continues this one (its first row repeats the last)."""
        return Sensitivities(self.names, self.columns, np.concatenate([self.values, later.values[1:]]),
                             later.final)

    def header(self) -> list[str]:
        """CSV columns after ``time``: ``<column>/<parameter>``, parameters fastest."""
        return [f"{c}/{p}" for c in self.columns for p in self.names]

    def __getitem__(self, key: tuple[str, str]) -> np.ndarray:
        column, name = key
        return self.values[:, self.columns.index(column), self.names.index(name)]


def column_sensitivities(params: SensitivityParameters, columns, times, q, u, xi, eta) -> Sensitivities:
    """:class:`Sensitivities` of the output columns ``columns(eq, times, q, u, udot) → {name:
    (m,)}`` (a function of the equations, a batch of states and their body-frame accelerations
    ``udot``; ``time`` is left out) at a batch of output states ``q`` (m, n, 7), ``u`` (m, n, 6)
    from their ``(ξ, η)`` (k, m, n, 6): per parameter, one difference quotient along its
    sensitivities jointly with the parameter itself (states and parameter moved by the same
    step, relative :data:`JVP_STEP` to the largest state and sensitivity of the batch, rounded
    down to a power of two, so that batches share the moved models), so that
    columns that depend on the parameters directly (accelerations, energy, tyre loads) get that
    part too. For a parameter whose sensitivities in the batch are below :data:`JOINT_FLOOR`
    (all entries), a step small enough for the parameter would move the states by round-off:
    its quotient along the sensitivities (parameter held, the states' largest move relative
    :data:`JVP_STEP`) and its quotient in the parameter (states held, :data:`PARAMETER_STEP`)
    are taken apart. Where the model is evaluated in one call, the moved states' accelerations
    are those near their unmoved state (:meth:`mbsim.dynamics.Equations.nearby`: one correction
    of its multipliers). A run's output states go through this in batches
    (:class:`mbsim.sensitivity_runs.SensitivityRun`), each with its own steps."""
    k = xi.shape[0]
    v = to_global(q, u)
    size = np.max(np.abs(np.concatenate([xi, eta], axis=-1)).reshape(k, -1), axis=1, initial=0.0)
    scale = 1.0 + np.max(np.abs(np.concatenate([q[..., :3], v], axis=-1)), initial=0.0)
    joint = size >= JOINT_FLOOR
    sigma = JVP_STEP * scale / np.where(joint, np.maximum(size, 1.0), np.maximum(size, 1e-300))
    sigma = 2.0 ** np.floor(np.log2(sigma))         # a power of two: batches share moved models
    moved = [params.moved(p, sigma[p] if joint[p] else PARAMETER_STEP) for p in range(k)]
    t = np.asarray(times, dtype=float)
    udot, _, near, _ = params.eq.stage_terms(q, u, t, ())               # no parameter derivatives
    index = np.arange(q.shape[0], dtype=np.int64)

    def evaluated(eq, q_at, u_at):
        near_eq = near.of(eq) if near is not None else None
        acc = eq.accelerations(q_at, u_at, t)[0] if near_eq is None else near_eq(q_at, u_at, index)
        return columns(eq, t, q_at, u_at, acc)

    base = columns(params.eq, t, q, u, udot)
    names = [c for c in base if c != "time"]
    values = np.empty((q.shape[0], len(names), k))
    for p in range(k):
        qp = compose(q, sigma[p] * xi[p])
        up = to_body(qp, v + sigma[p] * eta[p])
        along = evaluated(moved[p] if joint[p] else params.eq, qp, up)
        values[:, :, p] = np.stack([(along[c] - base[c]) / sigma[p] for c in names], axis=1)
        if not joint[p]:
            direct = evaluated(moved[p], q, u)
            values[:, :, p] += np.stack([(direct[c] - base[c]) / PARAMETER_STEP for c in names], axis=1)
    return Sensitivities(params.names, tuple(names), values)


def result_columns(names):
    """The ``columns`` function of :func:`column_sensitivities` for the result columns
    ``names`` (:func:`mbsim.results.result_columns`)."""
    def columns(eq, times, q, u, udot):
        energy, outputs = eq.report(q, u, times)
        table = column_table(names, times, q, u, udot, energy, outputs)
        return {name: table[:, i] for i, name in enumerate(names)}
    return columns


@single_threaded
def equilibrium_sensitivity(params: SensitivityParameters, state, fixed=(), free_velocities=None,
                            free_parameters: tuple[str, ...] = ()):
    """The change of a static or steady state ``state`` (a :class:`mbsim.state.State` at which
    the accelerations vanish) per sensitivity parameter: ``(ξ0, η0)`` (k, n, 6) and the changes
    (k, len(free_parameters)) of ``free_parameters`` (per unit) that keep it steady.

    The body-frame velocities are held (a spinning wheel keeps spinning about its own axle:
    ``η = W ξ``, ``δω = δφ × ω``), except along ``free_velocities`` (m, n, 6; global velocity
    directions the steady state adjusts, e.g. the wheels' spins) with amplitudes c; and the
    displacements ``fixed`` are held (indices into the flat (n, 6) ``(δr, δπ')``, as
    :func:`mbsim.statics.static_equilibrium` holds them). With ``ξ = N z`` in the null space of
    the linearised constraints and the fixed coordinates,

        (K_x + K_u W) N z + K_u V c + ∂V̇/∂p_free δp_free = −∂V̇/∂θ

    is solved in least squares (``K_x, K_u`` the difference Jacobian of the accelerations at the
    state, :meth:`mbsim.stepper.LocalStepper.difference_jacobian`); ``η = W ξ + V c``."""
    eq = params.eq
    n = eq.n
    stepper = RadauStepper(eq, state.t, state.flat(), state.t + 1.0)
    kx, ku = stepper.difference_jacobian()
    q, u = stepper.q, to_body(stepper.q, stepper.v)
    bodies = np.arange(n)
    spin = np.zeros((n, 6, n, 6))                        # δv = (0, δφ × ω) at fixed body-frame u
    spin[bodies, 3:, bodies, 3:] = -rotations.skew(stepper.v[:, 3:])
    to_body_axes = np.zeros((n, 6, n, 6))                # (δr, δπ') of a global (δr, δφ)
    to_body_axes[bodies, :3, bodies, :3] = np.eye(3)
    to_body_axes[bodies, 3:, bodies, 3:] = np.swapaxes(rotations.rotation_matrix(q[:, 3:]), 1, 2)
    spin, to_body_axes = spin.reshape(6 * n, 6 * n), to_body_axes.reshape(6 * n, 6 * n)
    held = []
    if eq.nc:
        from mbsim.state import kinematics
        jac = eq.constraints(kinematics(q, u), state.t).jac.reshape(eq.nc, 6 * n)
        held.append(jac @ to_body_axes)
    fixed = np.asarray(fixed, dtype=int).reshape(-1)
    if fixed.size:
        held.append(to_body_axes[fixed])
    basis = np.eye(6 * n)
    if held:                         # displacements that keep the constraints and the fixed ones
        _, sv, vt = np.linalg.svd(np.vstack(held))
        rank = int(np.sum(sv > sv[0] * 1e-10))
        basis = vt[rank:].T
    velocities = (np.zeros((6 * n, 0)) if free_velocities is None
                  else np.asarray(free_velocities, dtype=float).reshape(-1, 6 * n).T)
    columns = [(kx + ku @ spin) @ basis, ku @ velocities]
    if free_parameters:
        d = eq.parameter_derivatives(q, u, state.t, free_parameters)         # (J, n, 6) body
        columns.append(to_global(q[None], d).reshape(len(free_parameters), 6 * n).T)
    fp = to_global(q[None], params(q, u, state.t)).reshape(-1, 6 * n)      # (k, 6n)
    solution = np.linalg.lstsq(np.hstack(columns), -fp.T, rcond=None)[0]
    nz, nv = basis.shape[1], velocities.shape[1]
    xi = (basis @ solution[:nz]).T
    eta = xi @ spin.T + (velocities @ solution[nz:nz + nv]).T
    return xi.reshape(-1, n, 6), eta.reshape(-1, n, 6), solution[nz + nv:].T
