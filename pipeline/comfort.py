"""Ride comfort of the pipeline: the ISO 2631-1 weighted RMS and vibration dose value, from
:mod:`bushride.comfort` (shared with the ride's comfort summary, :mod:`mbsim.vehicle.comfort`),
and their sensitivities from the sensitivity history of the acceleration.

Both are exact consequences of the weighting being linear, ``a_w = W a`` (W the frequency
weighting applied to the record, :func:`bushride.comfort.weighted`): with the acceleration's
sensitivity ``S = ∂a/∂ln p`` (m/s², a history on the same samples), ``∂a_w/∂ln p = W S``, so

* weighted RMS: ``a_rms² = Q(a)``, a quadratic form of the record, ``∂a_rms/∂ln p = B(a, S) /
  a_rms`` with the bilinear form ``B(a, S) = [Q(a + S) − Q(a − S)] / 4`` (polarisation: exact,
  no step);
* VDV: ``VDV⁴ = Σ a_w⁴ Δt``, ``∂VDV/∂ln p = Σ a_w³ (W S) Δt / VDV³`` (m/s^1.75).
"""

import numpy as np

from bushride.comfort import Weighting, vibration_dose_value, weighted, weighted_rms, wk_weighting

__all__ = ["comfort_sensitivity", "vdv_sensitivity", "weighted_rms", "wk_weighting"]


def comfort_sensitivity(time, acceleration, sensitivity, weighting: Weighting = Weighting.WK) -> float:
    """∂a_w/∂ln p (m/s²) of the ISO 2631-1 weighted RMS of ``acceleration`` (m/s², uniform
    ``time``, s) from its sensitivity history (module docstring; default W_k, vertical)."""
    a, s = np.asarray(acceleration, float), np.asarray(sensitivity, float)
    aw = weighted_rms(time, a, weighting)
    return (weighted_rms(time, a + s, weighting) ** 2 - weighted_rms(time, a - s, weighting) ** 2) \
        / (4.0 * aw) if aw > 0 else 0.0


def vdv_sensitivity(time, acceleration, sensitivity, weighting: Weighting = Weighting.WK) -> float:
    """∂VDV/∂ln p (m/s^1.75) of the vibration dose value of ``acceleration`` from its
    sensitivity history (module docstring; default W_k)."""
    dt = float(time[1] - time[0])
    vdv = vibration_dose_value(time, acceleration, weighting)
    if not vdv > 0:
        return 0.0
    a_w = weighted(time, acceleration, weighting)
    return float(np.sum(a_w ** 3 * weighted(time, sensitivity, weighting)) * dt / vdv ** 3)
