"""Short rides: straight running from the equilibrium at speed, the bump response, the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from mbsim.cli import main
from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.ride import BASE_COLUMNS, ride
from mbsim.vehicle.road import read_road

DATA = Path(__file__).resolve().parents[1] / "data"
CAR = DATA / "vehicle" / "small_car.toml"
V = 90 / 3.6


@pytest.fixture(scope="module")
def car():
    return read_vehicle(CAR)


@pytest.mark.parametrize("joints", ["ideal", "bushing"])
def test_flat_road_runs_straight_without_start_up_transient(car, joints):
    """Issue 4 §4: 5 s on the flat road at 90 km/h, at the ride's default tolerances."""
    t_end = 5.0
    r = ride(car, read_road(DATA / "roads" / "flat.toml"), V, joints, t_end=t_end, output_step=0.01)
    c = r.columns
    assert r.success and c["time"][-1] == pytest.approx(t_end)
    assert np.max(np.abs(c["chassis.y"])) < 1e-3               # issue: < 0.05 m
    assert np.degrees(np.max(np.abs(c["chassis.yaw"]))) < 0.01  # issue: < 0.5°
    assert np.max(np.abs(c["chassis.vx"] / V - 1.0)) < 1e-4    # issue: within 1 %
    assert np.ptp(c["chassis.z"]) < 1e-5                      # starts in equilibrium: no transient
    assert np.max(np.abs(c["chassis.az"])) < 0.01
    assert c["chassis.x"][-1] == pytest.approx(c["chassis.x"][0] + V * t_end, rel=1e-4)


def test_left_bump_lifts_the_left_front_first_and_rolls_the_car(car):
    road = read_road(DATA / "roads" / "single_bump.toml")
    r = ride(car, road, V, "ideal", t_end=0.3, rtol=1e-4, atol=1e-6, output_step=0.005)
    c = r.columns
    assert r.success
    t, fl, fr = c["time"], c["tire.FL.fz"], c["tire.FR.fz"]
    static = fl[0]
    # front axle starts at x = 0 on the ride, the bump at x = 3 m: centre above it at t = 0.12 s
    reach = car.tires["front"].envelope_half_length
    before = (t > (3.0 - reach + 0.05) / V) & (t < 3.0 / V)
    assert np.all(fl[before] > static + 10.0)                 # enveloping: load rises early
    assert np.max(fl) > 1.5 * static and np.max(np.abs(fr - fr[0])) < 0.2 * (np.max(fl) - static)
    assert np.max(np.abs(c["chassis.roll"])) > 1e-3           # one-track bump excites roll
    assert np.max(c["chassis.z"] - c["chassis.z"][0]) > 2e-3


def test_stiff_bushings_converge_to_the_ideal_joints(car):
    """Issue #4 §4: all bushing stiffness ×100 gives the ideal variant's peaks within a few per
    cent, ×1000 closer still (single bump, 0.4 s: the front wheels over it and airborne)."""
    road = read_road(DATA / "roads" / "single_bump.toml")

    def run(joints, scale=None):
        r = ride(car, road, V, joints, scales=None if scale is None else {("all", "all"): scale},
                 t_end=0.4, rtol=1e-4, atol=1e-6, output_step=0.002)
        assert r.success
        return r.columns

    ideal = run("ideal")
    gap = {}
    for scale in (1.0, 100.0, 1000.0):
        c = run("bushing", scale)
        gap[scale] = np.max(np.abs(c["chassis.z"] - ideal["chassis.z"]))
        if scale > 1.0:
            for key in ("chassis.z", "chassis.az", "chassis.roll_acc", "tire.FL.fz"):
                peak = np.max(np.abs(c[key] - c[key][0]))
                assert peak == pytest.approx(np.max(np.abs(ideal[key] - ideal[key][0])), rel=0.02), key
    assert gap[1.0] > 5e-4                   # the production bushings do change the ride (~1 mm)
    assert gap[1000.0] < gap[100.0] < 0.1 * gap[1.0]


def test_cli_ride_writes_the_fixed_interface(tmp_path):
    out = tmp_path / "run"
    rc = main(["ride", str(CAR), "--road", str(DATA / "roads" / "single_bump.toml"), "--speed", "90",
               "--joints", "bushing", "--t-end", "0.02", "--output-step", "0.005", "--quiet",
               "--out", str(out)])
    assert rc == 0
    header = (out / "ride.csv").read_text().splitlines()[0].split(",")
    assert header[: len(BASE_COLUMNS)] == list(BASE_COLUMNS)
    for b in ("RB1", "RB2", "RB3"):
        for side in ("left", "right"):
            assert {f"{b}_{side}.radial", f"{b}_{side}.axial", f"{b}_{side}.angle"} <= set(header)
    assert {"SB_left.radial", "SB_right.radial"} <= set(header)
    doc = json.loads((out / "ride.json").read_text())
    assert sum(doc["static"]["tire_loads_N"].values()) == pytest.approx(doc["static"]["weight_N"], rel=1e-3)
    assert doc["t_end"] == pytest.approx(0.02) and doc["steps"] > 0
    assert (out / "ride.png").stat().st_size > 0 and (out / "rb1.png").stat().st_size > 0
