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
    return car, vehicle_modes(car, request.param)["modes"]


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


@pytest.mark.parametrize("joints, expected", [(["--joints", "ideal"], ["ideal"]),
                                             ([], ["ideal", "bushing"])])
def test_cli_modes_writes_one_document_per_variant(tmp_path, joints, expected):
    """The document of every case: {"model", "variants": [{"joints", "degrees_of_freedom",
    "real_eigenvalues", "equilibrium_residual", "modes": [...]}]}."""
    import json

    from mbsim.cli import main
    out = tmp_path / "modes.json"
    assert main(["modes", str(CAR), *joints, "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {"model", "variants"} and doc["model"] == str(CAR)
    assert [v["joints"] for v in doc["variants"]] == expected
    dof = {"ideal": 14, "bushing": 40}                       # docs/vehicle.md
    for v in doc["variants"]:
        assert set(v) == {"joints", "degrees_of_freedom", "real_eigenvalues", "equilibrium_residual",
                          "modes"}
        assert v["degrees_of_freedom"] == dof[v["joints"]]
        # every degree of freedom is an oscillating mode (a complex pair) or a real eigenvalue
        assert 2 * len(v["modes"]) + v["real_eigenvalues"] == 2 * v["degrees_of_freedom"]
        assert v["equilibrium_residual"] < 1e-6
        ms = v["modes"]
        labels = [m["label"] for m in ms]
        assert {"bounce", "pitch", "roll"} <= set(labels) and sum(x.startswith("wheel hop") for x in labels) == 4
        assert [m["frequency_Hz"] for m in ms] == sorted(m["frequency_Hz"] for m in ms)
        bounce = next(m for m in ms if m["label"] == "bounce")
        shape = bounce["shape"]
        assert len(shape) == 13 and all(len(b["translation"]) == len(b["rotation"]) == 3
                                        for b in shape.values())
        z = np.abs(shape["chassis"]["translation"])             # bounce: the chassis moves along z
        assert z[2] == max(z)
