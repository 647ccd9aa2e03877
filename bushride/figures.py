"""Figures drawn by a forked helper process while the command computes.

Importing matplotlib and drawing a figure take about half a second that a ride's user waits for
after the integration. On Linux a command starts a :class:`FigureProcess` first, before it loads
anything heavy: the forked child imports matplotlib on the second core while the parent computes,
then draws each figure it is sent (a module-level function and its arguments) in order.
A figure's arguments (a ride's columns: megabytes) are pickled to a temporary file and only its
path goes down the pipe, so :meth:`FigureProcess.draw` never waits for the child to read (a
pipe holds 64 KiB: the parent would block until the child had finished its imports and every
figure before).
:meth:`FigureProcess.finish` waits for them and raises the first failure. Each drawing function
writes its file atomically itself, so an interrupted or failed figure leaves no partial file.
Elsewhere (no ``fork``) the figures are drawn in the calling process, at :meth:`draw`.

The child ignores Ctrl-C (it reaches the whole process group): when the command fails or is
interrupted, leaving the context still finishes the figures already sent (those of completed
rides), then the child ends; if the parent ends abruptly, the child reads the end of its job pipe
and ends after the figure in hand.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import tempfile
from collections.abc import Callable

PRELOAD = ("numpy", "matplotlib.figure", "matplotlib.backends.backend_agg")
"""Modules the child imports as soon as it starts."""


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
    """The child: preload, then draw every job until the pipe ends; report failures."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the parent decides; figures end whole
    status = 0
    try:
        for name in preload:
            __import__(name)
        with os.fdopen(jobs_fd, "rb") as jobs, os.fdopen(done_fd, "wb") as done:
            while True:
                try:
                    path = pickle.load(jobs)
                except EOFError:
                    break
                with open(path, "rb") as payload:
                    function, args = pickle.load(payload)
                os.unlink(path)
                try:
                    function(*args)
                except OSError as exc:
                    pickle.dump(OSError(exc.errno, exc.strerror, exc.filename), done)
                except Exception as exc:                      # reported to the parent, one line
                    pickle.dump(FigureError(f"{function.__name__}: {exc}"), done)
    except BaseException:
        status = 1
    finally:
        os._exit(status)
