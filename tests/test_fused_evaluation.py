"""The constrained accelerations of a batch in one compiled call (mbsim.kernels.fused).

The call runs the same kernels in the same order as the kernel-by-kernel evaluation, so the two
must agree bit for bit — accelerations, multipliers and constraint violations — for every
element kind it takes (gravity, springs, bump stops, bushings of all four kinds, anti-roll bar,
drive, tyres), with and without joints and Baumgarte terms, for single states and batches,
and after the parameters change. Models it cannot take (an actuated spring, a driven joint, an
element without a fused kernel) are evaluated kernel by kernel.
"""

from pathlib import Path

import numpy as np
import pytest

from mbsim import rotations
from mbsim.dynamics import equations
from mbsim.model import ModelBuilder
from mbsim.vehicle.build import build_vehicle
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.elements import AntiRollBarElement, DriveElement
from mbsim.vehicle.road import read_road

ROOT = Path(__file__).resolve().parents[1]
LAWS = {
    "spherical": {"radial": {"stiffness": 2.0e3}},
    "cylindrical": {"radial": {"stiffness": 2.0e3}, "angular": {"stiffness": 50.0}},
    "revolute": {"radial": {"stiffness": 2.0e3}, "axial": {"stiffness": 1.0e3},
                 "angular": {"stiffness": 50.0}},
    "general": {"x": {"stiffness": 2.0e3}, "y": {"stiffness": 1.5e3}, "z": {"stiffness": 1.0e3},
                "rx": {"stiffness": 40.0}, "ry": {"stiffness": 30.0}, "rz": {"stiffness": 20.0}},
}


def mixed_model(joints=True, actuated=False, driven=False, twist=False):
    """Four bodies with every element kind the call takes (and, on request, one it does not)."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    for k, name in enumerate("abcd"):
        b.body(name, mass=1.0 + k, inertia=(0.1 + 0.01 * k, 0.2, 0.25 - 0.02 * k),
               position=(0.4 * k, 0.1 * k, 1.0 + 0.1 * k))
    extra = {"actuator": {"type": "harmonic", "amplitude": 3.0, "frequency": 1.0}} if actuated else {}
    b.force("coil", type="spring_damper", bodies=("ground", "a"), point=(0, 0, 2), point_j=(0, 0, 1),
            free_length=0.8, force_curve={"x": [-0.3, 0.0, 0.1, 0.4], "f": [-60.0, 0.0, 40.0, 300.0]},
            damping=5.0, **extra)
    b.force("link", type="spring_damper", bodies=("a", "b"), point=(0.1, 0, 1), point_j=(0.4, 0.1, 1.1),
            free_length=0.3, stiffness=800.0, damping=3.0)
    b.force("stop", type="bump_stop", bodies=("a", "c"), point=(0, 0, 1), point_j=(0.8, 0.2, 1.2),
            contact_length=0.9, stiffness=2e3, damping=10.0)
    b.force("rebound", type="bump_stop", bodies=("b", "d"), point=(0.4, 0.1, 1.1),
            point_j=(1.2, 0.3, 1.3), contact_length=0.7, stiffness=1e3, side="extension")
    pairs = {"spherical": ("a", "b"), "cylindrical": ("b", "c"), "revolute": ("c", "d"),
             "general": ("ground", "d")}
    for kind, bodies in pairs.items():
        keys = {} if kind == "spherical" else {"axis": (0.2, 0.3, 1.0)}
        if kind == "general":
            keys["x_axis"] = (1.0, 0.0, 0.0)
        b.bushing(f"bush_{kind}", type=kind, bodies=bodies, point=(0.5, 0.1, 1.2), damping=0.005,
                  **keys, **LAWS[kind])
    if twist:
        b.force("twist", type="rotational_spring_damper", bodies=("a", "b"), axis=(1, 0, 0),
                stiffness=20.0, damping=0.1)
    b.add_element(AntiRollBarElement(name="bar", links=np.array([0, 1]), chassis=2,
                                     sp=np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]),
                                     z0=np.array([-0.5, -0.4]), rate=400.0, damping=2.0, arm=0.2))
    b.add_element(DriveElement(wheels=np.array([0, 1]), chassis=2,
                               axis_body=np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
                               v_ref=1.0, gain=50.0, t_ss=5.0))
    if joints:
        b.joint("hinge", type="revolute", bodies=("ground", "a"), point=(0, 0, 1), axis=(0, 1, 0))
        b.joint("ball", type="spherical", bodies=("c", "d"), point=(1.0, 0.25, 1.25))
    if driven:
        b.joint("lift", type="driver", bodies=("ground", "b"), point=(0.4, 0.1, 1.1), axis=(0, 0, 1),
                coordinate="translation",
                motion={"type": "harmonic", "amplitude": 0.1, "frequency": 2.0})
    return b.build()


def vehicle_model(joints):
    car = read_vehicle(ROOT / "data" / "vehicle" / "small_car.toml")
    road = read_road(ROOT / "data" / "roads" / "ten_bumps.toml")
    return build_vehicle(car, road, joints, 25.0).model


def states(model, shape, seed):
    """States near the model's initial one (positions by ~1 cm and 0.1 rad, velocities ~1)."""
    rng = np.random.default_rng(seed)
    n = model.n_bodies
    q = np.broadcast_to(model.q0, shape + model.q0.shape).copy()
    q[..., :3] += 0.01 * rng.standard_normal(shape + (n, 3))
    q[..., 3:] = rotations.rotate_body(q[..., 3:], 0.1 * rng.standard_normal(shape + (n, 3)))
    return q, rng.standard_normal(shape + (n, 6))


