"""The repository stands alone: its tracked files refer only to files inside it.

Checked in every tracked text file (``git ls-files``) except this one:

* no mention of files outside the repository: the project's private notes, the shared folder
  beside the repository, or the paper's text file (:data:`FORBIDDEN`);
* every path that names a ``vehicle-data.md``, every ``docs/<name>.md`` path and every relative
  Markdown link to a ``.md`` file resolves to a tracked file, from the repository root or from the
  citing file's folder;
* every section such a reference cites (``docs/conventions.md §5.5``, ``docs/vehicle-data.md §A4,
  §B4``, and the vehicle file's abbreviation ``VD §B1`` for ``docs/vehicle-data.md §B1``) is a
  heading of the cited file (``## §5.`` / ``### §5.5 …``).
"""

import re
import subprocess
from functools import cache
from pathlib import Path, PurePosixPath

import pytest

ROOT = Path(__file__).resolve().parents[1]
SELF = PurePosixPath(Path(__file__).resolve().relative_to(ROOT).as_posix())
FORBIDDEN = tuple("".join(parts) for parts in (
    ("NOTES", ".md"), ("shared", "/reference"), ("..", "/shared"), ("/work", "/shared"),
    ("paper", ".txt")))
"""Names of files outside the repository, spelled in pieces so that this file cites none of them."""
ALIASES = {"VD": "docs/vehicle-data.md"}

_LABEL = r"§\s?([A-Z]?\d+(?:\.\d+)*|[A-Z](?![\w-]))"
# a path (not part of a URL) or a Markdown link target naming a .md file, then the sections it cites
_REFERENCE = re.compile(
    r"(?:\]\((?P<link>[\w./-]+\.md)\)|(?<![\w./:-])(?P<path>[\w./-]*(?:docs/[\w.-]+|vehicle-data)\.md)"
    r"|\b(?P<alias>" + "|".join(ALIASES) + r")(?= §))"
    r"(?P<sections>(?:(?:\s*[,–]\s*|\s+|\s+and\s+)" + _LABEL + r")*)")
_HEADING = re.compile(r"^#+\s+" + _LABEL + r"[.\s]", re.M)


@cache
def tracked() -> tuple[PurePosixPath, ...]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return tuple(PurePosixPath(p) for p in out.decode().split("\0") if p)


def texts():
    for path in tracked():
        if path == SELF or not (ROOT / path).is_file():
            continue
        data = (ROOT / path).read_bytes()
        if b"\0" not in data:
            yield path, data.decode("utf-8", errors="replace")


def resolve(citing: PurePosixPath, target: str) -> PurePosixPath | None:
    """The tracked file ``target`` names, from the root or from the citing file's folder."""
    files = set(tracked())
    for base in (PurePosixPath(), citing.parent):
        parts = []
        for part in (base / target).parts:
            if part == "..":
                if not parts:
                    break
                parts.pop()
            elif part != ".":
                parts.append(part)
        else:
            candidate = PurePosixPath(*parts) if parts else None
            if candidate in files:
                return candidate
    return None


@cache
def headings(doc: PurePosixPath) -> frozenset[str]:
    return frozenset(_HEADING.findall((ROOT / doc).read_text(encoding="utf-8")))


def references():
    for path, text in texts():
        for match in _REFERENCE.finditer(text):
            target = match["link"] or match["path"] or ALIASES[match["alias"]]
            line = text.count("\n", 0, match.start()) + 1
            yield path, line, target, re.findall(_LABEL, match["sections"])


def test_the_scan_sees_the_references_it_checks():
    # the checks below must not pass vacuously: the docs and the data cite each other
    found = {(str(p), t, tuple(s)) for p, _, t, s in references()}
    assert ("data/bushings/rb1.toml", "docs/vehicle-data.md", ("A4", "B4")) in found
    assert any(p == "data/vehicle/small_car.toml" and t == ALIASES["VD"] and s for p, t, s in found)
    assert any(p == "docs/mbsim-model.md" and t == "conventions.md" and s for p, t, s in found)
    assert headings(PurePosixPath("docs/conventions.md")) >= {"1", "5", "5.5", "8", "8.8"}
    assert headings(PurePosixPath("docs/vehicle-data.md")) >= {"A", "A1", "B1", "C2"}


@pytest.mark.parametrize("word", FORBIDDEN)
def test_no_file_mentions_what_is_outside_the_repository(word):
    hits = [f"{path}:{text.count(chr(10), 0, text.index(word)) + 1}"
            for path, text in texts() if word in text]
    assert not hits, f"{word!r} is not part of the repository; mentioned in {hits}"


def test_every_cited_file_and_section_exists():
    missing = []
    for path, line, target, sections in references():
        doc = resolve(path, target)
        if doc is None:
            missing.append(f"{path}:{line}: {target} is not a file of the repository")
            continue
        for label in sections:
            if label not in headings(doc):
                missing.append(f"{path}:{line}: {doc} has no section §{label}")
    assert not missing, "\n".join(missing)


def test_readme_lists_every_doc():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    docs = [p for p in tracked() if p.parent == PurePosixPath("docs") and p.suffix == ".md"]
    assert docs and all(f"`{p}`" in readme for p in docs), [str(p) for p in docs if f"`{p}`" not in readme]
