"""Curve fitting: interpolation, convergence to the sampled law, oddness, monotonicity,
C¹ continuity, linear extrapolation, rejected data and the table file round trip."""

import hashlib
import json

import numpy as np
import pytest

from fecharac.curve import Curve, write_curve_csv
from fecharac.fit import FitError, fit_curve, fit_directory, slope_derivative
from bushride.table import read_table, write_table

K0, B, REACH = 2.0e6, 1.0e-3, 3.0e-3     # N/m, m, m


def stiffening(x):
    """An odd, smooth, stiffening law F = K0 B sinh(x/B) (N), K(0) = K0."""
    return K0 * B * np.sinh(x / B)


def sampled(n, case="radial", law=stiffening, reach=REACH):
    x = np.linspace(0.0, reach, n + 1)
    return Curve(case, x, law(x))


def test_fit_reproduces_the_fe_points():
    curve = sampled(12)
    law, error = fit_curve(curve)
    assert error < 1e-14
    np.testing.assert_allclose(law.force(curve.abscissa), curve.values, rtol=1e-14, atol=0)


def test_fit_converges_to_the_sampled_law():
    """Between knots the PCHIP-slope Hermite law converges at third order in the spacing."""
    xx = np.linspace(0.0, REACH, 3001)
    errors = []
    for n in (8, 16, 32):
        law, _ = fit_curve(sampled(n))
        errors.append(np.abs(law.force(xx) - stiffening(xx)).max() / stiffening(REACH))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-4
    assert np.all(rates > 2.5), rates
    law, _ = fit_curve(sampled(32))
    assert law.initial_stiffness == pytest.approx(K0, rel=2e-3)


@pytest.mark.parametrize("law_fn", [stiffening, lambda x: 5e3 * np.arctan(x / 2e-3)],
                         ids=["stiffening", "softening"])
def test_fitted_law_is_odd_monotone_and_c1(law_fn):
    curve = sampled(9, law=law_fn)
    law, _ = fit_curve(curve)
    d = np.linspace(-2 * REACH, 2 * REACH, 4001)
    np.testing.assert_allclose(law.force(-d), -law.force(d), rtol=1e-14, atol=0)
    assert np.all(np.diff(law.force(d)) > 0)
    assert np.all(law.tangent(d) > 0)
    # C¹: one-sided difference quotients agree at 0 and at every knot (also the last one)
    h = 1e-9 * REACH
    for x in np.concatenate([[0.0], curve.abscissa[1:]]):
        right = (law.force(x + h) - law.force(x)) / h
        left = (law.force(x) - law.force(x - h)) / h
        assert right == pytest.approx(left, rel=1e-5)
        assert law.tangent(x) == pytest.approx(right, rel=1e-5)


def test_slope_derivative_is_the_derivative_of_the_fitted_slopes():
    """dk along a change df of the values: against a central difference of fit_curve itself
    (another step, 1e-4 of the scale), and exactly the slopes for df = f (PCHIP slopes are
    homogeneous of degree one in the values)."""
    curve = sampled(12)
    x, f = curve.abscissa, curve.values
    df = x * np.cos(x / REACH) * K0          # a change that moves the curvature of the law
    dk = slope_derivative(x, f, df)
    eps = 1e-4 * np.abs(f).max() / np.abs(df).max()
    plus, _ = fit_curve(Curve("radial", x, f + eps * df))
    minus, _ = fit_curve(Curve("radial", x, f - eps * df))
    by_fit = (plus.k - minus.k) / (2 * eps)
    np.testing.assert_allclose(dk, by_fit, rtol=1e-6, atol=1e-9 * np.abs(by_fit).max())
    law, _ = fit_curve(curve)
    np.testing.assert_allclose(slope_derivative(x, f, f), law.k, rtol=1e-8)
    assert np.all(slope_derivative(x, f, np.zeros_like(f)) == 0.0)


def test_extrapolation_is_linear_with_the_last_slope():
    law, _ = fit_curve(sampled(6))
    d = np.array([0.5e-3, 2e-3, 10e-3])
    np.testing.assert_allclose(law.force(REACH + d),
                               stiffening(REACH) + law.k[-1] * d, rtol=1e-13)
    np.testing.assert_allclose(law.tangent(-(REACH + d)), law.k[-1], rtol=1e-14)


def test_start_within_tolerance_is_accepted():
    curve = sampled(6)
    shifted = Curve("radial", curve.abscissa + 1e-13, curve.values + 1e-10)
    law, error = fit_curve(shifted)
    assert law.x[0] == 0.0 and law.f[0] == 0.0
    assert error < 1e-9