MODELS = {"vehicle, bushings": lambda: vehicle_model("bushing"),
          "vehicle, ideal joints": lambda: vehicle_model("ideal"),
          "every element kind": mixed_model,
          "no joints": lambda: mixed_model(joints=False)}


@pytest.fixture(scope="module", params=sorted(MODELS))
def eq(request):
    return equations(MODELS[request.param]())


@pytest.mark.parametrize("shape", [(), (1,), (3,), (2, 3)])
@pytest.mark.parametrize("stabilize", [True, False])
def test_one_call_gives_the_kernels_numbers_bit_for_bit(eq, shape, stabilize):
    assert eq.fused_plan()
    q, u = states(eq.model, shape, seed=len(shape) + 7 * stabilize)
    t = np.full(shape, 0.3)
    fused = eq.accelerations(q, u, t, stabilize=stabilize, violations=True)
    kernels = eq.accelerations_by_kernels(q, u, t, stabilize=stabilize, violations=True)
    for a, b in zip(fused[:2], kernels[:2]):
        assert a.shape == b.shape
        assert np.array_equal(a, b)
    assert fused[2] == kernels[2]
    assert np.max(np.abs(fused[0])) > 1.0                        # loads and constraints at work


def test_the_plan_follows_the_parameters():
    eq = equations(vehicle_model("bushing"))
    moved = eq.with_parameters({"front.radial.scale": 1.5, "tire.FL.stiffness": 1.5e5})
    q, u = states(eq.model, (3,), seed=1)
    fused = moved.accelerations(q, u, np.zeros(3))[0]
    assert np.array_equal(fused, moved.accelerations_by_kernels(q, u, np.zeros(3))[0])
    assert not np.allclose(fused, eq.accelerations(q, u, np.zeros(3))[0], rtol=1e-6, atol=0.0)


@pytest.mark.parametrize("keys", [{"actuated": True, "joints": False}, {"driven": True}, {"twist": True}],
                         ids=["actuated spring", "driven joint", "element without a fused kernel"])
