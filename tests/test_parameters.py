"""Parameters are data: the equations read p at evaluation time (docs/parameters.md).

- every element kind's analytic ``∂(loads)/∂p`` (bushings of the four types: scales, damping
  factors, law directions; spring and damper scales; anti-roll bar rate and damping; tyre
  vertical stiffness; drive torque) equals central differences of its loads (rel. 1e-6);
- ``Equations.parameter_derivatives`` equals central differences of the constrained
  accelerations, for single parameters and a vehicle group;
- a law direction equal to the law itself acts exactly as the law's scale (loads, derivatives);
- a scale set through p gives the same loads, and the same static equilibrium, as a model built
  with the scaled law; changing p shares the built model and its equations' structure;
- groups, unknown names and the documentation table.
"""

from pathlib import Path

import numpy as np
import pytest

from bushride.table import StiffnessLaw
from mbsim import rotations
from mbsim.dynamics import equations
from mbsim.laws import LawDirection
from mbsim.model import ModelBuilder, ModelError
from mbsim.parameters import ParameterError, table_markdown
from mbsim.state import kinematics
from mbsim.statics import static_equilibrium
from mbsim.vehicle.elements import AntiRollBarElement, DriveElement

ROOT = Path(__file__).resolve().parents[1]
REL = 1e-6


def table_law(k0, reach):
    """A stiffening table law F = k0 x (1 + 2 (x/reach)²) on 5 knots."""
    x = np.linspace(0.0, reach, 5)
    return StiffnessLaw(x, k0 * x * (1 + 2 * (x / reach) ** 2), k0 * (1 + 6 * (x / reach) ** 2))


LAWS = {"radial": table_law(2e4, 0.02), "axial": table_law(1e4, 0.02), "angular": table_law(50.0, 0.2),
        "x": table_law(2e4, 0.02), "y": table_law(3e4, 0.02), "z": table_law(1e4, 0.02),
        "rx": table_law(40.0, 0.2), "ry": table_law(60.0, 0.2), "rz": table_law(30.0, 0.2)}


