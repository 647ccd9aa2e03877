"""Vehicle equilibrium at speed: load balance, axle loads, ride heights; bushings converge to ideal joints."""

from pathlib import Path

import numpy as np
import pytest

from mbsim.dynamics import equations
from mbsim.vehicle.build import build_vehicle
from mbsim.vehicle.data import read_vehicle
from mbsim.statics import static_equilibrium
from mbsim.vehicle.modes import FLAT
from mbsim.vehicle.ride import equilibrium_at_speed, rest_equilibrium

CAR = Path(__file__).resolve().parents[1] / "data" / "vehicle" / "small_car.toml"
V = 25.0


@pytest.fixture(scope="module")
def car():
    return read_vehicle(CAR)


@pytest.fixture(scope="module")
def ideal(car):
    return equilibrium_at_speed(car, FLAT, "ideal", V)


@pytest.fixture(scope="module")
def bushing(car):
    return equilibrium_at_speed(car, FLAT, "bushing", V)


@pytest.mark.parametrize("variant", ["ideal", "bushing"])
def test_tire_loads_add_up_to_the_weight(request, car, variant):
    vm, static = request.getfixturevalue(variant)
    loads = static.tire_loads
    assert sum(loads.values()) == pytest.approx(car.total_mass * car.gravity, rel=1e-3)
    # static axle split of the data set: 61 % front (docs/vehicle-data.md §B1), symmetric left/right
    front = (loads["FL"] + loads["FR"]) / static.weight
    assert front == pytest.approx(0.61, abs=0.005)
    assert loads["FL"] == pytest.approx(loads["FR"], rel=1e-6)


@pytest.mark.parametrize("variant", ["ideal", "bushing"])
def test_ride_starts_in_equilibrium_at_speed(request, variant):
    vm, static = request.getfixturevalue(variant)
    eq = static.equations                               # the ride model at the equilibrium's p
    assert eq.model is vm.model
    udot, _ = eq.accelerations(static.state.q, static.state.u, 0.0)
    c = vm.chassis
    assert np.max(np.abs(udot[c])) < 1e-4             # m/s² and rad/s², vs g = 9.81
    assert np.max(np.abs(udot)) < 1e-2                # every body (small parts: light, stiffly held)
    assert np.allclose(static.state.u[:, 0], V)        # every body moves at the speed
    torque = eq.p[eq.parameters.slots("drive.torque")]
    assert torque == static.drive_torque > 0            # the drive balances rolling resistance


def test_ideal_ride_heights_are_near_design(ideal, car):
    _, static = ideal
    h = static.ride_heights
    # wheel-centre heights = r0 - Fz/kz (tyre deflection of the static load)
    for corner, axle in (("FL", "front"), ("RL", "rear")):
        t = car.tires[axle]
        expected = t.radius - static.tire_loads[corner] / t.vertical_stiffness
        assert h[f"wheel_{corner}_z"] == pytest.approx(expected, abs=2e-4)
    assert abs(h["chassis_com_z"] - h["chassis_com_z_design"]) < 0.01   # springs' free lengths


def test_bushings_deform_by_millimetres_at_equilibrium(bushing):
    vm, static = bushing
    out = equations(vm.model).outputs(static.state.q, static.state.u, 0.0)
    radial = max(abs(out[f"RB1_{s}.radial"]) for s in ("left", "right"))
    assert 1e-5 < radial < 5e-3


def test_stiffer_bushings_converge_to_the_ideal_equilibrium(car):
    """The front knuckle's offset from the ideal-joint equilibrium (relative to the chassis) falls
    like 1/k when every bushing law is scaled by k (linear compliance)."""
    ideal = rest_equilibrium(car, FLAT)
    errors = []
    vm = build_vehicle(car, FLAT, "bushing", 0.0)
    for factor in (1.0, 10.0):
        eq = equations(vm.model).with_parameters({"all.all.scale": factor})
        state = static_equilibrium(eq, ideal, fixed=vm.neutral).state
        d = state.q[:, :3] - ideal.q[:, :3]
        errors.append(np.linalg.norm(d[vm.model.body_index("knuckle_FL")] - d[vm.chassis]))
    assert 1e-4 < errors[0] < 5e-3                           # about a millimetre of compliance
    assert errors[1] / errors[0] == pytest.approx(0.1, rel=0.2)


@pytest.mark.parametrize("variant", ["ideal", "bushing"])
def test_constrained_accelerations_solve_the_full_kkt_system(request, variant):
    """The compiled Schur-complement solve (rows renumbered by reverse Cuthill–McKee, envelope
    Cholesky) gives u̇ and λ that satisfy ``M u̇ + Φ_qᵀ λ = g`` and ``Φ_q u̇ = γ`` to round-off, at
    perturbed moving states of the vehicle (64 ideal-joint rows, or the bushing variant's 38)."""
    from mbsim import rotations
    vm, static = request.getfixturevalue(variant)
    eq = equations(vm.model)
    rng = np.random.default_rng(3)
    q = np.repeat(static.state.q[None], 2, axis=0)
    q[:, :, :3] += 1e-3 * rng.standard_normal(q[:, :, :3].shape)
    q[:, :, 3:] = rotations.rotate_body(q[:, :, 3:], 1e-3 * rng.standard_normal(q[:, :, :3].shape))
    u = static.state.u[None] + 0.1 * rng.standard_normal((2,) + static.state.u.shape)
    udot, lam = eq.accelerations(q, u, 0.0, stabilize=False)
    for k in range(2):
        kin = eq.kinematics(q[k], u[k])
        g = eq.generalized_forces(kin, 0.0).ravel()
        c = eq.constraints(kin, 0.0)
        m_udot = (udot[k] / eq.inverse_mass_times(np.ones_like(udot[k]))).ravel()
        assert np.allclose(m_udot + c.jac.T @ lam[k], g, rtol=0.0, atol=1e-8 * np.abs(g).max())
        assert np.allclose(c.jac @ udot[k].ravel(), c.gamma, rtol=0.0,
                           atol=1e-9 * max(1.0, np.abs(c.gamma).max()))


def test_equilibrium_at_speed_with_a_scale_in_p_equals_the_car_built_with_the_scaled_laws(car, bushing):
    """``front.radial.scale = 1.1`` set in p (one built model per stage, no rebuild for p) gives
    the equilibrium at speed of a car whose RB1 and RB2 radial laws are scaled by 1.1 in its data,
    to solver tolerance; and it differs from the nominal one."""
    from dataclasses import replace
    scaled = dict(car.bushings)
    for name in ("RB1", "RB2"):
        spec = scaled[name]
        scaled[name] = replace(spec, laws={**spec.laws, "radial": spec.laws["radial"].scaled(1.1)})
    vm_p, by_p = equilibrium_at_speed(car, FLAT, "bushing", V, parameters={"front.radial.scale": 1.1})
    vm_d, by_data = equilibrium_at_speed(replace(car, bushings=scaled), FLAT, "bushing", V)
    np.testing.assert_allclose(by_p.state.q, by_data.state.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(by_p.state.u, by_data.state.u, rtol=1e-9, atol=1e-9)
    assert by_p.drive_torque == pytest.approx(by_data.drive_torque, rel=1e-8)
    slots = by_p.equations.parameters.slots("front.radial.scale")
    assert np.all(by_p.equations.p[slots] == 1.1) and np.all(by_data.equations.p[slots] == 1.0)
    assert np.max(np.abs(by_p.state.q - bushing[1].state.q)) > 1e-6
