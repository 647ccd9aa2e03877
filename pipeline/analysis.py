"""Numbers of the study, computed from the stage outputs (no plotting, no file formats here
beyond reading the stage CSV/JSON files).

* bushing stiffness at small and at full deflection, from the fitted tables;
* peak responses and the ISO 2631-1 comfort figure of every ride;
* relative sensitivities ``S = ∂ψ/∂ln p`` of each response to each design variable, as time
  histories: by direct differentiation (the reference ride carries them,
  ``sensitivities.csv``) and, when run, by forward and central differences; the tolerance
  study (direct, or forward without it); their RMS and peak, ranked. Every finite difference
  is taken between rides on the same frozen step sequence (that of the adaptive reference ride
  at the same tolerance), so it carries no step-size switching noise;
* the same sensitivities of the peak deformation of every bushing component (the larger of the
  two sides, from ``ride.json``'s ``deformation_ranges``; direct: the sensitivity history at
  the output time and side of the peak, signed as the deformation there) and of the ISO 2631-1
  a_wz (direct: the chain rule on the history, :func:`pipeline.comfort.comfort_sensitivity`);
* for each design parameter of a bushing, the first-order prediction ``ψ₀ + ln(1 + δ) S`` (δ
  the validation step, S = ∂ψ/∂ln p of the first scheme that ran among direct, central,
  forward; ``ln(1 + δ)`` is the change of ln p, 1 % less than δ for δ = 0.02) against the ride
  on the FE rerun at ``p (1 + δ)`` (same frozen steps), as the relative error of the predicted
  change.

Every figure derived from S (rankings, a_wz, peaks, validations) uses that one scheme
(:attr:`Sensitivity.scheme`); the others are checks.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushride.table import read_table
from fecharac.curve import is_rotation
from mbsim.io import read_result_csv
from pipeline.comfort import comfort_sensitivity, weighted_rms
from pipeline.config import DesignParameter, PipelineConfig
from pipeline.sensitivity import SensitivitySummary, agreement, central_difference, forward_difference
from pipeline.study import RideKey, StudyRecord, reference_ride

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


def _direct_response(direct, name, variable):
    """The direct sensitivity of the response ``_response(…, name)`` (chassis z from its value
    at the start, which moves with the equilibrium at speed)."""
    s = direct[name, variable]
    return s - s[0] if name == "chassis.z" else s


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


SCHEME_ORDER = ("direct", "central", "forward")
"""The scheme the study's figures use: the first of these that ran."""


@dataclass(frozen=True)
class Sensitivity:
    """One design variable's sensitivity ``S = ∂ψ/∂ln p`` of one response (unit of the
    response), by every scheme that ran (None: not run)."""

    variable: str
    response: str
    time: np.ndarray
    direct: np.ndarray | None
    forward: np.ndarray | None
    central: np.ndarray | None
    tight: np.ndarray | None              # the tolerance study's scheme at the tightened tolerance
    comfort: float                        # S of the ISO 2631-1 a_wz (m/s²), by :attr:`scheme`
    kind: str                             # "stiffness group" or "design parameter"
    peaks: dict
    """Component (``RB1.radial``) → S of its peak deformation (m or rad), by :attr:`scheme`."""

    @property
    def scheme(self) -> str:
        """The scheme of :attr:`history`: direct, else central, else forward."""
        return next(name for name in SCHEME_ORDER if getattr(self, name) is not None)

    @property
    def history(self) -> np.ndarray:
        """S(t) by :attr:`scheme`."""
        return getattr(self, self.scheme)

    @property
    def summary(self) -> SensitivitySummary:
        return SensitivitySummary.of(self.history)


def read_direct(directory: Path) -> dict[tuple[str, str], np.ndarray]:
    """The ``sensitivities.csv`` of a ride folder: ``(column, design variable)`` → ∂column/∂ln p."""
    found = read_result_csv(directory / "sensitivities.csv")
    return {tuple(name.split("/", 1)): values for name, values in found.items() if name != "time"}


def peak_sensitivities(columns: dict[str, np.ndarray], summary: dict,
                       direct: dict[tuple[str, str], np.ndarray], variable: str) -> dict[str, float]:
    """Component (``RB1.radial``) → ∂(peak deformation)/∂ln p by direct differentiation: the
    sensitivity of the deformation ``d`` of the side and output time where ``|d|`` peaks, times
    the sign of ``d`` there (the derivative of the peak while its time and side do not jump)."""
    best: dict[str, tuple[float, float]] = {}
    for column in summary.get("deformation_ranges", {}):
        instance, output = column.split(".")
        name = f"{instance.rsplit('_', 1)[0]}.{output}"
        d = columns[column]
        i = int(np.argmax(np.abs(d)))
        if name not in best or abs(d[i]) > best[name][0]:
            best[name] = (abs(d[i]), float(np.sign(d[i]) * direct[column, variable][i]))
    return {name: s for name, (_, s) in sorted(best.items())}


