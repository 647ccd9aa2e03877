"""``python -m fecharac``: FE curves of a bushing, and their fit into a stiffness table.

Subcommands::

    fecharac curves BUSHING.toml --out DIR [--plot] [--vtu] [--cases a,b] [--derivatives C10,D1]
    fecharac fit DIR --out TABLE.json [--components six|cases]
    fecharac fit DIR --format adams [--damping B] --out NAME.bus

``curves`` writes the folder ``DIR`` whole: ``<case>.csv`` (``displacement_m,force_N`` or
``angle_rad,moment_Nm``, one row per converged increment from zero), ``run.json`` (see
:mod:`fecharac.results`), with ``--plot`` ``curves.png`` and with ``--vtu`` ``<case>.vtu`` (last
converged increment), with ``--derivatives`` ``<case>.derivatives.csv``
(:mod:`fecharac.curve_derivatives`: the curve's derivatives with respect to the named material
constants and dimensions). The run is written into a temporary sibling folder that replaces ``DIR``
at the end, so ``DIR`` holds exactly one run. ``fit`` writes the stiffness table
(docs/stiffness-table.md) of the converged cases of such a folder: a table by case for an
axisymmetric part, a six-component table (x, y, z, rx, ry, rz in the bushing frame) otherwise
(``run.json``'s ``axisymmetric``), or the kind ``--components`` states; with ``--format adams``
the same laws as a bushing property file (``.bus``, docs/bus-files.md).

Exit status (:mod:`bushride.cli`): 0 done; 1 a case failed, or was stopped where the faces of
a void touch (no contact is modelled, :mod:`fecharac.void_closure`; ``DIR`` is still a complete
run, with run.json marking the case failed (``success`` false, ``stopped`` true for a closure)
and the run partial, the curve kept up to the last state before); 2 bad input (one line,
nothing written); 130 interrupted (``DIR`` as it was before).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tqdm import tqdm

from bushride.atomic import atomic_folder
from bushride.busfile import write_bus
from bushride.cli import ArgumentParser, bounded, output_file, output_folder, run
from bushride.schema import InputError
from bushride.table import TableKind, write_table
from fecharac.adams import run_shape
from fecharac.config import BushingSpec, load_bushing, mesh_bushing
from fecharac.curve import write_curve_csv
from fecharac.curve_derivatives import write_derivatives_csv
from fecharac.fit import FitError, fit_curve, fit_directory
from fecharac.geometry_parameters import geometry_names, geometry_parameter
from fecharac.loadcases import MOTIONS, BondedBushing, run_case
from fecharac.material_parameters import material_parameters
from fecharac.plot import plot_curves
from fecharac.results import case_record, run_record, write_run_json, write_vtu
from fecharac.runindex import DERIVATIVES_SUFFIX, RUN_FILE, is_curves_output

PROG = "fecharac"
COMPONENT_KINDS = {"six": TableKind.SIX, "cases": TableKind.CASES}
"""``fit --components``: the kind of table."""

CURVES_EPILOG = """\
units: the bushing file is in SI units (m, Pa, 1/Pa, rad; docs/bushing-file.md); curves are
written in m and N (radial, axial, spherical) or rad and N m (torsional, conical).

DIR holds exactly one run afterwards: it is replaced whole (an earlier run in it is gone, an
interrupted run leaves it as it was). A DIR that holds other files and no run.json of
fecharac is refused.

example:
  fecharac curves data/bushings/rb1.toml --out results/curves/rb1 --plot --cases radial,axial
"""

FIT_EPILOG = """\
units: the table is in SI units (x in m or rad, F in N or N m, k in N/m or N m/rad;
docs/stiffness-table.md). Only the cases run.json lists as converged are fitted; the folder's
curve files must be those run.json lists (same names, same sha256).

