"""Command line: ``python -m mbsim simulate|describe|modes MODEL ...`` (plus ``ride`` from the vehicle).

Exit status (:mod:`bushride.cli`): 0 done; 1 a computation failed (a simulation keeps its results
up to the failure and says where); 2 bad input (one line ``mbsim: error: ...`` naming the file or
option, the key and the value; nothing written); 130 interrupted (earlier results intact). Output
paths are checked before any work; results are written atomically.

The solver's modules are imported inside the commands, so that ``--help`` and a bad command line
answer without loading them.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

from bushride import cli as common
from bushride.schema import InputError
from mbsim.modelfile import ATOL_MAX, METHODS, OUTPUTS_MAX, RTOL_MAX, T_END_MAX_S
from mbsim.options import checked_parameters, parameter_names

PROG = "mbsim"
INPUT_ERRORS = ("bushride.table:TableError", "mbsim.model:ModelError",
                "mbsim.assembly:AssemblyError", "mbsim.dynamics:SingularConstraints",
                "mbsim.vehicle.data:VehicleDataError", "mbsim.vehicle.road:RoadError",
                "mbsim.vehicle.ride:RideError")
"""Error types (``module:name``) that mean bad input (exit status 2)."""
FAILURES = ("mbsim.statics:EquilibriumError", "bushride.figures:FigureError")
"""Error types that mean a computation failed (exit status 1)."""


def _loaded(refs: tuple[str, ...]) -> tuple[type[BaseException], ...]:
    """The types named in ``refs`` whose modules are loaded (only those can have been raised)."""
    found = []
    for ref in refs:
        module, name = ref.split(":")
        if module in sys.modules:
            found.append(getattr(sys.modules[module], name))
    return tuple(found)


def _vehicle_cli():
    """The vehicle's CLI module if it is installed (``mbsim.vehicle.cli``), else None."""
    if importlib.util.find_spec("mbsim.vehicle") is None or \
            importlib.util.find_spec("mbsim.vehicle.cli") is None:
        return None
    return importlib.import_module("mbsim.vehicle.cli")


def _assembled(model, settings, model_path: Path):
    """The consistent initial state of a generic model (errors name the file and the joint).

    Redundant joint equations were removed when the model was built (``[simulation] redundant``,
    :mod:`mbsim.redundancy`); which ones is said here, once, on standard error.
    """
    from mbsim.assembly import AssemblyError, assemble
    from mbsim.dynamics import SingularConstraints
    try:
        state = assemble(model)
    except (AssemblyError, SingularConstraints) as exc:
        raise InputError(f"{model_path}: {exc}") from None
    if model.redundancy_note:
        print(f"mbsim: {model_path}: {model.redundancy_note}", file=sys.stderr)
    return state


def _times(args, settings, model_path: Path) -> tuple[float, float]:
    """End time and output step (s): the options, else ``[simulation]``; bounded together."""
    t_end = args.t_end if args.t_end is not None else settings.t_end
    step = args.output_step if args.output_step is not None else settings.output_step
    for value, key, option in ((t_end, "t_end", "--t-end"), (step, "output_step", "--output-step")):
        if value is None:
            raise InputError(f"{model_path}: key 'simulation.{key}' is missing (or give {option})")
    if step < t_end / OUTPUTS_MAX:
        option, value = (("--output-step", args.output_step) if args.output_step is not None
                         else ("--t-end", args.t_end))
        raise InputError(f"{option} {value!r}: output step {step:g} s must be at least "
                         f"t_end / {OUTPUTS_MAX:g} = {t_end / OUTPUTS_MAX:g} s")
    return t_end, step


def sensitivities_path(out: Path) -> Path:
    """``R.sensitivities.csv`` beside ``R.csv``."""
    return out.with_name(out.stem + ".sensitivities.csv")


