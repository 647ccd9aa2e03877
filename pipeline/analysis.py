"""Numbers of the study, computed from the stage outputs (no plotting, no file formats here
beyond reading the stage CSV/JSON files).

* bushing stiffness at small and at full deflection, from the fitted tables;
* peak responses and the ISO 2631-1 comfort figure of every ride;
* relative sensitivities ``S = ∂ψ/∂ln k`` of each response to each design variable, as time
  histories (forward and, when run, central differences; the tolerance study) and their RMS and
  peak, ranked. Every difference is taken between rides on the same frozen step sequence (that of
  the adaptive reference ride at the same tolerance), so it carries no step-size switching noise.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fecharac.curve import is_rotation
from bushride.table import read_table
from pipeline.comfort import weighted_rms
from pipeline.config import PipelineConfig
from pipeline.sensitivity import SensitivitySummary, agreement, central_difference, forward_difference
from pipeline.study import RideKey, StudyRecord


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

    @property
    def summary(self) -> SensitivitySummary:
        return SensitivitySummary.of(self.forward)


def sensitivities(record: StudyRecord, config: PipelineConfig) -> list[Sensitivity]:
    """Every (design variable, response) sensitivity the study's rides allow."""
    v, h, tol = config.sensitivity_speed, config.perturbation, config.tolerance_factor

    def load(key):
        entry = record.rides.get(key)
        return read_ride(entry.directory)[0] if entry is not None else None

    reference = load(RideKey(v, "bushing", frozen=True))
    if reference is None:
        return []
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
        for response in config.responses:
            ref, pls = _response(reference, response), _response(plus, response)
            central = (central_difference(_response(minus, response), pls, h)
                       if minus is not None else None)
            tight = (forward_difference(_response(tight_reference, response),
                                        _response(tight_plus, response), h)
                     if tight_reference is not None and tight_plus is not None else None)
            out.append(Sensitivity(dv.name, response, t, forward_difference(ref, pls, h), central,
                                   tight, float(comfort)))
    return out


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
