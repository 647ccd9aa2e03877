"""Numbers of the comfort study (``[comfort]``), from its rides over the comfort road
(:func:`pipeline.study.comfort_rides`); no plotting, no file formats beyond reading the ride
folders.

Per ride (speed, joint variant): the ISO 2631-1 values of its ``ride.json`` comfort block
(:mod:`mbsim.vehicle.comfort`: chassis centre-of-mass acceleration over the whole record, no
seat model; W_k vertical, W_d lateral): weighted RMS ``a_wz``, ``a_wy`` (m/s²), VDV (m/s^1.75)
and crest factor (–). Per bushing ride that carries the direct sensitivities, for every design
variable p: ``∂a_wz/∂ln p``, ``∂a_wy/∂ln p`` (m/s²) and ``∂VDV_z/∂ln p`` (m/s^1.75), by the
chain rule on the sensitivity histories of ``chassis.az`` and ``chassis.ay``
(:mod:`pipeline.comfort`); and, beside them, the bump study's ``∂a_wz/∂ln p`` at the
sensitivity speed (:attr:`pipeline.analysis.Sensitivity.comfort`) with its a_wz, so that both
can be compared as elasticities ``∂ln a_wz/∂ln p`` (dimensionless).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bushride.comfort import Weighting
from pipeline.analysis import read_direct, read_ride
from pipeline.comfort import comfort_sensitivity, vdv_sensitivity, weighted_rms
from pipeline.config import PipelineConfig
from pipeline.study import StudyRecord, comfort_rides, reference_ride

VALUES = {"a_wz": ("z", "a_w_mps2"), "a_wy": ("y", "a_w_mps2"), "vdv_z": ("z", "vdv_mps1_75"),
          "vdv_y": ("y", "vdv_mps1_75"), "crest_z": ("z", "crest_factor"),
          "crest_y": ("y", "crest_factor")}
"""Comfort value → (axis, key) of the ride.json comfort block."""
UNITS = {"a_wz": "m/s²", "a_wy": "m/s²", "vdv_z": "m/s^1.75", "vdv_y": "m/s^1.75",
         "crest_z": "–", "crest_y": "–"}
SENSITIVITIES = {"a_wz": ("chassis.az", Weighting.WK, comfort_sensitivity),
                 "a_wy": ("chassis.ay", Weighting.WD, comfort_sensitivity),
                 "vdv_z": ("chassis.az", Weighting.WK, vdv_sensitivity)}
"""Differentiated value → (ride column, weighting, chain rule)."""


@dataclass(frozen=True)
class ComfortRide:
    """One ride over the comfort road.

    Attributes
    ----------
    speed : m/s.
    joints : ``ideal`` or ``bushing``.
    values : :data:`VALUES` name → value (SI, :data:`UNITS`; None where the record was too short
        or the crest factor undefined).
    t_end : s, simulated.
    wall_time_s : s, the ride's computation.
    directory : its cache folder.
    sensitivities : design variable → :data:`SENSITIVITIES` name → ∂value/∂ln p (unit of the
        value); empty unless the ride carried the direct sensitivities.
    """

    speed: float
    joints: str
    values: dict
    t_end: float
    wall_time_s: float
    directory: Path
    sensitivities: dict = field(default_factory=dict)


@dataclass(frozen=True)
class BumpComfort:
    """The bump study's a_wz (m/s²) of the reference ride at ``speed`` (m/s), and its
    ``∂a_wz/∂ln p`` by design variable (m/s², by ``scheme``)."""

    speed: float
    a_wz: float
    sensitivities: dict
    scheme: str


def comfort_rides_done(record: StudyRecord, config: PipelineConfig) -> list[ComfortRide]:
    """The comfort rides that completed, by speed then joints (ideal first)."""
    out = []
    for key in sorted(comfort_rides(config), key=lambda k: (k.speed, k.joints != "ideal")):
        entry = record.rides.get(key)
        if entry is None:
            continue
        cols, summary = read_ride(entry.directory)
        comfort = summary["comfort"]
        values = {name: (comfort[axis] or {}).get(item) for name, (axis, item) in VALUES.items()}
        sensitivities = {}
        if key.direct:
            direct, t = read_direct(entry.directory), cols["time"]
            sensitivities = {dv.name: {name: float(rule(t, cols[column], direct[column, dv.name], w))
                                       for name, (column, w, rule) in SENSITIVITIES.items()}
                             for dv in config.design_variables}
        out.append(ComfortRide(key.speed, key.joints, values, summary["t_end"],
                               summary["wall_time_s"], entry.directory, sensitivities))
    return out


def bump_comfort(record: StudyRecord, config: PipelineConfig, items) -> BumpComfort | None:
    """The bump study's a_wz and its sensitivities (``items``: :func:`pipeline.analysis.sensitivities`;
    None if the study computed none)."""
    entry = record.rides.get(reference_ride(config))
    if entry is None or not items:
        return None
    cols, _ = read_ride(entry.directory)
    return BumpComfort(config.sensitivity_speed, weighted_rms(cols["time"], cols["chassis.az"]),
                       {s.variable: s.comfort for s in items}, items[0].scheme)