def sensitivities(record: StudyRecord, config: PipelineConfig) -> list[Sensitivity]:
    """Every (design variable, response) sensitivity the study's rides allow."""
    v, h, tol = config.sensitivity_speed, config.perturbation, config.tolerance_factor

    def load(key):
        entry = record.rides.get(key)
        return read_ride(entry.directory) if entry is not None else (None, None)

    base_key = reference_ride(config)
    reference, summary = load(base_key)
    if reference is None:
        return []
    direct = read_direct(record.rides[base_key].directory) if base_key.direct else None
    tight_key = reference_ride(config, tol) if tol else None
    tight_reference = load(tight_key)[0] if tol else None
    tight_direct = (read_direct(record.rides[tight_key].directory)
                    if tol and tight_key.direct and tight_key in record.rides else None)
    reference_peaks = peak_deformations(summary)
    t = reference["time"]
    out = []
    for dv in config.design_variables:
        plus, plus_summary = load(RideKey(v, "bushing", dv.name, 1.0 + h, frozen=True))
        minus, minus_summary = (load(RideKey(v, "bushing", dv.name, 1.0 - h, frozen=True))
                                if "central" in config.schemes else (None, None))
        tight_plus = (load(RideKey(v, "bushing", dv.name, 1.0 + h, tol, frozen=True))[0]
                      if tol and tight_direct is None else None)
        if direct is not None:
            comfort = comfort_sensitivity(t, reference["chassis.az"], direct["chassis.az", dv.name])
            peak_s = peak_sensitivities(reference, summary, direct, dv.name)
        elif plus is not None:
            ends = ((minus, minus_summary, central_difference) if minus is not None
                    else (reference, summary, forward_difference))
            comfort = float(ends[2](weighted_rms(t, ends[0]["chassis.az"]),
                                    weighted_rms(t, plus["chassis.az"]), h))
            low, high = peak_deformations(ends[1]), peak_deformations(plus_summary)
            peak_s = {c: float(ends[2](low[c][0], high[c][0], h)) for c in reference_peaks}
        else:
            continue
        for response in config.responses:
            ref = _response(reference, response)
            pls = _response(plus, response) if plus is not None else None
            if tight_direct is not None:
                tight = _direct_response(tight_direct, response, dv.name)
            elif tight_reference is not None and tight_plus is not None:
                tight = forward_difference(_response(tight_reference, response),
                                           _response(tight_plus, response), h)
            else:
                tight = None
            out.append(Sensitivity(
                dv.name, response, t,
                _direct_response(direct, response, dv.name) if direct is not None else None,
                forward_difference(ref, pls, h) if pls is not None else None,
                central_difference(_response(minus, response), pls, h) if minus is not None else None,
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
    scheme: str          # the sensitivity used: direct, central or forward
    predicted: float
    actual: float
    error: float


def validations(record: StudyRecord, config: PipelineConfig,
                items: list[Sensitivity]) -> list[Validation]:
    """For each design parameter: every response, the a_wz and the peak deformations of the
    vehicle bushings its table feeds, predicted ``ψ₀ + ln(1 + δ) S`` against the rerun (S by
    :attr:`Sensitivity.scheme`)."""
    v, step = config.sensitivity_speed, config.validation_step
    base = record.rides.get(reference_ride(config))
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
        for s in mine:
            predicted = np.log1p(step) * s.history
            actual = _response(cols, s.response) - _response(ref_cols, s.response)
            out.append(Validation(dv.name, s.response, _unit(s.response), s.scheme,
                                  _rms(predicted), _rms(actual), _relative(predicted, actual)))
        t = ref_cols["time"]
        scalars = {"a_wz": (weighted_rms(t, ref_cols["chassis.az"]),
                            weighted_rms(t, cols["chassis.az"]), "m/s²", mine[0].comfort)}
        targets = {b for fe, b in config.table_targets.items() if fe == dv.bushing}
        scalars.update({c: (ref_peaks[c][0], rerun_peaks[c][0], ref_peaks[c][1], mine[0].peaks[c])
                        for c in ref_peaks if c.split(".")[0] in targets})
        for name, (psi0, psi, unit, slope) in scalars.items():
            predicted, actual = np.log1p(step) * float(slope), psi - psi0
            out.append(Validation(dv.name, name, unit, mine[0].scheme, predicted, actual,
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
    """The design variables of one response ordered by the RMS of S from each scheme other than
    the one used and from the tolerance study (where those rides ran), to check that the ranking
    does not depend on the scheme or the tolerance."""
    chosen = [s for s in items if s.response == response]
    out = {}
    used = chosen[0].scheme if chosen else None
    for name in (*(n for n in SCHEME_ORDER if n != used), "tight"):
        if chosen and all(getattr(s, name) is not None for s in chosen):
            out["tolerance" if name == "tight" else name] = [s.variable for s in sorted(
                chosen, key=lambda s: -SensitivitySummary.of(getattr(s, name)).rms)]
    return out


def scheme_agreements(s: Sensitivity) -> dict[str, float]:
    """Relative RMS difference (:func:`pipeline.sensitivity.agreement`) of the sensitivity by
    each other scheme that ran against that used: scheme → difference."""
    return {name: agreement(s.history, getattr(s, name)) for name in SCHEME_ORDER
            if name != s.scheme and getattr(s, name) is not None}


def tolerance_agreement(s: Sensitivity) -> float | None:
    """Relative RMS difference between the sensitivity at the default and at the tightened
    tolerance, by the tolerance study's scheme (direct, or forward without it)."""
    if s.tight is None:
        return None
    return agreement(s.direct if s.direct is not None else s.forward, s.tight)
