"""FE range against ride deformation: which FE case feeds which vehicle bushing component, the
peak/range ratios, how far a short case is extended, and when an extension is refused."""

import math

import pytest

from fecharac.config import load_bushing
from mbsim.vehicle.data import read_vehicle
from pipeline.config import load_config
from pipeline.coverage import (Component, CoverageRow, coverage, deformation_limit,
                               extended_range, table_components)
from pipeline.study import RideKey, StudyRecord, extend_ranges
from pipeline_files import DATA

RB2 = load_bushing(DATA / "bushings" / "rb2.toml")     # a = 12 mm, b = 32 mm, L = 56 mm


CASES = ("radial", "axial", "torsional", "conical", "spherical")


def test_components_take_their_default_case_and_both_instances():
    car = read_vehicle(DATA / "vehicle" / "small_car.toml")
    found = {(c.bushing, c.component): (c.fe_bushing, c.case)
             for c in table_components(car, {"rb1": "RB1", "rb2": "RB2", "rb3": "RB3", "sb": "SB"},
                                       {n: CASES for n in ("rb1", "rb2", "rb3", "sb")})}
    for rb in ("RB1", "RB2", "RB3"):
        fe = rb.lower()
        assert found.pop((rb, "radial")) == (fe, "radial")
        assert found.pop((rb, "axial")) == (fe, "axial")
        assert found.pop((rb, "angular")) == (fe, "conical")      # revolute: tilt, torsion free
    assert found == {("SB", "radial"): ("sb", "spherical")}
    assert Component("RB1", "angular", "rb1", "conical").columns == ("RB1_left.angle",
                                                                      "RB1_right.angle")


def test_ratio_is_the_largest_peak_of_either_side_over_the_range():
    comp = Component("RB2", "radial", "rb2", "radial")
    slow, fast = RideKey(60 / 3.6, "bushing"), RideKey(120 / 3.6, "bushing")
    rides = {slow: {"RB2_left.radial": 2e-3, "RB2_right.radial": 2.5e-3},
             fast: {"RB2_left.radial": 4e-3, "RB2_right.radial": 3e-3},
             RideKey(1.0, "ideal"): {}}                       # no bushings: not counted
    (row,) = coverage([comp], {("rb2", "radial"): 3e-3}, rides)
    assert row.peaks == {slow: 2.5e-3, fast: 4e-3} and row.worst == (fast, 4e-3)
    assert row.ratio == pytest.approx(4 / 3) and not row.covered


def test_extension_rounds_up_and_keeps_the_increment_size():
    # 1.25 x 6.85 mm = 8.56 mm -> 9 mm; 0.25 mm increments: 12 over 3 mm, 36 over 9 mm
    assert extended_range(6.85e-3, 1.25, 3e-3, 12, rotation=False) == (0.009, 36)
    new, steps = extended_range(0.1, 1.25, math.radians(5), 12, rotation=True)
    assert new == pytest.approx(math.radians(8)) and steps == 20      # 7.16 deg -> 8 deg
    assert new / steps <= math.radians(5) / 12


def test_limits_are_the_rubber_thickness():
    assert deformation_limit(RB2, "radial") == pytest.approx(0.020)
    assert deformation_limit(RB2, "axial") == pytest.approx(0.020)
    assert deformation_limit(RB2, "conical") == pytest.approx(2 * 0.020 / 0.056)   # sleeve ends
    assert deformation_limit(RB2, "torsional") == pytest.approx(0.020 / 0.032)     # sleeve surface


def _short(peak):
    key = RideKey(25.0, "bushing")
    comp = Component("RB2", "radial", "rb2", "radial")
    return [CoverageRow(comp, 3e-3, {key: peak})]


def test_extend_updates_the_range_or_refuses_beyond_the_thickness():
    config = load_config(DATA / "pipeline.toml")
    specs = {"rb2": RB2}
    record = StudyRecord(ranges={("rb2", "radial"): (3e-3, 12)})
    assert extend_ranges(config, specs, record, _short(5.5e-3), 0)
    assert record.ranges[("rb2", "radial")] == (0.007, 28) and not record.failures
    assert "rb2 radial: 3 -> 7 mm in 28 increments" in record.extensions[0]
    # 1.25 x 17 mm = 21.25 mm: thicker than the 20 mm of rubber
    assert not extend_ranges(config, specs, record, _short(17e-3), 1)
    stage, what, why = record.failures[-1]
    assert (stage, what) == ("coverage", "rb2 radial") and "would exceed what the rubber can take" in why
    assert record.ranges[("rb2", "radial")] == (0.007, 28)
    # no rounds left: the component is reported, nothing extended
    assert not extend_ranges(config, specs, record, _short(8e-3), config.coverage_rounds)
    assert record.failures[-1][:2] == ("coverage", "RB2 radial")


def test_a_general_bushings_y_and_ry_take_the_directional_cases_where_the_file_has_them():
    """A six-component RB1 (the voided variant) fed by a table by case: y and ry take radial_y
    and conical_y when the bushing file has them, as the ride's laws do
    (mbsim.bushings.table_key), else radial and conical."""
    car = read_vehicle(DATA / "vehicle" / "small_car_voided.toml")
    six = ("radial", "radial_y", "axial", "torsional", "conical", "conical_y")
    for cases, y, ry in ((six, "radial_y", "conical_y"), (CASES, "radial", "conical")):
        found = {c.component: c.case for c in table_components(car, {"v": "RB1"}, {"v": cases})}
        assert found == {"x": "radial", "y": y, "z": "axial", "rx": "conical", "ry": ry,
                         "rz": "torsional"}
