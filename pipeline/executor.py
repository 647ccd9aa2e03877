"""Run independent pipeline tasks in parallel: local processes or a Dask cluster.

A task is a module-level function and its keyword arguments (both picklable). ``run_tasks``
returns one :class:`TaskOutcome` per task, in order, and hands each to a callback as soon as it
is done (so that what completed is kept even if the run is interrupted); a task that raises is
reported with its parameters and error and does not stop the others. On Ctrl-C the tasks not
started are cancelled, the local workers stopped, and ``KeyboardInterrupt`` propagates.

The local worker processes outlive a stage: the next stage reuses them (:func:`close_workers`
stops them at the end of a run, or at exit). A worker's first task imports the tasks' modules
(``pipeline.stages``: about 2 s of numpy, SciPy, scikit-fem, numba and matplotlib) and loads the
compiled kernels it calls; with one pool per stage every stage paid that again.
"""

from __future__ import annotations

import atexit
import multiprocessing
import signal
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from tqdm import tqdm


@dataclass(frozen=True)
class Task:
    """``function(**kwargs)``, labelled for progress and error reports."""

    label: str
    function: Callable[..., Any]
    kwargs: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TaskOutcome:
    label: str
    value: Any = None
    error: str | None = None  # one-line error, with the traceback's last frame
    seconds: float = 0.0      # wall time of the task where it ran (s)

    @property
    def ok(self) -> bool:
        return self.error is None


def _call(task: Task) -> TaskOutcome:
    start = time.perf_counter()
    try:
        value = task.function(**task.kwargs)
        return TaskOutcome(task.label, value, seconds=time.perf_counter() - start)
    except Exception as exc:  # reported, not raised: the other tasks still complete
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return TaskOutcome(task.label, error=f"{type(exc).__name__}: {exc} "
                                             f"(at {where.filename}:{where.lineno})",
                           seconds=time.perf_counter() - start)


def run_tasks(tasks: Sequence[Task], jobs: int = 1, scheduler: str | None = None,
              description: str = "tasks", overall: tqdm | None = None,
              on_done: Callable[[int, TaskOutcome], None] | None = None) -> list[TaskOutcome]:
    """Run ``tasks``; ``scheduler`` (a Dask address) wins over ``jobs`` local processes. A stage
    bar counts the tasks; ``overall`` (the whole run's bar) advances with it. ``on_done(k,
    outcome)`` is called in this process as soon as task ``k`` is done."""
    if not tasks:
        return []
    bar = _Bars(tqdm(total=len(tasks), desc=description, unit="task", leave=True,
                     position=1 if overall is not None else 0), overall)
    outcomes: list[TaskOutcome | None] = [None] * len(tasks)

    def done(k: int, outcome: TaskOutcome) -> None:
        outcomes[k] = outcome
        bar.update()
        if on_done is not None:
            on_done(k, outcome)

    try:
        if scheduler:
            _run_dask(tasks, scheduler, done)
        elif jobs <= 1 or len(tasks) == 1:
            for k, task in enumerate(tasks):
                done(k, _call(task))
        else:
            _run_processes(tasks, jobs, done)
        return outcomes
    finally:
        bar.close()


class _Bars:
    """A stage bar and the overall bar, advanced together."""

    def __init__(self, stage: tqdm, overall: tqdm | None):
        self.stage, self.overall = stage, overall

    def update(self, n: int = 1):
        self.stage.update(n)
        if self.overall is not None:
            self.overall.update(n)

    def close(self):
        self.stage.close()


def _ignore_interrupt():
    """Worker initialiser: Ctrl-C is the parent's to handle (it stops the workers); a worker
    interrupted on its own would print a traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


_workers: dict[int, ProcessPoolExecutor] = {}
"""The kept local worker pool, by its number of workers (at most one)."""


def _pool(jobs: int) -> ProcessPoolExecutor:
    """The pool of ``jobs`` local workers, started at its first use and kept between stages."""
    if jobs not in _workers:
        close_workers()
        _workers[jobs] = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_interrupt,
                                             mp_context=multiprocessing.get_context("forkserver"))
    return _workers[jobs]


def close_workers() -> None:
    """Stop the kept local workers, after their running tasks: at the end of a run (and at exit)."""
    for pool in _workers.values():
        pool.shutdown(wait=True)
    _workers.clear()


atexit.register(close_workers)


def _run_processes(tasks, jobs, done):
    pool = _pool(jobs)
    try:
        futures = {pool.submit(_call, task): k for k, task in enumerate(tasks)}
        for future in as_completed(futures):
            done(futures[future], future.result())
    except BaseException:
        # interrupted (or a worker lost): drop the queued tasks and stop the running ones (their
        # scratch folders are discarded by the caller), and the pool with them; the next stage
        # starts a new one. ProcessPoolExecutor has no public way to stop workers
        _workers.pop(jobs, None)
        workers = list((pool._processes or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in workers:
            process.terminate()
        for process in workers:
            process.join(timeout=10)
        raise


def _run_dask(tasks, scheduler, done):
    from dask.distributed import Client, as_completed as dask_completed

    with Client(scheduler, set_as_default=False) as client:
        futures = [client.submit(_call, task, key=f"{k}-{task.label}", pure=False)
                   for k, task in enumerate(tasks)]
        index = {f.key: k for k, f in enumerate(futures)}
        try:
            for future in dask_completed(futures, loop=client.loop):   # no default client is set
                done(index[future.key], future.result())
        except BaseException:
            client.cancel(futures)
            raise
