"""The compiled rotation log map of the general bushing: ``φ`` of ``exp([φ]×)`` and ``J_r⁻¹(φ)``.

Rotation matrices come from :func:`mbsim.rotations.from_rotation_vector` (Euler parameters) and
:func:`mbsim.rotations.rotation_matrix`; the inverse right Jacobian is checked against central
differences of ``φ`` along ``R(s) = R exp(s [ω]×)``, whose rate is ``φ̇ = J_r⁻¹(φ) ω``.
"""

import numpy as np
import pytest

from mbsim.rotations import from_rotation_vector, log_map, rotation_matrix


def matrix(phi):
    return rotation_matrix(from_rotation_vector(np.asarray(phi, dtype=float)))


def log(r):
    phi, j_inv = log_map(tuple(tuple(float(x) for x in rows) for rows in r))
    return np.array(phi), np.array(j_inv)


ANGLES = [0.0, 1e-9, 1e-5, 5e-3, 2e-2, 0.3, 1.0, 2.0, 2.8]
"""rad: zero, the series branch (θ < 10⁻²) and its switch-over, up to 0.9 π."""


@pytest.mark.parametrize("angle", ANGLES)
def test_log_map_inverts_the_rotation_vector(angle):
    rng = np.random.default_rng(int(1e3 * angle) + 1)
    axis = rng.normal(size=3)
    phi = angle * axis / np.linalg.norm(axis)
    got, _ = log(matrix(phi))
    assert np.allclose(got, phi, rtol=0.0, atol=1e-13 * max(1.0, 1.0 / (np.pi - angle)))


@pytest.mark.parametrize("angle", [1e-6, 5e-3, 2e-2, 0.3, 1.0, 2.0, 2.8])
def test_inverse_right_jacobian_is_the_rate_of_the_rotation_vector(angle):
    rng = np.random.default_rng(7)
    axis = rng.normal(size=3)
    phi = angle * axis / np.linalg.norm(axis)
    r = matrix(phi)
    _, j_inv = log(r)
    h = 1e-6
    for omega in np.eye(3):
        ahead, _ = log(r @ matrix(h * omega))
        behind, _ = log(r @ matrix(-h * omega))
        rate = (ahead - behind) / (2 * h)
        assert np.allclose(j_inv @ omega, rate, rtol=0.0, atol=2e-8)


def test_inverse_right_jacobian_closed_form_and_identity_limit():
    """``J_r⁻¹ = I + ½[φ]× + β [φ]×²`` with β = 1/θ² − (1 + cos θ)/(2 θ sin θ); at φ = 0, I."""
    phi = np.array([0.4, -0.7, 0.2])
    theta = np.linalg.norm(phi)
    skew = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    beta = 1 / theta**2 - (1 + np.cos(theta)) / (2 * theta * np.sin(theta))
    _, j_inv = log(matrix(phi))
    assert np.allclose(j_inv, np.eye(3) + 0.5 * skew + beta * skew @ skew, rtol=0.0, atol=1e-14)
    assert np.array_equal(log(np.eye(3))[1], np.eye(3))
    # J_r⁻¹ φ = φ: the rate along the axis is the angular velocity about it
    assert np.allclose(j_inv @ phi, phi, rtol=0.0, atol=1e-15)
