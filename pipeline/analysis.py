"""Numbers of the study, computed from the stage outputs (no plotting, no file formats here
beyond reading the stage CSV/JSON files).

* bushing stiffness at small and at full deflection, from the fitted tables;
* peak responses and the ISO 2631-1 comfort figure of every ride;
* relative sensitivities ``S = ∂ψ/∂ln k`` of each response to each design variable, as time
  histories (forward and, when run, central differences; the tolerance study) and their RMS and
  peak, ranked. Every difference is taken between rides on the same frozen step sequence (that of
  the adaptive reference ride at the same tolerance), so it carries no step-size switching noise;
* the same sensitivities of the peak deformation of every bushing component (the larger of the
  two sides, from ``ride.json``'s ``deformation_ranges``) and of the ISO 2631-1 a_wz;
* for each design parameter of a bushing, the first-order prediction ``ψ₀ + ln(1 + δ) S`` (δ
  the validation step, S = ∂ψ/∂ln p central where run, else forward; ``ln(1 + δ)`` is the
  change of ln p, 1 % less than δ for δ = 0.02) against the ride on the FE rerun at
  ``p (1 + δ)`` (same frozen steps), as the relative error of the predicted change.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fecharac.curve import is_rotation
from bushride.table import read_table
from pipeline.comfort import weighted_rms
from pipeline.config import DesignParameter, PipelineConfig
from pipeline.sensitivity import SensitivitySummary, agreement, central_difference, forward_difference
from pipeline.study import RideKey, StudyRecord

RESPONSE_LABELS = {"chassis.z": ("CoM vertical position", "m"),
                   "chassis.az": ("CoM vertical acceleration", "m/s²"),
                   "chassis.roll_acc": ("roll acceleration", "rad/s²"),
                   "chassis.roll": ("roll angle", "rad"), "chassis.pitch": ("pitch angle", "rad")}
"""Response → (label, SI unit)."""


def read_ride(directory: Path) -> tuple[dict[str, np.ndarray], dict]:
    """The columns of ``ride.csv`` and the ``ride.json`` summary of a ride folder."""
    data = np.genfromtxt(directory / "ride.csv", delimiter=",", names=True, deletechars="")
    columns = {name: np.asarray(data[name], dtype=float) for name in data.dtype.names}
    return columns, json.loads((directory / "ride.json").read_text())


def stiffness_rows(record: StudyRecord) -> list[dict]:
    """Per bushing and case: K(0), secant F/x and tangent K at the largest computed deflection."""
    rows = []
    for bushing, entry in sorted(record.tables.items()):
        table = read_table(entry.directory / "table.json")
        for case, law in table.laws.items():
            reach = law.reach
            rows.append({"bushing": bushing, "case": case, "rotation": is_rotation(case),
                         "k0": law.initial_stiffness, "reach": reach,
                         "secant_at_reach": float(law.secant(reach)),
                         "tangent_at_reach": float(law.tangent(reach)),
                         "fit_error": table.fit_errors.get(case)})
    return rows


def ride_rows(record: StudyRecord, config: PipelineConfig) -> list[dict]:
    """Peaks and comfort of the main rides (every speed and variant)."""
    rows = []
    for speed in config.speeds:
        for joints in config.joints:
            entry = record.rides.get(RideKey(speed, joints))
            if entry is None:
                continue
            cols, summary = read_ride(entry.directory)
            row = {"speed": speed, "joints": joints, "peaks": summary["peaks"],
                   "comfort_awz": weighted_rms(cols["time"], cols["chassis.az"]),
                   "t_end": summary["t_end"], "wall_time_s": summary["wall_time_s"],
                   "directory": entry.directory}
            rows.append(row)
    return rows


def _response(cols, name):
    return cols[name] - cols[name][0] if name == "chassis.z" else cols[name]


def peak_deformations(summary: dict) -> dict[str, tuple[float, str]]:
    """Peak deformation of each bushing component over a ride, the larger of the left and right
    bushing: ``"RB1.radial"`` → (peak, unit) (m or rad), from ``ride.json``'s
    ``deformation_ranges`` (columns ``<bushing>_<side>.<output>``)."""
    peaks: dict[str, tuple[float, str]] = {}
    for column, entry in summary.get("deformation_ranges", {}).items():
        instance, output = column.split(".")
        name = f"{instance.rsplit('_', 1)[0]}.{output}"
        peaks[name] = (max(entry["peak"], peaks.get(name, (0.0, ""))[0]), entry["unit"])
    return dict(sorted(peaks.items()))


def kind(config: PipelineConfig, variable: str) -> str:
    """``"design parameter"`` or ``"stiffness group"``."""
    dv = next(d for d in config.design_variables if d.name == variable)
    return "design parameter" if isinstance(dv, DesignParameter) else "stiffness group"


@dataclass(frozen=True)
class Sensitivity:
    """One design variable's sensitivity of one response (unit of the response)."""

    variable: str
    response: str
    time: np.ndarray
    forward: np.ndarray
    central: np.ndarray | None
    tight_forward: np.ndarray | None      # forward difference at the tightened tolerance
    comfort_forward: float                # S of the ISO 2631-1 a_w (m/s²)
    kind: str                             # "stiffness group" or "design parameter"
    peaks_forward: dict
    """Component (``RB1.radial``) → S of its peak deformation (m or rad), forward differences."""

    @property
    def summary(self) -> SensitivitySummary:
        return SensitivitySummary.of(self.forward)


