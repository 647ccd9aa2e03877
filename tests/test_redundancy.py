"""Redundant joint equations: detected when a model is built, removed from its equations, and the
motion and reactions of the rest are those of the full, redundant system (issue #9, task 1)."""

import numpy as np
import pytest

from mbsim import redundancy, rotations
from mbsim.assembly import AssemblyError, assemble, check_independent
from mbsim.dynamics import equations
from mbsim.integrate import simulate
from mbsim.joints.types import JointTable
from mbsim.model import ModelBuilder, ModelError
from mbsim.modes import linearize
from mbsim.motion import Polynomial
from mbsim.state import kinematics
from mbsim.statics import static_equilibrium

G = 9.81
A, D = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])            # ground pivots (m)
B = 0.3 * np.array([np.cos(np.radians(60.0)), np.sin(np.radians(60.0)), 0.0])   # crank pin
C = D + 0.8 * np.array([np.cos(np.radians(100.0)), np.sin(np.radians(100.0)), 0.0])  # rocker pin
Z = (0.0, 0.0, 1.0)


def _link(b, name, p, q, mass):
    """A slender rod from p to q (body x along the rod)."""
    length = np.linalg.norm(q - p)
    angle = np.arctan2(q[1] - p[1], q[0] - p[0])
    b.body(name, mass=mass, inertia=(1e-4, mass * length**2 / 12, mass * length**2 / 12),
           position=(p + q) / 2, orientation=rotations.from_axis_angle([0, 0, 1], angle))


def _four_bar(joints: str) -> ModelBuilder:
    """Planar four-bar in the x–y plane, gravity −y, released from rest. ``"RRRR"``: four revolute
    joints about z (20 equations, rank 17); ``"RRSU"``: the coupler on a spherical joint at B and
    a universal joint at C (axis z on the coupler, cross axis ⟂ BC on the rocker), exactly 17
    independent equations and the same planar motion."""
    b = ModelBuilder(gravity=(0.0, -G, 0.0))
    _link(b, "crank", A, B, 1.0)
    _link(b, "coupler", B, C, 2.0)
    _link(b, "rocker", D, C, 1.5)
    b.joint("A", type="revolute", bodies=("ground", "crank"), point=A, axis=Z)
    if joints == "RRRR":
        b.joint("B", type="revolute", bodies=("crank", "coupler"), point=B, axis=Z)
        b.joint("C", type="revolute", bodies=("coupler", "rocker"), point=C, axis=Z)
    else:
        bc = (C - B) / np.linalg.norm(C - B)
        b.joint("B", type="spherical", bodies=("crank", "coupler"), point=B)
        b.joint("C", type="universal", bodies=("coupler", "rocker"), point=C, axis=Z,
                axis_j=np.cross(Z, bc))
    b.joint("D", type="revolute", bodies=("ground", "rocker"), point=D, axis=Z)
    return b


@pytest.fixture(scope="module")
def runs():
    """Both four-bars over 3 s (dop853, rtol 1e-11)."""
    out = {}
    for joints in ("RRRR", "RRSU"):
        model = _four_bar(joints).build()
        res = simulate(model, 3.0, 0.01, method="dop853", rtol=1e-11, atol=1e-12, state=assemble(model))
        assert res.success
        out[joints] = (model, res)
    return out


def test_the_loop_closing_joint_loses_its_out_of_plane_equations():
    model = _four_bar("RRRR").build()
    assert model.n_constraints == 20
    assert [(r.joint, r.index, r.meaning) for r in model.removed_constraints] == [
        ("D", 2, "d_z = 0"), ("D", 3, "f_i·h_j = 0"), ("D", 4, "g_i·h_j = 0")]
    assert equations(model).nc == 17
    assert model.redundancy_note == ("removed 3 redundant joint equations of 20 (rank 17): joint 'D' "
                                     "equations 2 (d_z = 0), 3 (f_i·h_j = 0), 4 (g_i·h_j = 0)")
    assert _four_bar("RRSU").build().removed_constraints == ()


