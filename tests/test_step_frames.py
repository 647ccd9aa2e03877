"""The integrators' local-coordinate maps against the quaternion algebra of mbsim.rotations."""

import numpy as np

from mbsim import rotations as R
from mbsim.step_frames import (compose, displace, local, polynomial_bodies, stage_bodies, to_body,
                               to_global)

RNG = np.random.default_rng(7)


def _positions(shape):
    q = np.empty(shape + (7,))
    q[..., :3] = RNG.standard_normal(shape + (3,))
    q[..., 3:] = R.normalize(RNG.standard_normal(shape + (4,)))
    return q


def test_velocity_frames_match_the_rotation_matrix_and_invert():
    q = _positions((5, 4))                       # a batch of 5 states of 4 bodies
    u = RNG.standard_normal((5, 4, 6))
    a = R.rotation_matrix(q[..., 3:])
    v = to_global(q, u)
    assert np.allclose(v[..., :3], u[..., :3], rtol=0, atol=0)
    assert np.allclose(v[..., 3:], (a @ u[..., 3:, None])[..., 0], atol=1e-14)
    assert np.allclose(to_body(q, v), u, atol=1e-14)


def test_compose_is_a_left_rotation_and_local_inverts_it():
    q0 = _positions((4,))
    x = RNG.standard_normal((3, 4, 6)) * np.array([1, 1, 1, 0.8, 0.8, 0.8])   # |Θ| < π
    q = compose(q0, x)
    expected = R.normalize(R.multiply(R.from_rotation_vector(x[..., 3:]), q0[:, 3:]))
    sign = np.sign(np.sum(q[..., 3:] * expected, axis=-1, keepdims=True))
    assert np.allclose(q[..., 3:], sign * expected, atol=1e-14)
    assert np.allclose(q[..., :3], q0[:, :3] + x[..., :3], atol=1e-15)
    assert np.allclose(local(q0, q), x, atol=1e-12)
    tiny = np.zeros((4, 6))
    tiny[:, 3:] = 1e-10 * RNG.standard_normal((4, 3))          # series branches near identity
    assert np.allclose(local(q0, compose(q0, tiny)), tiny, rtol=0, atol=1e-15)   # round-off of p


def test_displace_is_rotate_body_exactly():
    """The compiled projection update does rotate_body's arithmetic in the same order: equal bit
    for bit, from round-off sized corrections (the series branch) to finite rotations."""
    for size in (1e-13, 1e-9, 1e-4, 1.0):
        q = _positions((50,))
        dx = size * RNG.standard_normal((50, 6))
        out = displace(q, dx)
        assert np.array_equal(out[:, :3], q[:, :3] + dx[:, :3])
        assert np.array_equal(out[:, 3:], R.rotate_body(q[:, 3:], dx[:, 3:]))
    q = _positions((5,))                                # one state moved along a batch of dx
    dx = 1e-7 * RNG.standard_normal((3, 5, 6))
    moved = displace(q, dx)
    for k in range(3):
        assert np.array_equal(moved[k, :, 3:], R.rotate_body(q[:, 3:], dx[k, :, 3:]))
        assert np.array_equal(moved[k, :, :3], q[:, :3] + dx[k, :, :3])


def test_stage_bodies_is_compose_then_to_body_exactly():
    q0 = _positions((4,))
    v0 = RNG.standard_normal((4, 6))
    w = RNG.standard_normal((3, 4, 12)) * 0.5
    q, u = stage_bodies(q0, v0, w)
    expected_q = compose(q0, w[..., :6])
    assert np.array_equal(q, expected_q)
    assert np.array_equal(u, to_body(expected_q, v0 + w[..., 6:]))


def test_polynomial_bodies_is_the_numpy_cubic_then_stage_bodies_exactly():
    q0 = _positions((4,))
    v0 = RNG.standard_normal((4, 6))
    coeff = RNG.standard_normal((3, 4, 12)) * 0.3
    for s in (0.37, np.array([0.1, 0.5, 1.0, 1.7])):
        sr = np.reshape(np.asarray(s), np.shape(s) + (1, 1))
        w = sr * coeff[0] + sr * sr * coeff[1] + sr**3 * coeff[2]
        q, u = polynomial_bodies(q0, v0, coeff, s)
        expected_q, expected_u = stage_bodies(q0, v0, w)
        assert q.shape == np.shape(s) + (4, 7)
        assert np.array_equal(q, expected_q) and np.array_equal(u, expected_u)
