"""Equations of motion against exact solutions and conservation laws (issue §4)."""

import numpy as np
import pytest
from scipy.special import ellipk

from mbsim import rotations
from mbsim.assembly import AssemblyError, assemble
from mbsim.dynamics import equations
from mbsim.forces import ForceElement
from mbsim.integrate import simulate
from mbsim.model import ModelBuilder, ModelError
from mbsim.modes import linearize
from mbsim.motion import Polynomial
from mbsim.state import State
from mbsim.statics import static_equilibrium

G = 9.81


def _crossing_times(t, x):
    """Times where x crosses zero upwards, from a degree-5 fit through 6 samples around each."""
    out = []
    for k in np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0)):
        lo = max(0, k - 2)
        sl = slice(lo, lo + 6)
        coeff = np.polyfit(t[sl] - t[k], x[sl], 5)
        roots = np.roots(coeff)
        real = roots[np.abs(roots.imag) < 1e-9].real
        out.append(t[k] + real[np.argmin(np.abs(real - (t[k + 1] - t[k]) / 2))])
    return np.array(out)


def _pendulum(amplitude, joint):
    """Compound pendulum: rod of length 1 (CoM at 0.5), pivot at the origin, swinging in x–z."""
    m, length = 1.0, 1.0
    i_cm = m * length**2 / 12
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    l = length / 2
    p = rotations.from_axis_angle([0, 1, 0], -amplitude)    # body z along the rod, pointing down
    com = l * np.array([np.sin(amplitude), 0.0, -np.cos(amplitude)])
    b.body("rod", mass=m, inertia=(i_cm, i_cm, 1e-4), position=com,
           orientation=p)
    keys = {"axis": (0.0, 1.0, 0.0)} if joint == "revolute" else {}
    b.joint("pivot", type=joint, bodies=("ground", "rod"), point=(0.0, 0.0, 0.0), **keys)
    i_o = i_cm + m * l * l
    period = 4 * np.sqrt(i_o / (m * G * l)) * ellipk(np.sin(amplitude / 2) ** 2)
    return b.build(), period


@pytest.mark.parametrize("amplitude_deg, joint", [(5.0, "revolute"), (60.0, "spherical")])
def test_pendulum_period_matches_elliptic_integral(amplitude_deg, joint):
    model, period = _pendulum(np.radians(amplitude_deg), joint)
    res = simulate(model, 2.2 * period, 0.005, method="dop853", rtol=1e-12, atol=1e-13)
    assert res.success
    crossings = _crossing_times(res.times, res.q[:, 0, 0])
    assert crossings.size == 2
    assert abs((crossings[1] - crossings[0]) - period) < 1e-6 * period
    assert res.stats.max_position_violation < 1e-9


def _double_pendulum():
    """A spatial double pendulum of two spherical joints, the upper one to the ground."""
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("upper", mass=1.0, inertia=(0.1, 0.1, 0.01), position=(0.5, 0.0, 0.0),
           orientation=rotations.from_axis_angle([0, 1, 0], np.pi / 2), velocity=(0.0, 0.5, 0.0),
           angular_velocity=(0.0, 0.0, 1.0))
    b.body("lower", mass=0.7, inertia=(0.05, 0.06, 0.02), position=(1.0, 0.0, -0.4),
           velocity=(0.0, 1.0, 0.3), angular_velocity=(0.4, -0.3, 1.2))
    b.joint("top", type="spherical", bodies=("ground", "upper"), point=(0.0, 0.0, 0.0))
    b.joint("elbow", type="spherical", bodies=("upper", "lower"), point=(1.0, 0.0, 0.0))
    return b.build()