def sensitivities(record: StudyRecord, config: PipelineConfig) -> list[Sensitivity]:
    """Every (design variable, response) sensitivity the study's rides allow."""
    v, h, tol = config.sensitivity_speed, config.perturbation, config.tolerance_factor

    def load(key):
        entry = record.rides.get(key)
        return read_ride(entry.directory)[0] if entry is not None else None

    def peaks(key):
        return peak_deformations(read_ride(record.rides[key].directory)[1])

    reference = load(RideKey(v, "bushing", frozen=True))
    if reference is None:
        return []
    reference_peaks = peaks(RideKey(v, "bushing", frozen=True))
    tight_reference = load(RideKey(v, "bushing", tolerance=tol, frozen=True)) if tol else None
    out = []
    for dv in config.design_variables:
        plus = load(RideKey(v, "bushing", dv.name, 1.0 + h, frozen=True))
        if plus is None:
            continue
        minus = (load(RideKey(v, "bushing", dv.name, 1.0 - h, frozen=True))
                 if "central" in config.schemes else None)
        tight_plus = load(RideKey(v, "bushing", dv.name, 1.0 + h, tol, frozen=True)) if tol else None
        t = reference["time"]
        comfort = forward_difference(weighted_rms(t, reference["chassis.az"]),
                                     weighted_rms(t, plus["chassis.az"]), h)
        plus_peaks = peaks(RideKey(v, "bushing", dv.name, 1.0 + h, frozen=True))
        peak_s = {c: float(forward_difference(reference_peaks[c][0], plus_peaks[c][0], h))
                  for c in reference_peaks}
        for response in config.responses:
            ref, pls = _response(reference, response), _response(plus, response)
            central = (central_difference(_response(minus, response), pls, h)
                       if minus is not None else None)
            tight = (forward_difference(_response(tight_reference, response),
                                        _response(tight_plus, response), h)
                     if tight_reference is not None and tight_plus is not None else None)
            out.append(Sensitivity(dv.name, response, t, forward_difference(ref, pls, h), central,
                                   tight, float(comfort), kind(config, dv.name), peak_s))
    return out


@dataclass(frozen=True)
class Validation:
    """The first-order prediction of one response's change against an FE + fit + ride rerun.

    ``predicted``, ``actual``: the change of the response for ``p (1 + δ)`` (predicted:
    ``ln(1 + δ) S``), RMS over the ride for a time history, the change itself for a scalar
    (unit of the response); ``error``: ``‖predicted − actual‖ / ‖actual‖`` (RMS norms for a
    history; 0 if nothing changed).
    """

    variable: str
    response: str
    unit: str
    scheme: str          # the sensitivity used: central or forward
    predicted: float
    actual: float
    error: float