def test_models_the_call_cannot_take_are_evaluated_kernel_by_kernel(keys):
    """What keeps a model out of the one-call path still acts: the actuator's force and the
    driver's motion make the accelerations depend on time, the rotational spring adds its
    torques (against the same model without it). (The actuated spring acts on a free body: on the
    hinged one its line passes through the hinge and the reaction takes it all.)"""
    eq = equations(mixed_model(**keys))
    assert eq.fused_plan() is False
    q, u = states(eq.model, (2,), seed=3)
    times = np.array([0.1, 0.2])
    udot = eq.accelerations(q, u, times)[0]
    assert np.array_equal(udot, eq.accelerations_by_kernels(q, u, times)[0])
    change = eq.accelerations(q, u, times + 0.125)[0] - udot
    if "actuated" in keys:          # 3 N sin(2π t) along the coil on body a (1 kg), nothing else
        force = 3.0 * (np.sin(2 * np.pi * (times + 0.125)) - np.sin(2 * np.pi * times))
        assert np.allclose(np.linalg.norm(change[:, 0, :3], axis=1), np.abs(force) / 1.0, rtol=1e-9)
        assert np.max(np.abs(change[:, 1:, :3])) == 0.0
    elif "driven" in keys:          # the lift's 0.1 m at 2 Hz: (4π)² 0.1 = 16 m/s² of acceleration
        assert np.max(np.abs(change)) > 1.0
    else:
        assert np.array_equal(change, np.zeros_like(change))
        without = equations(mixed_model())
        assert without.fused_plan()
        assert np.max(np.abs(udot - without.accelerations(q, u, times)[0])) > 1.0


@pytest.mark.parametrize("joints", [True, False])
def test_a_run_iterates_in_one_call_with_the_same_numbers(joints):
    """radau5's Newton iteration with the model evaluated inside it
    (mbsim.kernels.newton.radau_iteration), and its step ends projected and evaluated in one
    call (mbsim.kernels.fused.projected_accelerations), against the same run evaluated kernel by
    kernel: the same steps, states and results, bit for bit; with and without joints."""
    from mbsim.integrate import simulate
    model = mixed_model(joints=joints)
    fused = equations(model)
    kernels = equations(model)
    object.__setattr__(kernels, "_plan", False)                  # as a model the call cannot take
    runs = [simulate(eq, 0.3, 0.01, rtol=1e-6, atol=1e-8) for eq in (fused, kernels)]
    assert runs[0].success and runs[0].stats.steps > 20
    assert np.array_equal(runs[0].step_times, runs[1].step_times)
    assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].u, runs[1].u)
    assert runs[0].stats.max_position_violation == runs[1].stats.max_position_violation


@pytest.mark.parametrize("joints", [True, False])
def test_the_difference_jacobian_in_one_call_is_the_kernels_one(joints):
    """mbsim.kernels.fused.difference_jacobian (position and velocity columns, colouring,
    scatter) against the integrator's difference Jacobian evaluated kernel by kernel, bit for
    bit, at a state off the initial one; and it is the accelerations' Jacobian (a central
    difference of one column agrees to 1e-5 relative)."""
    from mbsim.radau import RadauStepper
    model = mixed_model(joints=joints)
    q, u = states(model, (), seed=4)
    y = np.concatenate([q.ravel(), u.ravel()])
    fused, kernels = equations(model), equations(model)
    object.__setattr__(kernels, "_plan", False)
    steppers = [RadauStepper(eq, 0.0, y, 1.0) for eq in (fused, kernels)]
    assert np.array_equal(steppers[0].a0, steppers[1].a0)
    (kx, ku), (kx_ref, ku_ref) = (s.difference_jacobian() for s in steppers)
    assert np.array_equal(kx, kx_ref) and np.array_equal(ku, ku_ref)
    assert np.count_nonzero(kx) > 100 and np.count_nonzero(ku) > 100
    s = steppers[0]                     # column: velocity dof 2 of body 1, by central differences
    h = 1e-6
    col = 6 * 1 + 2
    moved = [s.v.copy(), s.v.copy()]
    moved[0][1, 2] += h
    moved[1][1, 2] -= h
    acc = [s._acc(s.q, v, 0.0) for v in moved]
    assert np.allclose(ku[:, col], ((acc[0] - acc[1]) / (2 * h)).ravel(), rtol=1e-5, atol=1e-5 * np.abs(ku).max())


