"""Vehicle modes about static equilibrium: ride frequencies and wheel hop against hand estimates."""

from pathlib import Path

import numpy as np
import pytest

from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.modes import vehicle_modes

CAR = Path(__file__).resolve().parents[1] / "data" / "vehicle" / "small_car.toml"


@pytest.fixture(scope="module", params=["ideal", "bushing"])
def modes(request):
    car = read_vehicle(CAR)
    return car, vehicle_modes(car, request.param)


def _first(modes, label):
    return next(m for m in modes if m["label"].startswith(label))


def test_body_modes_are_in_the_ride_band(modes):
    _, ms = modes
    for label in ("bounce", "pitch", "roll"):
        m = _first(ms, label)
        assert 1.0 <= m["frequency_Hz"] <= 1.8, (label, m)
        assert 0.15 < m["damping_ratio"] < 0.5          # dampers sized for zeta ~ 0.35 at the wheel


def test_wheel_hop_matches_the_unsprung_mass_on_tyre_plus_wheel_rate(modes):
    """f = √((k_t + k_w)/m_u)/2π; rear m_u includes the trailing arm's inertia about its pivot."""
    car, ms = modes
    hops = [m for m in ms if m["label"].startswith("wheel hop")]
    front = [m["frequency_Hz"] for m in hops if "F" in m["label"].split()[-1][0]]
    rear = [m["frequency_Hz"] for m in hops if m["label"].split()[-1][0] == "R"]
    assert len(front) == 2 and len(rear) == 2
    assert all(10.0 <= f <= 16.0 for f in front + rear), (front, rear)      # issue 4 §4
    assert all(0.1 < m["damping_ratio"] < 0.5 for m in hops)
    f = car.front
    m_front = f.wheel.mass + f.knuckle.mass + f.lower_arm.mass + f.strut_rod.mass
    k_front = car.tires["front"].vertical_stiffness + f.spring.rate * 0.95**2
    assert np.mean(front) == pytest.approx(np.sqrt(k_front / m_front) / (2 * np.pi), rel=0.1)
    r = car.rear
    lever = car.rear.hardpoints["pivot"][0] - car.rear.hardpoints["wheel_centre"][0]
    d = r.trailing_arm.com - car.rear.hardpoints["pivot"]
    inertia_pivot = r.trailing_arm.inertia[1] + r.trailing_arm.mass * (d[0] ** 2 + d[2] ** 2)
    m_rear = r.wheel.mass + inertia_pivot / lever**2
    k_rear = car.tires["rear"].vertical_stiffness + r.spring.rate * 0.70**2
    assert np.mean(rear) == pytest.approx(np.sqrt(k_rear / m_rear) / (2 * np.pi), rel=0.1)


def test_cli_modes_writes_labelled_list(tmp_path):
    import json

    from mbsim.cli import main
    out = tmp_path / "modes.json"
    assert main(["modes", str(CAR), "--joints", "ideal", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert isinstance(doc, list) and all({"frequency_Hz", "damping_ratio", "label"} <= set(m) for m in doc)
    labels = [m["label"] for m in doc]
    assert {"bounce", "pitch", "roll"} <= set(labels) and sum(x.startswith("wheel hop") for x in labels) == 4
    assert [m["frequency_Hz"] for m in doc] == sorted(m["frequency_Hz"] for m in doc)
