"""Model files (TOML) in, result files (CSV, JSON) out. The schema: :mod:`mbsim.modelfile`
(key table ``docs/keys/model.md``; guide ``docs/mbsim-model.md``).

A model file is validated against the schema first (every error one line naming the file, the key
and the value), then its body names are checked, and then every ``[[body]]``, ``[[joint]]``,
``[[bushing]]`` and ``[[force]]`` table is handed to the builder method of the same name with the
same keys, so files and Python models use one vocabulary. Every error is a
:class:`ModelFileError` whose message starts with the file name.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np

from bushride.atomic import write_text_atomic
from bushride.schema import InputError, decode, read_toml
from mbsim.results import result_columns, result_table
from mbsim.integrate import Method, SimulationResult
from mbsim.model import GROUND, Model, ModelBuilder, ModelError
from mbsim.modelfile import ModelFile, Simulation



class ModelFileError(InputError):
    """A model file that cannot be read; the message names the file, the element and the key."""


_DEFAULT = Simulation()


@dataclass(frozen=True)
class Settings:
    """``[simulation]``: end time and output step (s), tolerances, integrator, largest step (s),
    and what to do with redundant joint equations (``"remove"`` or ``"error"``)."""

    t_end: float | None = None
    output_step: float | None = None
    rtol: float = _DEFAULT.rtol
    atol: float = _DEFAULT.atol
    method: Method = Method(_DEFAULT.method)
    max_step: float | None = None
    redundant: str = _DEFAULT.redundant


def load_model(path: str | os.PathLike) -> tuple[Model, Settings]:
    """Read a model file; table paths are relative to its folder. Raises ModelFileError."""
    path = Path(path)
    try:
        doc, _ = read_toml(path)
        spec = decode(doc, ModelFile, path)
    except InputError as exc:
        raise ModelFileError(str(exc)) from None
    _check_names(spec, path)
    builder = ModelBuilder(spec.model.gravity, base_dir=path.parent)
    try:
        for body in spec.body:
            builder.body(**_given(body))
        for joint in spec.joint:
            builder.joint(**_given(joint))
        for bushing in spec.bushing:
            builder.bushing(**_given(bushing))
        for force in spec.force:
            builder.force(**_given(force))
        model = builder.build(redundant=spec.simulation.redundant)
    except ModelError as exc:
        raise ModelFileError(f"{path}: {exc}") from None
    sim = spec.simulation
    return model, Settings(sim.t_end, sim.output_step, sim.rtol, sim.atol, Method(sim.method),
                           sim.max_step, sim.redundant)


def _given(item):
    """A validated item as builder keywords: the keys given (None = not given), tables as dicts."""
    if isinstance(item, msgspec.Struct):
        return {key: _given(value) for key in item.__struct_fields__
                if (value := getattr(item, key)) is not None}
    return item


def _check_names(spec: ModelFile, path: Path) -> None:
    """Names unique; every body named by a joint, bushing or force declared."""
    seen = {GROUND}
    for section in ("body", "joint", "bushing", "force"):
        for k, item in enumerate(getattr(spec, section)):
            if item.name in seen:
                raise ModelFileError(f"{path}: key '{section}[#{k + 1}].name' = {item.name!r}: "
                                     f"used twice (names are unique across bodies, joints, "
                                     f"bushings and forces; '{GROUND}' is reserved)")
            seen.add(item.name)
    valid = (GROUND,) + tuple(b.name for b in spec.body)
    refs = [(f"{s}[\"{item.name}\"].bodies", item.bodies)
            for s in ("joint", "bushing", "force") for item in getattr(spec, s)
            if item.bodies is not None]
    refs += [(f"force[\"{f.name}\"].body", (f.body,)) for f in spec.force if f.body is not None]
    for key, names in refs:
        shown = list(names) if len(names) > 1 else names[0]
        unknown = [n for n in names if n not in valid]
        if unknown:
            raise ModelFileError(f"{path}: key '{key}' = {shown!r}: unknown body {unknown[0]!r}; "
                                 f"valid: {', '.join(valid)}")
        if len(names) == 2 and names[0] == names[1]:
            raise ModelFileError(f"{path}: key '{key}' = {shown!r}: connects body {names[0]!r} "
                                 f"to itself")


def run_summary(model_path: str | os.PathLike, result: SimulationResult, *, rtol: float,
                atol: float, max_step: float | None) -> dict:
    """The run summary written next to the result CSV: outcome, integrator and tolerances, work,
    largest constraint violations, energies (J) and the last state (SI)."""
    s = result.stats
    final = result.final
    t_start = float(result.times[0])
    return {
        "model": str(model_path), "success": result.success, "message": result.message,
        "method": s.method, "rtol": rtol, "atol": atol, "max_step": max_step,
        "t_start": t_start, "t_end": float(final.t),
        "outputs": int(result.times.size), "steps": s.steps, "rejected_steps": s.rejected_steps,
        "function_evaluations": s.function_evaluations,
        "jacobian_evaluations": s.jacobian_evaluations, "lu_decompositions": s.lu_decompositions,
        "wall_time_s": s.wall_time_s,
        "simulated_per_wall": (final.t - t_start) / s.wall_time_s if s.wall_time_s > 0 else None,
        "max_position_violation": s.max_position_violation,
        "max_velocity_violation": s.max_velocity_violation,
        "energy_initial_J": float(result.energy[0]), "energy_final_J": float(result.energy[-1]),
        "last_state": {"t": final.t, "q": final.q.tolist(), "u": final.u.tolist()},
    }


def write_result_csv(path: str | os.PathLike, model: Model, result: SimulationResult) -> Path:
    """Write the result CSV atomically (``%.10g``; SI units)."""
    return _write_table_csv(path, result_columns(model), result_table(model, result))


def write_sensitivity_csv(path: str | os.PathLike, times: np.ndarray, sens) -> Path:
    """Write sensitivities atomically (``%.10g``): ``time``, then ``<column>/<parameter>``
    (:class:`mbsim.sensitivity.Sensitivities`, parameters fastest)."""
    table = np.column_stack([np.asarray(times, dtype=float), sens.values.reshape(len(times), -1)])
    return _write_table_csv(path, ["time"] + sens.header(), table)


def _write_table_csv(path, header: list[str], table: np.ndarray) -> Path:
    """``header`` and the rows of ``table`` as CSV (``%.10g``), written atomically."""
    buf = _io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(header)
    row = ",".join(["%.10g"] * table.shape[1]) + "\n"        # one format per row: 2.5x faster
    buf.writelines(row % tuple(values) for values in table.tolist())
    return write_text_atomic(path, buf.getvalue())


def read_result_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a result CSV back: column name → values."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    return {name: data[:, k] for k, name in enumerate(rows[0])}


def write_json(path: str | os.PathLike, doc) -> Path:
    """Write a JSON document atomically (NaN/inf not allowed)."""
    return write_text_atomic(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")
