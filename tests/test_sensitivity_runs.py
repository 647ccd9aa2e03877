"""Sensitivities replayed from the states' step records (mbsim.sensitivity_runs): in a helper
process or in this one, the same numbers; parameters split into shares, the same sensitivities
to the iteration's tolerance; a share that fails, or a helper that dies, fails the run where it
stopped and keeps what was done."""

import os
from pathlib import Path

import numpy as np
import pytest

from mbsim import sensitivity, sensitivity_runs
from mbsim.integrate import simulate
from mbsim.model import ModelBuilder
from mbsim.state import State

ROOT = Path(__file__).resolve().parents[1]
GROUPS = ("front.radial.scale", "front.axial.scale", "front.angular.scale", "rear.radial.scale",
          "rear.axial.scale", "rear.angular.scale", "spherical.radial.scale")


def _vehicle():
    from mbsim.vehicle.data import read_vehicle
    from mbsim.vehicle.road import read_road
    return read_vehicle(ROOT / "data/vehicle/small_car.toml"), read_road(ROOT / "data/roads/ten_bumps.toml")


def _thirty(car, road):
    """Every bushing component's scale and damping, then the other rates: the first 30 (as
    ``benchmarks/sensitivity.py``)."""
    from mbsim.dynamics import equations
    from mbsim.vehicle.build import build_vehicle
    names = equations(build_vehicle(car, road, "bushing", 25.0).model).parameters.names
    ordered = [n for n in names if n.endswith(".scale")] + [n for n in names if n.endswith(".damping")]
    ordered += [n for n in names if n not in ordered and not n.startswith("drive.")]
    return tuple(ordered[:30])


@pytest.fixture(scope="module", autouse=True)
def warmed():
    """A first sensitivity run in this process: a process's first run differs from the later
    ones by round-off (some 1e-14 of the sensitivities; the states are the same), so runs are
    compared bit for bit only after it."""
    from mbsim.vehicle.ride import ride
    car, road = _vehicle()
    ride(car, road, 25.0, "bushing", sensitivity=GROUPS[:1], t_end=0.01)
    _mass_run(_mass(), sensitivity=["mount.radial.scale"])


@pytest.fixture
def helpers(monkeypatch):
    """The helper processes started (one per run that used one)."""
    started = []

    class Counted(sensitivity_runs._Helper):
        def __init__(self, *args):
            super().__init__(*args)
            started.append(self)
    monkeypatch.setattr(sensitivity_runs, "_Helper", Counted)
    return started


def _ride(names, helper: str, monkeypatch, t_end=0.3, **options):
    from mbsim.vehicle.ride import ride
    monkeypatch.setenv("MBSIM_SENSITIVITY_HELPER", helper)
    car, road = _vehicle()
    return ride(car, road, 25.0, "bushing", sensitivity=names, t_end=t_end, **options)


@pytest.mark.parametrize("count", [7, 30])
def test_a_helper_process_gives_the_in_process_numbers(monkeypatch, helpers, count):
    """The 90 km/h ride's sensitivities with the first share replayed in a forked helper and
    with every share replayed in this process: bit for bit the same (seven groups: one share;
    30 parameters: two, 25 + 5), the same run, and the helper's evaluations counted with the run's."""
    car, road = _vehicle()
    names = GROUPS if count == 7 else _thirty(car, road)
    assert len(sensitivity_runs.shares(len(names))) == (1 if count == 7 else 2)
    piped = _ride(names, "1", monkeypatch)
    assert len(helpers) == 1
    alone = _ride(names, "0", monkeypatch)
    assert len(helpers) == 1
    assert piped.success and alone.success
    assert np.array_equal(piped.sensitivities.values, alone.sensitivities.values)
    assert all(np.array_equal(a, b) for a, b in zip(piped.sensitivities.final, alone.sensitivities.final))
    assert np.array_equal(piped.step_times, alone.step_times)
    assert piped.summary["function_evaluations"] == alone.summary["function_evaluations"]
    assert np.max(np.abs(piped.sensitivities["chassis.z", names[0]])) > 1e-5


