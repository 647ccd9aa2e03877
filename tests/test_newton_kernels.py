"""Compiled Newton linear algebra (mbsim.kernels.newton) against dense NumPy formulas."""

import numpy as np
import pytest
import scipy.linalg

from mbsim import rotations
from mbsim.kernels.newton import dexp_inv_row, reduced_solve, velocity_matrix
from mbsim.radau import ALPHA_BETA, GAMMA, T, TI, A
from mbsim.stepper import dexp_inv

N = 4


def _system(mu, rng):
    """A random J_F = [[D, I], [K_x, K_u]] for N bodies at random angular velocities."""
    kx = rng.standard_normal((6 * N, 6 * N))
    ku = rng.standard_normal((6 * N, 6 * N))
    omega = 3.0 * rng.standard_normal((N, 3))
    d = np.zeros((6 * N, 6 * N))
    for b in range(N):
        d[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] = 0.5 * rotations.skew(omega[b])
    jf = np.block([[d, np.eye(6 * N)], [kx, ku]])
    dtype = np.result_type(mu, float)
    blocks = np.empty((N, 6, 6), dtype=dtype)
    matrix = np.empty((6 * N, 6 * N), dtype=dtype, order="F")
    velocity_matrix(dtype.type(mu), kx, ku, omega, blocks, matrix)
    return jf, kx, ku, d, blocks, matrix


@pytest.mark.parametrize("mu", [GAMMA / 1e-3, ALPHA_BETA.conjugate() / 1e-3, 2.5 - 4.0j])
def test_velocity_matrix_and_reduced_solve_equal_the_dense_system(mu):
    rng = np.random.default_rng(11)
    jf, kx, ku, d, blocks, matrix = _system(mu, rng)
    b_dense = np.linalg.inv(mu * np.eye(6 * N) - d)
    assert np.allclose(scipy.linalg.block_diag(*blocks), b_dense, rtol=1e-12, atol=1e-14)
    assert np.allclose(matrix, mu * np.eye(6 * N) - ku - kx @ b_dense, rtol=1e-12, atol=1e-12)
    lu, piv = scipy.linalg.lu_factor(matrix)
    r = rng.standard_normal(12 * N) + (1j * rng.standard_normal(12 * N) if np.iscomplexobj(matrix) else 0)
    dx, du = (np.full((N, 6), np.nan, dtype=matrix.dtype) for _ in range(2))
    reduced_solve(lu, piv, kx, blocks, r[:6 * N].reshape(N, 6), r[6 * N:].reshape(N, 6), dx, du)
    exact = np.linalg.solve(mu * np.eye(12 * N) - jf, r)
    assert np.allclose(np.concatenate([dx.ravel(), du.ravel()]), exact, rtol=1e-10, atol=1e-12)


def test_dexp_inv_row_equals_the_numpy_formula_on_both_sides_of_the_series_switch():
    rng = np.random.default_rng(2)
    for size in (1e-6, 5e-5, 2e-4, 0.3, 2.0):
        theta = size * rng.standard_normal(3)
        w = rng.standard_normal(3)
        assert np.allclose(dexp_inv_row(*theta, *w), dexp_inv(theta, w), rtol=1e-13, atol=1e-15)


def test_radau_transformation_diagonalises_the_inverse_coefficient_matrix():
    lam = TI @ np.linalg.inv(A) @ T
    alpha, beta = ALPHA_BETA.real, ALPHA_BETA.imag
    assert np.allclose(lam, [[GAMMA, 0, 0], [0, alpha, beta], [0, -beta, alpha]], atol=1e-12)


