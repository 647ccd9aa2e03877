"""A vehicle bushing given a six-component table (``[bushing.RB1] table = ..., orientation =
...``) is a general bushing. Made from RB1's own axisymmetric FE table (x = y = radial,
rx = ry = conical, z = axial, rz = torsional), its linear stiffness at the design position is
that of the paper's revolute RB1 plus exactly the torsional stiffness K_t(0) about the pivot
axis, which the revolute type leaves free; the ride names its six components."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from bushride.table import COMPONENTS, StiffnessTable, TableKind, read_table, write_table
from mbsim.cli import main
from mbsim.dynamics import equations, initial_state
from mbsim.state import kinematics
from mbsim.step_frames import displace
from mbsim.vehicle.build import build_vehicle
from mbsim.vehicle.data import VehicleDataError, read_vehicle, vehicle_from_dict
from mbsim.vehicle.road import read_road

DATA = Path(__file__).resolve().parents[1] / "data"
CAR = DATA / "vehicle" / "small_car.toml"
REDUCED = {"x": "radial", "y": "radial", "z": "axial",
           "rx": "conical", "ry": "conical", "rz": "torsional"}


def six_table_of_rb1(folder):
    rb1 = read_table(DATA / "bushings" / "rb1.table.json")
    path = folder / "rb1.six.json"
    write_table(StiffnessTable("rb1-six", {c: rb1.laws[REDUCED[c]] for c in COMPONENTS},
                               kind=TableKind.SIX), path)
    return path, rb1


def car_document(rb1):
    doc = tomllib.loads(CAR.read_text())
    doc["bushing"]["RB1"] = rb1
    return doc


def stiffness(model, h=1e-7):
    """``−∂g/∂(δr, δπ')`` at the model's initial state (at rest), central differences with one
    Richardson step (steps h and 2h), so that the quadratic term of the odd Hermite laws
    (``F = k₀u + c u|u| + ...``) drops out."""
    eq = equations(model)
    q0 = initial_state(model).q
    n = q0.shape[0]

    def central(step):
        shifts = np.concatenate([step * np.eye(6 * n), -step * np.eye(6 * n)]).reshape(-1, n, 6)
        q = displace(np.broadcast_to(q0, shifts.shape[:-1] + (7,)), shifts)
        g = eq.generalized_forces(kinematics(q, np.zeros(q.shape[:-1] + (6,))), 0.0)
        g = g.reshape(2, 6 * n, 6 * n)
        return -(g[0] - g[1]).T / (2 * step)

    return 2.0 * central(h) - central(2 * h)


def test_the_six_component_rb1_adds_exactly_the_torsional_stiffness_about_the_pivot(tmp_path):
    path, rb1 = six_table_of_rb1(tmp_path)
    car = read_vehicle(CAR)
    six = vehicle_from_dict(car_document({"table": str(path), "orientation": 0.4,
                                          "damping": 0.01}), "six", CAR.parent)
    road = read_road(DATA / "roads" / "flat.toml")
    paper, general = (build_vehicle(c, road, "bushing", 25.0).model for c in (car, six))
    assert general.body_names == paper.body_names
    dK = stiffness(general) - stiffness(paper)
    kt = rb1.laws["torsional"].initial_stiffness
    hp = car.front.hardpoints
    axis = hp["lca_rear_pivot"] - hp["lca_front_pivot"]
    expected = np.zeros_like(dK)
    chassis = 6 * general.body_index("chassis") + 3
    for corner, s in (("FL", 1.0), ("FR", -1.0)):
        a = axis * np.array([1.0, s, 1.0])
        block = kt * np.outer(a, a) / (a @ a)
        arm = 6 * general.body_index(f"lca_{corner}") + 3
        for i, j, sign in ((arm, arm, 1), (chassis, chassis, 1), (arm, chassis, -1),
                           (chassis, arm, -1)):
            expected[i:i + 3, j:j + 3] += sign * block
    assert np.abs(stiffness(paper)).max() > 1e4 * kt                # the difference is small
    np.testing.assert_allclose(dK, expected, rtol=0, atol=1e-3 * kt)


def test_a_ride_names_the_six_components_of_a_six_component_rb1(tmp_path):
    path, _ = six_table_of_rb1(tmp_path)
    text = CAR.read_text().replace('"../bushings/', f'"{DATA / "bushings"}/')
    start = text.index("[bushing.RB1]")
    end = text.index("[bushing.RB2]")
    text = (text[:start] + f'[bushing.RB1]\ntable = "{path}"\norientation = 0.0\n'
            f"damping = 0.01\n\n" + text[end:])
    (tmp_path / "car.toml").write_text(text)
    out = tmp_path / "run"
    assert main(["ride", str(tmp_path / "car.toml"), "--road", str(DATA / "roads" / "flat.toml"),
                 "--speed", "90", "--joints", "bushing", "--t-end", "0.02", "--output-step",
                 "0.005", "--quiet", "--out", str(out)]) == 0
    header = set((out / "ride.csv").read_text().splitlines()[0].split(","))
    doc = json.loads((out / "ride.json").read_text())
    for side in ("left", "right"):
        names = {f"RB1_{side}.{c}" for c in COMPONENTS}
        assert names <= header and f"RB1_{side}.radial" not in header
        assert names <= set(doc["peaks"]) and names <= set(doc["deformation_ranges"])
        rz = doc["deformation_ranges"][f"RB1_{side}.rz"]
        assert rz["unit"] == "rad" and rz["case"] == "rz" and rz["table"] == str(path)
        assert {f"RB2_{side}.radial", f"RB2_{side}.angle"} <= header
    assert (out / "rb1.png").stat().st_size > 0


@pytest.mark.parametrize("rb1, words", [
    ({"orientation": 0.0, "damping": 0.01}, ["'bushing.RB1.orientation'", "needs 'table'"]),
    ({"table": "SIX", "damping": 0.01}, ["'bushing.RB1.orientation'", "missing"]),
    ({"table": "SIX", "orientation": 0.0, "radial": {"stiffness": 1.0}, "damping": 0.01},
     ["'bushing.RB1.radial'", "not both"]),
    ({"table": str(DATA / "bushings" / "rb1.table.json"), "orientation": 0.0, "damping": 0.01},
     ["'bushing.RB1.table'", "not a six-component table"]),
    ({"radial": {"table": "SIX"}, "axial": {"stiffness": 1.0}, "angular": {"stiffness": 1.0},
      "damping": 0.01}, ["'bushing.RB1.radial.table'", "a six-component table"]),
    ({"table": "SIX", "orientation": 7.0, "damping": 0.01}, ["'bushing.RB1.orientation'", "7.0"]),
])
def test_a_six_component_bushing_given_wrongly_is_one_line(tmp_path, rb1, words):
    path, _ = six_table_of_rb1(tmp_path)
    rb1 = json.loads(json.dumps(rb1).replace('"SIX"', json.dumps(str(path))))
    with pytest.raises(VehicleDataError) as info:
        vehicle_from_dict(car_document(rb1), "car.toml", CAR.parent)
    message = str(info.value)
    assert "\n" not in message and message.startswith("car.toml: ")
    for word in words:
        assert word in message, message


def test_the_bushing_frames_follow_axis_and_orientation_and_mirror_to_the_right(tmp_path):
    """SB with a vertical axis and θ = π/2: x₀ = e_x (the axis is vertical), x = a × x₀ = e_y
    on the left and its mirror image −e_y on the right; RB1 with θ = 0: x = e_z made normal to
    the pivot axis."""
    path, _ = six_table_of_rb1(tmp_path)
    doc = car_document({"table": str(path), "orientation": 0.0, "damping": 0.01})
    doc["bushing"]["SB"] = {"table": str(path), "orientation": np.pi / 2, "axis": [0.0, 0.0, 2.0],
                            "damping": 0.01}
    car = vehicle_from_dict(doc, "six", CAR.parent)
    model = build_vehicle(car, read_road(DATA / "roads" / "flat.toml"), "bushing", 25.0).model
    (general,) = [s for s in model.bushing_sets if s.kind.value == "general"]   # with the beam
    frames = {name: general.frame_i[k] for k, name in enumerate(general.names)}   # body axes =
    hp = car.front.hardpoints                                                      # vehicle axes
    a = hp["lca_rear_pivot"] - hp["lca_front_pivot"]
    a = a / np.linalg.norm(a)
    up = np.array([0.0, 0.0, 1.0]) - a[2] * a
    expected = {"SB_left": ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
                "SB_right": ([0.0, -1.0, 0.0], [0.0, 0.0, 1.0]),
                "RB1_left": (up / np.linalg.norm(up), a)}
    for name, (x, z) in expected.items():
        np.testing.assert_allclose(frames[name][:, 0], x, atol=1e-12)
        np.testing.assert_allclose(frames[name][:, 2], z, atol=1e-12)
    mirror = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(frames["RB1_right"][:, 0], mirror * frames["RB1_left"][:, 0],
                               atol=1e-12)
