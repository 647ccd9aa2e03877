"""Time integration of the stabilised equations of motion, with outputs at fixed times.

The state ``y = [q, u]`` obeys the index-1 ODE of :mod:`mbsim.dynamics` (accelerations from the
augmented system with Baumgarte terms). Integrators, resolved once through :data:`METHODS`:

- ``"radau5"`` (default) — :class:`mbsim.radau.RadauStepper`, Radau IIA order 5, and
  ``"sdirk3"``, ``"trbdf2"`` — :class:`mbsim.stepper.ImplicitStepper`: L-stable one-step
  methods in local rotation coordinates with a reused Jacobian and projection of positions and
  velocities after every step (stiff bushings).
- ``"bdf"``, ``"radau"`` — scipy's implicit solvers (finite-difference Jacobian of the full
  state, Euler parameters as coordinates; Baumgarte stabilisation only).
- ``"dop853"``, ``"rk45"`` — scipy's explicit Runge–Kutta pairs (non-stiff models, tight tolerances).

Euler parameters are normalised when the rotation matrices are formed and at every output.
Every run reports the largest position and velocity constraint violation over all accepted
steps (``|Φ|``, ``|Φ_q u − ν|``). A failure (solver error, singular constraints, non-finite
state) stops the run; the result keeps the outputs up to the last good step and says when and why.
"""

from __future__ import annotations

import enum
import functools
import time as _time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from mbsim import results, rotations
from mbsim.dynamics import Equations, SingularConstraints, as_equations
from mbsim.model import Model
from mbsim.state import State
from mbsim.radau import RadauStepper
from mbsim.stepper import ImplicitStepper
from mbsim.threads import blas_single_thread

if TYPE_CHECKING:
    from mbsim.sensitivity import Sensitivities, SensitivityParameters

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-8


class Method(enum.Enum):
    RADAU5 = "radau5"
    SDIRK3 = "sdirk3"
    TRBDF2 = "trbdf2"
    RADAU = "radau"
    BDF = "bdf"
    DOP853 = "dop853"
    RK45 = "rk45"


_SCIPY = {Method.RADAU: "Radau", Method.BDF: "BDF", Method.DOP853: "DOP853", Method.RK45: "RK45"}
"""scipy.integrate's solver classes (scipy.integrate, ~0.3 s to import, is loaded only for these)."""


@dataclass(frozen=True)
class Statistics:
    """Run statistics; ``rejected_steps`` is None where the solver does not count them."""

    method: str
    steps: int
    rejected_steps: int | None
    function_evaluations: int
    jacobian_evaluations: int
    lu_decompositions: int
    wall_time_s: float
    max_position_violation: float
    max_velocity_violation: float


@dataclass(frozen=True)
class SimulationResult:
    """Outputs at ``times`` (k,): positions ``q`` (k, n, 7), velocities ``u`` (k, n, 6),
    accelerations ``udot`` (k, n, 6), ``energy`` (k,) J, element ``outputs`` (name → (k,)).
    ``success`` False means the run stopped early at ``times[-1]``; ``message`` says why.

    Named columns, the same as the result CSV's (:mod:`mbsim.results`): ``result["body.x"]``
    (or ``result.columns["body.x"]``, a read-only mapping of (k,) arrays), ``for name in
    result``, ``"body.x" in result``, and ``result.to_dataframe()`` (pandas, if installed).
    """

    times: np.ndarray
    q: np.ndarray
    u: np.ndarray
    udot: np.ndarray
    energy: np.ndarray
    outputs: dict[str, np.ndarray]
    stats: Statistics
    success: bool
    message: str
    final: State = field(repr=False)
    step_times: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    """End times of the accepted steps (s): a ``schedule`` that replays this run's steps."""
    column_names: tuple[str, ...] = field(repr=False, default=())
    """Names of the result columns (:func:`mbsim.results.result_columns` of the model)."""
    sensitivities: "Sensitivities | None" = field(repr=False, default=None)
    """``∂(column)/∂ln p`` of the columns for the parameters of ``simulate(sensitivity=…)``
    (:class:`mbsim.sensitivity.Sensitivities`), else None."""

    @functools.cached_property
    def table(self) -> np.ndarray:
        """All columns as one read-only array (k, len(column_names)), the CSV's body."""
        table = results.column_table(self.column_names, self.times, self.q, self.u, self.udot,
                                     self.energy, self.outputs)
        table.flags.writeable = False
        return table

    @functools.cached_property
    def columns(self) -> Mapping[str, np.ndarray]:
        """Column name → values (k,), read-only views of :attr:`table`, in CSV order."""
        return MappingProxyType({name: self.table[:, k] for k, name in enumerate(self.column_names)})

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            shown = ", ".join(self.column_names[:6])
            raise KeyError(f"no result column {name!r}; columns: {shown}, … "
                           f"({len(self.column_names)} in all, see result.column_names)") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.column_names)

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def to_dataframe(self):
        """The columns as a ``pandas.DataFrame`` (one row per output time, CSV column order).

        Raises ImportError if pandas is not installed (it is optional)."""
        try:
            import pandas
        except ImportError:
            raise ImportError("SimulationResult.to_dataframe needs pandas, which is not installed "
                              "(pip install pandas); result.columns gives the same arrays "
                              "without it") from None
        return pandas.DataFrame({name: np.array(v) for name, v in self.columns.items()},
                                columns=list(self.column_names))


