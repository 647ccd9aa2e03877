"""Force elements and their compiled accumulation into the generalised forces.

- the compiled pass (``add_loads`` into one array, then ``g = [f ; Aᵀ n − ω' × J' ω']``) equals an
  independent NumPy assembly of every element's ``loads`` (repeated bodies, the ground, elements
  without ``add_loads``), for a small model and for the vehicle (tyres, bushings, bar, drive);
- the conservative loads are minus the gradient of the potential (central differences of the
  energy along ``(δr, δπ')``);
- internal elements keep momentum: their forces sum to zero and their moments about the origin
  cancel; the drive puts ``T/n`` about each spin axis and the reaction on the chassis;
- a batch of states with one time per state equals the states one by one.
"""

from pathlib import Path

import numpy as np
import pytest

from mbsim import rotations
from mbsim.dynamics import equations
from mbsim.model import ModelBuilder
from mbsim.state import kinematics
from mbsim.step_frames import displace
from mbsim.vehicle.elements import AntiRollBarElement, DriveElement

ROOT = Path(__file__).resolve().parents[1]


def build(actuated=True, drive=True):
    """Three free bodies with every built-in element type, an anti-roll bar and a drive."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("a", mass=2.0, inertia=(0.1, 0.2, 0.25), position=(0.0, 0.0, 1.0))
    b.body("b", mass=1.0, inertia=(0.05, 0.06, 0.07), position=(1.0, 0.2, 1.1))
    b.body("c", mass=3.0, inertia=(0.3, 0.4, 0.5), position=(0.5, 0.0, 1.5))
    extra = {"actuator": {"type": "harmonic", "amplitude": 3.0, "frequency": 1.0}} if actuated else {}
    b.force("coil", type="spring_damper", bodies=("ground", "a"), point=(0, 0, 2), point_j=(0, 0, 1),
            free_length=0.8, force_curve={"x": [-0.3, 0.0, 0.1, 0.4], "f": [-60.0, 0.0, 40.0, 300.0]},
            damping=5.0, **extra)
    b.force("link", type="spring_damper", bodies=("a", "b"), point=(0.2, 0, 1), point_j=(0.9, 0.2, 1.1),
            free_length=0.6, stiffness=800.0, damping=3.0)
    b.force("link2", type="spring_damper", bodies=("c", "a"), point=(0.5, 0.1, 1.4), point_j=(0.1, 0, 1.0),
            free_length=0.5, stiffness=300.0, damping=1.0)
    b.force("stop", type="bump_stop", bodies=("a", "c"), point=(0, 0, 1), point_j=(0.5, 0, 1.5),
            contact_length=0.8, stiffness=2e3, damping=10.0)
    b.force("rebound", type="bump_stop", bodies=("b", "c"), point=(1, 0.2, 1.1), point_j=(0.5, 0, 1.5),
            contact_length=0.5, stiffness=1e3, side="extension")
    b.bushing("bush", type="revolute", bodies=("b", "c"), point=(0.8, 0.1, 1.3), axis=(0, 1, 0),
              radial={"stiffness": 1e4}, axial={"stiffness": 5e3}, angular={"stiffness": 50.0})
    b.force("twist", type="rotational_spring_damper", bodies=("a", "b"), axis=(1, 0, 0),
            stiffness=20.0, damping=0.1)
    b.add_element(AntiRollBarElement(name="bar", links=np.array([0, 1]), chassis=2,
                                     sp=np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]),
                                     z0=np.array([-0.5, -0.4]), rate=400.0, damping=2.0, arm=0.2))
    if drive:
        b.add_element(DriveElement(wheels=np.array([0, 1]), chassis=2,
                                   axis_body=np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
                                   v_ref=0.0, gain=50.0, t_ss=0.0))
    return b.build()


def states(model, count, seed, speed=1.0):
    rng = np.random.default_rng(seed)
    n = model.n_bodies
    q = np.repeat(model.q0[None], count, axis=0)
    q[..., :3] += 0.05 * rng.standard_normal((count, n, 3))
    q[..., 3:] = rotations.rotate_body(q[..., 3:], 0.2 * rng.standard_normal((count, n, 3)))
    return q, speed * rng.standard_normal((count, n, 6))


def assembled(model, q, u, t):
    """``g`` of one state from the elements' ``loads`` (NumPy scatter, the protocol itself)."""
    kin = kinematics(q, u)
    n = model.n_bodies
    force, torque = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    for e in model.elements:
        rows = np.where(np.asarray(e.bodies) < 0, n, e.bodies)
        f, tq = e.loads(kin, t)
        np.add.at(force, rows, f)
        np.add.at(torque, rows, tq)
    wb = u[:, 3:]
    moment = np.einsum("kji,kj->ki", kin.A[:n], torque[:n]) - np.cross(wb, np.einsum("kij,kj->ki", model.inertias, wb))
    return np.concatenate([force[:n], moment], axis=1)