def validations(record: StudyRecord, config: PipelineConfig,
                items: list[Sensitivity]) -> list[Validation]:
    """For each design parameter: every response, the a_wz and the peak deformations of the
    vehicle bushings its table feeds, predicted ``ψ₀ + ln(1 + δ) S`` against the rerun."""
    v, h, step = config.sensitivity_speed, config.perturbation, config.validation_step
    base = record.rides.get(RideKey(v, "bushing", frozen=True))
    if base is None:
        return []
    ref_cols, ref_summary = read_ride(base.directory)
    ref_peaks = peak_deformations(ref_summary)
    out = []
    for dv in config.design_variables:
        entry = record.rides.get(RideKey(v, "bushing", dv.name, 1.0 + step, frozen=True, rerun=True))
        mine = [s for s in items if s.variable == dv.name]
        if entry is None or not mine:
            continue
        cols, summary = read_ride(entry.directory)
        rerun_peaks = peak_deformations(summary)
        minus = (record.rides.get(RideKey(v, "bushing", dv.name, 1.0 - h, frozen=True))
                 if "central" in config.schemes else None)
        scheme = "central" if minus is not None else "forward"
        for s in mine:
            slope = s.central if s.central is not None else s.forward
            predicted = np.log1p(step) * slope
            actual = _response(cols, s.response) - _response(ref_cols, s.response)
            out.append(Validation(dv.name, s.response, _unit(s.response), scheme,
                                  _rms(predicted), _rms(actual), _relative(predicted, actual)))
        t = ref_cols["time"]
        scalars = {"a_wz": (weighted_rms(t, ref_cols["chassis.az"]),
                            weighted_rms(t, cols["chassis.az"]), "m/s²")}
        targets = {b for fe, b in config.table_targets.items() if fe == dv.bushing}
        scalars.update({c: (ref_peaks[c][0], rerun_peaks[c][0], ref_peaks[c][1])
                        for c in ref_peaks if c.split(".")[0] in targets})
        plus = {"a_wz": _scalar_plus(record, v, dv.name, h, lambda c, _: weighted_rms(t, c["chassis.az"]))}
        plus.update({c: _scalar_plus(record, v, dv.name, h, lambda _, p, c=c: p[c][0])
                     for c in scalars if c != "a_wz"})
        for name, (psi0, psi, unit) in scalars.items():
            ends = plus[name]
            slope = (central_difference(ends[0], ends[1], h) if ends[0] is not None
                     else forward_difference(psi0, ends[1], h))
            predicted, actual = np.log1p(step) * float(slope), psi - psi0
            out.append(Validation(dv.name, name, unit, scheme, predicted, actual,
                                  _relative(predicted, actual)))
    return out


@dataclass(frozen=True)
class LawCheck:
    """The FE part of a validation: one case of a design parameter's bushing, the first-order
    law ``F + δ p ∂F/∂p`` against the law fitted to the FE rerun at ``p (1 + δ)``, on the knots
    of the study's law; ``change``: largest ``|F_rerun − F|`` (N or N·m); ``error``: largest
    ``|F + δ p ∂F/∂p − F_rerun|`` over it."""

    variable: str
    case: str
    change: float
    error: float


def law_checks(record: StudyRecord, config: PipelineConfig) -> list[LawCheck]:
    """Every case of every design parameter's FE rerun (the cases the vehicle uses)."""
    out = []
    for dv in config.design_variables:
        rerun = record.reruns.get(dv.name)
        if rerun is None or dv.bushing not in record.tables:
            continue
        base = read_table(record.tables[dv.bushing].directory / "table.json")
        for case, law in read_table(rerun.directory / "table.json").laws.items():
            f = base.laws[case].f
            predicted = f + config.validation_step * dv.value * base.derivatives[case][dv.parameter].df
            actual = law.force(base.laws[case].x)
            change = float(np.abs(actual - f).max())
            out.append(LawCheck(dv.name, case, change,
                                float(np.abs(predicted - actual).max()) / change))
    return out


def _scalar_plus(record, v, variable, h, measure):
    """(ψ at 1 − h or None, ψ at 1 + h) of a scalar ``measure(columns, peaks)`` of the rides."""
    def at(factor):
        entry = record.rides.get(RideKey(v, "bushing", variable, factor, frozen=True))
        if entry is None:
            return None
        cols, summary = read_ride(entry.directory)
        return measure(cols, peak_deformations(summary))
    return at(1.0 - h), at(1.0 + h)


def _unit(response: str) -> str:
    return RESPONSE_LABELS[response][1]


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def _relative(predicted, actual) -> float:
    scale = _rms(actual)
    return _rms(np.asarray(predicted) - np.asarray(actual)) / scale if scale > 0 else 0.0


def ranking(items: list[Sensitivity], response: str) -> list[Sensitivity]:
    """Design variables for one response, most influential (largest RMS of S) first."""
    return sorted((s for s in items if s.response == response), key=lambda s: -s.summary.rms)


def alternative_rankings(items: list[Sensitivity], response: str) -> dict[str, list[str]]:
    """The design variables of one response ordered by the RMS of S from the central differences
    and from the tightened-tolerance study (where those rides ran), to check that the ranking
    does not depend on the difference scheme or the tolerance."""
    chosen = [s for s in items if s.response == response]
    out = {}
    for name, attribute in (("central", "central"), ("tolerance", "tight_forward")):
        if chosen and all(getattr(s, attribute) is not None for s in chosen):
            out[name] = [s.variable for s in sorted(
                chosen, key=lambda s: -SensitivitySummary.of(getattr(s, attribute)).rms)]
    return out


def scheme_agreement(s: Sensitivity) -> float | None:
    """Relative RMS difference of forward and central sensitivities (None if not run)."""
    return agreement(s.forward, s.central) if s.central is not None else None


def tolerance_agreement(s: Sensitivity) -> float | None:
    """Relative RMS difference between the default and the tightened-tolerance sensitivity."""
    return agreement(s.forward, s.tight_forward) if s.tight_forward is not None else None
