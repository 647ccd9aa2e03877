"""Euler-parameter algebra: identities, inverses, and derivatives against finite differences."""

import numpy as np
import pytest

from mbsim import rotations as R
from mbsim.stepper import dexp_inv

RNG = np.random.default_rng(3)


def _random_p(n=5):
    return R.normalize(RNG.standard_normal((n, 4)))


def _log(p):
    """Rotation vector of unit Euler parameters (test helper)."""
    p = p * np.sign(p[..., :1])
    s = np.linalg.norm(p[..., 1:], axis=-1, keepdims=True)
    return 2.0 * np.arctan2(s, p[..., :1]) * p[..., 1:] / s


def test_rotation_matrix_is_proper_orthogonal_and_composes():
    p, q = _random_p(), _random_p()
    a = R.rotation_matrix(p)
    assert np.allclose(a @ np.swapaxes(a, 1, 2), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(a), 1.0)
    assert np.allclose(R.rotation_matrix(R.multiply(p, q)), a @ R.rotation_matrix(q), atol=1e-14)


def test_matrix_formula_matches_nikravesh_definition():
    p = _random_p(1)[0]
    e0, e = p[0], p[1:]
    a = (2 * e0**2 - 1) * np.eye(3) + 2 * (np.outer(e, e) + e0 * R.skew(e))
    assert np.allclose(R.rotation_matrix(p), a, atol=1e-15)


def test_from_rotation_matrix_inverts_and_handles_sign():
    p = _random_p(200)
    back = R.from_rotation_matrix(R.rotation_matrix(p))
    assert np.allclose(back, p * np.sign(p[:, :1]), atol=1e-12)
    half_turns = R.from_axis_angle(np.eye(3), np.pi)
    assert np.allclose(R.rotation_matrix(R.from_rotation_matrix(R.rotation_matrix(half_turns))),
                       R.rotation_matrix(half_turns), atol=1e-12)


def test_cross_skew_and_axis_angle():
    a, b = RNG.standard_normal((4, 3)), RNG.standard_normal((4, 3))
    assert np.allclose(R.cross(a, b), np.cross(a, b))
    assert np.allclose((R.skew(a) @ b[:, :, None])[:, :, 0], np.cross(a, b))
    p = R.from_axis_angle([0, 0, 1], np.pi / 2)
    assert np.allclose(R.rotation_matrix(p) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_rotation_vector_series_is_continuous():
    small = np.array([3e-9, -2e-9, 1e-9])
    assert np.allclose(R.from_rotation_vector(small), R.from_rotation_vector(small * (1 + 1e-7)), atol=1e-15)
    phi = np.array([0.3, -0.2, 0.5])
    assert np.allclose(_log(R.from_rotation_vector(phi)), phi, atol=1e-14)


def test_pdot_and_l_g_matrices_against_finite_differences():
    p = _random_p(3)
    w_body = RNG.standard_normal((3, 3))
    h = 1e-6
    fd = (R.multiply(p, R.from_rotation_vector(h * w_body)) - R.multiply(p, R.from_rotation_vector(-h * w_body))) / (2 * h)
    assert np.allclose(R.p_dot(p, w_body), fd, atol=1e-9)
    pd = R.p_dot(p, w_body)
    assert np.allclose(2 * (R.l_matrix(p) @ pd[:, :, None])[:, :, 0], w_body, atol=1e-12)
    w = (R.rotation_matrix(p) @ w_body[:, :, None])[:, :, 0]
    assert np.allclose(2 * (R.g_matrix(p) @ pd[:, :, None])[:, :, 0], w, atol=1e-12)


def test_dexp_inverse_against_finite_differences():
    theta = np.array([[0.4, -0.7, 1.1], [1e-6, 2e-6, 0.0], [0.0, 0.0, 0.0]])
    w = RNG.standard_normal((3, 3))
    h = 1e-6
    p0 = R.from_rotation_vector(theta)
    plus = _log(R.multiply(R.from_rotation_vector(h * w), p0))     # global angular velocity w
    minus = _log(R.multiply(R.from_rotation_vector(-h * w), p0))
    plus[2], minus[2] = h * w[2], -h * w[2]
    assert np.allclose(dexp_inv(theta, w), (plus - minus) / (2 * h), atol=1e-8)


def test_twist_angle_and_gradients():
    frame = R.perpendicular_frame(np.array([[0.2, 0.3, 1.0]]))
    f_i, g_i, h = frame[:, :, 0], frame[:, :, 1], frame[:, :, 2]
    assert np.allclose(np.linalg.det(frame), 1.0)
    rot = R.rotation_matrix(R.from_axis_angle(h, 0.8))
    f_j = (rot @ f_i[:, :, None])[:, :, 0]
    theta, gi, gj = R.twist_angle(f_i, g_i, f_j)
    assert np.allclose(theta, 0.8)
    eps = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        turn = R.rotation_matrix(R.from_rotation_vector(e))
        tp = R.twist_angle(f_i, g_i, f_j @ turn.T)[0]
        tm = R.twist_angle(f_i, g_i, f_j @ turn)[0]
        assert np.allclose((tp - tm) / (2 * eps), gj[:, k], atol=1e-8)
        tp = R.twist_angle(f_i @ turn.T, g_i @ turn.T, f_j)[0]
        tm = R.twist_angle(f_i @ turn, g_i @ turn, f_j)[0]
        assert np.allclose((tp - tm) / (2 * eps), gi[:, k], atol=1e-8)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 0, 1], [0.3, -0.4, 0.8]])
def test_perpendicular_frame_uses_x_axis(axis):
    frame = R.perpendicular_frame(np.array(axis, float), np.array([0.0, 1.0, 0.0]) if axis != [0, 0, 1] else None)
    assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-14)
    assert np.allclose(frame[:, 2], np.array(axis) / np.linalg.norm(axis))
