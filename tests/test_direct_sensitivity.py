"""Direct differentiation in radau5 (mbsim.sensitivity): closed forms, an initial-state
sensitivity, and a constrained system against central differences on the frozen step sequence."""

import numpy as np
import pytest

from mbsim.dynamics import equations
from mbsim.integrate import simulate
from mbsim.model import ModelBuilder
from mbsim.sensitivity import SensitivityParameters, equilibrium_sensitivity
from mbsim.state import State
from mbsim.statics import static_equilibrium

COMPLEX_STEP = 1e-30


def _complex_step(f, x):
    """df/dx of an analytic closed form, exact to round-off."""
    return f(x + 1j * COMPLEX_STEP).imag / COMPLEX_STEP


# -- a mass on a linear spring–damper bushing ---------------------------------------------------
M, K, B, V0 = 2.5, 1.0e4, 0.002, 0.1


def _mass(factor=1.0):
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.body("mass", mass=M, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    b.bushing("mount", type="spherical", bodies=("ground", "mass"), point=(0.0, 0.0, 0.0),
              radial={"stiffness": K * factor}, damping=B)
    return b.build()


def _mass_x(t, ln_k, ln_v0=np.log(V0), velocity=False):
    """``m ẍ + b k ẋ + k x = 0``, ``x(0) = 0``, ``ẋ(0) = v0`` (damping b × stiffness): x, or ẋ."""
    k, v0 = np.exp(ln_k), np.exp(ln_v0)
    wn = np.sqrt(k / M)
    zeta = B * k / (2.0 * np.sqrt(k * M))
    wd = wn * np.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * wn * t)
    if velocity:
        return v0 * decay * (np.cos(wd * t) - zeta * wn / wd * np.sin(wd * t))
    return v0 / wd * decay * np.sin(wd * t)


def _mass_state(model):
    return State(0.0, model.q0, np.array([[V0, 0.0, 0.0, 0.0, 0.0, 0.0]]))


def test_stiffness_sensitivity_of_a_mass_on_a_bushing_is_the_closed_form():
    model = _mass()
    res = simulate(model, 0.5, 0.005, rtol=1e-8, atol=1e-10, state=_mass_state(model),
                   sensitivity=["mount.radial.scale"])
    assert res.success
    exact = _complex_step(lambda lk: _mass_x(res.times, lk), np.log(K))
    got = res.sensitivities["mass.x", "mount.radial.scale"]
    assert np.max(np.abs(exact)) > 3e-3                   # the sensitivity is far from trivial
    assert np.max(np.abs(got - exact)) < 1e-7 * np.max(np.abs(exact))
    velocity = _complex_step(lambda lk: _mass_x(res.times, lk, velocity=True), np.log(K))
    assert np.max(np.abs(res.sensitivities["mass.vx", "mount.radial.scale"] - velocity)) \
        < 1e-6 * np.max(np.abs(velocity))
    assert np.all(res.sensitivities["mass.y", "mount.radial.scale"] == 0.0)