def test_spatial_double_pendulum_conserves_energy():
    model = _double_pendulum()
    state = assemble(model)
    res = simulate(model, 5.0, 0.05, method="dop853", rtol=1e-12, atol=1e-13, state=state)
    assert res.success
    eq = equations(model)
    kinetic = np.array([eq.energy(q, u, 0.0) - sum(e.energy(eq.kinematics(q, u), 0.0) for e in model.elements)
                        for q, u in zip(res.q, res.u)])
    drift = np.max(np.abs(res.energy - res.energy[0])) / np.max(kinetic)
    assert drift < 1e-7
    assert np.ptp(kinetic) > 0.1 * np.max(kinetic)          # the motion is far from trivial
    assert res.stats.max_position_violation < 1e-9


def test_projection_derivative_lands_on_the_linearised_constraints():
    """Spatial double pendulum (a joint to the ground: a row with one block): the projected
    changes satisfy Φ_q δx' = 0 and Φ_q δu' + ∂(Φ_q u − ν)/∂q · δx = 0 (the velocities are
    projected with the Jacobian at the unprojected positions, as :meth:`projection` does; dense
    Φ_q, the derivative by central differences), and projecting δx' again changes nothing."""
    from mbsim.state import kinematics
    from mbsim.step_frames import displace

    model = _double_pendulum()
    state = assemble(model)
    eq = equations(model)
    q, u = state.q, state.u
    rng = np.random.default_rng(4)
    dx, du = rng.standard_normal((3, eq.n, 6)), rng.standard_normal((3, eq.n, 6))
    px, pu = eq.projection_derivative(q, u, 0.0, dx, du)
    jac = eq.constraints(kinematics(q, u), 0.0).jac
    assert np.max(np.abs(px.reshape(3, -1) @ jac.T)) < 1e-12 * np.max(np.abs(px))

    def velocity_residual(qq):
        c = eq.constraints(kinematics(qq, u), 0.0)
        return c.jac @ u.ravel() - c.nu

    eps = 1e-6
    for k in range(3):
        rate = (velocity_residual(displace(q, eps * dx[k])) - velocity_residual(displace(q, -eps * dx[k]))) / (2 * eps)
        assert np.max(np.abs(jac @ pu[k].ravel() + rate)) < 1e-6 * np.max(np.abs(pu[k]))
    assert np.max(np.abs(pu - du)) > 1e-3                  # the velocities did move
    again = eq.projection_derivative(q, u, 0.0, px, pu)
    assert np.allclose(again[0], px, rtol=0, atol=1e-12 * np.max(np.abs(px)))


def _free_body(omega_body):
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.body("box", mass=2.0, inertia=(1.0, 2.0, 3.0), position=(0.0, 0.0, 0.0),
           angular_velocity=omega_body)
    return b.build()


@pytest.mark.parametrize("axis, flips", [(0, False), (1, True), (2, False)])
def test_torque_free_body_conserves_momentum_and_shows_intermediate_axis_instability(axis, flips):
    w = np.full(3, 0.01)
    w[axis] = 2.0
    model = _free_body(w)
    res = simulate(model, 20.0, 0.01, method="dop853", rtol=1e-11, atol=1e-12)
    a = rotations.rotation_matrix(res.q[:, 0, 3:])
    h = (a @ (model.inertias[0] @ res.u[:, 0, 3:, None]))[:, :, 0]
    assert np.max(np.abs(h - h[0])) < 1e-8 * np.linalg.norm(h[0])
    assert np.max(np.abs(res.energy - res.energy[0])) < 1e-9 * res.energy[0]
    flipped = np.min(res.u[:, 0, 3 + axis]) < 0
    assert flipped == flips