def test_redundant_four_bar_moves_like_the_non_redundant_one(runs):
    (_, full), (_, exact) = runs["RRRR"], runs["RRSU"]
    assert np.ptp(full.q[:, 0, 0]) > 0.2                 # the crank swings through a large angle
    assert np.max(np.abs(full.q - exact.q)) < 1e-9
    assert np.max(np.abs(full.u - exact.u)) < 1e-8
    assert full.stats.max_position_violation < 1e-10
    assert np.ptp(full.energy) < 1e-8 * np.max(np.abs(full.energy))


def test_removed_equations_hold_along_the_motion(runs):
    model, res = runs["RRRR"]
    residuals = equations(model).removed_residuals(res.q, 0.0)
    assert residuals.shape == (res.times.size, 3)
    assert np.max(np.abs(residuals)) < 1e-10


def test_reduced_multipliers_solve_the_full_redundant_system(runs):
    model, res = runs["RRRR"]
    eq = equations(model)
    full = JointTable.pack(model.joint_sets)
    m = 6 * model.n_bodies
    for k in (0, 57, 143):
        q, u, t = res.q[k], res.u[k], float(res.times[k])
        udot, lam = eq.accelerations(q, u, t, stabilize=False)
        lam_full = eq.full_multipliers(lam)
        assert np.all(lam_full[[r.row for r in model.removed_constraints]] == 0.0)
        kin = kinematics(q, u)
        _, jac, gamma, _ = (x[0] for x in full.terms(kin, t, m))
        reduced = eq.constraints(kin, t)
        assert np.allclose(jac.T @ lam_full, reduced.jac.T @ lam, rtol=0, atol=1e-12 * np.max(np.abs(lam)))
        g = eq.generalized_forces(kin, t).ravel()
        mass_udot = np.concatenate([model.masses[:, None] * udot[:, :3],
                                    (model.inertias @ udot[:, 3:, None])[:, :, 0]], axis=1).ravel()
        scale = np.max(np.abs(g)) + np.max(np.abs(jac.T @ lam_full))
        assert np.max(np.abs(mass_udot + jac.T @ lam_full - g)) < 1e-12 * scale
        assert np.max(np.abs(jac @ udot.ravel() - gamma)) < 1e-12 * max(1.0, np.max(np.abs(gamma)))


def test_in_plane_ground_reactions_equal_those_of_the_non_redundant_four_bar(runs):
    """Planar statics of the loop is determinate: the in-plane forces at A and D are the same
    whichever equations carry the (indeterminate, here zero) out-of-plane ones."""
    for k in (0, 100, 199):
        forces = {}
        for joints, (model, res) in runs.items():
            rs = {r.name: r for r in equations(model).reactions(res.q[k], res.u[k], float(res.times[k]))}
            forces[joints] = np.array([rs["A"].force_j[:2], rs["D"].force_j[:2]])
        assert np.max(np.abs(forces["RRRR"] - forces["RRSU"])) < 1e-8 * np.max(np.abs(forces["RRSU"]))
        assert np.max(np.abs(forces["RRSU"])) > 1.0


def test_redundant_error_names_the_joint():
    with pytest.raises(ModelError, match=r"joint 'D': redundant constraints \(rank 17 of 20 .*d_z = 0"):
        _four_bar("RRRR").build(redundant="error")
    with pytest.raises(ModelError, match="redundant = 'keep' unknown; valid: remove, error"):
        _four_bar("RRRR").build(redundant="keep")
    assert _four_bar("RRSU").build(redundant="error").removed_constraints == ()


def test_a_model_without_redundancy_evaluates_exactly_the_full_joint_table():
    model = _four_bar("RRSU").build()
    eq = equations(model)
    rng = np.random.default_rng(3)
    q = model.q0 + np.concatenate([0.01 * rng.standard_normal((3, 3)), np.zeros((3, 4))], axis=1)
    u = rng.standard_normal((3, 6))
    kin = kinematics(q, u)
    c = eq.constraints(kin, 0.2)
    phi, jac, gamma, nu = (x[0] for x in JointTable.pack(model.joint_sets).terms(kin, 0.2, 18))
    assert np.array_equal(c.phi, phi) and np.array_equal(c.jac, jac)
    assert np.array_equal(c.gamma, gamma) and np.array_equal(c.nu, nu)
    assert eq.rows == model.constraint_rows