def _simulate(args) -> int:
    from mbsim import io
    from mbsim.dynamics import equations
    from mbsim.integrate import Method, simulate
    model_path = Path(args.model)
    out = common.output_file(args.out, "--out")
    summary_path = common.output_file(out.with_suffix(".json"), "--out (its .json summary)")
    outputs = {"the model file": model_path, "--out": out,
               "the run summary (--out with suffix .json)": summary_path}
    if args.sensitivity:
        outputs["the sensitivities (--out with suffix .sensitivities.csv)"] = common.output_file(
            sensitivities_path(out), "--out (its .sensitivities.csv)")
    common.distinct_outputs(outputs)
    model, settings = io.load_model(model_path)
    t_end, step = _times(args, settings, model_path)
    rtol = args.rtol if args.rtol is not None else settings.rtol
    atol = args.atol if args.atol is not None else settings.atol
    method = Method(args.method) if args.method is not None else settings.method
    eq = equations(model)
    if args.sensitivity:
        checked_parameters(eq, args.sensitivity, method)
    state = _assembled(model, settings, model_path)
    result = simulate(eq, t_end, step, rtol=rtol, atol=atol, method=method,
                      max_step=settings.max_step, state=state, progress=not args.quiet,
                      sensitivity=args.sensitivity)
    io.write_result_csv(out, model, result)
    if result.sensitivities is not None:
        io.write_sensitivity_csv(sensitivities_path(out), result.times, result.sensitivities)
    doc = io.run_summary(model_path, result, rtol=rtol, atol=atol, max_step=settings.max_step)
    io.write_json(summary_path, doc)
    print(f"{model_path}: {'completed' if result.success else 'FAILED'} to t = {doc['t_end']:.6g} s; "
          f"steps {doc['steps']}, rejected {doc['rejected_steps']}, evaluations "
          f"{doc['function_evaluations']}, wall {doc['wall_time_s']:.3f} s, largest violation "
          f"position {doc['max_position_violation']:.3g}, velocity {doc['max_velocity_violation']:.3g}; "
          f"wrote {out}{', ' + str(sensitivities_path(out)) if args.sensitivity else ''} and {summary_path}")
    if not result.success:
        print(f"{PROG}: error: {model_path}: {result.message}; last good state in {summary_path} "
              f"(key last_state), results up to then in {out}", file=sys.stderr)
        return common.EXIT_FAILED
    return common.EXIT_OK


def _generic(args) -> None:
    if args.joints is not None:
        raise InputError(f"--joints {args.joints}: applies to vehicle files only; {args.model} "
                         f"is a model file")


def _describe(args) -> int:
    vehicle = _vehicle_cli()
    if vehicle is not None and vehicle.handles(args.model):
        return vehicle.describe(args)
    _generic(args)
    from mbsim import io
    from mbsim.describe import describe_text
    model, settings = io.load_model(args.model)
    print(describe_text(model, _assembled(model, settings, Path(args.model))))
    return common.EXIT_OK


def _modes(args) -> int:
    common.distinct_outputs({"the model file": Path(args.model),
                             "--out": common.output_file(args.out, "--out")})
    vehicle = _vehicle_cli()
    if vehicle is not None and vehicle.handles(args.model):
        return vehicle.modes(args)
    _generic(args)
    import numpy as np

    from mbsim import io
    from mbsim.describe import modes_document, modes_variant
    from mbsim.state import State
    from mbsim.statics import EquilibriumError, static_equilibrium
    model, settings = io.load_model(args.model)
    state = _assembled(model, settings, Path(args.model))
    try:
        rest = static_equilibrium(model, State(state.t, state.q, np.zeros_like(state.u)))
    except EquilibriumError as exc:
        print(f"{PROG}: error: {args.model}: {exc}", file=sys.stderr)
        return common.EXIT_FAILED
    doc = modes_document(args.model, [modes_variant(model, rest)])
    io.write_json(args.out, doc)
    for m in doc["variants"][0]["modes"]:
        print(f"{m['frequency_Hz']:10.4f} Hz  damping ratio {m['damping_ratio']:.4f}")
    print(f"wrote {args.out}")
    return common.EXIT_OK


MODEL_HELP = "model file (TOML; keys in docs/keys/model.md); vehicle files (with [vehicle]) too"
JOINTS_HELP = "vehicle files only: the variant, ideal or bushing (default: both)"


GENERIC_COMMANDS = ("simulate", "describe", "modes")