@pytest.mark.parametrize("failing", [1, 2])
def test_a_step_whose_iteration_fails_is_solved_without_the_secant_step_then_afresh(monkeypatch, failing):
    """When a step's stage iteration with the secant step does not converge, the step is
    solved again without it, then (that failing too) with a Jacobian at the step: with the
    first one or two attempts of every step made to fail, every step goes through the attempts
    in that order and the sensitivity is still the closed form to the same precision."""
    from mbsim import sensitivity
    calls = []
    iterate = sensitivity.SensitivityReplay._iterate

    def failing_iterate(self, *args):
        calls.append((args[-1], self._slow))
        return None if len(calls) % (failing + 1) else iterate(self, *args)
    monkeypatch.setattr(sensitivity.SensitivityReplay, "_iterate", failing_iterate)
    model = _mass()
    res = simulate(model, 0.5, 0.005, rtol=1e-8, atol=1e-10, state=_mass_state(model),
                   sensitivity=["mount.radial.scale"])
    assert res.success and calls
    attempts = [(sensitivity.SECANT_PAIRS, False), (0, False), (0, True)][:failing + 1]
    assert calls == attempts * (len(calls) // len(attempts)) and len(calls) % len(attempts) == 0
    exact = _complex_step(lambda lk: _mass_x(res.times, lk), np.log(K))
    got = res.sensitivities["mass.x", "mount.radial.scale"]
    assert np.max(np.abs(got - exact)) < 1e-7 * np.max(np.abs(exact))


def test_initial_state_sensitivity_adds_to_the_parameter_sensitivity():
    """The sensitivity equations are linear: started from ∂y(0)/∂ln v0 they give
    ∂x/∂ln k + ∂x/∂ln v0 of the closed form."""
    model = _mass()
    eta0 = np.zeros((1, 1, 6))
    eta0[0, 0, 0] = V0                                     # ∂v(0)/∂ln v0
    res = simulate(model, 0.3, 0.005, rtol=1e-8, atol=1e-10, state=_mass_state(model),
                   sensitivity=["mount.radial.scale"], initial_sensitivity=(np.zeros((1, 1, 6)), eta0))
    exact = (_complex_step(lambda lk: _mass_x(res.times, lk), np.log(K))
             + _complex_step(lambda lv: _mass_x(res.times, np.log(K), lv), np.log(V0)))
    got = res.sensitivities["mass.x", "mount.radial.scale"]
    assert np.max(np.abs(got - exact)) < 1e-7 * np.max(np.abs(exact))


# -- a pendulum on an ideal hinge with a torsional bushing: period sensitivity -----------------
KT, W0 = 2.0, 1e-3                      # N m/rad; initial angular velocity, rad/s (small swing)
ROD_M, ROD_I, HALF = 1.0, 0.02, 0.25    # kg, kg m² about the CoM, m (hinge to CoM)


def _pendulum(factor=1.0):
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("rod", mass=ROD_M, inertia=(ROD_I, ROD_I, 1e-3), position=(0.0, 0.0, -HALF),
           velocity=(-W0 * HALF, 0.0, 0.0), angular_velocity=(0.0, W0, 0.0))
    b.joint("hinge", type="revolute", bodies=("ground", "rod"), point=(0, 0, 0), axis=(0, 1, 0))
    stiff = {"stiffness": 1e4}
    b.bushing("spring", type="general", bodies=("ground", "rod"), point=(0, 0, 0), axis=(0, 1, 0),
              x_axis=(1, 0, 0), x=stiff, y=stiff, z=stiff, rx=stiff, ry=stiff,
              rz={"stiffness": KT * factor}, damping=0.0)        # rz: about the hinge axis
    return b.build()


def _swing(t, ln_k):
    """Small swing ``θ = (w0/ω) sin ωt``, ``ω² = (k + m g l) / I_O`` about the hinge."""
    i_o = ROD_I + ROD_M * HALF**2
    omega = np.sqrt((np.exp(ln_k) + ROD_M * 9.81 * HALF) / i_o)
    return W0 / omega * np.sin(omega * t)


def test_pendulum_period_sensitivity_on_a_constrained_system():
    model = _pendulum()
    res = simulate(model, 3.0, 0.01, rtol=1e-9, atol=1e-12, sensitivity=["spring.rz.scale"])
    assert res.success
    exact = _complex_step(lambda lk: _swing(res.times, lk), np.log(KT))   # ∂θ/∂ln k
    got = 2.0 * res.sensitivities["rod.e2", "spring.rz.scale"]                          # e2 = sin(θ/2)
    assert np.max(np.abs(exact)) > 1e-4 * W0 * 10          # grows with t: the period moves
    assert np.max(np.abs(got - exact)) < 1e-6 * np.max(np.abs(exact))


# -- direct differentiation against central differences on the frozen step sequence -------------
def _double(factor=1.0):
    """A rod on a hinge carrying a bob on a spherical bushing, swinging in 3-D."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("rod", mass=1.0, inertia=(0.02, 0.02, 1e-3), position=(0.0, 0.0, -0.25),
           velocity=(-0.5, 0.0, 0.0), angular_velocity=(0.0, 2.0, 0.0))
    b.body("bob", mass=0.5, inertia=(0.01, 0.012, 2e-3), position=(0.1, 0.0, -0.5),
           velocity=(-1.0, 0.3, 0.0), angular_velocity=(0.5, 2.0, -1.0))
    b.joint("hinge", type="revolute", bodies=("ground", "rod"), point=(0, 0, 0), axis=(0, 1, 0))
    b.bushing("tip", type="spherical", bodies=("rod", "bob"), point=(0.0, 0.0, -0.5),
              radial={"stiffness": 2e3 * factor}, damping=2e-3)
    return b.build()


def test_direct_sensitivities_equal_central_differences_on_the_frozen_steps():
    model = _double()
    opts = dict(rtol=1e-6, atol=1e-9)
    res = simulate(model, 1.0, 0.01, sensitivity=["tip.radial.scale"], **opts)
    base = simulate(model, 1.0, 0.01, **opts)
    np.testing.assert_array_equal(res.table, base.table)          # the run itself is unchanged
    h = 1e-4
    plus = simulate(_double(1 + h), 1.0, 0.01, schedule=base.step_times, **opts)
    minus = simulate(_double(1 - h), 1.0, 0.01, schedule=base.step_times, **opts)
    checked = 0
    for column in res.sensitivities.columns:
        central = (plus[column] - minus[column]) / (np.log1p(h) - np.log1p(-h))
        scale = np.max(np.abs(central))
        if scale < 1e-9:
            continue
        direct = res.sensitivities[column, "tip.radial.scale"]
        assert np.max(np.abs(direct - central)) < 2e-4 * scale, column
        checked += 1
    assert checked >= 20


def test_sensitivities_need_radau5():
    with pytest.raises(ValueError, match="radau5"):
        simulate(_mass(), 0.1, 0.01, method="sdirk3", sensitivity=["mount.radial.scale"])


def _hanging(factor=1.0):
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("mass", mass=M, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    b.bushing("mount", type="spherical", bodies=("ground", "mass"), point=(0.0, 0.0, 0.0),
              radial={"stiffness": K * factor}, damping=B)
    return b.build()


def test_static_equilibrium_sensitivity_is_the_closed_form():
    """A mass hanging on a linear bushing sags by m g / k: ∂z/∂ln k = m g / k."""
    model = _hanging()
    state = static_equilibrium(model).state
    xi, eta, _ = equilibrium_sensitivity(SensitivityParameters(equations(model), ("mount.radial.scale",)), state)
    assert abs(xi[0, 0, 2] - M * 9.81 / K) < 1e-9 * M * 9.81 / K
    assert np.max(np.abs(xi[0, 0, [0, 1, 3, 4, 5]])) < 1e-12 and np.all(eta == 0.0)


def test_constrained_equilibrium_sensitivity_against_rebuilt_equilibria():
    """A rod on a hinge held off the vertical by a torsional bushing and a side load: the
    equilibrium's change per ln k from its linear system equals central differences of
    equilibria of rebuilt models, and keeps the hinge (linearised constraints)."""
    def build(factor=1.0):
        b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
        b.body("rod", mass=ROD_M, inertia=(ROD_I, ROD_I, 1e-3), position=(0.0, 0.0, -HALF))
        b.joint("hinge", type="revolute", bodies=("ground", "rod"), point=(0, 0, 0), axis=(0, 1, 0))
        stiff = {"stiffness": 1e4}
        b.bushing("spring", type="general", bodies=("ground", "rod"), point=(0, 0, 0),
                  axis=(0, 1, 0), x_axis=(1, 0, 0), x=stiff, y=stiff, z=stiff, rx=stiff, ry=stiff,
                  rz={"stiffness": KT * factor}, damping=0.0)
        b.force("push", type="applied_load", body="rod", point=(0.0, 0.0, -HALF), force=(3.0, 0.0, 0.0))
        return b.build()
    model = build()
    state = static_equilibrium(model).state
    xi, _, _ = equilibrium_sensitivity(SensitivityParameters(equations(model), ("spring.rz.scale",)), state)
    h = 1e-5
    plus, minus = (static_equilibrium(build(f)).state.q[0] for f in (1 + h, 1 - h))
    central = (plus[:3] - minus[:3]) / (np.log1p(h) - np.log1p(-h))
    assert np.max(np.abs(central)) > 1e-3
    np.testing.assert_allclose(xi[0, 0, :3], central, rtol=1e-5, atol=1e-9)
    r = state.q[0, :3]
    assert abs(np.dot(xi[0, 0, :3], r)) < 1e-8            # the CoM moves on its circle


# -- the vehicle ---------------------------------------------------------------------------------
def _vehicle():
    from pathlib import Path

    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.road import read_road
    root = Path(__file__).resolve().parents[1]
    return read_vehicle(root / "data/vehicle/small_car.toml"), read_road(root / "data/roads/ten_bumps.toml")


def test_equilibrium_at_speed_sensitivity_equals_central_differences_of_the_steady_solve():
    """Positions, wheel spins and drive torque of the 90 km/h steady state: the linear system
    against the whole steady-state solve rerun at p (1 ± h)."""
    from mbsim.step_frames import local
    from mbsim.vehicle.ride import _steady_sensitivity, equilibrium_at_speed
    car, road = _vehicle()
    vm, static = equilibrium_at_speed(car, road, "bushing", 25.0)
    group, h = "front.radial.scale", 1e-4
    params, (xi, _) = _steady_sensitivity(vm, static, (group,))
    runs = [equilibrium_at_speed(car, road, "bushing", 25.0, parameters={group: 1 + s * h})[1]
            for s in (1, -1)]
    central = local(runs[1].state.q, runs[0].state.q) / (np.log1p(h) - np.log1p(-h))
    assert np.max(np.abs(central)) > 1e-3
    assert np.max(np.abs(xi[0] - central)) < 2e-3 * np.max(np.abs(central))
    torque = (runs[0].drive_torque - runs[1].drive_torque) / (np.log1p(h) - np.log1p(-h))
    assert abs(params.followers[0][1][0] - torque) < 2e-3 * abs(torque)


PAPER_GROUPS = ("front.radial.scale", "front.axial.scale", "front.angular.scale",
                "rear.radial.scale", "rear.axial.scale", "rear.angular.scale",
                "spherical.radial.scale")


def test_ride_sensitivities_equal_central_differences_on_the_frozen_steps():
    """The 90 km/h ten-bump ride through the first bump at the advised sensitivity tolerance,
    all seven paper groups, whose effects span four orders (rear.angular's on a_z is about 1e-4
    of the radial groups'): chassis z within 0.2 %, vertical and roll acceleration within 1 %
    (RMS, relative to each group's own) of central differences of rides replayed on the
    reference ride's steps (measured: at most 0.08 % for z, 0.35 % and 0.47 % for the
    accelerations; before the output columns' steps were scaled to each parameter's
    sensitivities, rear.angular's a_z was 2.0 % off)."""
    from mbsim.vehicle.ride import ride
    car, road = _vehicle()
    opts = dict(rtol=1e-4, atol=1e-6, t_end=0.9)
    h = 1e-3
    direct = ride(car, road, 25.0, "bushing", sensitivity=PAPER_GROUPS, **opts)
    rms = lambda x: np.sqrt(np.mean(np.square(x)))
    for group in PAPER_GROUPS:
        runs = [ride(car, road, 25.0, "bushing", parameters={group: 1 + s * h},
                     schedule=direct.step_times, **opts) for s in (1, -1)]
        for column, bound in (("chassis.z", 2e-3), ("chassis.az", 1e-2), ("chassis.roll_acc", 1e-2)):
            central = (runs[0].columns[column] - runs[1].columns[column]) / (np.log1p(h) - np.log1p(-h))
            assert rms(central) > 0
            assert rms(direct.sensitivities[column, group] - central) < bound * rms(central), (group, column)


def test_ride_sensitivities_equal_adaptive_central_differences_at_tight_tolerance():
    """The same ride at rtol 1e-7 against central differences of rides on their own adaptive
    steps (h = 1e-3): front.radial's chassis z within 0.2 %, vertical and roll acceleration
    within 1 % (measured 0.023 %, 0.24 % and 0.34 %; with h = 1e-2 the accelerations differ by
    0.65 % and 1.1 %, the quotient's own error)."""
    from mbsim.vehicle.ride import ride
    car, road = _vehicle()
    opts = dict(rtol=1e-7, atol=1e-9, t_end=0.9)
    group, h = "front.radial.scale", 1e-3
    direct = ride(car, road, 25.0, "bushing", sensitivity=(group,), **opts)
    runs = [ride(car, road, 25.0, "bushing", parameters={group: 1 + s * h}, **opts) for s in (1, -1)]
    rms = lambda x: np.sqrt(np.mean(np.square(x)))
    for column, bound in (("chassis.z", 2e-3), ("chassis.az", 1e-2), ("chassis.roll_acc", 1e-2)):
        central = (runs[0].columns[column] - runs[1].columns[column]) / (np.log1p(h) - np.log1p(-h))
        assert rms(central) > 0
        assert rms(direct.sensitivities[column, group] - central) < bound * rms(central), column


def test_a_combined_law_direction_equal_to_the_laws_is_their_scale_in_the_ride():
    """RB1's radial law direction δF = F on both sides, as one combined sensitivity parameter,
    gives the ride the sensitivities of the group RB1.radial.scale (to the difference quotients'
    precision): directions, combined parameters and scales are one mechanism."""
    from mbsim.laws import LawDirection
    from mbsim.vehicle.ride import ride
    car, road = _vehicle()
    law = car.bushings["RB1"].laws["radial"]
    names = tuple(f"RB1_{side}.radial.direction:law" for side in ("left", "right"))
    res = ride(car, road, 25.0, "bushing", rtol=1e-4, atol=1e-6, t_end=0.7,
               directions={n: LawDirection.of(law) for n in names},
               sensitivity={"rb1.law": names, "RB1.radial.scale": ("RB1.radial.scale",)})
    for column in ("chassis.z", "chassis.az", "RB1_left.radial"):
        a, b = res.sensitivities[column, "rb1.law"], res.sensitivities[column, "RB1.radial.scale"]
        assert np.max(np.abs(b)) > 0
        assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(b)), column


def _two_mounts(weak):
    """The mass on two bushings in parallel: ``mount`` (K) and ``weak`` (``weak`` × K)."""
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.body("mass", mass=M, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    for name, k in (("mount", K), ("weak", weak * K)):
        b.bushing(name, type="spherical", bodies=("ground", "mass"), point=(0.0, 0.0, 0.0),
                  radial={"stiffness": k}, damping=B)
    return b.build()


def test_a_parameter_of_little_effect_is_as_accurate_relative_to_itself():
    """Two parameters whose effects differ by five orders (``k = k_1 + k_2``: ``∂x/∂ln k_2 =
    k_2 ∂x/∂k``): the small one matches its closed form as closely, relative to itself, as the
    large one. Its stage sensitivities converge against their own size, and the output columns
    are differenced with a step scaled to them (a step fixed for sensitivities below one moved
    the states by round-off: 2e-5 relative error here)."""
    weak = 1e-5
    model = _two_mounts(weak)
    res = simulate(model, 0.5, 0.005, rtol=1e-6, atol=1e-8, state=_mass_state(model),
                   sensitivity=["mount.radial.scale", "weak.radial.scale"])
    assert res.success
    for name, k in (("mount", K), ("weak", weak * K)):
        other = K * (1.0 + weak) - k
        exact = _complex_step(lambda lk: _mass_x(res.times, np.log(np.exp(lk) + other)), np.log(k))
        got = res.sensitivities["mass.x", f"{name}.radial.scale"]
        assert np.max(np.abs(got - exact)) < 2e-6 * np.max(np.abs(exact)), name