def test_states_near_a_base_state_get_its_multipliers_corrected():
    """Equations.nearby (the sensitivities' moved states): accelerations of states a relative
    1e-7 from their base state, with the base's multipliers corrected once instead of a new
    Schur factorisation, give the difference quotient of the exact accelerations to 1e-6; far
    from the base (1e-2) the second-order error shows; without joints they are the
    accelerations themselves."""
    eq = equations(vehicle_model("bushing"))
    q0, u0 = states(eq.model, (3,), seed=8)
    udot0, lam0 = eq.accelerations(q0, u0, np.zeros(3))
    near = eq.nearby(q0, u0, lam0)
    base = np.array([0, 1, 2, 2, 1, 0], dtype=np.int64)
    rng = np.random.default_rng(9)
    dq, du = rng.standard_normal((6, eq.n, 7)), rng.standard_normal((6, eq.n, 6))
    dq[..., 3:] *= 0.1
    errors = []
    for step in (1e-7, 1e-2):
        q, u = q0[base] + step * dq, u0[base] + step * du
        exact = eq.accelerations(q, u, np.zeros(6))[0] - udot0[base]
        approx = near(np.ascontiguousarray(q), np.ascontiguousarray(u), base) - udot0[base]
        errors.append(np.max(np.abs(approx - exact)) / np.max(np.abs(exact)))
    assert errors[0] < 1e-6
    assert errors[1] > 1e3 * errors[0]
    free = equations(mixed_model(joints=False))                # no multipliers: the same numbers
    q, u = states(free.model, (2,), seed=10)
    assert np.array_equal(free.nearby(q, u, np.zeros((2, 0)))(q, u, np.array([0, 1])),
                          free.accelerations(q, u, np.zeros(2))[0])


def test_sensitivities_are_projected_in_one_call_with_the_same_numbers():
    """mbsim.kernels.fused.projected_sensitivities against the sensitivity stepper's projection
    kernel by kernel (frames, the velocity residuals' quotient, the Schur solve), bit for bit,
    for random sensitivities at a state off the constraints."""
    from mbsim.sensitivity import SensitivityReplay, SensitivityParameters
    model = vehicle_model("bushing")
    fused, kernels = equations(model), equations(model)
    object.__setattr__(kernels, "_plan", False)
    q, u = states(model, (), seed=12)
    y = np.concatenate([q.ravel(), u.ravel()])
    rng = np.random.default_rng(13)
    xi, eta = rng.standard_normal((2, 3, model.n_bodies, 6))
    q1, v1 = q.copy(), rng.standard_normal((model.n_bodies, 6))
    q1[:, :3] += 1e-4
    out = []
    for eq in (fused, kernels):
        rates = SensitivityParameters(eq, ("front.radial.scale", "rear.axial.scale", "tire.FL.stiffness"))
        stepper = SensitivityReplay(eq, 0.0, y, rates)
        out.append(stepper._projected(q1, v1, xi, eta))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert not np.allclose(out[0][0], xi)                       # the projection acts