def test_slider_crank_positions_match_closed_form():
    r, length, omega = 0.2, 0.6, 2 * np.pi
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("crank", mass=1.0, inertia=(0.001, 0.004, 0.004), position=(r / 2, 0.0, 0.0))
    b.body("rod", mass=0.5, inertia=(0.001, 0.015, 0.015), position=(r + (length - r) / 2 - r / 2 + r / 2, 0.0, 0.0))
    b.body("slider", mass=0.3, inertia=(0.001, 0.001, 0.001), position=(r + length, 0.0, 0.0))
    b.joint("main", type="revolute", bodies=("ground", "crank"), point=(0, 0, 0), axis=(0, 0, 1))
    b.joint("pin", type="spherical", bodies=("crank", "rod"), point=(r, 0, 0))
    b.joint("wrist", type="universal", bodies=("rod", "slider"), point=(r + length, 0, 0),
            axis=(0, 0, 1), axis_j=(0, 1, 0))
    b.joint("guide", type="translational", bodies=("ground", "slider"), point=(r + length, 0, 0),
            axis=(1, 0, 0))
    b.joint("motor", type="driver", bodies=("ground", "crank"), point=(0, 0, 0), axis=(0, 0, 1),
            coordinate="rotation", motion=Polynomial((0.0, omega)))
    model = b.build()
    res = simulate(model, 1.0, 0.01, method="dop853", rtol=1e-10, atol=1e-12, state=assemble(model))
    theta = omega * res.times
    x = r * np.cos(theta) + np.sqrt(length**2 - (r * np.sin(theta)) ** 2)
    assert np.max(np.abs(res.q[:, 2, 0] - x)) < 1e-8
    assert np.max(np.abs(res.q[:, 0, 0] - r / 2 * np.cos(theta))) < 1e-8


def test_reactions_of_a_hanging_pendulum_balance_gravity():
    model, _ = _pendulum(0.0, "revolute")
    eq = equations(model)
    s = assemble(model)
    (reaction,) = eq.reactions(s.q, s.u, 0.0)
    assert np.allclose(reaction.force_j, [0.0, 0.0, G], atol=1e-10)      # pivot holds the weight
    assert np.allclose(reaction.force_i, -reaction.force_j)
    w = 3.0
    spun = s.with_(u=np.array([[-w * 0.5, 0.0, 0.0, 0.0, w, 0.0]]))   # v = ω × r
    (reaction,) = eq.reactions(spun.q, spun.u, 0.0)
    assert np.allclose(reaction.force_j, [0.0, 0.0, G + w * w * 0.5], atol=1e-9)   # + centripetal


def test_assembly_corrects_positions_and_velocities_and_names_bad_joints():
    model, _ = _pendulum(0.3, "revolute")
    q = model.q0.copy()
    q[0, :3] += [0.01, -0.02, 0.005]
    s = assemble(model, State(0.0, q, np.array([[0.3, 0.2, -0.1, 0.5, 1.0, 0.2]])))
    eq = equations(model)
    pos, vel = eq.violations(s.q, s.u, 0.0)
    assert pos < 1e-12 and vel < 1e-12
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("bar", mass=1.0, inertia=(0.1, 0.1, 0.1), position=(0.5, 0, 0))
    b.joint("a", type="distance", bodies=("ground", "bar"), point=(0, 0, 0), point_j=(0.5, 0, 0), length=0.2)
    b.joint("b", type="distance", bodies=("ground", "bar"), point=(2, 0, 0), point_j=(0.5, 0, 0), length=0.2)
    with pytest.raises(AssemblyError, match="joint '[ab]'.*cannot be satisfied"):
        assemble(b.build())
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("bar", mass=1.0, inertia=(0.1, 0.1, 0.1), position=(0.5, 0, 0))
    b.joint("hinge", type="revolute", bodies=("ground", "bar"), point=(0, 0, 0), axis=(0, 1, 0))
    b.joint("again", type="spherical", bodies=("ground", "bar"), point=(0, 0, 0))
    with pytest.raises(ModelError, match="joint 'again': redundant"):
        b.build(redundant="error")
    model = b.build()                     # default: the spherical's three equations are dropped
    assert [(r.joint, r.index) for r in model.removed_constraints] == [("again", k) for k in range(3)]
    assert equations(model).nc == 5


