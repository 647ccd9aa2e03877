"""Content-addressed stage cache, safe under concurrent writers and readers.

Each stage result lives in ``<root>/<stage>/<key>/``, where ``key`` is the SHA-256 of the
stage's canonical inputs (file contents, parameters, code version). A task writes into a private
scratch folder (``<root>/<stage>/.tmp-*``); sealing writes the manifest (the SHA-256 of every
file) and then renames the folder into place in one step, so an entry appears whole or not at
all. An entry is never changed in place, nor removed (except by ``--force``, which renames it
aside whole before the new one goes in): when two writers race for one key, the loser finds the
target taken and discards its own copy. A reader therefore sees a complete entry
or none, and a lost race, a half-written or a corrupted entry are all cache misses, never errors.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bushride.atomic import write_text_atomic

MANIFEST = "manifest.json"


def file_digest(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_key(inputs: Any) -> str:
    """SHA-256 of the canonical JSON form of ``inputs`` (dicts sorted by key)."""
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def code_version(*modules: str) -> str:
    """Digest of the source of the named packages (every ``.py`` file below them) and modules:
    a code change invalidates the cache."""
    import importlib

    h = hashlib.sha256()
    for name in sorted(modules):
        file = Path(importlib.import_module(name).__file__)
        root = file.parent
        paths = sorted(root.rglob("*.py")) if file.name == "__init__.py" else [file]
        for path in paths:
            h.update(f"{name}:{path.relative_to(root)}".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """One stage result folder; ``files`` are relative names inside it."""

    directory: Path

    @property
    def manifest_path(self) -> Path:
        return self.directory / MANIFEST

    def is_complete(self) -> bool:
        """True if the manifest exists and every listed file is present with its recorded hash."""
        try:
            manifest = json.loads(self.manifest_path.read_text())
            return all(file_digest(self.directory / name) == digest
                       for name, digest in manifest["files"].items())
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return False

    def metadata(self) -> dict:
        """The ``metadata`` the stage recorded when it sealed the entry."""
        return json.loads(self.manifest_path.read_text()).get("metadata", {})

    def seal(self, metadata: dict | None = None) -> None:
        """Record every file now in the folder (except the manifest) and write the manifest last."""
        files = {p.relative_to(self.directory).as_posix(): file_digest(p)
                 for p in sorted(self.directory.rglob("*"))
                 if p.is_file() and p.name != MANIFEST and not p.name.startswith(".")}
        write_text_atomic(self.manifest_path,
                          json.dumps({"files": files, "metadata": metadata or {}}, indent=1))


class StageCache:
    """Stage results under ``root``, keyed by the hash of their inputs."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def entry(self, stage: str, inputs: Any) -> CacheEntry:
        """Where the result for these inputs lives (whether or not it is there)."""
        return CacheEntry(self.root / stage / input_key(inputs))

    def lookup(self, stage: str, inputs: Any) -> CacheEntry | None:
        """The complete entry for these inputs, or ``None`` (partial entries count as missing)."""
        entry = self.entry(stage, inputs)
        return entry if entry.is_complete() else None

    def scratch(self, stage: str) -> CacheEntry:
        """A new, private, empty folder for a result being computed (see :meth:`commit`)."""
        folder = self.root / stage
        folder.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=".tmp-", dir=folder))
        scratch.chmod(0o755)          # mkdtemp makes 0700; entries are ordinary readable folders
        return CacheEntry(scratch)

    def commit(self, scratch: CacheEntry, stage: str, inputs: Any,
               metadata: dict | None = None, replace: bool = False) -> CacheEntry:
        """Seal ``scratch`` and rename it into place as the entry of ``inputs``; return the entry.

        If a complete entry is already there (another writer won), ``scratch`` is discarded and
        that entry returned, unless ``replace`` (a forced recomputation). An entry that is
        replaced, or incomplete (left by a crash, or corrupted), is first renamed aside whole, so
        that no reader ever sees it change under it (a reader at that moment gets a miss).
        """
        scratch.seal(metadata)
        target = self.entry(stage, inputs)
        for _ in range(3):
            try:
                os.rename(scratch.directory, target.directory)
                return target
            except OSError as exc:
                if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
            if not replace and target.is_complete():
                self.discard(scratch)
                return target
            aside = Path(tempfile.mkdtemp(prefix=".stale-", dir=target.directory.parent))
            try:
                os.rename(target.directory, aside / "entry")
            except FileNotFoundError:      # another writer moved it first
                pass
            self.discard(CacheEntry(aside))
        raise OSError(errno.EEXIST, "cache entry keeps being replaced", str(target.directory))

    def sweep(self) -> int:
        """Remove the scratch and set-aside folders a killed run left; return how many. Only
        for the holder of the output folder's lock (:mod:`pipeline.lock`): another run's
        scratch folders would go too."""
        leftovers = [p for pattern in (".tmp-*", ".stale-*") for p in self.root.glob(f"*/{pattern}")]
        for folder in leftovers:
            self.discard(CacheEntry(folder))
        return len(leftovers)

    @staticmethod
    def discard(scratch: CacheEntry) -> None:
        """Remove a scratch folder (never an entry in place)."""
        shutil.rmtree(scratch.directory, ignore_errors=True)
