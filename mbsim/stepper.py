"""Implicit one-step integrator for the stabilised multibody equations, on the rotation group.

Each step works in *local* coordinates about the step's start ``(q_n, v_n)``: body
displacements ``X = (Δr, Θ)`` (``Θ`` a *global* rotation vector, ``p = exp(Θ) ⊗ p_n``) and
*global* velocities ``V = (ṙ, ω)`` (``ω = A ω'``), with

    Ẋ = (ṙ, dexp⁻¹(Θ) ω),   dexp⁻¹(Θ) ω = ω − ½ Θ × ω + c(θ) Θ × (Θ × ω),
    c(θ) = (1 − (θ/2) cot(θ/2)) / θ²  (→ 1/12),      V̇ = (r̈, A ω̇'),  (r̈, ω̇') = a(q_n ⊕ X, u, t)

(``a`` from :meth:`mbsim.dynamics.Equations.accelerations`, with the body-frame ``u = (ṙ, Aᵀ ω)``;
``d(A ω')/dt = A ω̇'`` because ``ω' × ω' = 0``). Euler parameters stay unit by construction.
Global angular velocities keep a spinning body smooth: a wheel's ``ω`` is nearly constant while
its body-axis components turn at the spin rate, which would force steps that resolve every
revolution and make a Jacobian taken at the step start wrong a fraction of a turn later. The
Jacobian is taken in these global coordinates and reused across steps. Runge–Kutta scheme: a
stiffly accurate, L-stable (E)SDIRK with an embedded error estimate, resolved through
:data:`TABLEAUX` — ``sdirk3`` (Alexander's 3-stage order 3, embedded order 2; default) or
``trbdf2`` (order 2, embedded order 3, Hosea & Shampine); Radau IIA in :mod:`mbsim.radau`.

Stage equations ``Z_i = B_i + hγ F(Z_i)`` are solved by modified Newton (stopping when
``η |δ| < κ`` with the contraction estimate ``η = θ/(1 − θ)``, carried over between stages as in
Hairer & Wanner's RADAU5) with
``J_F ≈ [[D, I], [K_x, K_u]]`` (``K_x = ∂V̇/∂X``, ``K_u = ∂V̇/∂V`` by forward differences, reused
across steps; ``D = ∂Ẋ/∂X = diag(0, ½ ω̃)`` at the current velocities), reduced to the velocity
block (μ = 1/(hγ))

    (μ I − K_u − K_x B) δV = μ r_V + K_x B μ r_X,   δX = B (μ r_X + δV),   B = (μ I − D)⁻¹

(one LU of size 6n, refactored when h changes; the Jacobian is re-evaluated only when Newton
stalls). The error estimate ``E = h Σ (b_i − b̂_i) F_i`` is filtered by ``(I − hγ J_F)⁻¹``
(stiff components) and measured in the RMS norm scaled by ``atol + rtol |·|``. After every
accepted step positions and velocities are projected onto the constraints (one Newton step on
Φ in the mass metric; least-kinetic-energy velocity correction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbsim import rotations
from mbsim.lapack import getrf
from mbsim.dynamics import SINGULAR, Equations, SingularConstraints
from mbsim.kernels.fused import difference_jacobian as fused_jacobian, projected_accelerations
from mbsim.kernels.newton import reduced_solve, velocity_matrix
from mbsim.step_frames import compose, displace, local, to_body, to_global


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau ``(A, b, b̂, c)``; ``explicit_first``: stage 1 is ``y_n`` (ESDIRK)."""

    a: np.ndarray
    b: np.ndarray
    b_hat: np.ndarray
    c: np.ndarray
    explicit_first: bool
    error_exponent: float

    @property
    def gamma(self) -> float:
        return float(self.a[-1, -1])


