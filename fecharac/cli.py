"""``python -m fecharac``: FE curves of a bushing, and their fit into a stiffness table.

Subcommands::

    fecharac curves BUSHING.toml --out DIR [--plot] [--vtu] [--cases a,b]
    fecharac fit DIR --out TABLE.json

``curves`` writes ``DIR/<case>.csv`` (``displacement_m,force_N`` or ``angle_rad,moment_Nm``,
one row per converged increment from zero), ``DIR/run.json`` (see :mod:`fecharac.results`),
with ``--plot`` ``DIR/curves.png`` and with ``--vtu`` ``DIR/<case>.vtu`` (last converged
increment). Exit status: 0 all cases converged; 1 a case failed (its converged part is written
and run.json marks it failed); 2 bad input (one-line message, nothing written).
``fit`` writes the stiffness table (docs/stiffness-table.md); exit 2 on bad curves.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tqdm import tqdm

from fecharac.config import BushingSpec, ConfigError, load_bushing, mesh_bushing
from fecharac.curve import write_curve_csv
from fecharac.fit import FitError, fit_curve, fit_directory
from fecharac.loadcases import MOTIONS, BondedBushing, run_case
from fecharac.plot import plot_curves
from fecharac.results import case_record, run_record, write_run_json, write_vtu
from bushride.table import write_table


class _UsageError(Exception):
    """Bad command line or input: reported in one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fecharac", description="FE characterisation of rubber bushings.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{curves,fit}",
                                parser_class=_Parser)
    curves = sub.add_parser("curves", help="compute the force-displacement curves of a bushing")
    curves.add_argument("bushing", type=Path, help="bushing file (TOML, SI units)")
    curves.add_argument("--out", type=Path, required=True, help="output folder")
    curves.add_argument("--plot", action="store_true", help="also write DIR/curves.png")
    curves.add_argument("--vtu", action="store_true", help="also write DIR/<case>.vtu")
    curves.add_argument("--cases", help="comma-separated subset of the file's cases")
    fit = sub.add_parser("fit", help="fit the curves of a folder into a stiffness table")
    fit.add_argument("curve_dir", type=Path, help="folder written by 'curves'")
    fit.add_argument("--out", type=Path, required=True, help="stiffness table (JSON)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    try:
        try:
            args = _parser().parse_args(argv)
        except SystemExit as done:          # --help
            return int(done.code or 0)
        if args.command == "curves":
            return _curves(args)
        return _fit(args)
    except (_UsageError, ConfigError, FitError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _selected(spec: BushingSpec, cases: str | None):
    if cases is None:
        return spec.cases
    available = {c.case.value: c for c in spec.cases}
    chosen = []
    for name in cases.split(","):
        if name not in available:
            raise _UsageError(f"--cases: {name!r} is not a case of {spec.source}; "
                              f"valid: {', '.join(available)}")
        if available[name] not in chosen:
            chosen.append(available[name])
    return tuple(chosen)


def _curves(args) -> int:
    spec = load_bushing(args.bushing)
    cases = _selected(spec, args.cases)
    if args.out.exists() and not args.out.is_dir():
        raise _UsageError(f"--out: {args.out} exists and is not a folder")
    mesh = mesh_bushing(spec)
    bushing = BondedBushing.build(mesh, spec.material)
    t0 = time.perf_counter()
    provenance = {"bushing": spec.name, "input": str(spec.source), "input_hash": spec.sha256}
    results, records = [], {}
    for case_spec in cases:
        name = case_spec.case.value
        with tqdm(total=case_spec.steps, desc=f"{spec.name} {name}", unit="inc",
                  file=sys.stderr, bar_format="{l_bar}{bar}| {n:.2f}/{total} [{elapsed}] "
                  "{postfix}") as bar:
            def progress(lam, iterations, residual, bar=bar, steps=case_spec.steps):
                bar.update(lam * steps - bar.n)
                bar.set_postfix(newton=iterations, residual=f"{residual:.1e}N")
            result = run_case(bushing, case_spec.case, case_spec.maximum, case_spec.steps,
                              spec.solver, progress, provenance)
        results.append(result)
        records[name] = case_record(result, case_spec.steps)
        write_curve_csv(result.curve, args.out / f"{name}.csv")
        if args.vtu:
            write_vtu(bushing, result.path.u, args.out / f"{name}.vtu")
        if not result.success:
            unit = "rad" if MOTIONS[case_spec.case].rotation else "m"
            print(f"error: {spec.source}: case {name!r} failed (last converged motion "
                  f"{result.curve.abscissa[-1]:.6g} {unit} of {case_spec.maximum:g} {unit}): "
                  f"{result.path.message}", file=sys.stderr)
    write_run_json(run_record(spec, bushing, records, time.perf_counter() - t0),
                   args.out / "run.json")
    if args.plot:
        plot_curves([r.curve for r in results], args.out / "curves.png", title=spec.name,
                    laws=_laws(results))
    return 0 if all(r.success for r in results) else 1


def _laws(results):
    """Fitted laws of the cases, for the plot (a curve that cannot be fitted is left out)."""
    laws = {}
    for result in results:
        try:
            laws[result.curve.case] = fit_curve(result.curve)[0]
        except FitError:
            continue
    return laws


def _fit(args) -> int:
    table = fit_directory(args.curve_dir)
    write_table(table, args.out)
    return 0