def test_a_stage_sensitivity_solve_in_one_call_gives_the_calls_one_by_one_numbers():
    """mbsim.kernels.newton.sensitivity_solve (a step's whole iteration: moved states, their
    accelerations near the stages, residuals, the BLAS product and both LAPACK solves, update and
    convergence test, in one call) against sensitivity_moves, NearbyStates,
    sensitivity_residuals and mbsim.sensitivity.solved_update one by one, bit for bit, for
    random stage sensitivities and iteration matrices of the vehicle: the same stage
    sensitivities, contraction estimates, counts and verdict, with a parameter that leaves the
    batch after the first iteration (its estimate η = 0) and three that stay, with and without
    the secant step."""
    from mbsim.kernels.newton import secant_step, sensitivity_moves, sensitivity_residuals, sensitivity_solve
    from mbsim.lapack import addresses, getrf
    from mbsim.radau import ALPHA_BETA, GAMMA, TI, A, T
    from mbsim.sensitivity import NOISE_FLOOR, SECANT_FLOOR, SIZE_FLOOR, solved_update
    from mbsim.step_frames import to_global
    eq = equations(vehicle_model("bushing"))
    n, k, h, m = eq.n, 4, 2e-3, 6 * eq.n
    qs, us = states(eq.model, (3,), seed=21)
    vs = to_global(qs, us)
    udot, lam = eq.accelerations(qs, us, np.zeros(3))
    acc = np.ascontiguousarray(to_global(qs, udot))
    near = eq.nearby(qs, us, lam)
    rng = np.random.default_rng(22)
    s0, predicted = rng.standard_normal((k, n, 12)), 1e-2 * rng.standard_normal((k, 3, n, 12))
    fp = rng.standard_normal((k, 3, n, 6))
    b_r = rng.standard_normal((n, 6, 6))
    b_c = rng.standard_normal((n, 6, 6)) + 1j * rng.standard_normal((n, 6, 6))
    kx = rng.standard_normal((m, m))
    lu_r, piv_r, _ = getrf(np.asfortranarray(rng.standard_normal((m, m)) + m * np.eye(m)))
    lu_c, piv_c, _ = getrf(np.asfortranarray(rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m))
                                             + m * np.eye(m)))
    factors = (((lu_r, piv_r), kx, b_r), ((lu_c, piv_c), None, b_c))
    solve = (h, GAMMA / h, ALPHA_BETA.conjugate() / h, b_r, b_c, A, TI)
    iterations, tolerance = 3, 1e-300

    def one_call(eta0, pairs):
        ds, eta, counts = predicted.copy(), eta0.copy(), np.zeros(2, dtype=np.int64)
        made = sensitivity_solve(*near.plan.arguments, qs, vs, s0, ds, 1e-7, near.lam, near.factors, acc,
                                 fp, *solve[:3], A, TI, T, lu_r, piv_r, kx, b_r, lu_c, piv_c, b_c,
                                 addresses(), iterations, tolerance, NOISE_FLOOR, SIZE_FLOOR, pairs,
                                 SECANT_FLOOR, eta, counts)
        return made, ds, eta, counts.tolist()

    def one_by_one(eta0, pairs):
        ds, eta = predicted.copy(), eta0.copy()
        active, previous, floor, left, evaluated = np.arange(k), np.full(k, np.inf), np.zeros(1), k, 0
        last, seen = np.empty((k, 2, 36 * n)), np.zeros(k, dtype=np.int64)
        pool, held = np.empty((max(pairs, 1), 2, 36 * n)), np.zeros(2, dtype=np.int64)
        for it in range(iterations):
            now = active[:left].copy()
            part = ds[now]
            sigma, moved_q, moved_u = np.empty((left, 3)), np.empty((left, 3, n, 7)), np.empty((left, 3, n, 6))
            sensitivity_moves(qs, vs, s0[now], part, 1e-7, sigma, moved_q, moved_u)
            moved_udot = near(moved_q.reshape(-1, n, 7), moved_u.reshape(-1, n, 6),
                              np.tile(np.arange(3, dtype=np.int64), left))
            bx, rv = np.empty((3 * left, m)), np.empty((3 * left, m))
            sensitivity_residuals(moved_udot.reshape(left, 3, n, 6), moved_q, acc, vs, sigma,
                                  np.ascontiguousarray(fp[now]), s0[now], part, *solve, bx, rv)
            evaluated += 3 * left
            before = part.copy()
            left = solved_update(factors, bx, rv, s0[now], part, it, active, previous, eta, floor, tolerance)
            if pairs and left > 0:
                secant_step(before, part, now, active, left, previous, SECANT_FLOOR, last, seen, pool, held)
            ds[now] = part
            if left <= 0:
                return (-1 if left < 0 else it + 1), ds, eta, [evaluated, it + 1]
        return 0, ds, eta, [evaluated, iterations]

    for eta0, pairs, verdict, counts in (
            ([0.0, 1.0, 1.0, 1.0], 0, -1, [3 * (4 + 3 + 3), 3]),     # diverges at the third
            ([0.0, 1.0, 1.0, 1.0], 5, None, [3 * (4 + 3 + 3), 3]),
            ([0.0] * 4, 5, 1, [3 * 4, 1])):                          # all converge at once
        fused, reference = one_call(np.array(eta0), pairs), one_by_one(np.array(eta0), pairs)
        assert fused[0] == reference[0] and fused[3] == reference[3] == counts
        assert verdict is None or fused[0] == verdict
        assert np.array_equal(fused[1], reference[1]) and np.array_equal(fused[2], reference[2])
        assert not np.array_equal(fused[1], predicted)
    plain, secant = one_call(np.array([0.0, 1.0, 1.0, 1.0]), 0), one_call(np.array([0.0, 1.0, 1.0, 1.0]), 5)
    assert np.array_equal(plain[1][0], secant[1][0]) and not np.array_equal(plain[1][1:], secant[1][1:])