def parser(vehicle: bool = True) -> common.ArgumentParser:
    """The command-line parser; with ``vehicle`` the vehicle's subcommands too (if installed)."""
    p = common.ArgumentParser(
        prog=PROG, description="3-D rigid multibody solver (SI units in files and results)",
        epilog="example:\n  python -m mbsim simulate model.toml --out results/run.csv\n"
               "  python -m mbsim simulate --help")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser(
        "simulate", help="integrate a model file; write RESULT.csv and RESULT.json",
        description="Assemble the initial state, integrate, and write the outputs (SI units) to "
                    "RESULT.csv and the run summary (integrator, tolerances, steps, largest "
                    "constraint violations, last state) to RESULT.json next to it. Options "
                    "override the model file's [simulation] table.",
        epilog="example:\n  python -m mbsim simulate chain.toml --out results/chain.csv "
               "--t-end 2 --rtol 1e-4 --atol 1e-6")
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("--out", required=True, metavar="RESULT.csv",
                   help="result CSV; the summary goes to the same name with suffix .json")
    s.add_argument("--t-end", type=common.bounded(float, gt=0, le=T_END_MAX_S, unit="s"), metavar="S",
                   help=f"end time, s, at most {T_END_MAX_S:g} (default: [simulation] t_end)")
    s.add_argument("--output-step", type=common.bounded(float, gt=0, le=T_END_MAX_S, unit="s"),
                   metavar="S", help=f"output step, s, at least t_end / {OUTPUTS_MAX:g} "
                                     f"(default: [simulation] output_step)")
    s.add_argument("--rtol", type=common.bounded(float, gt=0, le=RTOL_MAX), metavar="R",
                   help=f"relative tolerance, in (0, {RTOL_MAX:g}] (default: [simulation] rtol, "
                        f"else 1e-6)")
    s.add_argument("--atol", type=common.bounded(float, gt=0, le=ATOL_MAX), metavar="A",
                   help=f"absolute tolerance, SI units of each state component, in (0, {ATOL_MAX:g}] "
                        f"(default: [simulation] atol, else 1e-8)")
    s.add_argument("--method", choices=METHODS,
                   help="integrator (default: [simulation] method, else radau5)")
    s.add_argument("--sensitivity", type=parameter_names, metavar="NAME[,NAME...]",
                   help="also integrate the sensitivities to these parameters or groups "
                        "(docs/parameters.md) by direct differentiation (radau5); writes "
                        "RESULT.sensitivities.csv: time, then <column>/<parameter> = "
                        "d(column)/d ln p")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_simulate)
    d = sub.add_parser(
        "describe", help="list bodies, joints, constraints, degrees of freedom, bushings",
        description="Print the bodies (mass kg, CoM m), joints, number of constraint equations, "
                    "degrees of freedom and bushings of a model.",
        epilog="example:\n  python -m mbsim describe chain.toml\n"
               "  python -m mbsim describe data/vehicle/small_car.toml --joints bushing")
    d.add_argument("model", help=MODEL_HELP)
    d.add_argument("--joints", choices=["ideal", "bushing"], help=JOINTS_HELP)
    d.set_defaults(func=_describe)
    m = sub.add_parser(
        "modes", help="modes about the static equilibrium; write MODES.json",
        description="Find the static equilibrium, linearise about it and write the modes "
                    "(natural and damped frequency Hz, damping ratio, shape: translations m "
                    "global, rotations rad body axes, largest component 1) to MODES.json.",
        epilog="example:\n  python -m mbsim modes chain.toml --out results/modes.json")
    m.add_argument("model", help=MODEL_HELP)
    m.add_argument("--out", required=True, metavar="MODES.json", help="modes JSON file")
    m.add_argument("--joints", choices=["ideal", "bushing"], help=JOINTS_HELP)
    m.set_defaults(func=_modes)
    hook = _vehicle_cli() if vehicle else None
    if hook is not None:
        hook.register(sub)
    return p


def _command(argv) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    # The vehicle's subcommands are registered only when the command may be one of them: loading
    # the vehicle's modules (plots, tyres, compiled kernels) costs a generic command ~1 s.
    args = parser(vehicle=command not in GENERIC_COMMANDS).parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, _loaded(INPUT_ERRORS)):
            raise InputError(text) from None
        if isinstance(exc, _loaded(FAILURES)):
            print(f"{PROG}: error: {text}", file=sys.stderr)
            return common.EXIT_FAILED
        raise


def main(argv=None) -> int:
    """Run ``mbsim`` with ``argv`` (default: the process's arguments); return the exit status."""
    return common.run(PROG, lambda: _command(argv))
