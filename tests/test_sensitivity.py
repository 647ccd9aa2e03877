"""Finite-difference sensitivities against an analytic response ψ(t; k) = k^n sin t."""

import numpy as np
import pytest

from pipeline.sensitivity import (SensitivitySummary, agreement, central_difference,
                                  forward_difference)

T = np.linspace(0.0, 10.0, 501)


def response(scale, n=2.0):
    return scale**n * np.sin(T)


def test_forward_and_central_converge_at_their_orders():
    exact = 2.0 * response(1.0)  # dψ/dln k = n ψ
    errors_f, errors_c = [], []
    for h in (0.04, 0.02, 0.01):
        errors_f.append(np.max(np.abs(forward_difference(response(1), response(1 + h), h) - exact)))
        errors_c.append(np.max(np.abs(central_difference(response(1 - h), response(1 + h), h) - exact)))
    assert errors_f[0] / errors_f[1] == pytest.approx(2.0, rel=0.05)  # first order
    assert errors_c[0] / errors_c[1] == pytest.approx(4.0, rel=0.05)  # second order
    assert errors_c[-1] < 1e-4 * np.max(np.abs(exact))


def test_forward_is_exact_for_response_linear_in_log_k():
    h = 0.01
    ref, plus = 3.0 * np.log(1.0) + T, 3.0 * np.log(1 + h) + T
    np.testing.assert_allclose(forward_difference(ref, plus, h), 3.0, rtol=1e-9)


def test_summary_and_agreement():
    s = SensitivitySummary.of(np.array([0.0, -2.0, 1.0, 1.0]))
    assert s.peak == 2.0 and s.rms == pytest.approx(np.sqrt(1.5))
    assert agreement(np.sin(T), 1.01 * np.sin(T)) == pytest.approx(0.01 / 1.01, rel=1e-9)


@pytest.mark.parametrize("h", [0.0, -0.01])
def test_non_positive_step_rejected(h):
    with pytest.raises(ValueError, match="positive"):
        forward_difference(T, T, h)


def test_alternative_rankings_order_by_each_scheme_and_skip_missing_ones():
    from pipeline.analysis import Sensitivity, alternative_rankings

    t = np.linspace(0.0, 1.0, 11)

    def item(name, forward, central, tight, direct=None):
        return Sensitivity(name, "chassis.z", t, None if direct is None else direct * np.sin(t),
                           forward * np.sin(t), central * np.sin(t),
                           None if tight is None else tight * np.sin(t), 0.0, "stiffness group", {})

    items = [item("a", 3.0, 1.0, 3.0), item("b", 2.0, 2.0, 2.0), item("c", 1.0, 3.0, 1.0)]
    assert [s.scheme for s in items] == ["central"] * 3        # no direct: central is used
    orders = alternative_rankings(items, "chassis.z")
    assert orders == {"forward": ["a", "b", "c"], "tolerance": ["a", "b", "c"]}
    items[0] = item("a", 3.0, 1.0, None)        # one tolerance ride missing: no tolerance ranking
    assert set(alternative_rankings(items, "chassis.z")) == {"forward"}
    assert alternative_rankings(items, "chassis.az") == {}
    items = [item(n, 1.0, 2.0, None, d) for n, d in (("a", 1.0), ("b", 3.0))]
    assert [s.scheme for s in items] == ["direct"] * 2           # direct used where it ran
    assert alternative_rankings(items, "chassis.z") == {"central": ["a", "b"], "forward": ["a", "b"]}


def test_comfort_sensitivity_is_the_derivative_of_the_weighted_rms_and_the_vdv():
    """∂a_w/∂ε and ∂VDV/∂ε of a(t) + ε s(t) by the chain rule (polarisation; the weighting's
    linearity) against central differences of weighted_rms and vibration_dose_value themselves,
    for W_k and W_d; and exactly a_w, VDV for s = a (both homogeneous of degree one)."""
    from bushride.comfort import Weighting, vibration_dose_value
    from pipeline.comfort import comfort_sensitivity, vdv_sensitivity, weighted_rms

    t = np.arange(0.0, 4.0, 0.002)
    a = np.sin(2 * np.pi * 1.5 * t) + 0.3 * np.sin(2 * np.pi * 6.0 * t + 1.0)
    s = 0.5 * np.cos(2 * np.pi * 4.0 * t) + 0.2 * t
    eps = 1e-5
    for w in Weighting:
        by_difference = (weighted_rms(t, a + eps * s, w) - weighted_rms(t, a - eps * s, w)) / (2 * eps)
        assert comfort_sensitivity(t, a, s, w) == pytest.approx(by_difference, rel=1e-7)
        assert comfort_sensitivity(t, a, a, w) == pytest.approx(weighted_rms(t, a, w), rel=1e-12)
        by_difference = (vibration_dose_value(t, a + eps * s, w)
                         - vibration_dose_value(t, a - eps * s, w)) / (2 * eps)
        assert vdv_sensitivity(t, a, s, w) == pytest.approx(by_difference, rel=1e-7)
        assert vdv_sensitivity(t, a, a, w) == pytest.approx(vibration_dose_value(t, a, w), rel=1e-12)


def test_peak_sensitivity_follows_the_side_and_sign_of_the_peak():
    """The peak |d| over both sides: its sensitivity is that of the side and time where it lies,
    signed as d there (a negative peak that grows in size has a positive sensitivity)."""
    from pipeline.analysis import peak_sensitivities

    columns = {"RB1_left.radial": np.array([0.0, 1.0, -3.0, 0.5]),
               "RB1_right.radial": np.array([0.0, 2.0, 1.0, 0.0])}
    direct = {("RB1_left.radial", "p"): np.array([0.0, 5.0, -0.7, 1.0]),
              ("RB1_right.radial", "p"): np.array([9.0, 9.0, 9.0, 9.0])}
    summary = {"deformation_ranges": {c: {} for c in columns}}
    assert peak_sensitivities(columns, summary, direct, "p") == {"RB1.radial": pytest.approx(0.7)}