kind of table: for a part run.json records as axisymmetric (a cylindrical annulus, a
spherical shell) a table by load case (radial, axial, torsional, conical, ...); otherwise (a
user mesh) a six-component table: x <- radial, y <- radial_y, z <- axial, rx <- conical,
ry <- conical_y, rz <- torsional, in the bushing frame, all six cases converged.
--components states the kind instead (cases: e.g. a user mesh known to be axisymmetric).
A radial case along a stated direction (cases.radial.direction) is the radial law of a table
by case and no component of a six-component table (refused there). Named radial cases
([[cases.radial_along]]) are no laws of either kind; a six-component fit reports how well its
x and y laws predict each (small-load stiffness k_x cos²φ + k_y sin²φ and the whole curve, in
the table's provenance.named_radial_cases and on stdout).

--format adams writes the laws as a bushing property file (TeimOrbit .bus, docs/bus-files.md)
in mm, degrees and newtons, as the file declares: X radial, Y radial_y, Z axial, RX conical,
RY conical_y, RZ torsional (a spherical bushing's law is X); its damping block holds the viscous
c = b K(0) of the stiffness-proportional damping b given by --damping (default 0: the FE curves
are static and carry no damping; the command says so when it writes zeros).

example:
  fecharac fit results/curves/rb1 --out data/bushings/rb1.table.json
  fecharac fit results/curves/rb1 --format adams --damping 0.01 --out rb1.bus
"""


def _parser() -> ArgumentParser:
    parser = ArgumentParser(prog=PROG, description="FE characterisation of rubber bushings: "
                            "force-displacement curves, and their fit into stiffness tables.",
                            epilog="example:\n  fecharac curves data/bushings/rb1.toml --out "
                            "results/curves/rb1\n  fecharac fit results/curves/rb1 --out "
                            "rb1.table.json")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{curves,fit}",
                                parser_class=ArgumentParser)
    curves = sub.add_parser("curves", help="compute the force-displacement curves of a bushing",
                            description="Compute the FE force-displacement (or moment-angle) "
                            "curves of a bushing's load cases.", epilog=CURVES_EPILOG)
    curves.add_argument("bushing", type=Path, help="bushing file (TOML, SI units)")
    curves.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder (required), replaced whole by this run")
    curves.add_argument("--plot", action="store_true", help="also write DIR/curves.png")
    curves.add_argument("--vtu", action="store_true",
                        help="also write DIR/<case>.vtu (displacement in m, pressure and von "
                        "Mises stress in Pa, at the last converged increment)")
    curves.add_argument("--cases", metavar="A,B",
                        help="comma-separated subset of the file's cases (default: all of them)")
    curves.add_argument("--derivatives", metavar="NAME,NAME",
                        help="also write DIR/<case>.derivatives.csv: the curve's derivatives "
                        "(SI) with respect to these constants of the file's law (C10, C01, ..., "
                        "mu_1, alpha_1, ..., D1, ...) or dimensions (inner_radius, "
                        "outer_radius, length, void1_inner_radius, void1_outer_radius, "
                        "void1_span, void1_fillet, sleeve1_inner_radius, ...)")
    fit = sub.add_parser("fit", help="fit the curves of a folder into a stiffness table",
                         description="Fit the converged curves of a 'fecharac curves' folder "
                         "into one stiffness table (odd, monotone, C1 laws).", epilog=FIT_EPILOG)
    fit.add_argument("curve_dir", type=Path, metavar="DIR", help="folder written by 'curves'")
    fit.add_argument("--out", type=Path, required=True, metavar="TABLE",
                     help="stiffness table to write (JSON, required; NAME.bus with --format adams)")
    fit.add_argument("--components", choices=tuple(COMPONENT_KINDS), default=None,
                     help="six: a six-component table (x, y, z, rx, ry, rz); cases: a table by "
                     "load case; default: cases if run.json records the part as axisymmetric, "
                     "else six")
    fit.add_argument("--format", choices=("table", "adams"), default="table",
                     help="table: the JSON stiffness table; adams: a bushing property file (.bus)")
    fit.add_argument("--damping", type=bounded(float, ge=0.0, le=1.0, unit="s"), metavar="B",
                     help="with --format adams (default 0): stiffness-proportional damping "
                     "b (s), written as c = b K(0) per direction")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    def body() -> int:
        try:
            args = _parser().parse_args(argv)
        except SystemExit as done:          # --help
            return int(done.code or 0)
        return _curves(args) if args.command == "curves" else _fit(args)
    return run(PROG, body)


def _selected(spec: BushingSpec, cases: str | None):
    if cases is None:
        return spec.cases
    available = {c.name: c for c in spec.cases}
    chosen = []
    for name in cases.split(","):
        if name not in available:
            raise InputError(f"--cases: {name!r} is not a case of {spec.source}; "
                             f"valid: {', '.join(available)}")
        if available[name] not in chosen:
            chosen.append(available[name])
    return tuple(chosen)


def _parameters(spec: BushingSpec, names: str | None):
    if names is None:
        return ()
    material = material_parameters(spec.material)
    valid = tuple(material) + geometry_names(spec.geometry)
    chosen = []
    for name in names.split(","):
        if name not in valid:
            raise InputError(f"--derivatives: {name!r} is not a constant of the law or a "
                             f"dimension of {spec.source}; valid: {', '.join(valid)}")
        if name not in chosen:
            chosen.append(name)
    parameters = []
    for name in chosen:
        if name in material:
            parameters.append(material[name])
            continue
        try:
            parameters.append(geometry_parameter(spec.geometry, spec.mesh, name))
        except ValueError as exc:
            raise InputError(f"--derivatives: {name!r} of {spec.source}: {exc}") from None
    return tuple(parameters)


def _replaceable(out: Path, bushing: Path) -> Path:
    """``out`` may be replaced whole: it is absent, empty, or an earlier curves output that does
    not hold the bushing file."""
    out = output_folder(out, "--out")
    if out.is_dir() and any(out.iterdir()) and not is_curves_output(out):
        raise InputError(f"--out: folder {out} is not empty and holds no {RUN_FILE} of "
                         f"'fecharac curves'; it would be replaced whole: give a new or empty "
                         f"folder")
    if out.resolve() in bushing.resolve().parents:
        raise InputError(f"--out: folder {out} holds the bushing file {bushing}; it would be "
                         f"replaced whole: give another folder")
    return out


def _curves(args) -> int:
    spec = load_bushing(args.bushing)
    cases = _selected(spec, args.cases)
    parameters = _parameters(spec, args.derivatives)
    out = _replaceable(args.out, args.bushing)
    bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
    t0 = time.perf_counter()
    provenance = {"bushing": spec.name, "input": str(spec.source), "input_hash": spec.sha256}
    results, records = [], {}
    with atomic_folder(out) as tmp:
        for case_spec in cases:
            result = _run(bushing, spec, case_spec, provenance, parameters)
            name = case_spec.name
            results.append(result)
            csv = write_curve_csv(result.curve, tmp / f"{name}.csv")
            derivatives = None if result.derivatives is None else write_derivatives_csv(
                result.derivatives, tmp / f"{name}{DERIVATIVES_SUFFIX}")
            records[name] = case_record(result, case_spec.steps, csv, derivatives)
            if args.vtu:
                write_vtu(bushing, result.path.u, tmp / f"{name}.vtu")
            if not result.success:
                unit = "rad" if MOTIONS[case_spec.case].rotation else "m"
                what = "stopped" if result.path.stopped else "failed"
                print(f"{PROG}: {spec.source}: case {name!r} {what} (last converged motion "
                      f"{result.curve.abscissa[-1]:.6g} {unit} of {case_spec.maximum:g} {unit}): "
                      f"{result.path.message}", file=sys.stderr)
        if args.plot:
            plot_curves([r.curve for r in results], tmp / "curves.png", title=spec.name,
                        laws=_laws(results))
        write_run_json(run_record(spec, bushing, records, time.perf_counter() - t0),
                       tmp / RUN_FILE)
        written = sorted(p.name for p in tmp.iterdir())
    failed = [r.curve.case for r in results if not r.success]
    state = (f"partial: {', '.join(failed)} failed or stopped" if failed else
             "all cases converged")
    print(f"{PROG}: wrote {out}/ ({state}): {', '.join(written)}")
    return 1 if failed else 0


def _run(bushing, spec, case_spec, provenance, parameters):
    name = case_spec.name
    with tqdm(total=case_spec.steps, desc=f"{spec.name} {name}", unit="inc", file=sys.stderr,
              bar_format="{l_bar}{bar}| {n:.2f}/{total} [{elapsed}] {postfix}") as bar:
        def progress(lam, iterations, residual, bar=bar, steps=case_spec.steps):
            bar.update(lam * steps - bar.n)
            bar.set_postfix(newton=iterations, residual=f"{residual:.1e}N")
        return run_case(bushing, case_spec.case, case_spec.maximum, case_spec.steps,
                        spec.solver, progress, provenance, parameters, case_spec.direction,
                        name)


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
    adams = args.format == "adams"
    if not adams and args.damping is not None:
        raise InputError("--damping applies only with --format adams")
    if adams != (args.out.suffix.lower() == ".bus"):
        raise InputError(f"--out {args.out}: " + ("a bushing property file is named NAME.bus"
                                                  if adams else "a .bus file is written with "
                                                  "--format adams"))
    out = output_file(args.out, "--out")
    kind = None if args.components is None else COMPONENT_KINDS[args.components]
    table = fit_directory(args.curve_dir, kind=kind)
    if adams:
        damping = 0.0 if args.damping is None else args.damping
        if args.damping is None:
            print(f"{PROG}: {out}: [DAMPING] holds zeros (the FE curves carry no damping; "
                  f"give --damping B)", file=sys.stderr)
        write_bus(table, out, damping, shape=run_shape(args.curve_dir))
    else:
        write_table(table, out)
    left_out = table.provenance.get("failed_cases") or []
    note = f"; left out (failed): {', '.join(left_out)}" if left_out else ""
    what = "six components" if table.six_component else "cases"
    print(f"{PROG}: wrote {out} ({what} {', '.join(table.laws)}{note})")
    for case, entry in (table.provenance.get("named_radial_cases") or {}).items():
        check = entry.get("table_check")
        print(f"{PROG}: {case} (radial along {entry['direction_rad']:.6g} rad): " + (
            "no law of the table" if check is None else
            f"no law; the table's x, y laws give its small-load stiffness "
            f"{check['stiffness_table_N_per_m']:.6g} N/m, FE {check['stiffness_fe_N_per_m']:.6g} "
            f"N/m ({100 * check['stiffness_error']:+.3g} %), its curve within "
            f"{100 * check['curve_error']:.3g} % of its largest force"))
    return 0
