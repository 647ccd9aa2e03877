"""Atomic output: every result file, and every result folder, appears whole or not at all.

Each file writer writes to a temporary file in the destination folder and renames it over
the destination (``os.replace`` is atomic on POSIX within one file system). A folder that one
run owns whole (``fecharac curves --out DIR``) is written as a temporary sibling folder and
swapped into place at the end (:func:`atomic_folder`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    On any exception the temporary file is removed and ``path`` is left untouched.
    The temporary name keeps the destination's suffix (so e.g. matplotlib picks the format).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are ordinary readable files
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike):
    """Yield a new empty temporary folder beside ``path``; on success it replaces ``path``.

    The whole content of ``path`` is then what the body wrote: nothing of an earlier content
    survives. On any exception (Ctrl-C included) the temporary folder is removed and ``path``
    is left as it was. The swap is two renames (``path`` → a hidden ``.<name>.old-*`` sibling,
    the temporary folder → ``path``) and the removal of the old folder; a process killed
    between them leaves ``path`` absent or complete, never mixed. Temporary folders are hidden
    siblings (``.<name>.*.tmp``), never inside ``path``, so a stale one left by a kill is never
    read as results.

    The caller decides beforehand whether an existing ``path`` may be replaced.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    os.chmod(tmp, 0o755)  # mkdtemp makes 0700; results are ordinary readable folders
    try:
        yield tmp
        replace_folder(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def replace_folder(new: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Put folder ``new`` in the place of ``path`` (removing what was there); return ``path``.

    ``new`` and ``path`` must be on one file system (siblings, as :func:`atomic_folder` makes).
    """
    new, path = Path(new), Path(path)
    if not path.exists():
        os.replace(new, path)
        return path
    old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.old-"))
    os.replace(path, old / "previous")
    os.replace(new, path)
    shutil.rmtree(old, ignore_errors=True)
    return path
