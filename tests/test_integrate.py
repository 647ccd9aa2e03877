"""Integrators against an exact solution, tolerance proportionality, drift control, failure handling."""

import numpy as np
import pytest

from mbsim.forces import ForceElement
from mbsim.integrate import simulate
from mbsim.model import ModelBuilder
from mbsim.state import State

M, K, C = 2.0, 800.0, 8.0


def _oscillator(k=K):
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.body("mass", mass=M, inertia=(0.01, 0.02, 0.03), position=(0.3, 0.0, 0.0))
    b.joint("rail", type="translational", bodies=("ground", "mass"), point=(0.3, 0, 0), axis=(1, 0, 0))
    b.force("coil", type="spring_damper", bodies=("ground", "mass"), point=(0, 0, 0), point_j=(0.3, 0, 0),
            free_length=0.25, stiffness=k, damping=C)
    return b.build()


def _exact(t, k=K):
    """x(t) − 0.25 for x(0) = 0.3, ẋ(0) = 0: underdamped free vibration."""
    wn = np.sqrt(k / M)
    z = C / (2 * np.sqrt(k * M))
    wd = wn * np.sqrt(1 - z * z)
    return 0.05 * np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))


@pytest.mark.parametrize("method, ratio, bound", [("radau5", 30.0, 1e-4), ("sdirk3", 30.0, 1e-4),
                                                  ("trbdf2", 12.0, 2e-3)])
def test_implicit_error_falls_with_the_tolerance(method, ratio, bound):
    """100× tighter tolerances: the global error falls by ~100^(p/(p̂+1)) (radau5: p = 5, order-3
    estimate → ~300; sdirk3: p = 3 with an order-2 estimate → ~100; trbdf2: p = 2 controlled by
    an order-3 estimate → ~22)."""
    errors = []
    for rtol in (1e-3, 1e-5):
        res = simulate(_oscillator(), 1.0, 0.01, method=method, rtol=rtol, atol=rtol * 1e-2)
        assert res.success
        errors.append(np.max(np.abs(res.q[:, 0, 0] - 0.25 - _exact(res.times))))
        assert res.stats.max_position_violation < 1e-12          # projection after every step
        assert np.allclose(np.linalg.norm(res.q[:, 0, 3:], axis=1), 1.0, atol=1e-14)
    assert errors[1] < errors[0] / ratio
    assert errors[1] < bound * 0.05          # relative to the amplitude, at rtol = 1e-5


def test_frozen_step_sequence_gives_smooth_finite_difference_sensitivities():
    """Replaying a reference run's steps (no error control) makes ∂x/∂ln k by forward differences
    far more accurate than differencing two adaptive runs (step-switching noise ~ tolerance)."""
    h, rtol = 0.01, 1e-3

    def run(k, schedule=None):
        res = simulate(_oscillator(k), 1.0, 0.01, rtol=rtol, atol=rtol * 1e-2, schedule=schedule)
        assert res.success
        return res

    reference = run(K)
    base, plus = run(K, reference.step_times), run(K * (1 + h), reference.step_times)
    assert np.array_equal(plus.step_times, reference.step_times)
    exact = (_exact(base.times, K * (1 + h)) - _exact(base.times)) / np.log1p(h)

    def error(a, b):
        return np.max(np.abs((b.q[:, 0, 0] - a.q[:, 0, 0]) / np.log1p(h) - exact))

    frozen, adaptive = error(base, plus), error(reference, run(K * (1 + h)))
    assert frozen < 0.02 * np.max(np.abs(exact)) and frozen < 0.2 * adaptive


def test_outputs_on_the_requested_grid_and_reported_statistics():
    res = simulate(_oscillator(), 0.5, 0.05)
    assert np.allclose(res.times, np.arange(11) * 0.05)
    assert res.stats.steps > 0 and res.stats.function_evaluations > res.stats.steps
    assert res.stats.rejected_steps is not None
    assert np.allclose(res.udot[0, 0, 0], -K * 0.05 / M)              # ẍ(0) = −k δ/m


def test_stiff_model_needs_few_implicit_steps():
    """k/m = 1e8 (ω = 1e4 rad/s), critically damped: the implicit method takes large steps."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("mass", mass=1.0, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, -0.1))
    b.bushing("mount", type="spherical", bodies=("ground", "mass"), point=(0, 0, -0.1),
              radial={"stiffness": 1e8}, damping=2e-4)
    res = simulate(b.build(), 1.0, 0.1, rtol=1e-6, atol=1e-9)
    assert res.success and res.stats.steps < 200
    assert abs(res.q[-1, 0, 2] - (-0.1 - 9.81 / 1e8)) < 1e-9


class _Exploding(ForceElement):
    """A force element that returns NaN after t = 0.2 s (to test failure handling)."""

    names = ("bomb",)
    bodies = np.array([0])

    def loads(self, kin, t, args=None):
        f = np.full((1, 3), np.nan if t > 0.2 else 0.0)
        return f, np.zeros((1, 3))


@pytest.mark.parametrize("method", ["radau5", "sdirk3", "dop853"])
def test_failure_keeps_results_and_names_the_time(method):
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("mass", mass=1.0, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    b.add_element(_Exploding())
    res = simulate(b.build(), 1.0, 0.05, method=method)
    assert not res.success
    assert "failed at t = 0.2" in res.message
    assert 0.15 <= res.times[-1] <= 0.2
    assert np.allclose(res.q[-1, 0, 2], -0.5 * 9.81 * res.times[-1] ** 2, atol=1e-8)
    assert res.final.t <= 0.2 + 1e-12 and np.all(np.isfinite(res.final.q))


def test_free_fall_from_a_given_state():
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("ball", mass=1.0, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    model = b.build()
    start = State(1.0, np.array([[0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0]]), np.array([[1.0, 0, 0, 0, 0, 0]]))
    res = simulate(model, 2.0, 0.25, state=start)
    t = res.times - 1.0
    assert np.allclose(res.q[:, 0, 2], 2.0 - 0.5 * 9.81 * t**2, atol=1e-10)
    assert np.allclose(res.q[:, 0, 0], t, atol=1e-12)
