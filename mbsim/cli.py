"""Command line: ``python -m mbsim simulate|describe|modes MODEL ...`` (plus ``ride`` from the vehicle).

Bad input and failures print one line ``mbsim: error: ...`` to stderr and exit with status 2.
Files named with ``--out`` are written atomically.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np

from bushride.table import TableError
from mbsim import io
from mbsim.assembly import AssemblyError, assemble
from mbsim.dynamics import SingularConstraints, equations
from mbsim.integrate import Method, simulate
from mbsim.model import ModelError
from mbsim.modes import linearize, null_basis
from mbsim.statics import EquilibriumError, static_equilibrium

ERRORS = (io.ModelFileError, ModelError, AssemblyError, EquilibriumError, SingularConstraints,
          TableError, OSError, ValueError)


class CommandError(RuntimeError):
    """A failure reported as one line with exit status 2."""


def _vehicle_cli():
    """The vehicle's CLI module if it is installed (``mbsim.vehicle.cli``), else None."""
    if importlib.util.find_spec("mbsim.vehicle") is None or \
            importlib.util.find_spec("mbsim.vehicle.cli") is None:
        return None
    return importlib.import_module("mbsim.vehicle.cli")


def summary(path, result) -> dict:
    """The run summary written to RESULT.json."""
    s = result.stats
    final = result.final
    return {
        "model": str(path), "success": result.success, "message": result.message,
        "method": s.method, "t_start": float(result.times[0]), "t_end": float(final.t),
        "outputs": int(result.times.size), "steps": s.steps, "rejected_steps": s.rejected_steps,
        "function_evaluations": s.function_evaluations,
        "jacobian_evaluations": s.jacobian_evaluations, "lu_decompositions": s.lu_decompositions,
        "wall_time_s": s.wall_time_s,
        "simulated_per_wall": (final.t - float(result.times[0])) / s.wall_time_s if s.wall_time_s > 0 else None,
        "max_position_violation": s.max_position_violation,
        "max_velocity_violation": s.max_velocity_violation,
        "energy_initial_J": float(result.energy[0]), "energy_final_J": float(result.energy[-1]),
        "last_state": {"t": final.t, "q": final.q.tolist(), "u": final.u.tolist()},
    }


def _simulate(args) -> int:
    model, settings = io.load_model(args.model)
    t_end = args.t_end if args.t_end is not None else settings.t_end
    step = args.output_step if args.output_step is not None else settings.output_step
    if t_end is None or step is None:
        raise CommandError(f"{args.model}: [simulation] needs 't_end' and 'output_step' (or --t-end, "
                           f"--output-step)")
    state = assemble(model)
    result = simulate(model, t_end, step, rtol=args.rtol or settings.rtol, atol=args.atol or settings.atol,
                      method=Method(args.method) if args.method else settings.method,
                      max_step=settings.max_step, state=state, progress=not args.quiet)
    out = Path(args.out)
    io.write_result_csv(out, model, result)
    doc = summary(args.model, result)
    io.write_json(out.with_suffix(".json"), doc)
    print(f"{args.model}: {'completed' if result.success else 'FAILED'} to t = {doc['t_end']:.6g} s; "
          f"steps {doc['steps']}, rejected {doc['rejected_steps']}, evaluations "
          f"{doc['function_evaluations']}, wall {doc['wall_time_s']:.3f} s, largest violation "
          f"position {doc['max_position_violation']:.3g}, velocity {doc['max_velocity_violation']:.3g}; "
          f"wrote {out} and {out.with_suffix('.json')}")
    if not result.success:
        raise CommandError(f"{args.model}: {result.message}; last good state in "
                           f"{out.with_suffix('.json')} (key last_state), results up to then in {out}")
    return 0


