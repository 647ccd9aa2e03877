"""Vehicle data file: the shipped data set is complete and consistent. Bad vehicle files: the
corpus in test_vehicle_inputs.py."""

import re
from pathlib import Path

import numpy as np
import pytest

from mbsim.vehicle.data import read_vehicle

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


def test_a_table_case_of_the_component_s_motion_is_read(tmp_path):
    from bushride.table import read_table
    path = _variant(tmp_path, r"^angular = \{ table = (.*rb1.table.json\") \}",
                    r'angular = { table = \1, case = "torsional" }')
    car = read_vehicle(path)
    torsional = read_table(CAR.parents[1] / "bushings" / "rb1.table.json").law("torsional")
    assert np.array_equal(car.bushings["RB1"].laws["angular"].k, torsional.k)
    assert car.bushings["RB1"].sources["angular"].endswith("rb1.table.json:torsional")


def test_printing_a_vehicle_or_its_model_gives_a_summary():
    from mbsim.vehicle.build import build_vehicle
    from mbsim.vehicle.modes import FLAT
    car = read_vehicle(CAR)
    text = str(car)
    assert "\n" not in text and "array" not in text and len(text) < 300
    assert "small_car" in text and "1200.0 kg" in text and "4 bushings" in text
    vm = build_vehicle(car, FLAT, "bushing", 0.0)
    text = str(vm)
    assert "\n" not in text and "array" not in text and len(text) < 300
    assert f"{vm.model.n_bodies} bodies" in text and f"{len(vm.model.joints)} joints" in text
    assert f"{len(vm.model.bushing_info)} bushings" in text
