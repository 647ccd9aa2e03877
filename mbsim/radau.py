"""Radau IIA (3 stages, order 5, stiffly accurate, L-stable) in local rotation coordinates.

Same local coordinates (global rotation vectors and angular velocities), Jacobian reuse, velocity-block reduction and projection as
:mod:`mbsim.stepper`. Collocation at ``c = ((4 − √6)/10, (4 + √6)/10, 1)``: stage increments
``W_i = Z_i − Z_0`` with ``W = h (A ⊗ I) F(Z_0 + W)``. Simplified Newton after the
transformation ``A⁻¹ = T Λ T⁻¹``, ``Λ = diag(γ, [[α, β], [−β, α]])`` (Hairer & Wanner, Solving
ODEs II, IV.8): one real system with ``μ = γ/h`` and one complex system with ``μ = (α − iβ)/h``,
each reduced to the velocity block ``μ² I − μ K_u − K_x`` (size 6n). ``T`` and ``Λ`` are computed
from the exact ``A`` at import. Error estimate (RADAU5's embedded order-3 formula):
``err = (γ/h I − J_F)⁻¹ (F(Z_0) + Σ e_i W_i / h)``, ``e = (−13 − 7√6, −13 + 7√6, −1)/3``, refined
once through ``F(Z_0 + err)`` after a rejection; step factor ``0.9 (2k_max + 1)/(2k_max + k)
err^(−1/4)``. Predictor and dense output: the collocation polynomial through ``(0, 0)`` and
``(c_i, W_i)``.

Frozen step sequence (``schedule``): the steps end exactly at the given times, without error
control, and Newton is converged :data:`FROZEN_KAPPA`/κ times tighter. Runs of slightly different
models (finite-difference sensitivities) then share one discretisation, so their difference is
the derivative of one smooth map of the parameters ("internal numerical differentiation", Bock
1981) instead of carrying step-size switching noise of the order of the tolerance. A step whose
Newton iteration fails with a fresh Jacobian is split in two (the schedule times are kept).
"""

from __future__ import annotations

import numpy as np

from mbsim.dynamics import SINGULAR, Equations, SingularConstraints
from mbsim.kernels.newton import (error_scale, radau_error, radau_iteration, radau_newton_update,
                                  radau_prediction)
from mbsim.step_frames import polynomial_bodies, stage_bodies, to_global
from mbsim.stepper import LocalStepper, dexp_inv

