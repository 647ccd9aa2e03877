"""Benchmark: the latency a user feels, as whole processes (issue §7).

Runs each command below as a subprocess, once to warm up (the compiled kernels' cache, the file
system) and then ``--repeat`` times, and prints the median and the fastest wall time against the
target. Wall time is that of the whole process, start-up and output included.

=========  ====================================================================  ========
name       command                                                               target
=========  ====================================================================  ========
help       ``python -m mbsim --help``                                            0.3 s
chain16    ``python -m mbsim simulate chain16.toml --rtol 1e-3 --atol 1e-5``      0.9 s
ride       ``python -m mbsim ride small_car --road ten_bumps --speed 90``         2.4 s
           ``--joints bushing`` (plots included)
=========  ====================================================================  ========

The machine may be shared: compare medians of runs made at the same time, and read the load
(printed from ``os.getloadavg``) next to them. The CPU time (user + system) of each process is
printed too: on a busy machine it is the better estimate of the wall time on an idle one.

    .venv/bin/python benchmarks/latency.py [--repeat N] [--only help,chain16,ride]
        [--chain16 PATH] [--checkout DIR] [--against DIR]

``--checkout DIR`` times another checkout of the project (e.g. an older commit made with
``git worktree add``) with the same interpreter: its folder goes first on ``PYTHONPATH``.
``--against DIR`` times a second checkout too, alternating run by run with the first, so that
both see the same load (before/after comparisons on a busy machine).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CHAIN16 = ROOT / "benchmarks" / "chain16.toml"
TARGETS_S = {"help": 0.3, "chain16": 0.9, "ride": 2.4}


def commands(chain16: Path, out: Path) -> dict[str, list[str]]:
    """The timed command lines (arguments after ``python -m mbsim``)."""
    return {
        "help": ["--help"],
        "chain16": ["simulate", str(chain16), "--rtol", "1e-3", "--atol", "1e-5", "--quiet",
                    "--out", str(out / "chain16.csv")],
        "ride": ["ride", "data/vehicle/small_car.toml", "--road", "data/roads/ten_bumps.toml",
                 "--speed", "90", "--joints", "bushing", "--quiet", "--out", str(out / "ride")],
    }


def wall_time(argv: list[str], checkout: Path) -> tuple[float, float]:
    """Wall and CPU time (s) of ``python -m mbsim ARGV`` run in ``checkout``; raises on a
    non-zero exit."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(checkout)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "mbsim", *argv], cwd=checkout, env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"mbsim {' '.join(argv)}: exit {done.returncode}: {done.stderr.strip()}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _load() -> str:
    """The 1, 5 and 15 minute load averages (as ``uptime`` prints them)."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5, help="timed runs per command after the warm-up")
    p.add_argument("--only", default=",".join(TARGETS_S), help="comma list of: " + ", ".join(TARGETS_S))
    p.add_argument("--chain16", type=Path, default=DEFAULT_CHAIN16, help="the 16-body chain model")
    p.add_argument("--checkout", type=Path, default=ROOT, help="project checkout to time")
    p.add_argument("--against", type=Path, help="a second checkout, timed alternately")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.only.split(",")]
    checkouts = [args.checkout.resolve()] + ([args.against.resolve()] if args.against else [])
    with tempfile.TemporaryDirectory(prefix="mbsim-latency-") as tmp:
        lines = commands(args.chain16.resolve(), Path(tmp))
        print(f"load average {_load()}; {args.repeat} runs after one warm-up")
        print(f"{'command':<8} {'median':>8} {'min':>8} {'cpu med':>8} {'cpu min':>8} {'target':>8}  "
              f"checkout")
        for name in names:
            times: dict[Path, list[tuple[float, float]]] = {c: [] for c in checkouts}
            for checkout in checkouts:
                wall_time(lines[name], checkout)
            for _ in range(args.repeat):
                for checkout in checkouts:
                    times[checkout].append(wall_time(lines[name], checkout))
            target = TARGETS_S[name]
            for checkout, runs in times.items():
                wall = [w for w, _ in runs]
                cpu = [c for _, c in runs]
                verdict = "ok" if statistics.median(wall) <= target else "over"
                print(f"{name:<8} {statistics.median(wall):7.3f}s {min(wall):7.3f}s "
                      f"{statistics.median(cpu):7.3f}s {min(cpu):7.3f}s {target:7.1f}s  {checkout} "
                      f"({verdict})")
        print(f"load average {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