def _outputs(model, eq, times, ys):
    """Output arrays for the saved states: q (k, n, 7), u, u̇, energy (k,), element outputs; the
    accelerations and reports are evaluated in batches of 32 to 256 states, as many as keep the
    batch's constraint Jacobians (nc × 6n each) within :data:`OUTPUT_BATCH_ENTRIES`."""
    n = model.n_bodies
    chunk = _batch_states(eq)
    y = np.array(ys).reshape(len(ys), -1)
    q = y[:, : 7 * n].reshape(-1, n, 7).copy()
    q[:, :, 3:] = rotations.normalize(q[:, :, 3:])
    u = y[:, 7 * n:].reshape(-1, n, 6).copy()
    udot = np.empty_like(u)
    energy = np.empty(len(ys))
    outputs: dict[str, np.ndarray] = {}
    for lo in range(0, len(ys), chunk):
        sl = slice(lo, lo + chunk)
        udot[sl], _, e, o = eq.accelerations_and_report(q[sl], u[sl], times[sl])
        energy[sl] = e
        for key, values in o.items():
            outputs.setdefault(key, np.empty(len(ys)))[sl] = values
    return q, u, udot, energy, outputs


OUTPUT_BATCH_ENTRIES = 2**19
"""Constraint-Jacobian entries (4 MB) of one batch of output states in :func:`_outputs`."""


