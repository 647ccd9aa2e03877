"""The solver-only example models of ``data/models/`` each show the physical fact they are for
(issue #9, task 2): run as their files say."""

from pathlib import Path

import numpy as np
import pytest
from scipy.special import ellipk

from mbsim import io
from mbsim.assembly import assemble
from mbsim.dynamics import equations
from mbsim.integrate import simulate
from mbsim.statics import static_equilibrium

MODELS = Path(__file__).resolve().parents[1] / "data" / "models"


def _run(name):
    model, s = io.load_model(MODELS / f"{name}.toml")
    res = simulate(model, s.t_end, s.output_step, rtol=s.rtol, atol=s.atol, method=s.method,
                   max_step=s.max_step, state=assemble(model))
    assert res.success
    return model, res


def _upward_crossings(t, x):
    """Times where x crosses zero upwards (cubic through four samples around each)."""
    out = []
    for k in np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0)):
        sl = slice(k - 1, k + 3)
        roots = np.roots(np.polyfit(t[sl] - t[k], x[sl], 3))
        real = roots[np.abs(roots.imag) < 1e-9].real
        out.append(t[k] + real[np.argmin(np.abs(real - (t[k + 1] - t[k]) / 2))])
    return np.array(out)


def test_pendulum_on_a_bushing_has_the_ideal_pendulum_period():
    model, res = _run("pendulum_bushing")
    m, l, theta0 = 2.0, 0.4, np.radians(30.0)          # the file's rod: 2 kg, CoM 0.4 m down, 30°
    i_pivot = model.inertias[0][0, 0] + m * l * l
    period = 4 * np.sqrt(i_pivot / (m * 9.81 * l)) * ellipk(np.sin(theta0 / 2) ** 2)
    crossings = _upward_crossings(res.times, res["rod.x"])
    assert crossings.size == 2
    # the rubber's stretch δ lengthens the pendulum by a fraction ~δ/l of the period at most
    stretch = np.max(res["pivot.radial"])
    assert 1e-6 < stretch < 1e-5
    assert abs(crossings[1] - crossings[0] - period) < stretch / l * period


def test_four_bar_sheds_its_redundant_equations_and_conserves_energy():
    model, res = _run("fourbar")
    assert [(r.joint, r.index) for r in model.removed_constraints] == [("D", 2), ("D", 3), ("D", 4)]
    eq = equations(model)
    kinetic = res.energy - np.array([sum(e.energy(eq.kinematics(q, u), 0.0) for e in model.elements)
                                     for q, u in zip(res.q, res.u)])
    assert np.max(kinetic) > 0.5                         # J: a large swing
    assert np.ptp(res.energy) < 1e-8 * np.max(kinetic)
    assert np.max(np.abs(eq.removed_residuals(res.q, 0.0))) < 1e-10   # the loop still closes
    assert np.max(np.abs(res.q[:, :, 2])) < 1e-12         # and stays in its plane
    assert res.stats.max_position_violation < 1e-10


@pytest.fixture(scope="module")
def corner():
    model, settings = io.load_model(MODELS / "suspension_corner.toml")
    return model, static_equilibrium(model)


def test_corner_tyre_carries_the_weight_at_equilibrium(corner):
    model, eqm = corner
    weight = float(np.sum(model.masses)) * 9.81
    out = equations(model).outputs(eqm.state.q, eqm.state.u, 0.0)
    wheel = eqm.state.q[model.body_index("wheel"), :3]
    line = wheel - np.array([0.0, 0.78, -1.0])            # tyre spring: ground anchor → wheel
    vertical = -out["tyre.force"] * line[2] / np.linalg.norm(line)
    assert abs(vertical - weight) < 1e-6 * weight
    assert abs((1.31616 - out["tyre.length"]) - weight / 200e3) < 1e-5 * weight / 200e3
    # the coil's preload holds the body within a few millimetres of the file's geometry
    assert abs(eqm.state.q[0, 2] - model.q0[0, 2]) < 0.01


def test_corner_settles_to_its_equilibrium_losing_energy(corner):
    model, eqm = corner
    _, res = _run("suspension_corner")
    z_eq = eqm.state.q[0, 2]
    assert abs(res["body.z"][0] - z_eq) > 5e-3            # starts visibly off equilibrium
    assert abs(res["body.z"][-1] - z_eq) < 5e-4           # ζ ≈ 0.2 at 1.4 Hz: settled after 2 s
    assert np.max(np.diff(res.energy)) < 1e-9 * np.max(np.abs(res.energy))   # dampers only take
