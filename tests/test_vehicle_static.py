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
    # static axle split of the data set: 61 % front (vehicle-data §B1), symmetric left/right
    front = (loads["FL"] + loads["FR"]) / static.weight
    assert front == pytest.approx(0.61, abs=0.005)
    assert loads["FL"] == pytest.approx(loads["FR"], rel=1e-6)


@pytest.mark.parametrize("variant", ["ideal", "bushing"])
def test_ride_starts_in_equilibrium_at_speed(request, variant):
    vm, static = request.getfixturevalue(variant)
    eq = equations(vm.model)
    udot, _ = eq.accelerations(static.state.q, static.state.u, 0.0)
    c = vm.chassis
    assert np.max(np.abs(udot[c])) < 1e-4             # m/s² and rad/s², vs g = 9.81
    assert np.max(np.abs(udot)) < 1e-2                # every body (small parts: light, stiffly held)
    assert np.allclose(static.state.u[:, 0], V)        # every body moves at the speed
    assert vm.drive.t_ss > 0                           # the drive balances rolling resistance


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
    for factor in (1.0, 10.0):
        vm = build_vehicle(car, FLAT, "bushing", 0.0, scales={("all", "all"): factor})
        state = static_equilibrium(vm.model, ideal, fixed=vm.neutral).state
        d = state.q[:, :3] - ideal.q[:, :3]
        errors.append(np.linalg.norm(d[vm.model.body_index("knuckle_FL")] - d[vm.chassis]))
    assert 1e-4 < errors[0] < 5e-3                           # about a millimetre of compliance
    assert errors[1] / errors[0] == pytest.approx(0.1, rel=0.2)