def test_nearby_states_serve_the_equations_at_other_parameters():
    """NearbyStates.of: the bases' multipliers and Schur factors serve the equations at other
    parameters. The Schur complement depends on the positions and masses only, so at the
    bases' own positions the one correction of λ is exact whatever the loads: a 30 % change of
    the front bushings and a doubled tyre rate give the moved equations' own accelerations to
    round-off. A model not evaluated in one call has no nearby states."""
    eq = equations(vehicle_model("bushing"))
    moved = eq.with_parameters({"front.radial.scale": 1.3, "tire.FL.stiffness": 2.0e5})
    q0, u0 = states(eq.model, (3,), seed=23)
    udot0, lam0 = eq.accelerations(q0, u0, np.zeros(3))
    base = np.arange(3, dtype=np.int64)
    borrowed = eq.nearby(q0, u0, lam0).of(moved)(q0, u0, base)
    exact = moved.accelerations(q0, u0, np.zeros(3))[0]
    change = np.max(np.abs(exact - udot0))
    assert change > 1.0                                          # the parameters act
    assert np.max(np.abs(borrowed - exact)) < 1e-9 * change
    driven = equations(mixed_model(driven=True))
    q, u = states(driven.model, (2,), seed=25)
    assert driven.nearby(q, u, driven.accelerations(q, u, np.zeros(2))[1]) is None


def test_outputs_of_some_elements_are_their_part_of_the_report():
    """Equations.outputs_of gives exactly the chosen elements' outputs of Equations.report."""
    from mbsim.forces import BushingForces
    model = vehicle_model("bushing")
    eq = equations(model)
    q, u = states(model, (4,), seed=24)
    chosen = tuple(e for e in model.elements if isinstance(e, BushingForces))
    outputs = eq.outputs_of(chosen, q, u, np.zeros(4))
    report = eq.report(q, u, np.zeros(4))[1]
    assert outputs and set(outputs) < set(report)
    assert all(np.array_equal(outputs[key], report[key]) for key in outputs)


@pytest.mark.parametrize("shape", [(), (3,)])
def test_parameter_derivatives_in_one_call_give_the_element_by_element_numbers(eq, shape):
    """Equations.parameter_derivatives through mbsim.kernels.fused.parameter_accelerations
    against the element-by-element path, bit for bit: every parameter of the model, relative
    and per unit, in weighted combinations, with the states' own Schur factors given; and
    the derivatives act (a tyre or bushing rate moves the accelerations)."""
    import copy
    names = tuple(eq.parameters.names)
    assert eq._parameter_plan(names)
    by_elements = copy.copy(eq)
    object.__setattr__(by_elements, "_parameter_plans", {names: False})
    q, u = states(eq.model, shape, seed=30 + len(shape))
    t = np.zeros(shape)
    weights = np.random.default_rng(31).standard_normal((3, len(names)))
    for options in ({"relative": True}, {}, {"weights": weights}):
        fused = eq.parameter_derivatives(q, u, t, names, **options)
        assert np.array_equal(fused, by_elements.parameter_derivatives(q, u, t, names, **options))
    assert np.max(np.abs(fused)) > 0.0
    if eq.nc and shape:
        factors = eq.nearby(q, u, eq.accelerations(q, u, t)[1]).factors
        assert np.array_equal(eq.parameter_derivatives(q, u, t, names, relative=True, factors=factors),
                              by_elements.parameter_derivatives(q, u, t, names, relative=True))


