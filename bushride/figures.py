"""Figures drawn by forked helper processes while the command computes.

Importing matplotlib and drawing a figure take about half a second that a ride's user waits for
after the integration. On Linux a command starts a :class:`FigureProcess` first, before it loads
anything heavy: the forked child imports matplotlib on the second core while the parent computes,
then forks a drawer for each figure it is sent (a module-level function and its arguments), at
most :data:`DRAWERS` at a time: a ride's figures, sent together when it ends, are drawn side by
side on both cores while the parent waits for them (drawing one takes ~0.2 s here, mostly
matplotlib's tick layout), and a fork of the child starts with matplotlib already imported and
whatever the child prepared while it waited (:data:`PRELOAD`: the ride's empty figures, which
are about a third of that time).
A figure's arguments (a ride's columns: megabytes) are pickled to a temporary file and only its
path goes down the pipe, so :meth:`FigureProcess.draw` never waits for the child to read (a
pipe holds 64 KiB: the parent would block until the child had finished its imports and every
figure before).
:meth:`FigureProcess.finish` waits for them and raises the first failure. Each drawing function
writes its file atomically itself, so an interrupted or failed figure leaves no partial file.
Elsewhere (no ``fork``) the figures are drawn in the calling process, at :meth:`draw`.

The child and its drawers ignore Ctrl-C (it reaches the whole process group): when the command
fails or is interrupted, leaving the context still finishes the figures already sent (those of
completed rides), then the child ends; if the parent ends abruptly, the child reads the end of
its job pipe and ends after the figures in hand.
"""

from __future__ import annotations

import importlib
import os
import pickle
import signal
import sys
import tempfile
from collections.abc import Callable

PRELOAD = ("numpy", "matplotlib.figure", "matplotlib.backends.backend_agg")
"""Modules the child imports as soon as it starts. An entry ``"module:function"`` also calls
that function (no arguments) once the entries before it are done: it prepares what every drawer
then inherits (say, empty figures, :func:`mbsim.vehicle.output.prepare_stacked`)."""
DRAWERS = 2
"""Figures drawn at once (one forked drawer each): this machine's cores."""
REPORT_BYTES = 4096
"""Largest failure report a drawer writes to the shared pipe (POSIX ``PIPE_BUF``: a write up to
this size arrives whole, never interleaved with another drawer's)."""


class FigureError(RuntimeError):
    """A figure could not be drawn (the message names the figure function and the reason)."""


class FigureProcess:
    """Draws figures in a forked child (module docstring); use as a context manager or call
    :meth:`finish`."""

    def __init__(self, preload: tuple[str, ...] = PRELOAD):
        self._pid = None
        if not (hasattr(os, "fork") and sys.platform.startswith("linux")):
            return
        jobs_read, jobs_write = os.pipe()
        done_read, done_write = os.pipe()
        pid = os.fork()
        if pid == 0:                                          # the child never returns
            os.close(jobs_write)
            os.close(done_read)
            _serve(jobs_read, done_write, preload)
        os.close(jobs_read)
        os.close(done_write)
        self._pid = pid
        self._sent: list[str] = []
        self._jobs = os.fdopen(jobs_write, "wb")
        self._done = os.fdopen(done_read, "rb")

    def draw(self, function: Callable, *args) -> None:
        """Draw ``function(*args)`` (a module-level function, arguments that pickle)."""
        if self._pid is None:
            function(*args)
            return
        fd, path = tempfile.mkstemp(prefix="bushride-figure-", suffix=".pickle")
        with os.fdopen(fd, "wb") as payload:
            pickle.dump((function, args), payload, protocol=pickle.HIGHEST_PROTOCOL)
        self._sent.append(path)
        pickle.dump(path, self._jobs)
        self._jobs.flush()

    def finish(self) -> None:
        """Wait until every figure is drawn; raise :class:`FigureError` for the first that
        failed (or OSError, as the drawing function raised it)."""
        if self._pid is None:
            return
        pid, self._pid = self._pid, None
        self._jobs.close()
        failures = []
        while True:
            try:
                failures.append(pickle.load(self._done))
            except EOFError:
                break
        self._done.close()
        _, status = os.waitpid(pid, 0)
        for path in self._sent:            # the child removes each payload; a dead child may not
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
        if failures:
            raise failures[0]
        if status:
            raise FigureError(f"the figure process ended with status {status}; figures may be "
                              f"missing")

    def __enter__(self) -> "FigureProcess":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.finish()
            return
        try:                        # the command failed: still finish the figures sent so far
            self.finish()
        except (FigureError, OSError):
            pass


def _serve(jobs_fd: int, done_fd: int, preload: tuple[str, ...]) -> None:
    """The child: preload, then fork a drawer for every job until the pipe ends, at most
    :data:`DRAWERS` at once; wait for them all. Ends with status 1 if a drawer died."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the parent decides; figures end whole
    status = 0
    drawers: set[int] = set()
    try:
        for name in preload:
            _preload(name)
        with os.fdopen(jobs_fd, "rb") as jobs:
            while True:
                try:
                    path = pickle.load(jobs)
                except EOFError:
                    break
                while len(drawers) >= DRAWERS:
                    status |= _reap(drawers)
                pid = os.fork()
                if pid == 0:
                    _draw(path, done_fd)
                drawers.add(pid)
        while drawers:
            status |= _reap(drawers)
    except BaseException:
        status = 1
    finally:
        os._exit(status)


def _preload(entry: str) -> None:
    """Import the module of a :data:`PRELOAD` entry; call its function if it names one."""
    module, _, function = entry.partition(":")
    loaded = importlib.import_module(module)
    if function:
        getattr(loaded, function)()


def _reap(drawers: set[int]) -> int:
    """Wait for one drawer to end; 1 if it did not end cleanly."""
    pid, code = os.wait()
    drawers.discard(pid)
    return 0 if code == 0 else 1


def _draw(path: str, done_fd: int) -> None:
    """A drawer (never returns): draw the job of payload ``path``; report a failure to the
    parent in one write."""
    status = 0
    try:
        with open(path, "rb") as payload:
            function, args = pickle.load(payload)
        os.unlink(path)
        try:
            function(*args)
        except OSError as exc:
            _report(done_fd, OSError(exc.errno, exc.strerror, exc.filename))
        except Exception as exc:                          # reported to the parent, one line
            _report(done_fd, FigureError(f"{function.__name__}: {exc}"))
    except BaseException:
        status = 1
    finally:
        os._exit(status)


def _report(done_fd: int, error: BaseException) -> None:
    """One pickled failure to the parent, whole (:data:`REPORT_BYTES`; a longer message is cut)."""
    data = pickle.dumps(error)
    if len(data) > REPORT_BYTES:
        data = pickle.dumps(FigureError(str(error)[: REPORT_BYTES // 2]))
    os.write(done_fd, data)
