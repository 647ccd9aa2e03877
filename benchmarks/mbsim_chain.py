"""Benchmark: the 16-body chain (benchmarks/chain16.toml), 5 s, as the issue §5 asks.

Reports wall time, simulated/wall, steps, rejected steps, evaluations, largest constraint
violations, µs per right-hand-side evaluation, a cProfile summary of the run, and the position
error against a run with tolerances 100× tighter (largest CoM difference over all bodies and
output times, m). ``--compare`` also runs the other integrators at the same tolerances (the
scipy ones over the first 5 % of the run, extrapolated: they need tiny steps or many Jacobians
here).

    .venv/bin/python benchmarks/mbsim_chain.py [--model PATH] [--rtol R] [--atol A] [--method M] [--compare]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import time

import numpy as np

from mbsim.assembly import assemble
from mbsim.dynamics import equations
from mbsim.integrate import Method, simulate
from mbsim.io import load_model
from mbsim.threads import blas_single_thread

DEFAULT_MODEL = os.path.join(os.path.dirname(__file__), "chain16.toml")


def _run(model, state, t_end, step, method, rtol, atol):
    res = simulate(model, t_end, step, method=method, rtol=rtol, atol=atol, state=state)
    return res


def _line(tag, res):
    s = res.stats
    sim = res.times[-1] - res.times[0]
    return (f"{tag:<22} wall {s.wall_time_s:7.3f} s  sim/wall {sim / s.wall_time_s:6.2f}  steps {s.steps:6d}  "
            f"rejected {s.rejected_steps}  evals {s.function_evaluations:7d}  jac {s.jacobian_evaluations:3d}  "
            f"lu {s.lu_decompositions:4d}  max|Φ| {s.max_position_violation:.1e}  "
            f"max|Φ̇| {s.max_velocity_violation:.1e}  ok {res.success}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--rtol", type=float)
    p.add_argument("--atol", type=float)
    p.add_argument("--method", default=None, choices=[m.value for m in Method])
    p.add_argument("--compare", action="store_true")
    args = p.parse_args(argv)
    model, settings = load_model(args.model)
    rtol = args.rtol or settings.rtol
    atol = args.atol or settings.atol
    method = Method(args.method) if args.method else settings.method
    t_end, step = settings.t_end, settings.output_step
    state = assemble(model)
    eq = equations(model)
    y = state.flat()
    n = 500
    with blas_single_thread():
        for _ in range(20):
            eq.rhs(0.0, y)
        t0 = time.perf_counter()
        for _ in range(n):
            eq.rhs(0.0, y)
        rhs_us = (time.perf_counter() - t0) / n * 1e6
        batch = np.repeat(state.q[None], 3, axis=0), np.repeat(state.u[None], 3, axis=0)
        t0 = time.perf_counter()
        for _ in range(n):
            eq.accelerations(*batch, 0.0)
        batch_us = (time.perf_counter() - t0) / n * 1e6
    print(f"model {os.path.normpath(args.model)}: {model.n_bodies} bodies, {eq.nc} constraint equations, "
          f"{len(model.bushing_info)} bushings; t_end {t_end} s, output step {step} s; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"right-hand side: {rhs_us:.0f} µs per evaluation; a batch of 3 states (one Radau "
          f"Newton iteration): {batch_us:.0f} µs")
    res = _run(model, state, t_end, step, method, rtol, atol)
    print(_line(f"{method.value} rtol={rtol:g}", res))
    ref = _run(model, state, t_end, step, method, rtol / 100, atol / 100)
    print(_line(f"{method.value} rtol={rtol / 100:g}", ref))
    err = np.max(np.abs(res.q[:, :, :3] - ref.q[:, :, :3]))
    print(f"position error vs 100x tighter tolerances: {err:.2e} m")
    profile = cProfile.Profile()
    profile.enable()
    _run(model, state, t_end, step, method, rtol, atol)
    profile.disable()
    buf = io.StringIO()
    pstats.Stats(profile, stream=buf).sort_stats("tottime").print_stats(15)
    print("profile of the run (cProfile, sorted by own time):")
    print("\n".join(line for line in buf.getvalue().splitlines()[3:28] if line.strip()))
    if args.compare:
        for other in Method:
            if other is method:
                continue
            window = t_end if other in (Method.SDIRK3, Method.TRBDF2, Method.RADAU5) else 0.05 * t_end
            r = _run(model, state, window, step, other, rtol, atol)
            tag = other.value + ("" if window == t_end else f" ({window:g} s)")
            line = _line(tag, r)
            if window != t_end:
                line += f"  -> {r.stats.wall_time_s * t_end / window:.0f} s for {t_end:g} s"
            else:
                line += f"  err {np.max(np.abs(r.q[:, :, :3] - ref.q[:, :, :3])):.1e} m"
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