def test_joint_table_select_keeps_the_chosen_rows_exactly():
    model = _four_bar("RRRR").build()
    full = JointTable.pack(model.joint_sets)
    rng = np.random.default_rng(1)
    q = model.q0.copy()
    q[:, :3] += 0.01 * rng.standard_normal((3, 3))
    kin = kinematics(q, rng.standard_normal((3, 6)))
    keep = np.array([0, 2, 3, 9, 15, 16, 17, 18, 19])       # joint B loses all of its equations
    terms = full.terms(kin, 0.0, 18)
    for a, b in zip(full.select(keep).terms(kin, 0.0, 18), terms):
        assert np.array_equal(a[0], b[0][keep])


def test_dependent_rows_match_the_numerical_rank():
    rng = np.random.default_rng(7)
    basis = rng.standard_normal((5, 12))
    rows = np.vstack([basis, rng.standard_normal((4, 5)) @ basis])       # rank 5, 9 rows
    order = rng.permutation(9)
    dep = redundancy.dependent(rows, order)
    assert dep.size == 9 - np.linalg.matrix_rank(rows)
    assert dep.tolist() == sorted(order[5:])          # the rows after the first five in order
    near = np.vstack([basis[:2], basis[0] + basis[1] + 1e-6 * basis[2]])
    assert redundancy.dependent(near).size == 0                     # independent by 1e-6: kept
    near[2] = basis[0] + basis[1] + 1e-13 * basis[2]
    assert redundancy.dependent(near).tolist() == [2]


def test_equations_dependent_where_assembled_are_a_singular_configuration():
    """Two distance joints are independent where the point starts, but not where the two
    spheres touch (0.5, 0, 0): there the check names the second joint."""
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("bar", mass=1.0, inertia=(0.1, 0.1, 0.1), position=(0.5, 0.1, 0.0))
    for name, anchor in (("a", (0, 0, 0)), ("b", (1, 0, 0))):
        b.joint(name, type="distance", bodies=("ground", "bar"), point=anchor,
                point_j=(0.5, 0.1, 0.0), length=0.5)
    model = b.build()
    assert model.removed_constraints == ()
    q = model.q0.copy()
    q[0, 1] = 0.0
    with pytest.raises(AssemblyError, match="joint 'b': joint equations dependent at the assembled "
                                            r"configuration \(rank 1 of 2.*singular"):
        check_independent(equations(model), q, 0.0)


def test_redundant_four_bar_has_the_equilibrium_and_linearisation_of_the_non_redundant_one():
    """Newton from the released configuration finds the upper (unstable) equilibrium of the
    one-degree-of-freedom loop: one real pair ±√(k/m) of the same value for both joint sets."""
    results = {}
    for joints in ("RRRR", "RRSU"):
        model = _four_bar(joints).build()
        eqm = static_equilibrium(model)
        lin = linearize(model, eqm.state)
        assert lin.basis.shape == (18, 1) and lin.n_real == 2 and not lin.modes
        results[joints] = eqm.state.q, np.sort(np.linalg.eigvals(lin.matrix).real)
    assert np.max(np.abs(results["RRRR"][0] - results["RRSU"][0])) < 1e-9
    rate = results["RRSU"][1]
    assert rate[0] == pytest.approx(-rate[1]) and rate[1] > 1.0        # 1/s: unstable
    assert np.allclose(results["RRRR"][1], rate, rtol=1e-6)


@pytest.mark.parametrize("driver_first", [True, False])
def test_a_driver_on_a_coordinate_the_joints_fix_is_refused_whatever_the_order(driver_first):
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("wheel", mass=1.0, inertia=(0.1, 0.1, 0.2), position=(0.0, 0.0, 0.0))
    joints = [lambda: b.joint("motor", type="driver", bodies=("ground", "wheel"), point=(0, 0, 0),
                              axis=Z, coordinate="rotation", motion=Polynomial((0.0, 1.0))),
              lambda: b.joint("weld", type="fixed", bodies=("ground", "wheel"), point=(0, 0, 0))]
    for add in joints if driver_first else joints[::-1]:
        add()
    with pytest.raises(ModelError, match="joint 'motor': redundant constraints .*θ = f\\(t\\)"):
        b.build(redundant="error")
    model = b.build()
    assert model.removed_constraints == ()                   # the driver is not silently dropped
    with pytest.raises(AssemblyError, match="joint 'motor': the driver's equation .* depends on"):
        assemble(model)