def _batch_states(eq) -> int:
    """States per batch of output evaluations: 32 to 256, as many as keep the batch's
    constraint Jacobians within :data:`OUTPUT_BATCH_ENTRIES`."""
    return int(np.clip(OUTPUT_BATCH_ENTRIES // max(1, eq.nc * 6 * eq.n), 32, 256))


def simulate(system: Model | Equations, t_end: float, output_step: float, *, rtol: float = DEFAULT_RTOL,
             atol: float = DEFAULT_ATOL, method: Method | str = Method.RADAU5,
             state: State | None = None, max_step: float | None = None,
             schedule: np.ndarray | None = None, progress: bool = False,
             sensitivity: "Sequence[str] | SensitivityParameters | None" = None,
             initial_sensitivity: tuple[np.ndarray, np.ndarray] | None = None,
             sensitivity_columns=None) -> SimulationResult:
    """Integrate a model, or its equations at their parameter values (:meth:`mbsim.dynamics.
    Equations.with_parameters`), from ``state`` (default: the model's initial state at t = 0)
    to ``t_end``.

    Outputs at ``t0, t0 + output_step, ...`` up to ``t_end`` (s) from the solvers' dense output.
    ``rtol``/``atol`` are the local error tolerances (atol in SI units of each state component).
    ``schedule``: step end times (s) to replay without error control (radau5 only; e.g. the
    ``step_times`` of a reference run, for finite-difference sensitivities — :mod:`mbsim.radau`).
    ``sensitivity``: names of parameters or groups (``docs/parameters.md``), or their
    :class:`mbsim.sensitivity.SensitivityParameters` of ``system``; the run then also
    integrates their sensitivities by direct differentiation (radau5 only;
    :mod:`mbsim.sensitivity`) from ``initial_sensitivity`` = ``(ξ, η)`` (k, n, 6) each (default
    zero), and the result carries :attr:`SimulationResult.sensitivities` of the result columns,
    or of ``sensitivity_columns(eq, times, q, u, udot) → {name: (m,)}``
    (:func:`mbsim.sensitivity.column_sensitivities`).
    """
    method = Method(method)
    if schedule is not None and method is not Method.RADAU5:
        raise ValueError(f"a step schedule needs method 'radau5', got {method.value!r}")
    if sensitivity is not None and method is not Method.RADAU5:
        raise ValueError(f"sensitivities need method 'radau5', got {method.value!r}")
    eq = as_equations(system)
    model = eq.model
    n = model.n_bodies
    if state is None:
        state = State(0.0, model.q0.copy(), model.u0.copy())
    t0 = state.t
    if not t_end > t0 or not output_step > 0:
        raise ValueError(f"need t_end > t0 and output_step > 0, got t_end={t_end}, t0={t0}, "
                         f"output_step={output_step}")
    n_out = int(np.floor((t_end - t0) / output_step + 1e-9)) + 1
    t_out = t0 + output_step * np.arange(n_out)
    y0 = state.flat()
    max_step = np.inf if max_step is None else max_step
    run = None                         # the sensitivities' (a helper process may go with it)
    with blas_single_thread():
        try:
            if method in _SCIPY:
                import scipy.integrate
                solver = getattr(scipy.integrate, _SCIPY[method])(eq.rhs, t0, y0, t_end, rtol=rtol,
                                                                  atol=atol, max_step=max_step)
            elif sensitivity is not None:
                from mbsim.sensitivity import SensitivityParameters, result_columns
                from mbsim.sensitivity_runs import RecordingRadauStepper, SensitivityRun
                if not isinstance(sensitivity, SensitivityParameters):
                    sensitivity = SensitivityParameters(eq, tuple(sensitivity))
                if sensitivity_columns is None:
                    sensitivity_columns = result_columns(tuple(results.result_columns(model)))
                xi0, eta0 = (None, None) if initial_sensitivity is None else initial_sensitivity
                run = SensitivityRun(eq, sensitivity, t0, y0, xi0, eta0, t_out, rtol, atol,
                                     sensitivity_columns, _batch_states(eq))
                solver = RecordingRadauStepper(eq, t0, y0, t_end, run, rtol=rtol, atol=atol,
                                               max_step=max_step, schedule=schedule)
            elif method is Method.RADAU5:
                solver = RadauStepper(eq, t0, y0, t_end, rtol=rtol, atol=atol, max_step=max_step,
                                      schedule=schedule)
            else:
                solver = ImplicitStepper(eq, t0, y0, t_end, rtol=rtol, atol=atol, max_step=max_step,
                                         scheme=method.value)
            return _run(model, eq, solver, method, t0, t_end, t_out, y0, progress, run)
        finally:
            if run is not None:
                run.close()


def outputs_reached(t_out: np.ndarray, first: int, t: float) -> tuple[int, int]:
    """Of the output times ``t_out[first:]`` (s, increasing), where those before ``t`` end and
    where those up to ``t`` (within round-off) end: the outputs a step ending at ``t`` reaches,
    ``t_out[first:inner]`` on its dense output and ``t_out[inner:end]`` at its end."""
    end = int(np.searchsorted(t_out, t + 1e-12 * max(1.0, abs(t)), side="right"))
    inner = first + int(np.count_nonzero(t_out[first:end] < t))
    return inner, max(end, first)


def _progress_bar(total: float):
    """The progress bar of a run of ``total`` simulated seconds (tqdm, imported only for a run
    that shows one: 35 ms of a quiet command's start-up)."""
    from tqdm import tqdm
    return tqdm(total=total, unit="s sim", leave=False,
                bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]")


def _run(model, eq, solver, method, t0, t_end, t_out, y0, progress, sensitivity=None):
    """The integration loop; ``sensitivity``: the run's
    :class:`mbsim.sensitivity_runs.SensitivityRun` (fed by ``solver``), or None."""
    n, n_out = model.n_bodies, t_out.size
    rows = []
    max_pos = max_vel = 0.0
    message, success, steps = "completed", True, 0
    k_next = 0
    start = _time.perf_counter()
    bar = _progress_bar(float(t_end - t0)) if progress else None
    last_t, last_y = t0, y0.copy()
    step_times = []
    step_states = []                   # (t, y) after each step, for a failure found later
    try:
        rows.append(y0.copy())
        k_next = 1
        while solver.status == "running" and k_next < n_out:
            msg = solver.step()
            if solver.status == "failed":
                raise RuntimeError(msg or "step failed")
            y = solver.y
            if not np.all(np.isfinite(y)):
                raise RuntimeError("state became non-finite")
            steps += 1
            step_times.append(solver.t)
            violation = getattr(solver, "violation", None)
            if violation is None:
                violation = eq.violations(y[: 7 * n].reshape(n, 7), y[7 * n:].reshape(n, 6), solver.t)
            max_pos, max_vel = max(max_pos, violation[0]), max(max_vel, violation[1])
            inner, k_end = outputs_reached(t_out, k_next, solver.t)
            if k_end > k_next:
                if inner > k_next:
                    ys = solver.dense_output()(t_out[k_next:inner])
                    rows.extend(ys.T if method in _SCIPY else ys)
                rows.extend(y.copy() for _ in range(k_end - inner))
                k_next = k_end
            if bar is not None:
                bar.update(solver.t - last_t)
            last_t, last_y = solver.t, y.copy()
            if sensitivity is not None:
                step_states.append((last_t, last_y))
                if sensitivity.failure is not None:
                    break
    except (RuntimeError, SingularConstraints, np.linalg.LinAlgError, FloatingPointError) as exc:
        success = False
        message = f"integrator failed at t = {last_t:.9g} s: {exc}"
    finally:
        if bar is not None:
            bar.close()
    times = t_out[: len(rows)]
    q, u, udot, energy, outputs = _outputs(model, eq, times, rows)
    counts = {"nfev": 0, "njev": 0, "nlu": 0}
    sens = None
    if sensitivity is not None:
        sens, counts, failure = sensitivity.finish(times, q, u, success)
        m = sens.values.shape[0]                                 # the outputs it reached
        if failure is not None and failure[0] is None:         # the helper died: the step there
            failure = (int(np.searchsorted(step_times, times[m - 1] - 1e-12 * max(1.0, abs(times[m - 1]))))
                       + 1, failure[1])                       # the first step to reach it
        if failure is not None and failure[0] < steps:          # a share failed at an earlier step
            steps = failure[0]
            last_t, last_y = step_states[steps - 1] if steps else (t0, y0.copy())
            step_times = step_times[:steps]
            times, q, u, udot, energy = times[:m], q[:m], u[:m], udot[:m], energy[:m]
            outputs = {key: values[:m] for key, values in outputs.items()}
            success, message = False, f"integrator failed at t = {last_t:.9g} s: {failure[1]}"
    wall = _time.perf_counter() - start
    stats = Statistics(method.value, steps, getattr(solver, "rejected", None),
                       int(solver.nfev) + counts["nfev"], int(getattr(solver, "njev", 0)) + counts["njev"],
                       int(getattr(solver, "nlu", 0)) + counts["nlu"], wall, max_pos, max_vel)
    final = State.from_flat(last_t, last_y, n)
    final.q[:, 3:] = rotations.normalize(final.q[:, 3:])
    return SimulationResult(times, q, u, udot, energy, outputs, stats, success, message, final,
                            np.array(step_times), tuple(results.result_columns(model)), sens)
