"""Pipeline stage tasks on a coarse mesh: FE case → curve files, fit → table and plot, and the
vehicle taking its bushing laws from the fitted tables."""

import json

import numpy as np
import pytest

from fecharac.curve import read_curve_csv
from bushride.table import read_table
from mbsim.vehicle.data import read_vehicle
from pipeline import stages
from pipeline_files import DATA

COARSE = {"radial": 2, "circumferential": 12, "axial": 3}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stage")
    curves = {}
    for case in ("radial", "axial", "conical"):
        meta = stages.fe_case(str(DATA / "bushings" / "rb1.toml"), case, str(folder), COARSE, 3)
        assert meta["increments"] == 3 and meta["elements"] == 72
        curves[case] = str(folder / f"{case}.csv")
    stages.fit_bushing("rb1", curves, str(folder))
    return folder, curves


def test_fe_stage_writes_curve_and_record(fitted):
    folder, curves = fitted
    curve = read_curve_csv(curves["radial"])
    assert curve.abscissa[0] == 0.0 and curve.abscissa[-1] == pytest.approx(3e-3)
    assert np.all(np.diff(curve.values) > 0)                     # stiff, monotone
    record = json.loads((folder / "radial.json").read_text())
    assert record["success"] and record["elements"] == 72


def test_fit_stage_reproduces_curves_and_plots(fitted):
    folder, curves = fitted
    table = read_table(folder / "table.json")
    for case, path in curves.items():
        curve = read_curve_csv(path)
        law = table.law(case)
        np.testing.assert_allclose(law.force(curve.abscissa), curve.values,
                                   rtol=1e-9, atol=1e-9 * np.abs(curve.values).max())
    assert (folder / "curves.png").stat().st_size > 1000


def test_vehicle_takes_laws_from_tables(fitted):
    folder, _ = fitted
    car = stages.vehicle_with_tables(read_vehicle(DATA / "vehicle" / "small_car.toml"),
                                     {"RB1": str(folder / "table.json")})
    table = read_table(folder / "table.json")
    rb1 = car.bushings["RB1"]
    for component, case in (("radial", "radial"), ("axial", "axial"), ("angular", "conical")):
        assert rb1.laws[component].initial_stiffness == table.law(case).initial_stiffness
    shipped = read_vehicle(DATA / "vehicle" / "small_car.toml").bushings["RB2"]
    assert car.bushings["RB2"].laws["radial"].initial_stiffness == \
        shipped.laws["radial"].initial_stiffness                  # untouched bushings keep theirs