def test_static_equilibrium_and_mode_of_a_torsion_spring_pendulum():
    m, l, k = 2.0, 0.4, 30.0
    i_cm = 0.01
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("arm", mass=m, inertia=(0.005, i_cm, i_cm), position=(l, 0.0, 0.0))
    b.joint("hinge", type="revolute", bodies=("ground", "arm"), point=(0, 0, 0), axis=(0, -1, 0))
    b.force("spring", type="rotational_spring_damper", bodies=("ground", "arm"), axis=(0, -1, 0),
            stiffness=k, damping=0.05)
    model = b.build()
    eqm = static_equilibrium(model)
    theta = -np.arctan2(eqm.state.q[0, 2], eqm.state.q[0, 0])      # droop below horizontal
    assert abs(k * theta - m * G * l * np.cos(theta)) < 1e-8
    i_o = i_cm + m * l * l
    k_eff = k + m * G * l * np.sin(theta)
    (mode,) = linearize(model, eqm.state).modes
    assert abs(mode.frequency_Hz - np.sqrt(k_eff / i_o) / (2 * np.pi)) < 1e-6 * mode.frequency_Hz
    assert abs(mode.damping_ratio - 0.05 / (2 * np.sqrt(k_eff * i_o))) < 1e-6


def test_mass_on_spring_statics_and_modes():
    m, k, c = 3.0, 1200.0, 6.0
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("mass", mass=m, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, -0.5))
    b.joint("slide", type="translational", bodies=("ground", "mass"), point=(0, 0, -0.5), axis=(0, 0, 1))
    b.force("coil", type="spring_damper", bodies=("ground", "mass"), point=(0, 0, 0), point_j=(0, 0, -0.5),
            free_length=0.5, stiffness=k, damping=c)
    model = b.build()
    eqm = static_equilibrium(model)
    assert abs(eqm.state.q[0, 2] - (-0.5 - m * G / k)) < 1e-10
    (mode,) = linearize(model, eqm.state).modes
    assert abs(mode.frequency_Hz - np.sqrt(k / m) / (2 * np.pi)) < 1e-6 * mode.frequency_Hz
    assert abs(mode.damping_ratio - c / (2 * np.sqrt(k * m))) < 1e-6


def test_batched_accelerations_equal_one_by_one():
    """A batch of states (as the implicit integrators evaluate stages) gives the single results,
    for every element type, a driver with time, and a user element without batch support."""
    class Drag(ForceElement):
        names = ("drag",)
        bodies = np.array([1])

        def loads(self, kin, t, args=None):
            return -0.3 * kin.v[[1]], np.zeros((1, 3))

    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("a", mass=2.0, inertia=(0.1, 0.2, 0.25), position=(0.0, 0.0, 1.0))
    b.body("b", mass=1.0, inertia=(0.05, 0.06, 0.07), position=(1.0, 0.0, 1.0))
    b.body("c", mass=1.5, inertia=(0.05, 0.06, 0.07), position=(2.0, 0.0, 1.0))
    b.joint("hinge", type="revolute", bodies=("ground", "a"), point=(0, 0, 1), axis=(0, 1, 0))
    b.joint("motor", type="driver", bodies=("ground", "a"), point=(0, 0, 1), axis=(0, 1, 0),
            coordinate="rotation", motion=Polynomial((0.0, 0.5, 0.2)))
    b.joint("ball", type="spherical", bodies=("a", "b"), point=(0.5, 0, 1))
    for kind, comps in (("spherical", {"radial": {"stiffness": 1e4}}),
                        ("general", {c: {"stiffness": 1e3} for c in ("x", "y", "z", "rx", "ry", "rz")})):
        extra = {} if kind == "spherical" else {"axis": (0, 0, 1), "x_axis": (1, 0, 0)}
        b.bushing(f"bush_{kind}", type=kind, bodies=("b", "c"), point=(1.5, 0, 1), **extra, **comps)
    b.force("coil", type="spring_damper", bodies=("ground", "c"), point=(2, 0, 2), point_j=(2, 0, 1),
            free_length=0.8, stiffness=500.0, damping=5.0, actuator={"type": "harmonic", "amplitude": 3.0, "frequency": 1.0})
    b.force("stop", type="bump_stop", bodies=("ground", "c"), point=(2, 0, 2), point_j=(2, 0, 1),
            contact_length=1.2, stiffness=1e4, damping=10.0)
    b.force("twist", type="rotational_spring_damper", bodies=("a", "b"), axis=(1, 0, 0), stiffness=20.0, damping=0.1)
    b.force("push", type="applied_load", body="b", force=(1.0, 2.0, 0.0), torque=(0.0, 0.0, 0.5),
            motion={"type": "harmonic", "amplitude": 1.0, "frequency": 2.0})
    b.add_element(Drag())
    model = b.build()
    eq = equations(model)
    rng = np.random.default_rng(5)
    q = np.repeat(model.q0[None], 3, axis=0)
    q[:, :, :3] += 0.01 * rng.standard_normal((3, 3, 3))
    q[:, :, 3:] = rotations.rotate_body(q[:, :, 3:], 0.05 * rng.standard_normal((3, 3, 3)))
    u = rng.standard_normal((3, 3, 6))
    times = np.array([0.1, 0.4, 0.7])
    batched, lam = eq.accelerations(q, u, times)
    for k in range(3):
        single, lam_k = eq.accelerations(q[k], u[k], times[k])
        assert np.allclose(batched[k], single, rtol=1e-12, atol=1e-10)
        assert np.allclose(lam[k], lam_k, rtol=1e-12, atol=1e-10)


