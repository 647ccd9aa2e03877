"""The stiffness-table law: odd, C¹, exact at the knots, linear beyond, file round trip."""

import json

import numpy as np
import pytest

from bushride.table import StiffnessLaw, StiffnessTable, TableError, read_table, write_table


def stiffening_law():
    x = np.linspace(0.0, 3e-3, 7)
    f = 1.5e6 * x + 4e10 * x**3
    k = 1.5e6 + 12e10 * x**2
    return StiffnessLaw(x, f, k)


def test_law_interpolates_knots_and_is_odd():
    law = stiffening_law()
    np.testing.assert_allclose(law.force(law.x), law.f, rtol=1e-14)
    np.testing.assert_allclose(law.tangent(law.x), law.k, rtol=1e-14)
    d = np.linspace(-5e-3, 5e-3, 101)
    np.testing.assert_allclose(law.force(-d), -law.force(d), rtol=1e-14, atol=0)
    np.testing.assert_allclose(law.tangent(-d), law.tangent(d), rtol=1e-14)


def test_tangent_is_derivative_of_force_and_continuous():
    law = stiffening_law()
    d = np.concatenate([np.linspace(-4e-3, 4e-3, 41), [law.reach, -law.reach, 0.0]])
    h = 1e-9
    fd = (law.force(d + h) - law.force(d - h)) / (2 * h)
    np.testing.assert_allclose(law.tangent(d), fd, rtol=1e-5)


def test_energy_is_integral_of_force():
    law = stiffening_law()
    d = np.array([-6e-3, -2e-3, 0.0, 1e-3, law.reach, 5e-3])
    h = 1e-8
    np.testing.assert_allclose((law.energy(d + h) - law.energy(d - h)) / (2 * h), law.force(d),
                               rtol=1e-5, atol=1e-6)
    assert law.energy(0.0) == 0.0
    x = 2e-3  # exact for the cubic law the knots sample (Hermite reproduces cubics)
    assert law.energy(x) == pytest.approx(0.5 * 1.5e6 * x**2 + 1e10 * x**4, rel=1e-12)


def test_linear_extrapolation_beyond_reach():
    law = stiffening_law()
    x = law.reach + 1e-3
    assert law.force(x) == pytest.approx(law.f[-1] + law.k[-1] * 1e-3, rel=1e-14)
    assert law.tangent(-x) == pytest.approx(law.k[-1])


def test_secant_limit_at_zero_and_scaling():
    law = stiffening_law()
    assert law.secant(0.0) == pytest.approx(law.initial_stiffness)
    assert law.secant(1e-12) == pytest.approx(law.initial_stiffness, rel=1e-9)
    s = law.scaled(1.01)
    np.testing.assert_allclose(s.force(2e-3), 1.01 * law.force(2e-3), rtol=1e-14)


def test_linear_law_is_exact():
    law = StiffnessLaw.linear(2.0e5)
    d = np.array([-10.0, -1e-3, 0.0, 0.5, 7.0])
    np.testing.assert_allclose(law.force(d), 2.0e5 * d, rtol=1e-13)
    np.testing.assert_allclose(law.tangent(d), 2.0e5, rtol=1e-13)


def test_round_trip(tmp_path):
    table = StiffnessTable("rb1", {"radial": stiffening_law()}, {"hash": "abc"}, {"radial": 1e-3})
    path = write_table(table, tmp_path / "t.json")
    back = read_table(path)
    assert back.bushing == "rb1" and back.fit_errors == {"radial": 1e-3}
    np.testing.assert_array_equal(back.law("radial").k, table.law("radial").k)
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]  # no temp file left behind


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d["cases"].update(shear=d["cases"]["radial"]), "cases.shear"),
    (lambda d: d["cases"]["radial"].update(k=[-1.0] * 7), "cases.radial"),
])
def test_bad_tables_name_file_and_key(tmp_path, mutate, key):
    path = write_table(StiffnessTable("rb1", {"radial": stiffening_law()}), tmp_path / "t.json")
    doc = json.loads(path.read_text())
    mutate(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(TableError, match=key) as info:
        read_table(path)
    assert str(path) in str(info.value)


def test_missing_table_is_a_clear_error(tmp_path):
    with pytest.raises(TableError, match="not found"):
        read_table(tmp_path / "nope.json")


def two_kind_table(tmp_path):
    torsion = StiffnessLaw(np.array([0.0, 0.1, 0.2]), np.array([0.0, 2.0, 4.2]),
                           np.array([20.0, 21.0, 22.0]))
    table = StiffnessTable("rb1", {"radial": stiffening_law(), "torsional": torsion})
    return write_table(table, tmp_path / "rb1.table.json")


def test_writer_states_the_unit_of_each_case(tmp_path):
    doc = json.loads(two_kind_table(tmp_path).read_text())
    assert (doc["cases"]["radial"]["unit_x"], doc["cases"]["radial"]["unit_f"]) == ("m", "N")
    assert (doc["cases"]["torsional"]["unit_x"], doc["cases"]["torsional"]["unit_f"]) == \
        ("rad", "N m")


def test_component_law_takes_the_case_of_its_motion_kind(tmp_path):
    path = two_kind_table(tmp_path)
    table = read_table(path)
    assert table.source == str(path)
    assert table.component_law("radial", rotation=False) is table.law("radial")
    assert table.component_law("torsional", rotation=True) is table.law("torsional")


@pytest.mark.parametrize("case, rotation, expected", [
    ("torsional", False, "case 'torsional' is a rotation (rad, N m), but the component is "
                         "translational; valid cases: radial"),
    ("radial", True, "case 'radial' is a translation (m, N), but the component is rotational; "
                     "valid cases: torsional"),
    ("conical", True, "case 'conical': the table of bushing 'rb1' has no such case; it has "
                      "radial, torsional"),
])
def test_component_law_refuses_the_other_motion_kind(tmp_path, case, rotation, expected):
    path = two_kind_table(tmp_path)
    with pytest.raises(TableError) as info:
        read_table(path).component_law(case, rotation=rotation)
    assert str(info.value) == f"{path}: {expected}"