def test_stage_update_of_many_sensitivities_equals_the_dense_radau_system():
    """One iteration of the sensitivities' stage equations (mbsim.kernels.newton.
    sensitivity_residuals, then mbsim.sensitivity.solved_update) for k parameters at once: the stage derivatives from their NumPy formulas, the residuals
    r = ds − h (A ⊗ I) G, and the update δ with (I − h A ⊗ J_F) δ = −r, J_F dense (with the
    rotation block ω̃ of the variational equations)."""
    from mbsim.kernels.newton import sensitivity_residuals
    from mbsim.lapack import getrf
    from mbsim.sensitivity import solved_update
    from mbsim.step_frames import to_global

    rng, h, k = np.random.default_rng(5), 2e-3, 4
    kx = rng.standard_normal((6 * N, 6 * N))
    ku = rng.standard_normal((6 * N, 6 * N))
    omega = 3.0 * rng.standard_normal((N, 3))

    def factored(mu):
        dtype = np.result_type(mu, float)
        blocks, matrix = np.empty((N, 6, 6), dtype=dtype), np.empty((6 * N, 6 * N), dtype=dtype, order="F")
        velocity_matrix(dtype.type(mu), kx, ku, 2.0 * omega, blocks, matrix)
        return getrf(matrix)[:2], kx, blocks

    factors = (factored(GAMMA / h), factored(ALPHA_BETA.conjugate() / h))
    d = np.zeros((6 * N, 6 * N))
    for b in range(N):
        d[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] = rotations.skew(omega[b])
    jf = np.block([[d, np.eye(6 * N)], [kx, ku]])
    perm = np.concatenate([np.arange(12 * N).reshape(N, 12)[:, :6].ravel(),     # (n, 12) → x | v
                           np.arange(12 * N).reshape(N, 12)[:, 6:].ravel()])
    q = rng.standard_normal((k, 3, N, 7))
    q[..., 3:] /= np.linalg.norm(q[..., 3:], axis=-1, keepdims=True)
    udot, fp = rng.standard_normal((k, 3, N, 6)), rng.standard_normal((k, 3, N, 6))
    acc, vs = rng.standard_normal((3, N, 6)), rng.standard_normal((3, N, 6))
    sigma = rng.uniform(0.5, 2.0, (k, 3))
    s0, ds = rng.standard_normal((k, N, 12)), rng.standard_normal((k, 3, N, 12))
    s = s0[:, None] + ds
    g = np.empty_like(s)
    g[..., :3] = s[..., 6:9]
    g[..., 3:6] = s[..., 9:] + rotations.cross(vs[None, ..., 3:], s[..., 3:6])
    g[..., 6:] = (to_global(q, udot) - acc[None]) / sigma[..., None, None] + fp
    r = ds - h * np.einsum("ij,kjnc->kinc", A, g)
    system = np.eye(36 * N) - h * np.kron(A, jf)
    exact = np.empty_like(ds)
    for p in range(k):
        rhs = -r[p].reshape(3, 12 * N)[:, perm].ravel()
        exact[p].reshape(3, 12 * N)[:, perm] = np.linalg.solve(system, rhs).reshape(3, 12 * N)
    updated = ds.copy()
    bx, rv = np.empty((3 * k, 6 * N)), np.empty((3 * k, 6 * N))
    sensitivity_residuals(udot, q, acc, vs, sigma, fp, s0, updated, h, GAMMA / h,
                          ALPHA_BETA.conjugate() / h, factors[0][2], factors[1][2], A, TI, bx, rv)
    active, previous, eta, floor = np.arange(k), np.full(k, np.inf), np.full(k, 1e300), np.zeros(1)
    left = solved_update(factors, bx, rv, s0, updated, 0, active, previous, eta, floor, 1.0)
    assert np.allclose(updated - ds, exact, rtol=1e-9, atol=1e-12)
    size = np.max(np.abs(s0[:, None] + updated).reshape(k, -1), axis=1)
    step = np.max(np.abs(exact).reshape(k, -1), axis=1)
    assert floor[0] == pytest.approx(1e-6 * np.max(size), rel=1e-12)       # SIZE_FLOOR of the largest
    assert left == k and list(active) == list(range(k))    # no parameter converges at η = 1e300
    assert previous == pytest.approx(step / size, rel=1e-12)


def test_sensitivity_moves_step_each_stage_state_along_each_sensitivity():
    """The moved states of the difference quotients: (q_i, v_i) ⊕ σ_pi S_pi with σ_pi = step
    (1 + max|(r_i, v_i)|) / max|S_pi| (mbsim.kernels.newton.sensitivity_moves)."""
    from mbsim.kernels.newton import sensitivity_moves
    from mbsim.step_frames import stage_bodies

    rng, k = np.random.default_rng(8), 3
    qs = rng.standard_normal((3, N, 7))
    qs[..., 3:] /= np.linalg.norm(qs[..., 3:], axis=-1, keepdims=True)
    vs = rng.standard_normal((3, N, 6))
    s0, ds = rng.standard_normal((k, N, 12)), rng.standard_normal((k, 3, N, 12))
    ds[1] = -s0[1][None]                                    # a zero sensitivity: σ from size 1
    sigma, q, u = np.empty((k, 3)), np.empty((k, 3, N, 7)), np.empty((k, 3, N, 6))
    sensitivity_moves(qs, vs, s0, ds, 1e-7, sigma, q, u)
    s = s0[:, None] + ds
    size = np.max(np.abs(s).reshape(k, 3, -1), axis=2)
    scale = 1.0 + np.max(np.abs(np.concatenate([qs[..., :3], vs], axis=-1)).reshape(3, -1), axis=1)
    expected = 1e-7 * scale[None] / np.where(size > 0, size, 1.0)
    assert np.allclose(sigma, expected, rtol=1e-14)
    assert np.allclose(sigma[1], 1e-7 * scale)
    q_ref, u_ref = stage_bodies(qs, vs, expected[..., None, None] * s)
    assert np.allclose(q, q_ref, rtol=1e-14, atol=1e-15)
    assert np.allclose(u, u_ref, rtol=1e-14, atol=1e-15)