def build(br_radial=LAWS["radial"]):
    """Three free bodies joined by bushings of every type (table laws; ``br_radial`` the radial
    entry of the revolute bushing ``br``), a spring with a curve and a damper, an anti-roll bar
    and a drive."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("a", mass=2.0, inertia=(0.1, 0.2, 0.25), position=(0.0, 0.0, 1.0))
    b.body("b", mass=1.0, inertia=(0.05, 0.06, 0.07), position=(1.0, 0.2, 1.1))
    b.body("c", mass=3.0, inertia=(0.3, 0.4, 0.5), position=(0.5, 0.0, 1.5))
    b.bushing("bs", type="spherical", bodies=("ground", "a"), point=(0.0, 0.0, 1.2), damping=0.02,
              radial=LAWS["radial"])
    b.bushing("br", type="revolute", bodies=("a", "b"), point=(0.5, 0.1, 1.0), axis=(0, 1, 0.2),
              radial=br_radial, axial=LAWS["axial"], angular=LAWS["angular"], damping=0.03)
    b.bushing("bc", type="cylindrical", bodies=("b", "c"), point=(0.8, 0.1, 1.3), axis=(1, 0, 0.3),
              radial=LAWS["radial"], angular=LAWS["angular"], damping=0.01)
    b.bushing("bg", type="general", bodies=("c", "ground"), point=(0.5, 0.0, 1.7), axis=(0, 0, 1),
              x_axis=(1, 0, 0), damping=0.02, **{c: LAWS[c] for c in ("x", "y", "z", "rx", "ry", "rz")})
    b.force("coil", type="spring_damper", bodies=("ground", "a"), point=(0, 0, 2), point_j=(0, 0, 1),
            free_length=0.8, force_curve={"x": [-0.3, 0.0, 0.1, 0.4], "f": [-60.0, 0.0, 40.0, 300.0]},
            damping=5.0)
    b.add_element(AntiRollBarElement(name="bar", links=np.array([0, 1]), chassis=2,
                                     sp=np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]),
                                     z0=np.array([-0.5, -0.4]), rate=400.0, damping=2.0, arm=0.2))
    b.add_element(DriveElement(wheels=np.array([0, 1]), chassis=2,
                               axis_body=np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
                               v_ref=1.0, gain=50.0, t_ss=3.0))
    model = b.build()
    return model, equations(model)


def states(model, count, seed):
    """Deformed, moving states near the built configuration."""
    rng = np.random.default_rng(seed)
    n = model.n_bodies
    q = np.repeat(model.q0[None], count, axis=0)
    q[..., :3] += 0.01 * rng.standard_normal((count, n, 3))
    q[..., 3:] = rotations.rotate_body(q[..., 3:], 0.05 * rng.standard_normal((count, n, 3)))
    return q, rng.standard_normal((count, n, 6))


def directions(model, seed=7):
    """A random law direction on the knots of every component of bushing ``br`` and ``bg.rz``."""
    rng = np.random.default_rng(seed)
    out = {}
    for bushing, comp in (("br", "radial"), ("br", "angular"), ("bg", "rz"), ("bs", "radial")):
        law = LAWS[comp]
        f = np.concatenate([[0.0], rng.normal(size=law.x.size - 1) * law.f[-1]])
        out[f"{bushing}.{comp}.direction:d{seed}"] = LawDirection(law.x, f, rng.normal(size=law.x.size) * law.k[0])
    return out


@pytest.fixture(scope="module")
def small():
    model, eq = build()
    return eq.with_directions(directions(model)).with_parameters(
        {"br.radial.direction:d7": 0.05, "bg.rz.direction:d7": -0.1})


@pytest.fixture(scope="module")
def vehicle():
    from mbsim.vehicle.build import build_vehicle
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.road import read_road

    car = read_vehicle(ROOT / "data/vehicle/small_car.toml")
    road = read_road(ROOT / "data/roads/ten_bumps.toml")
    return build_vehicle(car, road, "bushing", 25.0)


def element_loads(element, kin, args):
    out = np.zeros(kin.stacked[0].shape[:2] + (2, 3))
    element.add_loads(kin, 0.3, args, out)
    return out


def check_element_derivatives(eq, kin, elements):
    """Every parameter of each element: analytic ∂loads/∂p_j vs central differences of the loads."""
    checked = 0
    for e in eq.elements:
        if type(e).__name__ not in elements:
            continue
        p = eq.p[np.concatenate([eq.parameters.slots(x.name) for x in e.parameters])]
        which = np.arange(p.size)
        analytic = np.zeros((kin.stacked[0].shape[0], p.size) + kin.stacked[0].shape[1:2] + (2, 3))
        e.add_parameter_loads(kin, 0.3, eq.args_of(e), which, analytic)
        for j in which:
            h = 1e-6 * max(abs(p[j]), 1.0)
            up, down = p.copy(), p.copy()
            up[j] += h
            down[j] -= h
            fd = (element_loads(e, kin, e.prepare(up)) - element_loads(e, kin, e.prepare(down))) / (2 * h)
            scale = np.max(np.abs(fd))
            assert scale > 0, (e.parameters[j].name, "has no effect at the test states")
            err = np.max(np.abs(analytic[:, j] - fd))
            assert err <= REL * scale, (e.parameters[j].name, err, scale)
            checked += 1
    return checked


def test_every_bushing_spring_bar_and_drive_parameter_derivative_matches_differences(small):
    q, u = states(small.model, 3, seed=1)
    kinds = {"BushingForces", "SpringDamperSet", "AntiRollBarElement", "DriveElement"}
    count = check_element_derivatives(small, kinematics(q, u), kinds)
    assert count == len(small.parameters) == 2 * (1 + 3 + 2 + 6) + 4 + 2 + 2 + 1


def test_tyre_stiffness_derivative_matches_differences(vehicle):
    model = vehicle.model
    q = np.repeat(model.q0[None], 2, axis=0)
    q[..., 2] -= 0.01                                     # near the design pose, tyres loaded
    u = np.zeros((2, model.n_bodies, 6))
    u[..., 0] = 25.0
    u[1, :, 2] = 0.2
    count = check_element_derivatives(equations(model), kinematics(q, u), {"TireElement"})
    assert count == 4


def test_acceleration_derivatives_match_differences_with_constraints(vehicle):
    """∂u̇/∂p from the elements' derivatives and one Schur solve equals central differences of
    the constrained accelerations (the vehicle: 100+ joint equations), for a bushing scale,
    a damping factor, a group, the tyre stiffness, the bar rate and the drive torque."""
    eq = equations(vehicle.model)
    rng = np.random.default_rng(8)
    q = vehicle.model.q0.copy()
    q[:, :3] += 1e-3 * rng.standard_normal(q[:, :3].shape) - [0.0, 0.0, 0.01]
    q[:, 3:] = rotations.rotate_body(q[:, 3:], 1e-3 * rng.standard_normal(q[:, :3].shape))
    u = 0.1 * rng.standard_normal(vehicle.model.u0.shape)
    u[:, 0] += 25.0
    names = ["RB1_left.radial.scale", "SB_right.radial.damping", "front.axial.scale",
             "tire.FL.stiffness", "anti_roll_bar.rate", "drive.torque"]
    got = eq.parameter_derivatives(q, u, 0.0, names)
    assert got.shape == (len(names), vehicle.model.n_bodies, 6)
    for j, name in enumerate(names):
        x = float(eq.p[eq.parameters.slots(name)[0]])
        h = 1e-2 * max(abs(x), 1.0)           # u̇ is linear in each: no truncation error
        up = eq.with_parameters({name: x + h}).accelerations(q, u, 0.0)[0]
        down = eq.with_parameters({name: x - h}).accelerations(q, u, 0.0)[0]
        fd = (up - down) / (2 * h)
        assert np.max(np.abs(fd)) > 0
        assert np.max(np.abs(got[j] - fd)) <= 1e-5 * np.max(np.abs(fd)), name


def test_a_direction_equal_to_the_law_acts_as_its_scale():
    model, eq = build()
    law = LAWS["radial"]
    eq_d = eq.with_directions({"br.radial.direction:self": LawDirection.of(law)})
    q, u = states(model, 4, seed=3)
    by_scale = eq.with_parameters({"br.radial.scale": 1.1}).accelerations(q, u, 0.2)[0]
    by_direction = eq_d.with_parameters({"br.radial.direction:self": 0.1}).accelerations(q, u, 0.2)[0]
    np.testing.assert_allclose(by_direction, by_scale, rtol=1e-12, atol=1e-12 * np.max(np.abs(by_scale)))
    d = eq_d.parameter_derivatives(q, u, 0.2, ["br.radial.direction:self", "br.radial.scale"])
    np.testing.assert_allclose(d[:, 0], d[:, 1], rtol=1e-12, atol=1e-12 * np.max(np.abs(d)))


def test_scale_through_p_equals_the_model_built_with_the_scaled_law():
    """Loads and the static equilibrium of the nominal model with ``br.radial.scale = 1.1`` equal
    those of a model built with the 1.1-scaled law (to round-off / solver tolerance)."""
    model, eq = build()
    by_p = eq.with_parameters({"br.radial.scale": 1.1})
    built = build(LAWS["radial"].scaled(1.1))[1]
    q, u = states(model, 3, seed=2)
    ref = built.accelerations(q, u, 0.1)[0]
    np.testing.assert_allclose(by_p.accelerations(q, u, 0.1)[0], ref, rtol=1e-11,
                               atol=1e-11 * np.max(np.abs(ref)))
    a = static_equilibrium(by_p).state.q
    b = static_equilibrium(built).state.q
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    assert np.max(np.abs(a - static_equilibrium(model).state.q)) > 1e-5     # the scale matters
    assert by_p.model is model and equations(model).p[by_p.parameters.slots("br.radial.scale")] == 1.0


def test_the_scale_key_is_the_parameter_nominal_value():
    """``{stiffness = k, scale = s}`` keeps the law k and gives p the nominal s: the loads are
    those of stiffness s k."""
    def model(entry):
        b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
        b.body("m", mass=1.0, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
        b.bushing("hang", type="spherical", bodies=("ground", "m"), point=(0.0, 0.0, 0.0), radial=entry)
        return b.build()
    keyed, plain = model({"stiffness": 1e4, "scale": 1.3}), model({"stiffness": 1.3e4})
    eq = equations(keyed)
    assert eq.parameters.names == ("hang.radial.scale", "hang.radial.damping")
    np.testing.assert_array_equal(eq.p, [1.3, 0.01])
    q = keyed.q0.copy()
    q[0, :3] = (0.001, -0.002, 0.003)
    u = np.full((1, 6), 0.1)
    np.testing.assert_allclose(eq.accelerations(q, u, 0.0)[0], equations(plain).accelerations(q, u, 0.0)[0],
                               rtol=1e-14)


def test_changing_p_never_rebuilds():
    """Other values share the model, the joint table, the Schur ordering and the colouring; the
    cached nominal equations keep their p; p is read-only."""
    model, eq = build()
    other = eq.with_parameters({"bar.rate": 500.0, "coil.spring.scale": 2.0})
    assert other.model is eq.model and other._joints is eq._joints and other._order is eq._order
    assert other.colors is eq.colors and equations(model) is eq
    assert eq.p[eq.parameters.slots("bar.rate")] == 400.0 and other.p[other.parameters.slots("bar.rate")] == 500.0
    with pytest.raises(ValueError):
        other.p[0] = 3.0
    q, u = states(model, 1, seed=4)
    assert not np.allclose(other.accelerations(q[0], u[0], 0.0)[0], eq.accelerations(q[0], u[0], 0.0)[0])


def test_unknown_names_are_refused_with_the_valid_ones(vehicle):
    eq = equations(vehicle.model)
    with pytest.raises(ParameterError, match=r"unknown parameter 'front\.radial\.scal'; valid: .*front\.radial\.scale"):
        eq.with_parameters({"front.radial.scal": 1.1})
    with pytest.raises(ParameterError, match="law direction 'RB9_left.radial.direction:x'"):
        eq.with_directions({"RB9_left.radial.direction:x": LawDirection.of(LAWS["radial"])})
    with pytest.raises(ParameterError, match="on the law's knots"):
        eq.with_directions({"RB1_left.radial.direction:x": LawDirection.of(LAWS["radial"])})
    with pytest.raises(ModelError, match="unknown members"):
        ModelBuilder(gravity=(0, 0, -9.81)).body("m", mass=1.0, inertia=(1, 1, 1), position=(0, 0, 0)) \
            .parameter_group("g", ["nothing.scale"]).build()


def test_vehicle_groups_set_every_member_and_scales_multiply(vehicle):
    from mbsim.vehicle.build import scale_parameters
    eq = equations(vehicle.model)
    members = {eq.parameters.names[k] for k in eq.parameters.slots("front.radial.scale")}
    assert members == {f"{b}_{s}.radial.scale" for b in ("RB1", "RB2") for s in ("left", "right")}
    for group, names in (("rear.spring.scale", {"spring_RL.spring.scale", "spring_RR.spring.scale"}),
                         ("front.damper.scale", {"damper_FL.damper.scale", "damper_FR.damper.scale"}),
                         ("rear.tire.stiffness", {"tire.RL.stiffness", "tire.RR.stiffness"})):
        assert {eq.parameters.names[k] for k in eq.parameters.slots(group)} == names
    p = eq.with_parameters({"all.all.scale": 2.0, "front.radial.scale": 1.1}).p
    assert p[eq.parameters.slots("RB1_right.radial.scale")] == 1.1
    assert p[eq.parameters.slots("SB_left.radial.scale")] == 2.0
    values = scale_parameters({("all", "all"): 2.0, ("front", "radial"): 1.1})
    assert values["RB2_left.radial.scale"] == pytest.approx(2.2) and values["RB3_left.axial.scale"] == 2.0
    d = eq.parameter_derivatives(vehicle.model.q0, vehicle.model.u0, 0.0,
                                 ["front.radial.scale", "RB1_left.radial.scale", "RB1_right.radial.scale",
                                  "RB2_left.radial.scale", "RB2_right.radial.scale"])
    np.testing.assert_allclose(d[0], d[1:].sum(axis=0), rtol=1e-12, atol=1e-12 * np.max(np.abs(d)))
    scaled = eq.with_parameters({"RB1_left.radial.scale": 2.0})           # ∂/∂ln p = p ∂/∂p
    d_abs = scaled.parameter_derivatives(vehicle.model.q0, vehicle.model.u0, 0.0, ["RB1_left.radial.scale"])
    d_rel = scaled.parameter_derivatives(vehicle.model.q0, vehicle.model.u0, 0.0,
                                         ["RB1_left.radial.scale", "front.radial.scale"], relative=True)
    np.testing.assert_array_equal(d_rel[0], 2.0 * d_abs[0])
    np.testing.assert_allclose(d_rel[1], 2.0 * d_abs[0] + d[2:].sum(axis=0), rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(d)))


def test_the_documentation_table_is_the_code_s():
    text = (ROOT / "docs/parameters.md").read_text()
    assert table_markdown() in text, "docs/parameters.md is stale: paste mbsim.parameters.table_markdown()"


def test_a_simulation_reads_p_a_direction_as_its_scale():
    """simulate takes the equations: the run with the direction ε = 0.1 (direction = the law)
    equals the run with the scale 1.1, and differs from the nominal run."""
    from mbsim.integrate import simulate
    model, eq = build()
    start = static_equilibrium(model).state
    with_direction = eq.with_directions({"br.radial.direction:self": LawDirection.of(LAWS["radial"])})
    kick = start.with_(u=start.u + 0.2)
    runs = [simulate(system, 0.2, 0.01, state=kick) for system in
            (with_direction.with_parameters({"br.radial.direction:self": 0.1}),
             eq.with_parameters({"br.radial.scale": 1.1}), eq)]
    assert all(r.success for r in runs)
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-9)
    assert np.max(np.abs(runs[1].q - runs[2].q)) > 1e-6


def test_law_directions_reach_the_one_call_evaluation(small):
    """Equations with law directions and nonzero amplitudes (the FE design parameters' path)
    evaluated in one compiled call give the kernel-by-kernel accelerations bit for bit."""
    assert small.fused_plan()
    q, u = states(small.model, 4, seed=2)
    t = np.zeros(4)
    assert np.array_equal(small.accelerations(q, u, t)[0], small.accelerations_by_kernels(q, u, t)[0])
    plain = small.with_parameters({"br.radial.direction:d7": 0.0, "bg.rz.direction:d7": 0.0})
    assert not np.array_equal(small.accelerations(q, u, t)[0], plain.accelerations(q, u, t)[0])