def test_reverse_cuthill_mckee_numbering_is_scipys():
    """The Schur complement's row order is SciPy's reverse Cuthill–McKee numbering (same seeds
    and tie-breaks), on random symmetric patterns with and without self-couplings and with
    several components, so the factorisation and its round-off are those of SciPy's order."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    from mbsim.schur import reverse_cuthill_mckee as _reverse_cuthill_mckee
    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(1, 60))
        pattern = rng.random((n, n)) < rng.uniform(0.02, 0.4)
        pattern |= pattern.T
        np.fill_diagonal(pattern, rng.random(n) < 0.9)
        expected = reverse_cuthill_mckee(csr_matrix(pattern), symmetric_mode=True)
        assert np.array_equal(_reverse_cuthill_mckee(pattern), expected)


def test_the_schur_envelope_plan_is_the_one_its_definition_gives():
    """mbsim.schur.envelope_order (vectorised) against its definition written out row by row, on
    random constraint rows of one or two bodies (the ground is -1): rows couple when they share
    a body; in reverse Cuthill–McKee order each row's envelope starts at its first coupled row;
    one product per shared body of every envelope entry, in row, column, block order; below
    the diagonal, the rows whose envelope reaches each column, rising."""
    from mbsim.schur import envelope_order, reverse_cuthill_mckee
    rng = np.random.default_rng(5)
    for _ in range(50):
        nc, n = int(rng.integers(1, 40)), int(rng.integers(2, 12))
        cols = 6 * rng.integers(0, n, size=(nc, 2))
        cols[rng.random(nc) < 0.3, 0] = -1                             # rows on the ground
        blocks = [set(int(c) for c in row if c >= 0) for row in cols]
        coupled = np.array([[bool(blocks[p] & blocks[q]) for q in range(nc)] for p in range(nc)])
        order = reverse_cuthill_mckee(coupled)
        permuted = coupled[np.ix_(order, order)]
        first = [int(np.flatnonzero(permuted[a, :a + 1])[0]) for a in range(nc)]
        products = [(a, e, order[a], h, order[e], hq) for a in range(nc) for e in range(first[a], a + 1)
                    for h, c in enumerate(cols[order[a]]) if c >= 0
                    for hq, cq in enumerate(cols[order[e]]) if cq == c]
        below = [[e for e in range(a + 1, nc) if first[e] <= a] for a in range(nc)]
        got = envelope_order(cols)
        assert np.array_equal(got[0], order) and np.array_equal(got[1], first)
        assert np.array_equal(got[2], np.array(products, dtype=np.int64).reshape(-1, 6))
        assert np.array_equal(got[3], np.cumsum([0] + [len(b) for b in below]))
        assert np.array_equal(got[4], [e for b in below for e in b])
        assert all(x.dtype == np.int64 for x in got)


def test_accelerations_at_one_position_equal_those_of_each_state():
    """Equations.accelerations_at_position (the velocity columns of a difference Jacobian: one
    Schur factorisation for a batch of velocities) gives each state's constrained accelerations,
    Baumgarte terms included: a double pendulum with a damped bushing, positions off the
    constraints (Φ ≠ 0), random velocities (Φ_q u ≠ ν)."""
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("upper", mass=1.0, inertia=(0.1, 0.1, 0.01), position=(0.5, 0.0, 0.0))
    b.body("lower", mass=0.7, inertia=(0.05, 0.06, 0.02), position=(1.0, 0.0, -0.4))
    b.joint("top", type="spherical", bodies=("ground", "upper"), point=(0.0, 0.0, 0.0))
    b.joint("elbow", type="revolute", bodies=("upper", "lower"), point=(1.0, 0.0, 0.0), axis=(0, 1, 0))
    b.bushing("mount", type="spherical", bodies=("ground", "lower"), point=(1.0, 0.0, -0.4),
              radial={"stiffness": 2e3}, damping=0.05)
    model = b.build()
    eq = equations(model)
    rng = np.random.default_rng(11)
    q = model.q0.copy()
    q[:, :3] += 0.01 * rng.standard_normal((2, 3))
    q[:, 3:] = rotations.normalize(q[:, 3:] + 0.01 * rng.standard_normal((2, 4)))
    u = rng.standard_normal((7, 2, 6))
    one = eq.accelerations_at_position(q, u, 0.2)
    each = eq.accelerations(np.repeat(q[None], 7, axis=0), u, 0.2)[0]
    assert np.max(np.abs(eq.constraints(eq.kinematics(q, u[0]), 0.2).phi)) > 1e-3
    assert np.allclose(one, each, rtol=1e-12, atol=1e-12 * np.max(np.abs(each)))


def test_accelerations_and_report_in_one_pass_equal_the_two_calls():
    """The vehicle (bushings, springs, bump stops, anti-roll bars, tyres on a bump, drive,
    gravity) at 40 disturbed states, both variants: ``accelerations_and_report`` gives the
    accelerations, multipliers, energy and every output of ``accelerations`` and ``report``
    bit for bit, though each element that can adds its loads from its report's kernel pass."""
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.ride import equilibrium_at_speed
    from mbsim.vehicle.road import read_road
    from mbsim.vehicle.suspension import Joints
    car, road = read_vehicle("data/vehicle/small_car.toml"), read_road("data/roads/ten_bumps.toml")
    rng = np.random.default_rng(1)
    for joints in (Joints.BUSHING, Joints.IDEAL):
        _, static = equilibrium_at_speed(car, road, joints, 25.0)
        eq, b = static.equations, 40
        q = np.repeat(static.state.q[None], b, axis=0)
        q[:, :, 0] += rng.uniform(14.5, 16.5, (b, 1))          # the front wheels on the first bump
        q[:, :, 2] += rng.normal(0.0, 0.01, (b, 1))
        u = static.state.u[None] + rng.normal(0.0, 0.3, (b,) + static.state.u.shape)
        t = np.linspace(0.0, 1.0, b)
        udot, lam, energy, outputs = eq.accelerations_and_report(q, u, t)
        udot_2, lam_2 = eq.accelerations(q, u, t)
        energy_2, outputs_2 = eq.report(q, u, t)
        assert np.array_equal(udot, udot_2) and np.array_equal(lam, lam_2)
        assert np.array_equal(energy, energy_2)
        assert outputs.keys() == outputs_2.keys()
        assert all(np.array_equal(outputs[k], outputs_2[k]) for k in outputs)
        assert np.max(np.abs(outputs["tire.FL.fz"] - outputs["tire.RL.fz"])) > 0.0
