"""Transmissibility (mbsim.vehicle.transmissibility): the linearised model's response of the
chassis vertical acceleration to the road, against exact limits and against the nonlinear ride
over a sinusoidal road."""

import numpy as np
import pytest

import tomllib
from pathlib import Path

from mbsim.vehicle.crg import ElevationGrid
from mbsim.vehicle.data import read_vehicle, vehicle_from_dict
from mbsim.vehicle.iso8608 import Coherence, RandomProfile
from mbsim.vehicle.ride import ride
from mbsim.vehicle.road import Road
from mbsim.vehicle.transmissibility import profile_response, transmissibility

SPEED = 25.0          # m/s
F0 = 2.0              # Hz of the sinusoidal road at SPEED (wavelength 12.5 m)


@pytest.fixture(scope="module")
def result():
    car = read_vehicle("data/vehicle/small_car.toml")
    return car, transmissibility(car, "bushing", SPEED, np.array([0.01, 0.03, 0.05, F0, 10.0]))


def test_a_slow_rise_of_the_whole_road_lifts_the_car_with_it(result):
    """As ω → 0 the chassis follows a road rise under all four wheels (displacement ratio 1,
    O(ω²) away); a rise under one path lifts the CoM by half (the rest is roll), checked at
    0.03 Hz: the one-sided input also steers the car, and below about 0.03 Hz at 90 km/h the
    difference quotients' round-off, amplified by the neutral heading and position modes, moves it
    (0.43, 0.43 and 0.50 at 0.01 Hz with steps 1e-7, 1e-6 and 1e-5); the symmetric car responds alike to either path,
    and the paths add."""
    _, tr = result
    assert abs(tr.displacement("both")[0]) == pytest.approx(1.0, abs=2e-3)
    assert abs(tr.displacement("left")[1]) == pytest.approx(0.5, abs=2e-3)
    np.testing.assert_allclose(tr.response["left"][3:], tr.response["right"][3:], rtol=1e-5)
    np.testing.assert_allclose(tr.response["left"][1:3], tr.response["right"][1:3], rtol=1e-3)
    np.testing.assert_allclose(tr.response["both"], tr.response["left"] + tr.response["right"], rtol=1e-12)
    assert abs(tr.displacement("both")[2]) - 1.0 < 0.02          # still nearly rigid at 0.05 Hz


def test_the_ride_over_a_small_sinusoidal_road_has_the_predicted_amplitude(result):
    """Both tracks carry z = A sin(2π x/λ) (A = 2 mm, λ = V/F0), faded in over the first 10 m;
    after 2.5 s the chassis's vertical acceleration oscillates at F0 with amplitude
    |H_both(F0)| A (measured: 0.2 % above it; the linearisation in coordinates that turn with
    the wheels was 5.6 % below, which this check at 1 % would catch)."""
    car, tr = result
    amplitude, wavelength = 2e-3, SPEED / F0
    x = np.arange(0.0, 130.0 + 1e-9, 0.025)
    fade = np.clip((x - 2.0) / 10.0, 0.0, 1.0)
    z = amplitude * fade * np.sin(2 * np.pi * x / wavelength)
    grid = ElevationGrid(0.0, 0.025, np.array([-2.0, 2.0]), np.stack([z, z], axis=1))
    road = Road(name="sine", length=400.0, settling_distance=0.0, lateral_ramp=0.1, crg=grid)
    res = ride(car, road, SPEED, "bushing", t_end=4.0, output_step=0.002)
    t, az = res.columns["time"], res.columns["chassis.az"]
    late = t >= 2.5
    # amplitude of the F0 component by projection over the last 1.5 s (3 periods)
    phase = 2 * np.pi * F0 * t[late]
    c, s = np.mean(az[late] * np.cos(phase)), np.mean(az[late] * np.sin(phase))
    measured = 2 * np.hypot(c, s)
    predicted = abs(tr.response["both"][3]) * amplitude
    assert measured == pytest.approx(predicted, rel=0.01), (measured, predicted)


def test_a_ride_over_a_small_random_road_follows_the_linear_response_to_its_harmonics():
    """A random profile on independent tracks (RMS 0.3 mm: the linear regime), the car's dampers
    made linear and symmetric (their rebound/bump split is a kink at zero velocity that no
    amplitude makes small: with it the same check reads 9 %): once both axles are on the profile
    and the start-up has decayed (t ≥ 1.5 s), the ride's chassis vertical acceleration equals the
    linear model's steady response to the profile's own harmonics (every path, phase and delay),
    measured 1.6 % RMS apart (time domain, all frequencies up to 60 Hz)."""
    path = Path("data/vehicle/small_car.toml")
    doc = tomllib.loads(path.read_text())
    for axle, rate in (("front", 1900.0), ("rear", 1500.0)):      # the files' linear equivalents
        doc[axle]["damper"] = {"velocity": [-1.0, 0.0, 1.0], "force": [-rate, 0.0, rate]}
    car = vehicle_from_dict(doc, str(path), path.parent)
    prof = RandomProfile(gd0=2.56e-8, waviness=2.0, start=6.0, length=60.0, resolution=0.05,
                         taper=5.0, seed=11, tracks=(0.74, -0.74), coherence=Coherence.INDEPENDENT)
    road = Road(name="small", length=120.0, settling_distance=0.0, lateral_ramp=0.1, profile=prof)
    res = ride(car, road, SPEED, "bushing", t_end=2.7, output_step=0.002)
    t, az = res.columns["time"], res.columns["chassis.az"]
    predicted, x = profile_response(car, "bushing", SPEED, prof, res.columns["chassis.x"], 60.0)
    keep = (t >= 1.5) & (x - car.wheelbase >= prof.start) & (x <= prof.start + prof.length)
    assert t[keep][-1] - t[keep][0] > 1.0                        # over a second of record
    error = np.sqrt(np.mean((az[keep] - predicted[keep]) ** 2) / np.mean(az[keep] ** 2))
    assert error < 0.03, error