_S6 = np.sqrt(6.0)
C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])
A = np.array([[(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
              [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
              [(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9]])
E = np.array([-13 - 7 * _S6, -13 + 7 * _S6, -1.0]) / 3


def _transformation():
    values, vectors = np.linalg.eig(np.linalg.inv(A))
    real = int(np.argmin(np.abs(values.imag)))
    cplx = int(np.argmax(values.imag))
    v = vectors[:, cplx]
    t = np.column_stack([vectors[:, real].real, v.real, v.imag])
    return t, np.linalg.inv(t), float(values[real].real), complex(values[cplx])


T, TI, GAMMA, ALPHA_BETA = _transformation()
"""``A⁻¹ T = T Λ``: with ``T = [v_γ, Re v, Im v]`` for ``A⁻¹ v = (α + iβ) v``, ``Λ`` has the
block ``[[α, β], [−β, α]]``, so the complex system uses ``μ = (α − iβ)/h``."""
VANDER_INV = np.linalg.inv(np.column_stack([C, C**2, C**3]))
_E_ROW = E[None, :]
FROZEN_KAPPA = 1e-4
"""Newton stopping constant on a frozen step sequence (κ = 0.05 with error control)."""


def _combine(m, w):
    """``Σ_j m_ij W_j`` for the stage arrays ``W`` (3, n, 12) and a matrix ``m`` (k, 3): one
    matrix product (what ``np.tensordot(m, w, axes=1)`` computes, without its set-up)."""
    return np.dot(m, w.reshape(3, -1)).reshape((m.shape[0],) + w.shape[1:])


class RadauStepper(LocalStepper):
    """Radau IIA order 5 (module docstring)."""

    refresh_after = 5
    """Newton iterations of an accepted step after which the Jacobian is re-evaluated (with the
    coloured, batched differences it costs about as much as four Newton iterations)."""

    def __init__(self, eq: Equations, t0, y0, t_bound, rtol=1e-6, atol=1e-8, max_step=np.inf,
                 first_step=None, schedule=None):
        super().__init__(eq, t0, y0, t_bound, rtol, atol, max_step, first_step)
        self._lu_c = None
        self._poly = None
        self._schedule = None
        if schedule is not None:
            times = np.asarray(schedule, dtype=float)
            times = times[(times > self.t) & (times < self.t_bound)]
            if np.any(np.diff(times) <= 0):
                raise ValueError("step schedule must be increasing")
            self._schedule = np.append(times, self.t_bound)
            self._next = 0
            self.kappa = FROZEN_KAPPA
            self.newton_max = 12
            self.h = self._schedule[0] - self.t

    def _factor(self, h):
        self._lu = self._velocity_matrix(GAMMA / h)
        self._lu_c = self._velocity_matrix(ALPHA_BETA.conjugate() / h)
        self._lu_h = h

    def _norm(self, w, scale):
        r = w / scale
        return float(np.sqrt(np.sum(r * r) / r.size))

    def _scale(self):
        """The error weights (n, 12) of :meth:`_scales` side by side (compiled)."""
        out = np.empty((self.n, 12))
        error_scale(self.q, self.v, self.rtol, self.atol, out)
        return out

    def _prediction(self, h):
        """Initial stage increments from the previous collocation polynomial (else zero): the
        stages' local displacements and global velocity changes on it (compiled,
        :func:`mbsim.kernels.newton.radau_prediction`)."""
        w = np.zeros((3, self.n, 12))
        if self._poly is not None:
            t0, h0, q0, v0, coeff = self._poly
            s = (self.t + C * h - t0) / h0
            radau_prediction(q0, v0, coeff, s, s * s, s**3, self.q, self.v, w.reshape(-1, 12))
        return w

    @staticmethod
    def _poly_bodies(t0, h, q0, v0, coeff, t):
        """Positions (..., n, 7) and body-frame velocities (..., n, 6) on the collocation
        polynomial at ``t`` (a scalar, or an array of times: then one state per time)."""
        return polynomial_bodies(q0, v0, coeff, (np.asarray(t) - t0) / h)

    def _stage_acc(self, w, times):
        """Global accelerations (3, n, 6) at the stages ``Z_0 + W_i`` (one batch of three)."""
        q, u = stage_bodies(self.q, self.v, w)
        self.nfev += 3
        return to_global(q, self.eq.accelerations(q, u, times)[0])

    def _newton(self, h, scale):
        """Simplified Newton on the transformed stage equations; W (3, n, 12) or None, iterations.
        The model is evaluated at the three stages in one batch; the rest of an iteration is one
        compiled pass (:func:`mbsim.kernels.newton.radau_newton_update`); for a model evaluated
        in one call (:meth:`mbsim.dynamics.Equations.fused_plan`) the whole iteration is one
        (:func:`mbsim.kernels.newton.radau_iteration`), with the same numbers."""
        w = np.ascontiguousarray(self._prediction(h))
        z = _combine(TI, w)
        mu_r, mu_c = GAMMA / h, ALPHA_BETA.conjugate() / h
        (lu_r, piv_r), kx, b_r = self._lu
        (lu_c, piv_c), _, b_c = self._lu_c
        times = self.t + C * h
        prev = None
        eta = max(self._eta, 1e-3) ** 0.8
        plan = self.eq.fused_plan()
        for it in range(self.newton_max):
            if plan:
                self.nfev += 3
                norm = radau_iteration(*plan.arguments, self.q, self.v, w, z, mu_r, mu_c, lu_r, piv_r,
                                       b_r, lu_c, piv_c, b_c, kx, T, TI, scale)
                if norm == -1.0:
                    raise SingularConstraints(SINGULAR)
            else:
                acc = self._stage_acc(w, times)
                norm = radau_newton_update(acc, self.v, w, z, mu_r, mu_c, lu_r, piv_r, b_r, lu_c,
                                           piv_c, b_c, kx, T, TI, scale)
            if not np.isfinite(norm):
                return None, it
            if prev is not None:
                rate = norm / prev
                if rate >= 0.99:
                    return None, it + 1
                eta = rate / (1 - rate)
            if eta * norm < self.kappa:
                self._eta = eta
                return w, it + 1
            prev = norm
        return None, self.newton_max

    def step(self):
        """Advance one accepted step; returns None or a failure message (status 'failed')."""
        if self._jac is None:
            self._jacobian()
        rejected_before = False
        while True:
            h, failure = self._trial_step()
            if failure:
                return failure
            scale = self._scale()
            w, iters = self._newton(h, scale)
            if w is None:
                if not self._jac_current:
                    self._jacobian()
                else:
                    self.h = 0.5 * h
                self.rejected += 1
                rejected_before = True
                continue
            if self._schedule is not None:
                return self._advance(h, w, iters)
            ze = _combine(_E_ROW, w)[0] / h
            mu_r = GAMMA / h
            (lu_r, piv_r), kx, b_r = self._lu
            e = np.empty((self.n, 12))
            radau_error(self.v, self.a0, ze, lu_r, piv_r, kx, b_r, e)
            err = self._norm(e, scale)
            if err > 1.0 and (rejected_before or self._poly is None):
                x, v = e[:, :6], self.v + e[:, 6:]
                fe = np.concatenate([v, self._acc(self._positions(x), v, self.t)], axis=1)
                fe[:, 3:6] = dexp_inv(x[:, 3:], v[:, 3:])
                rhs = fe + ze
                ex, eu = self._reduced_solve(mu_r, self._lu, rhs[:, :6], rhs[:, 6:])
                err = self._norm(np.concatenate([ex, eu], axis=1), scale)
            safety = 0.9 * (2 * self.newton_max + 1) / (2 * self.newton_max + iters)
            factor = safety * max(err, 1e-10) ** -0.25
            if not err <= 1.0:
                self.h = h * max(0.2, min(0.9, factor))
                self.rejected += 1
                rejected_before = True
                continue
            break
        self._advance(h, w, iters)
        ratio = min(10.0, factor)
        if rejected_before:
            ratio = min(1.0, ratio)
        if not 1.0 <= ratio <= 1.2:
            self.h = h * ratio
        return None

    def _advance(self, h, w, iters):
        """Accept the step of size ``h`` with stage increments ``w``; on a frozen sequence, aim
        the next step at the next schedule time."""
        coeff = _combine(VANDER_INV, w)
        t0, q0, v0 = self.t, self.q, self.v
        self.t = t0 + h
        if self._schedule is not None:
            if self.t >= self._schedule[self._next] - 1e-12 * max(1.0, abs(self.t)):
                self.t = self._schedule[self._next]          # exactly on the schedule
                self._next = min(self._next + 1, len(self._schedule) - 1)
            self.h = self._schedule[self._next] - self.t
        self._accept(*stage_bodies(self.q, self.v, w[2]))
        if iters >= self.refresh_after:     # slow contraction: a fresh Jacobian for the next step
            self._jacobian()
        self._poly = (t0, h, q0, v0, coeff)
        if self.t >= self.t_bound:
            self.status = "finished"
        return None

    def dense_output(self):
        """The collocation polynomial of the last step, ``t → y`` (flat states, body-frame
        velocities; for an array of k times, (k, 13 n))."""
        poly = self._poly

        def dense(t):
            q, u = self._poly_bodies(*poly, t)
            return np.concatenate([q.reshape(q.shape[:-2] + (-1,)), u.reshape(u.shape[:-2] + (-1,))], axis=-1)
        return dense