@pytest.mark.parametrize("joints", ["ideal", "bushing"])
def test_stage_terms_in_one_call_give_the_three_calls_numbers(joints):
    """Equations.stage_terms (mbsim.kernels.fused.stage_terms: accelerations, multipliers, Schur
    factors and parameter derivatives of a batch with the kinematics and joint terms once)
    against accelerations, nearby and parameter_derivatives one by one, bit for bit, for
    weighted combinations of every parameter of the vehicle, and for no parameter at all; and a
    model not evaluated in one call gets the three calls' numbers through the same method."""
    eq = equations(vehicle_model(joints))
    names = tuple(eq.parameters.names)
    weights = np.random.default_rng(33).standard_normal((4, len(names)))
    q, u = states(eq.model, (3,), seed=34)
    t = np.zeros(3)
    udot, lam, near, d = eq.stage_terms(q, u, t, names, weights)
    ref_udot, ref_lam = eq.accelerations(q, u, t)
    ref_near = eq.nearby(q, u, ref_lam)
    ref_d = eq.parameter_derivatives(q, u, t, names, weights=weights, factors=ref_near.factors)
    assert np.array_equal(udot, ref_udot) and np.array_equal(lam, ref_lam)
    assert np.array_equal(near.factors, ref_near.factors) and np.array_equal(near.lam, ref_near.lam)
    assert np.array_equal(d, ref_d) and np.max(np.abs(d)) > 0.0
    udot, lam, near, d = eq.stage_terms(q, u, t, ())       # no parameters: the output columns' use
    assert np.array_equal(udot, ref_udot) and np.array_equal(near.factors, ref_near.factors)
    assert d.shape == (3, 0, eq.n, 6)
    by_kernels = equations(mixed_model(driven=True))
    names = tuple(by_kernels.parameters.names)
    assert not by_kernels.fused_plan()
    q, u = states(by_kernels.model, (2,), seed=35)
    udot, lam, near, d = by_kernels.stage_terms(q, u, np.zeros(2), names)
    assert near is None and np.array_equal(udot, by_kernels.accelerations(q, u, np.zeros(2))[0])
    assert np.array_equal(d, by_kernels.parameter_derivatives(q, u, np.zeros(2), names))


def test_derivative_variants_skip_only_elements_whose_factors_are_all_zero():
    """Bushings and springs run in several derivative variants skip, in each variant, the
    elements it does not concern (all their scales zero): the loads equal those of each
    parameter's variant run alone (one variant: nothing skipped), bit for bit."""
    from mbsim.forces import BushingForces, SpringDamperSet
    from mbsim.state import kinematics
    model = vehicle_model("bushing")
    eq = equations(model)
    q, u = states(model, (2,), seed=40)
    kin = kinematics(q, u)
    checked = 0
    for element, args in zip(eq.elements, eq._args):
        if not isinstance(element, (BushingForces, SpringDamperSet)):
            continue
        which = np.arange(len(element.parameters))[::3]
        together = np.zeros((2, which.size, eq.n + 1, 2, 3))
        element.add_parameter_loads(kin, 0.0, args, which, together)
        for v, w in enumerate(which):
            alone = np.zeros((2, 1, eq.n + 1, 2, 3))
            element.add_parameter_loads(kin, 0.0, args, np.array([w]), alone)
            assert np.array_equal(together[:, v], alone[:, 0])
        assert np.max(np.abs(together)) > 0.0
        checked += 1
    assert checked >= 2