def test_sensitivity_prediction_is_the_previous_polynomial_less_the_current_sensitivities():
    """mbsim.kernels.newton.sensitivity_prediction: s0 + Σ_j τ^j c_j at the new stage times,
    less the current (ξ, η), bit for bit the NumPy formula it replaces (the previous step's
    dense sensitivity minus the current ones); a cubic in τ: exact at τ = 0 (s0 − current)."""
    from mbsim.kernels.newton import sensitivity_prediction

    rng, k = np.random.default_rng(9), 3
    s0, coeff = rng.standard_normal((k, N, 12)), rng.standard_normal((k, 3, N, 12))
    xi, eta = rng.standard_normal((2, k, N, 6))
    tau = np.array([0.0, 1.3, 2.1])
    out = np.empty((k, 3, N, 12))
    sensitivity_prediction(s0, coeff, np.stack([tau, tau * tau, tau**3]), xi, eta, out)
    dense = s0[:, None] + np.einsum("jm,kjnc->kmnc", np.stack([tau, tau * tau, tau**3]), coeff)
    expected = np.concatenate([dense[..., :6] - xi[:, None], dense[..., 6:] - eta[:, None]], axis=-1)
    assert np.array_equal(out, expected)
    assert np.array_equal(out[:, 0], s0 - np.concatenate([xi, eta], axis=-1))


def test_the_secant_step_solves_a_shared_low_rank_iteration_in_three_iterations():
    """mbsim.kernels.newton.secant_step on the fixed-point iteration x ← M x + c_p of four
    parameters that share one operator M (as the sensitivities' stage equations share theirs),
    M of rank 3 with eigenvalues 0.9, −0.8, 0.7: the plain iteration still carries 26 % of the
    solution's size after 12 iterations (0.9¹² ≈ 0.28); with the secant pairs of all four
    parameters every one is at the exact fixed point (I − M)⁻¹ c_p to round-off from the third
    iteration, with a pool of 3 pairs as with 7; with every change below the step's floor, the
    plain iteration's numbers."""
    from mbsim.kernels.newton import secant_step
    k, n, length = 4, 1, 36
    rng = np.random.default_rng(5)
    basis = np.linalg.qr(rng.standard_normal((length, 3)))[0]
    operator = basis @ np.diag([0.9, -0.8, 0.7]) @ basis.T
    c = rng.standard_normal((k, length))
    exact = np.linalg.solve(np.eye(length) - operator, c.T).T

    def errors(pairs, iterations=12, floor=0.0):
        x, out = np.zeros((k, length)), []
        last, seen = np.empty((k, 2, length)), np.zeros(k, dtype=np.int64)
        pool, held = np.empty((max(pairs, 1), 2, length)), np.zeros(2, dtype=np.int64)
        for _ in range(iterations):
            before, x = x.copy(), x @ operator.T + c
            if pairs:
                change = np.max(np.abs(x - before), axis=1) / np.max(np.abs(x), axis=1)
                secant_step(before.reshape(k, 3, n, 12), x.reshape(k, 3, n, 12), np.arange(k), np.arange(k),
                            k, change, floor, last, seen, pool, held)
            out.append(np.abs(x - exact).max() / np.abs(exact).max())
        return np.array(out)

    plain = errors(0)
    assert plain[-1] > 0.2 and np.all(np.diff(plain) < 0)
    for pairs in (3, 7):
        accelerated = errors(pairs)
        assert accelerated[1] > 0.5 and np.all(accelerated[2:] < 1e-13)
    assert np.array_equal(errors(7, floor=np.inf), plain)        # changes below the floor: plain