def describe_text(model) -> str:
    """Bodies, joints, constraint count, degrees of freedom and bushings of a model."""
    eq = equations(model)
    lines = [f"bodies ({model.n_bodies}):"]
    for b in model.bodies:
        lines.append(f"  {b.name}: mass {b.inertia.mass:g} kg, CoM {np.round(b.position, 6).tolist()} m")
    lines.append(f"joints ({len(model.joints)}):")
    for j in model.joints:
        n_eq = next(s.n_eq for s in model.joint_sets if j.name in s.names)
        lines.append(f"  {j.name}: {j.kind.value} {j.bodies[0]} -> {j.bodies[1]} ({n_eq} equations)")
    state = assemble(model)
    dof = null_basis(eq, state.q, state.t).shape[1]
    lines.append(f"constraints: {eq.nc}; degrees of freedom: {dof} (6 x {model.n_bodies} - rank)")
    lines.append(f"bushings ({len(model.bushing_info)}):")
    for b in model.bushing_info:
        lines.append(f"  {b.name}: {b.kind.value} {b.bodies[0]} -> {b.bodies[1]}")
    return "\n".join(lines)


def _describe(args) -> int:
    vehicle = _vehicle_cli()
    if vehicle is not None and vehicle.handles(args.model):
        return vehicle.describe(args)
    model, _ = io.load_model(args.model)
    print(describe_text(model))
    return 0


def modes_document(model, equilibrium) -> dict:
    """Modes about a static equilibrium as a JSON document."""
    lin = linearize(model, equilibrium.state)
    modes = []
    for m in lin.modes:
        shape = {b: {"translation": m.shape[k, :3].real.tolist(), "rotation": m.shape[k, 3:].real.tolist()}
                 for k, b in enumerate(model.body_names)}
        modes.append({"frequency_Hz": m.frequency_Hz, "damping_ratio": m.damping_ratio,
                      "damped_frequency_Hz": m.damped_frequency_Hz, "shape": shape})
    return {"degrees_of_freedom": int(lin.basis.shape[1]), "real_eigenvalues": lin.n_real,
            "equilibrium_residual": equilibrium.residual, "modes": modes}


def _modes(args) -> int:
    vehicle = _vehicle_cli()
    if vehicle is not None and vehicle.handles(args.model):
        return vehicle.modes(args)
    model, _ = io.load_model(args.model)
    doc = modes_document(model, static_equilibrium(model))
    io.write_json(args.out, doc)
    for m in doc["modes"]:
        print(f"{m['frequency_Hz']:10.4f} Hz  damping ratio {m['damping_ratio']:.4f}")
    print(f"wrote {args.out}")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mbsim", description="3-D rigid multibody solver")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="integrate a model file, write RESULT.csv and RESULT.json")
    s.add_argument("model")
    s.add_argument("--out", required=True, help="result CSV (summary goes next to it as .json)")
    s.add_argument("--t-end", type=float, help="end time (s), overrides [simulation] t_end")
    s.add_argument("--output-step", type=float, help="output step (s)")
    s.add_argument("--rtol", type=float)
    s.add_argument("--atol", type=float)
    s.add_argument("--method", choices=[m.value for m in Method])
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_simulate)
    d = sub.add_parser("describe", help="bodies, joints, constraints, DOF, bushings")
    d.add_argument("model")
    d.add_argument("--joints", choices=["ideal", "bushing"], help="vehicle variant (vehicle files)")
    d.set_defaults(func=_describe)
    m = sub.add_parser("modes", help="modes about static equilibrium")
    m.add_argument("model")
    m.add_argument("--out", required=True)
    m.add_argument("--joints", choices=["ideal", "bushing"], help="vehicle variant (vehicle files)")
    m.set_defaults(func=_modes)
    vehicle = _vehicle_cli()
    if vehicle is not None:
        vehicle.register(sub)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except CommandError as exc:
        print(f"mbsim: error: {exc}", file=sys.stderr)
    except ERRORS as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"mbsim: error: {text}", file=sys.stderr)
    return 2