def _sdirk3() -> Tableau:
    g = 0.4358665215084590   # root of x³ − 3x² + 3x/2 − 1/6 in (1/6, 1/2): L-stability
    b = np.array([-(6 * g * g - 16 * g + 1) / 4, (6 * g * g - 20 * g + 5) / 4, g])
    a = np.array([[g, 0.0, 0.0], [(1 - g) / 2, g, 0.0], b])
    b2 = (1 - 2 * g) / (1 - g)   # embedded: Σ b̂ = 1, Σ b̂ c = 1/2, b̂_3 = 0
    return Tableau(a, b, np.array([1 - b2, b2, 0.0]), np.array([g, (1 + g) / 2, 1.0]), False, 1 / 3)


def _trbdf2() -> Tableau:
    g = 2 - np.sqrt(2.0)
    d, w = g / 2, np.sqrt(2.0) / 4
    a = np.array([[0.0, 0.0, 0.0], [d, d, 0.0], [w, w, d]])
    return Tableau(a, a[-1].copy(), np.array([(1 - w) / 3, (3 * w + 1) / 3, d / 3]),
                   np.array([0.0, g, 1.0]), True, 1 / 3)


TABLEAUX = {"sdirk3": _sdirk3(), "trbdf2": _trbdf2()}


def dexp_inv(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``Θ̇ = dexp⁻¹(Θ) ω`` (..., 3) for ``p = exp(Θ) ⊗ p_n`` and the global angular velocity
    ``ω`` (module docstring); series for small ``|Θ|``."""
    ang = np.sqrt(np.sum(theta * theta, axis=-1))
    small = ang < 1e-4
    safe = np.where(small, 1.0, ang)
    c = np.where(small, 1.0 / 12.0 + ang**2 / 720.0,
                 (1.0 - 0.5 * safe / np.tan(0.5 * safe)) / safe**2)
    tw = rotations.cross(theta, w)
    return w - 0.5 * tw + c[..., None] * rotations.cross(theta, tw)


def _coloring(colors):
    """Index arrays of the coloured differences of :meth:`LocalStepper._jacobian`, from
    :attr:`mbsim.dynamics.Equations.colors`: the number of colours; each perturbed body with its
    colour; and each Jacobian block (row body, column body) that a colour fills, with the colour
    of its column body."""
    member = np.concatenate([m for m, _ in colors]).astype(np.int64)
    member_color = np.concatenate([np.full(len(m), c, dtype=np.int64) for c, (m, _) in enumerate(colors)])
    blocks = [(r, b, c) for c, (members, rows) in enumerate(colors) for b in members for r in rows[b]]
    row, col, col_color = (np.array(x, dtype=np.int64) for x in zip(*blocks))
    return len(colors), member, member_color, row, col, col_color


class LocalStepper:
    """Shared machinery of the one-step methods in local coordinates, with the interface of
    ``scipy.integrate.OdeSolver`` (``step``, ``t``, ``y``, ``status``, ``dense_output``,
    ``nfev``, ``njev``, ``nlu``) plus ``rejected``. ``y`` is the flat state
    ``[q.ravel(), u.ravel()]`` of :mod:`mbsim.state` (body-frame ``ω'``); internally the
    velocities are global, ``v = (ṙ, ω)`` (n, 6), and so are the accelerations ``a0``."""

    newton_max = 6
    kappa = 0.05

    def __init__(self, eq: Equations, t0, y0, t_bound, rtol=1e-6, atol=1e-8, max_step=np.inf,
                 first_step=None):
        self.eq = eq
        self.n = eq.n
        self.t = float(t0)
        self.t_bound = float(t_bound)
        self.rtol, self.atol = float(rtol), float(atol)
        self.max_step = float(max_step)
        n = self.n
        self.q = y0[: 7 * n].reshape(n, 7).copy()
        self.q[:, 3:] = rotations.normalize(self.q[:, 3:])
        self.v = to_global(self.q, y0[7 * n:].reshape(n, 6))
        self.status = "running"
        self.nfev = self.njev = self.nlu = self.rejected = 0
        self._jac = None
        self._lu = None
        self._lu_h = None
        self._jac_current = False
        self._eta = 1.0
        self._coloring = _coloring(eq.colors)
        self.a0, self.violation = self._acc_checked()
        self.h = self._initial_step() if first_step is None else float(first_step)
        self._dense = None

    def _local(self, y):
        """A flat state ``y`` (or a batch, leading axes) in this step's local coordinates:
        ``X`` (..., n, 6) and ``V`` (..., n, 6)."""
        q = y[..., : 7 * self.n].reshape(y.shape[:-1] + (self.n, 7))
        return local(self.q, q), to_global(q, y[..., 7 * self.n:].reshape(q.shape[:-1] + (6,)))

    def _reduced_solve(self, mu, fac, rx, ru):
        """Solve ``(μ I − J_F) [δX; δV] = [r_X; r_V]`` with ``J_F = [[D, I], [K_x, K_u]]``:
        ``(μ I − K_u − K_x B) δV = r_V + K_x B r_X``, ``δX = B (r_X + δV)``, ``B = (μ I − D)⁻¹``
        (block diagonal per body; ``fac`` from :meth:`_velocity_matrix`; compiled,
        :func:`mbsim.kernels.newton.reduced_solve`)."""
        (lu, piv), kx, b = fac
        dtype = lu.dtype
        dx = np.empty((self.n, 6), dtype=dtype)
        du = np.empty((self.n, 6), dtype=dtype)
        reduced_solve(lu, piv, kx, b, np.ascontiguousarray(rx, dtype=dtype),
                      np.ascontiguousarray(ru, dtype=dtype), dx, du)
        return dx, du

    def _velocity_matrix(self, mu, spin=1.0, jac=None):
        """Factor ``μ I − K_u − K_x B`` at the current angular velocities (module docstring;
        assembled by :func:`mbsim.kernels.newton.velocity_matrix`) for the Newton Jacobian, or
        ``jac = (K_x, K_u)``; ``spin`` scales the angular velocities in ``D = diag(0, ½ ω̃)``
        (2 for equations in rotation variations ``δφ̇ = δω + ω × δφ``, :mod:`mbsim.sensitivity`)."""
        n = self.n
        kx, ku = self._jac if jac is None else jac
        dtype = np.result_type(mu, float)
        b = np.empty((n, 6, 6), dtype=dtype)
        matrix = np.empty((6 * n, 6 * n), dtype=dtype, order="F")    # factored in place
        velocity_matrix(dtype.type(mu), kx, ku, np.ascontiguousarray(spin * self.v[:, 3:]), b, matrix)
        self.nlu += 1
        lu, piv, _ = getrf(matrix)                      # a zero pivot: non-finite Newton updates
        return (lu, piv), kx, b

    # -- model evaluations ---------------------------------------------------------------------
    @property
    def y(self) -> np.ndarray:
        return np.concatenate([self.q.ravel(), to_body(self.q, self.v).ravel()])

    def _acc(self, q, v, t):
        """Global accelerations ``V̇`` at one state or a batch (leading axis) given by positions
        and global velocities; counts one evaluation per state."""
        self.nfev += 1 if q.ndim == 2 else q.shape[0]
        return to_global(q, self.eq.accelerations(q, to_body(q, v), t)[0])

    def _acc_checked(self):
        """Global accelerations at the (projected) step end and its constraint violations."""
        self.nfev += 1
        udot, _, violation = self.eq.accelerations(self.q, to_body(self.q, self.v), self.t,
                                                   violations=True)
        return to_global(self.q, udot), violation

    def _positions(self, x):
        """``q_n ⊕ X`` for X of shape (..., n, 6)."""
        return compose(self.q, x)

    def _f(self, x, v, t):
        """``F(Z)`` for ``Z = (X, V)``, each (n, 6)."""
        xdot = np.concatenate([v[:, :3], dexp_inv(x[:, 3:], v[:, 3:])], axis=1)
        return xdot, self._acc(self._positions(x), v, t)

    def _initial_step(self):
        sc = self.atol + self.rtol * np.abs(self.v)
        d1 = np.sqrt(np.mean((self.a0 / sc) ** 2))
        d0 = np.sqrt(np.mean((self.v / sc) ** 2))
        h = 0.01 * d0 / d1 if d1 > 1e-10 and d0 > 1e-10 else 1e-4
        return float(min(max(h, 1e-6), 1e-2, self.max_step))

    def _jacobian(self):
        """Re-evaluate the Jacobian :meth:`difference_jacobian` for the Newton iterations."""
        self._jac = self.difference_jacobian()
        self._jac_current = True
        self._lu = None

    def difference_jacobian(self):
        """``(K_x, K_u)`` (6n, 6n) each: forward differences of ``V̇`` in ``X`` and ``V`` at the
        step start. Each colour of :attr:`mbsim.dynamics.Equations.colors` perturbs its bodies'
        dof k together (6 states per colour and half); the position columns go through the model
        as one batch, the velocity columns as another at the step's own positions (their
        constraint Schur complement factored once,
        :meth:`mbsim.dynamics.Equations.accelerations_at_position`). In one compiled call for a
        model evaluated in one (:func:`mbsim.kernels.fused.difference_jacobian`: the same
        numbers)."""
        n, t = self.n, self.t
        nc, member, member_color, row, col, col_color = self._coloring
        plan = self.eq.fused_plan()
        if plan:
            kx, ku = np.zeros((6 * n, 6 * n)), np.zeros((6 * n, 6 * n))
            if not fused_jacobian(*plan.arguments, self.q, self.v, self.a0, member, member_color, row,
                                  col, col_color, nc, kx, ku):
                raise SingularConstraints(SINGULAR)
            self.nfev += 12 * nc
            self.njev += 1
            return kx, ku
        step_x = 1e-7 * np.concatenate([1.0 + np.abs(self.q[:, :3]), np.ones((n, 3))], axis=1)
        step_v = 1e-7 * (1.0 + np.abs(self.v))
        k = np.arange(6)
        dx = np.zeros((nc, 6, n, 6))
        dv = np.repeat(np.repeat(self.v[None, None], nc, axis=0), 6, axis=1)
        dx[member_color[:, None], k, member[:, None], k] = step_x[member]
        dv[member_color[:, None], k, member[:, None], k] += step_v[member]
        acc_x = self._acc(self._positions(dx.reshape(-1, n, 6)), np.repeat(self.v[None], 6 * nc, axis=0), t)
        moved = dv.reshape(-1, n, 6)
        acc_v = to_global(self.q, self.eq.accelerations_at_position(self.q, to_body(self.q, moved), t))
        self.nfev += moved.shape[0]
        diff = (np.stack([acc_x, acc_v]) - self.a0).reshape(2, nc, 6, n, 6)
        jac = np.zeros((n, 6, 2, n, 6))      # rows (body, dof), x|v, columns (body, dof)
        jac[row, :, 0, col, :] = np.swapaxes(diff[0][col_color, :, row, :], 1, 2) / step_x[col][:, None]
        jac[row, :, 1, col, :] = np.swapaxes(diff[1][col_color, :, row, :], 1, 2) / step_v[col][:, None]
        jac = jac.reshape(6 * n, 12 * n)
        self.njev += 1
        return np.ascontiguousarray(jac[:, : 6 * n]), np.ascontiguousarray(jac[:, 6 * n:])

    def _scales(self):
        sx = np.empty((self.n, 6))
        sx[:, :3] = self.atol + self.rtol * np.abs(self.q[:, :3])
        sx[:, 3:] = self.atol + self.rtol
        return sx, self.atol + self.rtol * np.abs(self.v)

    def _accept(self, q1, u1):
        """Move to the step end: positions ``q_1`` (n, 7) and body-frame velocities ``u_1``
        (n, 6), projected onto the constraints; refresh the accelerations there (in one
        compiled call for a model evaluated in one, :func:`mbsim.kernels.fused.
        projected_accelerations`: the same numbers)."""
        self._jac_current = False
        plan = self.eq.fused_plan()
        if plan:
            n = self.n
            q, v, a0, worst = np.empty((n, 7)), np.empty((n, 6)), np.empty((n, 6)), np.zeros(2)
            if not projected_accelerations(*plan.arguments, np.ascontiguousarray(q1, dtype=float),
                                           np.ascontiguousarray(u1, dtype=float), q, v, a0, worst):
                raise SingularConstraints(SINGULAR)
            self.nfev += 1
            self.q, self.v, self.a0, self.violation = q, v, a0, (float(worst[0]), float(worst[1]))
            return
        q, u = self._project(q1, u1, self.t)
        self.q, self.v = q, to_global(q, u)
        self.a0, self.violation = self._acc_checked()

    def _project(self, q, u, t):
        """Mass-orthogonal projection onto the constraints: one Newton step on Φ, then the
        least-kinetic-energy velocity correction (body-frame ``u``;
        :meth:`mbsim.dynamics.Equations.projection`)."""
        dx, u = self.eq.projection(q, u, t)
        return displace(q, dx), u

    def _trial_step(self) -> tuple[float, str | None]:
        """The next trial step ``h`` (s) with its iteration matrix factorised, or a failure
        message (status 'failed') when ``h`` has fallen to round-off."""
        h = min(self.h, self.max_step, self.t_bound - self.t)
        if h < 1e-14 * max(1.0, abs(self.t)):
            self.status = "failed"
            return h, f"step size {h:.3g} s too small"
        if self._lu is None or self._lu_h != h:
            self._factor(h)
        return h, None


class ImplicitStepper(LocalStepper):
    """(E)SDIRK methods of :data:`TABLEAUX` (module docstring)."""

    def __init__(self, eq: Equations, t0, y0, t_bound, rtol=1e-6, atol=1e-8, max_step=np.inf,
                 first_step=None, scheme="sdirk3"):
        self.tab = TABLEAUX[scheme]
        super().__init__(eq, t0, y0, t_bound, rtol, atol, max_step, first_step)

    def _factor(self, h):
        mu = 1.0 / (h * self.tab.gamma)
        self._lu = self._velocity_matrix(mu)
        self._lu_h = h

    def _solve(self, rx, ru, h):
        """``(I − hγ J_F)⁻¹ [r_X; r_U]``."""
        mu = 1.0 / (h * self.tab.gamma)
        return self._reduced_solve(mu, self._lu, mu * rx, mu * ru)

    # -- one step --------------------------------------------------------------------------------
    def _attempt(self, h):
        """Stages of one step of size h; returns (X, U, F-list) or None if Newton failed."""
        tab, n, t = self.tab, self.n, self.t
        hg = h * tab.gamma
        sx, su = self._scales()
        x0 = np.zeros((n, 6))
        fx0 = self.v
        stages = []
        for i in range(len(tab.c)):
            if i == 0 and tab.explicit_first:
                stages.append((x0, self.v, fx0, self.a0))
                continue
            bx, bu = x0.copy(), self.v.copy()
            for j, (_, _, fxj, fuj) in enumerate(stages):
                bx = bx + h * tab.a[i, j] * fxj
                bu = bu + h * tab.a[i, j] * fuj
            ti = t + tab.c[i] * h
            x, u = self._predict(i, h, stages, fx0)
            prev = None
            eta = max(self._eta, 1e-3) ** 0.8
            for it in range(self.newton_max):
                fx, fu = self._f(x, u, ti)
                dx, du = self._solve(bx + hg * fx - x, bu + hg * fu - u, h)
                x, u = x + dx, u + du
                norm = np.sqrt((np.sum((dx / sx) ** 2) + np.sum((du / su) ** 2)) / (12 * n))
                if not np.isfinite(norm):
                    return None
                if prev is not None:
                    rate = norm / prev
                    if rate >= 0.99:
                        return None
                    eta = rate / (1 - rate)
                if eta * norm < self.kappa:
                    break
                prev = norm
            else:
                return None
            self._eta = eta
            stages.append((x, u, (x - bx) / hg, (u - bu) / hg))
        return stages

    def _predict(self, i, h, stages, fx0):
        """Stage predictor: Hermite extrapolation through the step start and the last stage, or
        (first stage) the previous step's interpolant, in this step's local coordinates."""
        c = self.tab.c[i] * h
        if stages and self.tab.c[i - 1] > 0:
            c1 = self.tab.c[i - 1] * h
            x1, u1, fx1, fu1 = stages[-1]
            return (_hermite(c / c1, c1, 0.0, fx0, x1, fx1), _hermite(c / c1, c1, self.v, self.a0, u1, fu1))
        if self._dense is not None:
            return self._local(self._dense_at(self.t + c))
        return c * fx0, self.v + c * self.a0

    def step(self):
        """Advance one accepted step; returns None or a failure message (status 'failed')."""
        if self._jac is None:
            self._jacobian()
        tab = self.tab
        while True:
            h, failure = self._trial_step()
            if failure:
                return failure
            stages = self._attempt(h)
            if stages is None:
                if not self._jac_current:
                    self._jacobian()
                else:
                    self.h = 0.5 * h
                self.rejected += 1
                continue
            ex = sum(h * (tab.b[i] - tab.b_hat[i]) * s[2] for i, s in enumerate(stages))
            eu = sum(h * (tab.b[i] - tab.b_hat[i]) * s[3] for i, s in enumerate(stages))
            ex, eu = self._solve(ex, eu, h)
            sx, su = self._scales()
            err = np.sqrt((np.sum((ex / sx) ** 2) + np.sum((eu / su) ** 2)) / (12 * self.n))
            factor = 0.9 * max(err, 1e-10) ** (-tab.error_exponent)
            if not err <= 1.0:
                self.h = h * max(0.2, min(0.9, factor))
                self.rejected += 1
                continue
            break
        x1, v1, fx1, fv1 = stages[-1]
        t0, q0, v0, a0 = self.t, self.q, self.v, self.a0
        self.t = t0 + h
        q1 = self._positions(x1)
        self._accept(q1, to_body(q1, v1))
        self._dense = (t0, h, q0, x1, v0, v1, v0, a0, fx1, fv1)
        ratio = min(5.0, factor)
        if not 1.0 <= ratio <= 1.3:
            self.h = h * ratio
        if self.t >= self.t_bound:
            self.status = "finished"
        return None

    def _dense_at(self, t):
        t0, h, q0, x1, v0, v1, fx0, a0, fx1, fv1 = self._dense
        s = np.reshape((np.asarray(t) - t0) / h, np.shape(t) + (1, 1))
        q = compose(q0, _hermite(s, h, 0.0, fx0, x1, fx1))
        u = to_body(q, _hermite(s, h, v0, a0, v1, fv1))
        return np.concatenate([q.reshape(q.shape[:-2] + (-1,)), u.reshape(u.shape[:-2] + (-1,))], axis=-1)

    def dense_output(self):
        """Cubic Hermite interpolant over the last step, ``t → y`` (local coordinates; for an
        array of k times, (k, 13 n))."""
        return self._dense_at


def _hermite(s, h, y0, f0, y1, f1):
    """Cubic Hermite through ``(0, y0, f0)`` and ``(h, y1, f1)`` at ``s h``."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * f0 + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * h * f1)