@pytest.fixture(scope="module")
def vehicle():
    from mbsim.vehicle.build import build_vehicle
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.road import read_road

    car = read_vehicle(ROOT / "data/vehicle/small_car.toml")
    road = read_road(ROOT / "data/roads/ten_bumps.toml")
    return build_vehicle(car, road, "bushing", 25.0).model


def test_compiled_generalized_forces_equal_the_assembled_element_loads(vehicle):
    for model, shift in ((build(), 0.0), (vehicle, 25.0)):
        q, u = states(model, 3, seed=1)
        if shift:                     # the vehicle near its design pose, rolling (tyres in contact)
            q = np.repeat(model.q0[None], 3, axis=0)
            q[..., 2] -= 0.01
            u = 0.1 * u
            u[..., 0] += shift
        times = np.array([0.1, 0.25, 0.4])
        g = equations(model).generalized_forces(kinematics(q, u), times)
        for k in range(3):
            reference = assembled(model, q[k], u[k], times[k])
            assert np.allclose(g[k], reference, rtol=1e-12, atol=1e-9 * np.max(np.abs(reference)))
        assert np.max(np.abs(g)) > 1.0


def test_conservative_loads_are_minus_the_gradient_of_the_energy():
    model = build(actuated=False)
    eq = equations(model)
    q = states(model, 1, seed=2)[0][0]
    u = np.zeros((model.n_bodies, 6))
    g = eq.generalized_forces(kinematics(q, u), 0.0)
    h = 1e-6
    grad = np.zeros_like(g)
    for k in range(model.n_bodies):
        for c in range(6):
            dx = np.zeros((model.n_bodies, 6))
            dx[k, c] = h
            grad[k, c] = (eq.energy(displace(q, dx), u, 0.0) - eq.energy(displace(q, -dx), u, 0.0)) / (2 * h)
    assert np.allclose(g, -grad, rtol=1e-6, atol=1e-6 * np.max(np.abs(g)))
    outputs = eq.outputs(q, u, 0.0)
    assert outputs["stop.penetration"] > 0 and outputs["stop.force"] > 0   # the stop is engaged
    assert abs(outputs["bar.twist"]) > 1e-3


def test_internal_elements_keep_momentum_and_the_drive_torque_is_shared():
    model = build(actuated=False)
    q, u = states(model, 1, seed=3)
    kin = kinematics(q[0], u[0])
    for e in model.elements:
        if e.names == ("gravity",):
            continue                                            # the only load from outside
        f, tq = e.loads(kin, 0.0)
        rows = np.asarray(e.bodies)
        moment = tq + np.cross(kin.r[rows], f)                  # about the origin (ground rows too)
        scale = np.max(np.abs(f)) + np.max(np.abs(tq))
        assert scale > 1e-3, e.names
        assert np.allclose(f.sum(axis=0), 0.0, atol=1e-12 * scale), e.names
        assert np.allclose(moment.sum(axis=0), 0.0, atol=1e-12 * scale), e.names
    drive = model.elements[-1]
    torque = drive.torque(kin)
    v_x = kin.v[2] @ kin.A[2][:, 0]
    assert torque == pytest.approx(-50.0 * v_x, rel=1e-14)
    _, tq = drive.loads(kin, 0.0)
    for m, w in enumerate(drive.wheels):
        assert np.allclose(tq[m], 0.5 * torque * kin.A[w] @ drive.axis_body[m], rtol=1e-14, atol=0)


def test_a_batch_of_states_equals_the_states_one_by_one():
    model = build()
    eq = equations(model)
    q, u = states(model, 4, seed=4)
    times = np.array([0.0, 0.1, 0.3, 0.7])
    g = eq.generalized_forces(kinematics(q, u), times)
    energy, outputs = eq.report(q, u, times)
    for k in range(4):
        single = eq.generalized_forces(kinematics(q[k], u[k]), times[k])
        assert np.allclose(g[k], single, rtol=1e-13, atol=0.0)
        e_k, out_k = eq.report(q[k], u[k], times[k])
        assert energy[k] == pytest.approx(e_k, rel=1e-13)
        for key, value in out_k.items():
            assert outputs[key][k] == pytest.approx(value, rel=1e-13, abs=1e-300), key
    # the actuator follows its own time in every state: 3 sin(2π t) on top of spring and damper
    kin = kinematics(q[1], u[1])
    coil = next(e for e in model.elements if "coil" in e.names)
    passive = next(e for e in build(actuated=False).elements if "coil" in e.names)
    assert (coil.outputs(kin, 0.3)["coil.force"] - passive.outputs(kin, 0.3)["coil.force"]
            == pytest.approx(3.0 * np.sin(2 * np.pi * 0.3), rel=1e-12))
