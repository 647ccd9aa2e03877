"""Content-addressed stage cache.

Each stage result lives in ``<root>/<stage>/<key>/``, where ``key`` is the SHA-256 of the
stage's canonical inputs (file contents, parameters, code version). An entry is complete only
when its ``manifest.json`` exists and every file it lists has the recorded SHA-256; the manifest
is written last and atomically, so an interrupted stage leaves an entry that is detected as
partial and recomputed, never used.
"""

from __future__ import annotations

import hashlib
import json
import shutil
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
            files = manifest["files"]
        except (OSError, ValueError, KeyError, TypeError):
            return False
        for name, digest in files.items():
            path = self.directory / name
            if not path.is_file() or file_digest(path) != digest:
                return False
        return True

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
        return CacheEntry(self.root / stage / input_key(inputs))

    def lookup(self, stage: str, inputs: Any) -> CacheEntry | None:
        """The complete entry for these inputs, or ``None`` (partial entries count as missing)."""
        entry = self.entry(stage, inputs)
        return entry if entry.is_complete() else None

    def fresh(self, stage: str, inputs: Any) -> CacheEntry:
        """An empty folder for a new result (any previous, partial content is removed)."""
        entry = self.entry(stage, inputs)
        if entry.directory.exists():
            shutil.rmtree(entry.directory)
        entry.directory.mkdir(parents=True)
        return entry