def test_parameters_split_in_shares_have_the_sensitivities_of_one_batch(monkeypatch):
    """The seven groups replayed as two shares (4 + 3, each with its own iteration, secant pool
    and Jacobian refreshes) against one share, through the first bump at the advised
    sensitivity tolerance: chassis z within 0.01 %, vertical and roll acceleration within
    0.2 % (RMS, relative to each group's own; measured at most 0.002 % and 0.037 %), a fifth of
    the bounds of the agreement with central differences (``tests/test_direct_sensitivity.py``)."""
    opts = dict(t_end=0.9, rtol=1e-4, atol=1e-6)
    one = _ride(GROUPS, "0", monkeypatch, **opts)
    monkeypatch.setattr(sensitivity_runs, "shares", lambda k: [slice(0, 4), slice(4, k)])
    two = _ride(GROUPS, "0", monkeypatch, **opts)
    rms = lambda x: np.sqrt(np.mean(np.square(x)))
    for group in GROUPS:
        for column, bound in (("chassis.z", 1e-4), ("chassis.az", 2e-3), ("chassis.roll_acc", 2e-3)):
            a, b = one.sensitivities[column, group], two.sensitivities[column, group]
            assert rms(a) > 0 and rms(a - b) < bound * rms(a), (group, column, rms(a - b) / rms(a))
    assert not np.array_equal(one.sensitivities.values, two.sensitivities.values)


# -- failures, on a mass on a linear bushing -----------------------------------------------------
def _mass():
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.body("mass", mass=2.5, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    b.bushing("mount", type="spherical", bodies=("ground", "mass"), point=(0.0, 0.0, 0.0),
              radial={"stiffness": 1e4}, damping=0.002)
    model = b.build()
    return model, State(0.0, model.q0, np.array([[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]]))


def _mass_run(state_model, **options):
    model, state = state_model
    return simulate(model, 0.5, 0.001, rtol=1e-8, atol=1e-10, state=state, **options)


FAIL_AT = 0.2


@pytest.fixture
def failing_from(monkeypatch):
    """Every step from ``t`` on makes the sensitivities fail as ``how`` says."""
    advance = sensitivity.SensitivityReplay.advance

    def patch(how, t=FAIL_AT):
        def failing(self, step):
            if step.t0 >= t:
                how()
            advance(self, step)
        monkeypatch.setattr(sensitivity.SensitivityReplay, "advance", failing)
    return patch


def _forced():
    raise RuntimeError("forced failure")


def test_a_share_that_fails_in_the_helper_fails_the_run_as_in_process(monkeypatch, helpers, failing_from):
    """A stage solve failing in every step from t = 0.2 s on: with the helper as without it, the
    run stops at the end of its last step before, says so, and keeps the states (those of the
    run without sensitivities) and sensitivities up to there, the same numbers."""
    failing_from(_forced)
    model = _mass()
    plain = _mass_run(model)
    runs = {}
    for helper in ("1", "0"):
        monkeypatch.setenv("MBSIM_SENSITIVITY_HELPER", helper)
        runs[helper] = _mass_run(model, sensitivity=["mount.radial.scale"])
    assert len(helpers) == 1
    piped, alone = runs["1"], runs["0"]
    for res in (piped, alone):
        m = len(res.times)
        assert not res.success and res.message.endswith(": forced failure"), res.message
        assert abs(res.final.t - FAIL_AT) < 0.01 and res.times[-1] <= res.final.t < res.times[-1] + 0.001
        assert res.message.startswith(f"integrator failed at t = {res.final.t:.9g} s")
        assert np.array_equal(res.q, plain.q[:m]) and np.array_equal(res.u, plain.u[:m])
        assert res.sensitivities.values.shape[0] == m and res.sensitivities.final is None
    assert piped.message == alone.message and np.array_equal(piped.times, alone.times)
    assert np.array_equal(piped.sensitivities.values, alone.sensitivities.values)
    assert np.array_equal(piped.final.q, alone.final.q)


def test_a_helper_that_dies_fails_the_run_and_keeps_what_it_sent(monkeypatch, helpers, failing_from):
    """The helper process ending at t = 0.4 s (exit code 3), after it has sent its first batch
    of 256 output times: the run fails, says so, and keeps those output times, their states
    those of the run without sensitivities, their sensitivities those of the whole run."""
    model = _mass()
    plain = _mass_run(model)
    monkeypatch.setenv("MBSIM_SENSITIVITY_HELPER", "0")
    whole = _mass_run(model, sensitivity=["mount.radial.scale"])
    failing_from(lambda: os._exit(3), t=0.4)
    monkeypatch.setenv("MBSIM_SENSITIVITY_HELPER", "1")
    res = _mass_run(model, sensitivity=["mount.radial.scale"])
    assert len(helpers) == 1
    assert not res.success and "helper process ended unexpectedly (exit code 3)" in res.message
    m = len(res.times)
    assert m == 256 and res.times[-1] <= res.final.t < res.times[-1] + 0.001
    assert np.array_equal(res.q, plain.q[:m])
    assert np.array_equal(res.sensitivities.values, whole.sensitivities.values[:m])