@pytest.mark.parametrize("x, f, expected", [
    ([0.0, 1e-3, 2e-3, 3e-3], [0.0, 2e3, 1.9e3, 3e3], ["case 'axial'", "force", "point 2"]),
    ([0.0, 1e-3, 1e-3, 3e-3], [0.0, 2e3, 2.5e3, 3e3], ["case 'axial'", "abscissa", "point 2"]),
    ([0.0, 1e-3, 2e-3, 3e-3], [10.0, 2e3, 2.5e3, 3e3], ["case 'axial'", "(0, 0)", "10.0"]),
    ([1e-4, 1e-3, 2e-3, 3e-3], [0.0, 2e3, 2.5e3, 3e3], ["case 'axial'", "(0, 0)", "0.0001"]),
    ([0.0, 1e-3], [0.0, 2e3], ["case 'axial'", "2 points", "2 increments"]),
    ([0.0, 1e-3, 2e-3], [0.0, np.nan, 3e3], ["case 'axial'", "point 1", "nan"]),
    ([0.0, 1e-3, 2e-3], [0.0, -2e3, -3e3], ["case 'axial'", "force", "point 1"]),
])
def test_bad_curves_raise_fit_error(x, f, expected):
    curve = Curve("axial", np.array(x), np.array(f), {"file": "out/axial.csv"})
    with pytest.raises(FitError) as info:
        fit_curve(curve)
    message = str(info.value)
    assert message.startswith("out/axial.csv: ")
    for text in expected:
        assert text in message


INPUT_HASH = "ab" * 32


def write_run(folder, success):
    """run.json as ``fecharac curves`` writes it (the keys ``fit`` reads), for the CSVs there."""
    cases = {p.stem: {"success": success.get(p.stem, True),
                      "csv": {"file": p.name,
                              "sha256": hashlib.sha256(p.read_bytes()).hexdigest()}}
             for p in sorted(folder.glob("*.csv"))}
    (folder / "run.json").write_text(json.dumps({
        "format": "fecharac.curves", "version": 1, "bushing": "rb1", "input_hash": INPUT_HASH,
        "cases": cases}))


def write_curves(folder, success=None):
    write_curve_csv(sampled(8, "radial"), folder / "radial.csv")
    write_curve_csv(sampled(6, "conical", law=lambda a: 300.0 * np.sinh(a / 0.05),
                            reach=0.0873), folder / "conical.csv")
    write_run(folder, success or {})


def test_fit_directory_round_trip_through_table_file(tmp_path):
    write_curves(tmp_path)
    table = fit_directory(tmp_path)
    assert table.bushing == "rb1"
    assert sorted(table.laws) == ["conical", "radial"]
    assert table.provenance["input_hash"] == INPUT_HASH
    digest = hashlib.sha256((tmp_path / "radial.csv").read_bytes()).hexdigest()
    assert table.provenance["curves"]["radial"]["sha256"] == digest
    assert all(e < 1e-9 for e in table.fit_errors.values())   # CSV keeps 11 digits
    path = write_table(table, tmp_path / "table.json")
    back = read_table(path)
    d = np.linspace(-0.01, 0.01, 101)
    for case, law in table.laws.items():
        np.testing.assert_array_equal(back.law(case).force(d), law.force(d))
        np.testing.assert_array_equal(back.law(case).tangent(d), law.tangent(d))
    assert back.fit_errors == table.fit_errors
    assert back.provenance == table.provenance
    assert fit_directory(tmp_path, bushing_name="rb2").bushing == "rb2"


def test_fit_directory_reads_only_the_converged_cases(tmp_path):
    """A case run.json marks failed is left out (and named in the provenance), even though its
    CSV (the converged part of its path) is in the folder."""
    write_curves(tmp_path, success={"conical": False})
    table = fit_directory(tmp_path)
    assert sorted(table.laws) == ["radial"]
    assert table.provenance["failed_cases"] == ["conical"]


def test_fit_directory_errors_name_the_file(tmp_path):
    with pytest.raises(FitError, match="run.json: not found"):
        fit_directory(tmp_path)
    (tmp_path / "axial.csv").write_text("displacement_m,force_N\n0.0,0.0\n1e-3,abc\n")
    write_run(tmp_path, {})
    with pytest.raises(FitError, match="axial.csv"):
        fit_directory(tmp_path)
    (tmp_path / "axial.csv").write_text("displacement_m,force_N\n0,0\n1e-3,5\n2e-3,4\n")
    write_run(tmp_path, {})
    with pytest.raises(FitError, match=r"axial\.csv: case 'axial': force is not increasing"):
        fit_directory(tmp_path)
    write_run(tmp_path, {"axial": False})
    with pytest.raises(FitError, match="no case converged"):
        fit_directory(tmp_path)
    with pytest.raises(FitError, match="does not exist"):
        fit_directory(tmp_path / "missing")
