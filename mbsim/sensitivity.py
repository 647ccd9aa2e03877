"""Direct differentiation of a radau5 run with respect to model parameters (staggered direct
method).

What is differentiated. The *discrete* solution of :class:`mbsim.radau.RadauStepper`: for each
parameter ``p`` the derivative ``S = ∂y/∂ln p`` of the states it accepts, step by step, on the
step sequence of the run itself (the sensitivities take no part in the error control, so the
run and its steps are exactly those without them). Within a step the derivative of the
converged collocation equations ``W = h (A ⊗ I) F(Z_0 + W)`` is

    dW = h (A ⊗ I) [J_F(Z_i) (dZ_0 + dW_i) + ∂F/∂ln p (Z_i)],

a linear system at the step's own three stage states ``Z_i``. It is iterated against the
step's Newton iteration matrix (the two factorised systems of the radau5 step, real and
complex) until the increment is below 1e-7 of the sensitivity, or stalls below 1e-5 of it at the
difference quotients' round-off (as CVODES's staggered method iterates), starting from the
previous step's polynomial; the products ``J_F(Z_i) d`` are difference quotients of the compiled model along ``d``
(relative step 1e-7, all parameters and stages in one batch), and ``∂F/∂ln p`` comes from a
:class:`ParameterRates`. After the step, the position and velocity sensitivities are mapped
through the derivative of the constraint projection
(:meth:`mbsim.dynamics.Equations.projection_derivative`), so they satisfy the linearised position
and velocity constraints. Between steps, sensitivities follow the derivative of the collocation
polynomial (the dense output). On the constraint manifold the result is the derivative of the
continuous solution to within the integration error, and of the discrete map to within the
difference-quotient error (about 1e-7 relative).

Coordinates. A sensitivity is carried as ``ξ = (δr, δφ)`` (global position change and global
rotation vector, ``p → exp(δφ) ⊗ p``) and ``η = (δṙ, δω)`` (global velocities) per body, both
(k, n, 6) for k parameters: the stepper's local coordinates, in which ``dZ_0 = (ξ, η)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mbsim import rotations
from mbsim.dynamics import Equations
from mbsim.results import column_table
from mbsim.radau import A, ALPHA_BETA, C, GAMMA, T, TI, VANDER_INV, RadauStepper
from mbsim.step_frames import compose, to_body, to_global
from mbsim.stepper import dexp_inv

JVP_STEP = 1e-7
"""Relative step of the difference quotients ``J_F d`` (states of unit size move by this)."""
SOLVE_TOLERANCE = 1e-7
"""Stage sensitivities are converged when the last increment is below this fraction of them, """
NOISE_FLOOR = 1e-5
"""or below this fraction and no longer halving: the iteration has reached the round-off of the
difference quotients (about 1e-7 of the sensitivity where fast spinning wheels set the step)."""
SOLVE_ITERATIONS = 30


class ParameterRates(Protocol):
    """``∂u̇/∂ln p`` at fixed states: the change of the body-frame accelerations (r̈, ω̇') per
    relative change of each parameter, with positions and velocities held."""

    names: tuple[str, ...]

    def __call__(self, q: np.ndarray, u: np.ndarray, t) -> np.ndarray:
        """(k, ..., n, 6) for positions ``q`` (..., n, 7), body-frame velocities ``u``
        (..., n, 6) and ``t`` (scalar or one per state)."""


@dataclass(frozen=True)
class ModelDifferenceRates:
    """:class:`ParameterRates` from equations of models built with each parameter at
    ``p (1 ± h)``: ``(u̇₊ − u̇₋) / 2h``, exact (to round-off) for accelerations linear in the
    parameter at a fixed state — scale factors of stiffness and damping laws, spring rates."""

    names: tuple[str, ...]
    plus: tuple[Equations, ...]
    minus: tuple[Equations, ...]
    h: float = 1e-3

    def __call__(self, q, u, t):
        return np.stack([(ep.accelerations(q, u, t)[0] - em.accelerations(q, u, t)[0]) / (2 * self.h)
                         for ep, em in zip(self.plus, self.minus)])


def left_jacobian(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``dexp(Θ) x`` (..., 3): ``exp(Θ + δΘ) = exp(dexp(Θ) δΘ) exp(Θ)`` to first order, for
    global rotation vectors; ``dexp(Θ) x = x + a Θ × x + b Θ × (Θ × x)``, ``a = (1 − cos θ)/θ²``,
    ``b = (θ − sin θ)/θ³`` (series below θ = 1e-4)."""
    ang = np.sqrt(np.sum(theta * theta, axis=-1))
    small = ang < 1e-4
    safe = np.where(small, 1.0, ang)
    a = np.where(small, 0.5 - ang**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - ang**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    tx = rotations.cross(theta, x)
    return x + a[..., None] * tx + b[..., None] * rotations.cross(theta, tx)


class SensitiveRadauStepper(RadauStepper):
    """:class:`mbsim.radau.RadauStepper` that also carries ``∂y/∂ln p`` for the parameters of
    ``rates`` (module docstring). ``xi0``, ``eta0`` (k, n, 6): the initial sensitivities in the
    module's coordinates (default zero: parameters that do not move the initial state)."""

    def __init__(self, eq: Equations, t0, y0, t_bound, rates: ParameterRates, xi0=None, eta0=None,
                 **options):
        super().__init__(eq, t0, y0, t_bound, **options)
        k, n = len(rates.names), self.n
        self.rates = rates
        self.xi = np.zeros((k, n, 6)) if xi0 is None else np.array(xi0, dtype=float).reshape(k, n, 6)
        self.eta = np.zeros((k, n, 6)) if eta0 is None else np.array(eta0, dtype=float).reshape(k, n, 6)
        self.sensitivity_iterations = 0
        self._sens_poly = None

    # -- the model in local coordinates, batched -----------------------------------------------
    def _stage_f(self, q0, v0, w, times):
        """``F(Z_0 + W)`` (..., n, 12) for stage increments ``w`` (..., n, 12) about ``(q0, v0)``
        and one time per state ``times`` (...)."""
        x = w[..., :6]
        v = v0 + w[..., 6:]
        q = compose(q0, x)
        shape = w.shape[:-2]
        times = np.broadcast_to(times, shape).ravel()
        u = to_body(q, v)
        n = self.n
        udot = self.eq.accelerations(q.reshape(-1, n, 7), u.reshape(-1, n, 6), times)[0]
        self.nfev += times.size
        acc = to_global(q, udot.reshape(shape + (n, 6)))
        return np.concatenate([v[..., :3], dexp_inv(x[..., 3:], v[..., 3:]), acc], axis=-1)

    def _jvp(self, q0, v0, w, f, d, times):
        """``J_F(Z_0 + W) d`` (k, 3, n, 12) by difference quotients along each direction ``d``
        (k, 3, n, 12) from the stage values ``f = F(Z_0 + W)`` (3, n, 12)."""
        k = d.shape[0]
        size = np.max(np.abs(d).reshape(k, 3, -1), axis=2)
        z = np.concatenate([w[..., :6], v0 + w[..., 6:]], axis=-1)
        scale = 1.0 + np.max(np.abs(z).reshape(3, -1), axis=1)
        sigma = JVP_STEP * scale[None, :] / np.where(size > 0, size, 1.0)
        moved = self._stage_f(q0, v0, w[None] + sigma[..., None, None] * d,
                              np.broadcast_to(times, (k, 3)))
        return (moved - f[None]) / sigma[..., None, None]

    def _stage_solve(self, h, r):
        """``δ`` with ``(I − h A ⊗ J_F) δ = −r`` (k, 3, n, 12) through the step's two factorised
        systems (``(h⁻¹ Λ ⊗ I − I ⊗ J_F) ζ = −h⁻¹ (Λ ⊗ I)(T⁻¹ ⊗ I) r``, ``δ = (T ⊗ I) ζ``)."""
        rt = np.einsum("ij,kjnc->kinc", TI, r)
        mu_r, mu_c = GAMMA / h, ALPHA_BETA.conjugate() / h
        zeta = np.empty_like(rt)
        for p in range(r.shape[0]):
            rr = -mu_r * rt[p, 0]
            dx, du = self._reduced_solve(mu_r, self._lu, rr[:, :6], rr[:, 6:])
            zeta[p, 0, :, :6], zeta[p, 0, :, 6:] = dx, du
            rc = -mu_c * (rt[p, 1] + 1j * rt[p, 2])
            dx, du = self._reduced_solve(mu_c, self._lu_c, rc[:, :6], rc[:, 6:])
            zeta[p, 1, :, :6], zeta[p, 1, :, 6:] = dx.real, du.real
            zeta[p, 2, :, :6], zeta[p, 2, :, 6:] = dx.imag, du.imag
        return np.einsum("ij,kjnc->kinc", T, zeta)

    def _stage_sensitivities(self, h, w):
        """Converged stage sensitivities ``dW`` (k, 3, n, 12) of the step of size ``h`` with
        stage increments ``w`` (module docstring)."""
        q0, v0, t0 = self.q, self.v, self.t
        k = self.xi.shape[0]
        times = t0 + C * h
        f = self._stage_f(q0, v0, w, times)
        qs = compose(q0, w[..., :6])
        fp = to_global(qs[None], self.rates(qs, to_body(qs, v0 + w[..., 6:]), times))
        dz0 = np.concatenate([self.xi, self.eta], axis=-1)[:, None]
        dw = self._predicted(times)
        previous = np.inf
        for it in range(SOLVE_ITERATIONS):
            g = self._jvp(q0, v0, w, f, dz0 + dw, times)
            g[..., 6:] += fp
            r = dw - h * np.einsum("ij,kjnc->kinc", A, g)
            delta = self._stage_solve(h, r)
            dw += delta
            self.sensitivity_iterations += 1
            change = np.max(np.abs(delta)) / max(np.max(np.abs(dz0 + dw)), 1e-300)
            if change <= SOLVE_TOLERANCE or (change <= NOISE_FLOOR and change > 0.5 * previous):
                return dw
            previous = change
        raise RuntimeError(f"sensitivity stage equations did not converge in {SOLVE_ITERATIONS} "
                           f"iterations at t = {t0:.9g} s (step {h:.3g} s)")

    def _predicted(self, times):
        """Initial stage sensitivities: the previous step's polynomial continued to the stage
        times (its local coordinates are the new step's to first order), else zero."""
        k = self.xi.shape[0]
        if self._sens_poly is None:
            return np.zeros((k, 3, self.n, 12))
        xi, eta = self.dense_sensitivity(times)
        return np.concatenate([xi - self.xi[:, None], eta - self.eta[:, None]], axis=-1)

    # -- accepting a step ----------------------------------------------------------------------
    def _advance(self, h, w, iters):
        t0, q0, v0 = self.t, self.q, self.v
        dw = self._stage_sensitivities(h, w)
        dz0 = np.concatenate([self.xi, self.eta], axis=-1)
        super()._advance(h, w, iters)
        coeff = self._poly[4]
        dcoeff = np.einsum("ij,kjnc->kinc", VANDER_INV, dw)
        self._sens_poly = (t0, h, q0, v0, coeff, dz0, dcoeff)
        xi, eta = _global_sensitivity(w[2, :, :6], dz0 + dw[:, 2])
        q1, v1 = compose(q0, w[2, :, :6]), v0 + w[2, :, 6:]
        self.xi, self.eta = self._projected(q1, v1, xi, eta)

    def _projected(self, q1, v1, xi, eta):
        """Sensitivities at the unprojected step end ``(q1, v1)`` mapped through the derivative
        of the projection, at the projected end ``(self.q, self.v)``."""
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
        (m,) (module docstring; not projected, as the states of the dense output)."""
        t0, h, q0, v0, coeff, dz0, dcoeff = self._sens_poly
        s = (np.asarray(t, dtype=float) - t0) / h
        powers = np.stack([s, s * s, s**3])                         # (3, m)
        x = np.einsum("jm,jnc->mnc", powers, coeff)                  # (m, n, 12)
        dz = dz0[:, None] + np.einsum("jm,kjnc->kmnc", powers, dcoeff)
        return _global_sensitivity(x[..., :6], dz)


def _global_sensitivity(x, dz):
    """``(ξ, η)`` of local-coordinate sensitivities ``dz = (dX, dV)`` (k, ..., n, 12) about the
    local displacement ``x`` (..., n, 6): ``δφ = dexp(Θ) dΘ`` (:func:`left_jacobian`)."""
    xi = dz[..., :6].copy()
    xi[..., 3:] = left_jacobian(np.broadcast_to(x[..., 3:], xi[..., 3:].shape), dz[..., 3:6])
    return xi, dz[..., 6:].copy()


def state_sensitivity(q: np.ndarray, u: np.ndarray, xi: np.ndarray, eta: np.ndarray):
    """Sensitivities of the flat state's parts from ``(ξ, η)`` (k, ..., n, 6): ``δq`` (k, ..., n, 7)
    (``δr``, ``δp = ½ (0, δφ) ⊗ p``) and ``δu`` of the body-frame velocities (k, ..., n, 6)
    (``δω' = Aᵀ δω − Aᵀδφ × ω'``), at positions ``q`` (..., n, 7) and body-frame ``u``."""
    dq = np.empty(xi.shape[:-1] + (7,))
    dq[..., :3] = xi[..., :3]
    zero = np.zeros(xi.shape[:-1] + (1,))
    dq[..., 3:] = 0.5 * rotations.multiply(np.concatenate([zero, xi[..., 3:]], axis=-1),
                                           np.broadcast_to(q[..., 3:], dq[..., 3:].shape))
    du = to_body(np.broadcast_to(q, xi.shape[:-1] + (7,)), eta)
    xb = to_body(np.broadcast_to(q, xi.shape[:-1] + (7,)), xi)
    du[..., 3:] -= rotations.cross(xb[..., 3:], np.broadcast_to(u[..., 3:], du[..., 3:].shape))
    return dq, du


@dataclass(frozen=True)
class Sensitivities:
    """``∂(column)/∂ln p`` of a run's result columns: ``values`` (k, len(columns), len(names))
    at the run's output times, for the columns of :func:`mbsim.results.result_columns` except
    ``time`` and ``energy`` (body positions, Euler parameters, velocities, accelerations,
    bushing deformations), in the units of each column."""

    names: tuple[str, ...]
    columns: tuple[str, ...]
    values: np.ndarray

    def header(self) -> list[str]:
        """CSV columns after ``time``: ``<column>/<parameter>``, parameters fastest."""
        return [f"{c}/{p}" for c in self.columns for p in self.names]

    def __getitem__(self, key: tuple[str, str]) -> np.ndarray:
        column, name = key
        return self.values[:, self.columns.index(column), self.names.index(name)]


def column_sensitivities(eq: Equations, rates: ParameterRates, names: tuple[str, ...], times, q,
                         u, xi, eta, batch_states: int) -> Sensitivities:
    """:class:`Sensitivities` of the result columns ``names`` (:func:`mbsim.results.result_columns`)
    at the output states ``q`` (m, n, 7), ``u`` (m, n, 6) from their ``(ξ, η)`` (k, m, n, 6):
    difference quotients of the column map along each sensitivity (relative step
    :data:`JVP_STEP`), plus the accelerations' explicit change ``rates`` at the fixed state.
    States are evaluated ``batch_states`` at a time."""
    k, m = xi.shape[0], q.shape[0]
    keep = [i for i, c in enumerate(names) if c not in ("time", "energy")]
    out = np.empty((m, len(keep), k))
    acc_cols = [j for j, i in enumerate(keep) if names[i].rsplit(".", 1)[-1] in ("ax", "ay", "az")]
    step = max(1, batch_states // 2)
    v = to_global(q, u)
    for lo in range(0, m, step):
        sl = slice(lo, lo + step)
        mm = q[sl].shape[0]
        size = np.max(np.abs(np.concatenate([xi[:, sl], eta[:, sl]], axis=-1)).reshape(k, mm, -1), axis=2)
        scale = 1.0 + np.max(np.abs(np.concatenate([q[sl, :, :3], v[sl]], axis=-1)).reshape(mm, -1), axis=1)
        sigma = JVP_STEP * scale[None] / np.where(size > 0, size, 1.0)          # (k, mm)
        base_t = np.asarray(times[sl], dtype=float)
        base = _columns(eq, names, base_t, q[sl], u[sl])
        fp = rates(q[sl], u[sl], base_t)                                         # (k, mm, n, 6)
        for p in range(k):
            s = sigma[p][:, None, None]
            qp = compose(q[sl], s * xi[p, sl])
            up = to_body(qp, v[sl] + s * eta[p, sl])
            moved = _columns(eq, names, base_t, qp, up)
            d = (moved - base)[:, keep] / sigma[p][:, None]
            d[:, acc_cols] += fp[p][:, :, :3].reshape(mm, -1)
            out[sl, :, p] = d
    return Sensitivities(tuple(rates.names), tuple(names[i] for i in keep), out)


def _columns(eq, names, times, q, u):
    udot = eq.accelerations(q, u, times)[0]
    energy, outputs = eq.report(q, u, times)
    return column_table(names, times, q, u, udot, energy, outputs)
