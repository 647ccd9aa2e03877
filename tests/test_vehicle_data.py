"""Vehicle data file: the shipped data set is complete and consistent; bad files name file and key."""

import re
from pathlib import Path

import numpy as np
import pytest

from mbsim.vehicle.data import VehicleDataError, read_vehicle

CAR = Path(__file__).resolve().parents[1] / "data" / "vehicle" / "small_car.toml"


def test_small_car_mass_budget_and_layout():
    car = read_vehicle(CAR)
    assert car.total_mass == pytest.approx(1200.0)                     # docs/vehicle-data.md §B1
    # sprung CoM from the axle-load split: 61 % front of 1200 kg, unsprung 2 x 40 front, 2 x 35 rear
    sprung_front = 0.61 * 1200 - 80.0
    assert -car.chassis.com[0] == pytest.approx(car.wheelbase * (car.chassis.mass - sprung_front)
                                                / car.chassis.mass, abs=1e-3)
    hp = car.front.hardpoints
    # strut spring free length = design length + static force / rate (documented reasoning)
    design = np.linalg.norm(hp["strut_top"] - hp["strut_lower"])
    assert car.front.spring.free_length == pytest.approx(design + 326 * 9.81 / 0.95 / 20500, abs=1e-4)
    assert car.front.anti_roll_bar.bar_rate == pytest.approx(79.3e9 * np.pi * 0.015**4 / 32, rel=1e-12)


def _variant(tmp_path, old, new):
    text = CAR.read_text().replace('"../bushings/', f'"{CAR.parents[1] / "bushings"}/')
    assert re.search(old, text, flags=re.M), old
    p = tmp_path / "car.toml"
    p.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return p


@pytest.mark.parametrize("old, new, key", [
    (r"^ball_joint = .*$", "", "front.hardpoints.ball_joint"),
    (r"^free_length = 0.64695$", "", "front.spring.free_length"),
    (r"^radial = \{ table = .*rb1.table.json\" \}", 'radial = { table = "nope/rb1.table.json" }', "bushing.RB1.radial.table"),
    (r"^rate = 20500.0", "rate = -1.0", "front.spring.rate"),
    (r"^mass = 1042.8", "mass = 1042.8\ncolour = 1", "chassis.colour"),
    (r"^wheelbase = 2.60", "wheelbase = 2.90", "layout.wheelbase"),
    (r"^damping = 0.01\n\n\[bushing.RB2\]", "\n[bushing.RB2]", "bushing.RB1.damping"),
    (r"^angular = \{ table = .*rb1.table.json\" \}", 'angular = { table = "x.json", size = 1 }', "bushing.RB1.angular.size"),
    (r"^strut_top = \[.*\]", "strut_top = [0.1, 0.5]", "front.hardpoints.strut_top"),
])
def test_bad_vehicle_files_name_file_and_key(tmp_path, old, new, key):
    path = _variant(tmp_path, old, new)
    with pytest.raises(VehicleDataError) as err:
        read_vehicle(path)
    assert str(path) in str(err.value) and key in str(err.value)


def test_bushing_tables_are_read_relative_to_the_vehicle_file(tmp_path):
    from bushride.table import StiffnessLaw, StiffnessTable, write_table
    law = StiffnessLaw(np.array([0.0, 1e-3, 3e-3]), np.array([0.0, 1500.0, 6000.0]),
                       np.array([1.4e6, 1.7e6, 3.0e6]))
    write_table(StiffnessTable("rb1", {"radial": law}), tmp_path / "tables" / "rb1.table.json")
    path = _variant(tmp_path, r"^radial = \{ table = .*rb1.table.json\" \}",
                    'radial = { table = "tables/rb1.table.json" }')
    car = read_vehicle(path)
    got = car.bushings["RB1"].laws["radial"]
    assert np.array_equal(got.f, law.f) and car.bushings["RB1"].sources["radial"].endswith("rb1.table.json:radial")
