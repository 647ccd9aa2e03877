"""One study at a time per output folder.

A run holds an exclusive ``flock`` on ``OUT/.pipeline.lock`` for its whole duration; a second run
on the same folder fails at once, in one line, instead of writing the same report files at the
same time. The lock goes with the process (also when it is killed), so a stale lock file never
blocks anything; the file itself is left in place (removing it would race with the next run).
``flock`` works across processes of one machine and, on Linux NFS clients, across machines.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from pathlib import Path

from bushride.schema import InputError

LOCK_NAME = ".pipeline.lock"


class FolderInUse(InputError):
    """Another run holds the output folder."""


@contextlib.contextmanager
def study_lock(out: Path):
    """Hold the lock of output folder ``out`` (created if needed) inside the ``with`` block.

    Raises
    ------
    FolderInUse
        If another process holds it; the message says which (pid, host, start time).
    """
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            raise FolderInUse(f"--out {out}: folder in use by another pipeline run ({holder}); "
                              "wait for it to finish or give another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since "
                      f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}\n".encode(), 0)
        yield
    finally:
        os.close(fd)
