"""A curves folder as one run: what ``run.json`` says about the curve files beside it.

``fecharac curves`` writes a folder holding exactly one run: ``<case>.csv`` per computed case,
``run.json`` (written last), and optionally ``curves.png``, ``<case>.vtu`` and
``<case>.derivatives.csv``. ``run.json`` lists each case with its ``success`` and its curve
file's (and derivatives file's) name and sha256. :func:`converged_curves`
is what a reader of the folder (``fecharac fit``) uses: it refuses a folder whose files are not
the ones its ``run.json`` lists (a curve file missing, extra or changed since the run, or a
record without the bushing file's hash) and returns the curve files of the converged cases.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Annotated, Literal

import msgspec
from msgspec import Meta

from bushride.schema import InputError, decode
from fecharac.curve import CASE_NAME_PATTERN, CASES, MAX_CASE_NAME

RUN_FILE = "run.json"
RUN_FORMAT = "fecharac.curves"
RUN_VERSION = 1
DERIVATIVES_SUFFIX = ".derivatives.csv"
"""File name of a case's derivatives: ``<case>.derivatives.csv``."""

Sha256 = Annotated[str, Meta(pattern="^[0-9a-f]{64}$", description="hex sha256")]


class CurveFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    file: Annotated[str, Meta(pattern=r"^[a-z][a-z0-9_]*\.csv$")]
    sha256: Sha256


class DerivativesFile(msgspec.Struct, frozen=True):
    file: Annotated[str, Meta(pattern=r"^[a-z][a-z0-9_]*\.derivatives\.csv$")]
    sha256: Sha256


class CaseIndex(msgspec.Struct, frozen=True):
    success: bool
    csv: CurveFile
    derivatives: DerivativesFile | None = None
    direction_rad: float = 0.0
    """The radial case's direction from the x axis (rad); 0 in a record without the key."""
    load_case: Literal["radial"] | None = None
    """``"radial"`` for a named radial case (listed under its own name), else None."""


class RunIndex(msgspec.Struct, frozen=True):
    """The part of ``run.json`` that says which files make the run (other keys are kept)."""

    format: Literal["fecharac.curves"]
    version: Literal[1]
    bushing: Annotated[str, Meta(min_length=1)]
    input_hash: Sha256
    cases: dict[Annotated[str, Meta(pattern=CASE_NAME_PATTERN, max_length=MAX_CASE_NAME)],
                CaseIndex]
    """By case name: a built-in case (:data:`fecharac.curve.CASES`) or a named radial case
    (its entry's ``load_case`` is ``"radial"``)."""
    axisymmetric: bool | None = None
    """The part is axisymmetric (:func:`fecharac.symmetry.is_axisymmetric`); None in a record
    written before the key existed."""


class RunMismatch(InputError):
    """A curves folder whose files are not those of its ``run.json`` (names file and why)."""


def sha256_of(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def is_curves_output(folder: str | os.PathLike) -> bool:
    """True if ``folder`` holds a ``run.json`` written by ``fecharac curves``.

    Records written before ``format`` was added (they have ``input_hash`` and ``cases``) count.
    """
    try:
        doc = json.loads((Path(folder) / RUN_FILE).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(doc, dict) and (doc.get("format") == RUN_FORMAT
                                      or {"input_hash", "cases"} <= set(doc))


def read_run(folder: str | os.PathLike) -> tuple[RunIndex, dict]:
    """The checked index of ``folder/run.json`` and the whole document."""
    path = Path(folder) / RUN_FILE
    try:
        doc = json.loads(path.read_bytes())
    except FileNotFoundError:
        raise RunMismatch(f"{path}: not found; a folder written by 'fecharac curves' has one")
    except OSError as exc:
        raise RunMismatch(f"{path}: cannot read ({exc.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunMismatch(f"{path}: not a JSON run record ({exc})") from None
    try:
        return decode(doc, RunIndex, path), doc
    except InputError as exc:
        raise RunMismatch(str(exc)) from None


def converged_curves(folder: str | os.PathLike) -> tuple[RunIndex, dict, dict[str, Path]]:
    """Check that ``folder`` is one complete run; return (index, run document, case → CSV path
    of the converged cases, the built-in ones in :data:`CASES` order, then the named radial
    cases in the record's order).

    Raises
    ------
    RunMismatch
        no or unreadable ``run.json``, a record without ``input_hash``, a curve file listed but
        absent or changed (sha256), a ``.csv`` not listed, no converged case.
    """
    folder = Path(folder)
    index, doc = read_run(folder)
    run_path = folder / RUN_FILE
    listed = {entry.csv.file: case for case, entry in index.cases.items()}
    listed.update({entry.derivatives.file: case for case, entry in index.cases.items()
                   if entry.derivatives is not None})
    for case, entry in index.cases.items():
        if (case in CASES) != (entry.load_case is None):
            raise RunMismatch(f"{run_path}: key 'cases.{case}.load_case' = {entry.load_case!r}: "
                              f"a built-in case has none, a named radial case has \"radial\"")
        if entry.csv.file != f"{case}.csv":
            raise RunMismatch(f"{run_path}: key 'cases.{case}.csv.file' = {entry.csv.file!r}: "
                              f"must be {case + '.csv'!r}")
        if entry.derivatives is not None and entry.derivatives.file != case + DERIVATIVES_SUFFIX:
            raise RunMismatch(f"{run_path}: key 'cases.{case}.derivatives.file' = "
                              f"{entry.derivatives.file!r}: must be "
                              f"{case + DERIVATIVES_SUFFIX!r}")
    extra = sorted(p.name for p in folder.glob("*.csv") if p.name not in listed)
    if extra:
        raise RunMismatch(f"{folder / extra[0]}: not listed in {run_path}; the folder mixes runs "
                          f"(run 'fecharac curves' again)")
    for case, entry in index.cases.items():
        for listed_file in (entry.csv, entry.derivatives):
            if listed_file is None:
                continue
            path = folder / listed_file.file
            if not path.is_file():
                raise RunMismatch(f"{path}: listed in {run_path} but missing")
            actual = sha256_of(path)
            if actual != listed_file.sha256:
                raise RunMismatch(f"{path}: sha256 {actual[:12]}… differs from "
                                  f"{listed_file.sha256[:12]}… recorded in {run_path}; the file "
                                  f"changed after the run")
    order = [c for c in CASES if c in index.cases] + [c for c in index.cases if c not in CASES]
    converged = {c: folder / index.cases[c].csv.file for c in order if index.cases[c].success}
    if not converged:
        raise RunMismatch(f"{run_path}: key 'cases': no case converged; nothing to fit")
    return index, doc, converged
