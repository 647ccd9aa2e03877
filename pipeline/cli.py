"""``python -m pipeline run [CONFIG] [--out DIR] [--jobs N] [--scheduler ADDRESS] [--force] [--quick]``.

Runs (or resumes, from the stage cache in ``DIR/cache``) the study of the pipeline file, then
writes ``DIR/report.md``, ``DIR/report.html``, figures, sensitivity CSVs and a log
(``DIR/pipeline.log``). Exit status (:mod:`bushride.cli`): 0 done; 1 some task failed (the rest
completes, the failures are reported); 2 bad input, one line, before any work (also: the output
folder is in use by another run); 130 interrupted (one line; the results of earlier runs and the
cache entries completed so far are kept).
"""

from __future__ import annotations

import logging
import os
import sys
import time
from pathlib import Path

from bushride.cli import ArgumentParser, bounded, output_folder, run
from fecharac.config import ConfigError
from mbsim.vehicle.data import VehicleDataError
from mbsim.vehicle.road import RoadError
from pipeline.cache import StageCache
from pipeline.config import load_config
from pipeline.design_study import run_design
from pipeline.executor import close_workers
from pipeline.lock import study_lock
from pipeline.report import write_report
from pipeline.study import run_study, validate_inputs

BAD_INPUT = (ConfigError, VehicleDataError, RoadError)

EXAMPLES = """\
examples:
  python -m pipeline run data/pipeline.toml --out results/          # the study (make pipeline)
  python -m pipeline run data/pipeline.toml --out /tmp/q --quick    # smoke test, about a minute

The pipeline file is described key by key, with units and bounds, in docs/keys/pipeline.md.
Two runs on one output folder are refused (the second exits with status 2 at once)."""


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m pipeline", epilog=EXAMPLES, description=(
        "The study: FE curves of the bushings -> stiffness tables -> rides -> stiffness "
        "sensitivities -> report. `python -m pipeline run --help` lists the options."))
    sub = p.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    run_ = sub.add_parser("run", help="run the study of a pipeline file",
                          description="Run (or resume from the cache) the study of a pipeline "
                                      "file and write its report.", epilog=EXAMPLES)
    run_.add_argument("config", nargs="?", default=Path("data/pipeline.toml"), type=Path,
                      help="pipeline file (TOML, SI units)")
    run_.add_argument("--out", type=Path, default=Path("results"),
                      help="output folder: report, figures, CSVs, log and the stage cache (cache/)")
    run_.add_argument("--jobs", type=bounded(int, ge=1, le=1024), default=os.cpu_count() or 1,
                      help="local worker processes (default: all cores, here %(default)s)")
    run_.add_argument("--scheduler", metavar="ADDRESS",
                      help="Dask scheduler address, e.g. tcp://127.0.0.1:8786 (replaces --jobs; "
                           "the workers must see the output folder)")
    run_.add_argument("--force", action="store_true", help="ignore the cache, recompute everything")
    run_.add_argument("--quick", action="store_true",
                      help="the [quick] table: coarse meshes, short rides; a smoke test, no verdicts")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    return run("pipeline", lambda: _run(parser().parse_args(argv)), BAD_INPUT)


def _run(args) -> int:
    out = output_folder(args.out, "--out")
    config = load_config(args.config, quick=args.quick)
    validate_inputs(config)
    with study_lock(out):
        StageCache(out / "cache").sweep()      # what a killed run left (this run holds the lock)
        handler = logging.FileHandler(out / "pipeline.log")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        logger = logging.getLogger("pipeline")
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        try:
            return _study(config, out, args, logger)
        except KeyboardInterrupt:
            logger.warning("interrupted")
            raise
        finally:
            logger.removeHandler(handler)
            handler.close()


def _study(config, out: Path, args, logger) -> int:
    t0 = time.perf_counter()
    logger.info("study %s into %s (jobs %d, scheduler %s, force %s, quick %s)", config.source,
                out, args.jobs, args.scheduler, args.force, args.quick)
    try:
        record = run_study(config, out, args.jobs, args.scheduler, args.force)
        record.design = run_design(config, out, record, args.jobs, args.scheduler, args.force)
    finally:
        close_workers()                  # the workers kept from stage to stage
    write_report(record, config, out)
    seconds = time.perf_counter() - t0
    stages = ", ".join(f"{s} {t:.1f} s ({record.computed[s]} run)"
                       for s, t in record.stage_seconds.items())
    logger.info("done in %.1f s: %s", seconds, stages)
    print(f"report: {out / 'report.md'} ({seconds:.1f} s: {stages})")
    for stage, label, error in record.failures:
        print(f"pipeline: failed: {stage} {label}: {error}", file=sys.stderr)
    return 1 if record.failures else 0
