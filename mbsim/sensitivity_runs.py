"""A run's sensitivities beside its states: step records, and where they are replayed.

The states' stepper (:class:`RecordingRadauStepper`) hands each accepted step to the run's
:class:`SensitivityRun` as a :class:`StepRecord`. The sensitivities only read the records
(:class:`mbsim.sensitivity.SensitivityReplay`), so they can be carried wherever the records
reach. The parameters are split into shares (:func:`shares`), each replayed on its own; with a
second core the first share is replayed by a helper process forked at the run's start
(:class:`_Helper`), pipelined with the states, and the others in this process after each step.
The split depends on the number of parameters only, so the numbers are the same with or without
the helper, on any machine. Records go to the helper a few at a time
(:data:`RECORDS_PER_MESSAGE`, through :mod:`mbsim.channel`), its sensitivities at the output times come back a batch of
output states at a time, and the output columns are formed in batches by both processes
(:meth:`SensitivityRun.finish`).

The helper is used (:func:`helper_wanted`) when this process may fork (``fork`` start method,
not itself a ``multiprocessing`` worker, such as a pipeline pool's, no other Python thread
running) and has two or more CPUs, for models of :data:`HELPER_MIN_BODIES` bodies or more;
``MBSIM_SENSITIVITY_HELPER=0`` turns it off, ``=1`` on wherever ``fork`` exists. A share that fails
in the helper fails the run at its last step replayed (``SimulationResult.message``), as a
failure in this process does.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import threading
import traceback
import warnings
from typing import NamedTuple

import numpy as np

from mbsim import channel
from mbsim.dynamics import Equations, SingularConstraints
from mbsim.radau import RadauStepper
from mbsim.sensitivity import (Sensitivities, SensitivityParameters, SensitivityReplay,
                               column_sensitivities)

STATES_WORTH = 5.0
"""The states' own integration, and :data:`COLUMNS_WORTH` one parameter's output columns, in
parameters' worth of sensitivity replay, for the split of :func:`shares`. Fitted on the 90
km/h ride (``benchmarks/sensitivity.py``) on a 2-core AMD EPYC (AVX-512) where the ride takes
0.8-0.9 s: with 30 parameters a second share of 2 / 4 / 6 / 8 gave 5.01 / 4.62 / 4.60 / 4.70
times the ride (medians of five, interleaved); this gives 5. (On an earlier machine, where the
ride took 1.1-1.3 s, 2 was the best: the states there were worth 11 parameters.)"""
COLUMNS_WORTH = 0.5
SECOND_SHARE_MIN = 3
"""A second share smaller than this stays in the first: a share costs its replay's fixed part
(the stage states' terms, the projection, the per-step calls) again: the seven groups as
7 + 0 / 6 + 1 / 5 + 2 took 1.92 / 2.43 / 3.13 times the ride."""
RECORDS_PER_MESSAGE = 8
"""Records sent to the helper together. Through ``multiprocessing.Queue`` (before
:mod:`mbsim.channel`) a message cost about 0.2 ms of either process's CPU whatever its size
(1200 records of 200 kB: 0.26 s of the sender's and 0.20 s of the receiver's time one by one,
0.05 s and 0.03 s eight at a time). Through the channel, 1 / 4 / 8 / 16 records a message gave
1.91 / 2.13 / 2.15 / 2.60 times the ride for the seven groups and 5.63 / 5.19 / 5.02 / 5.58 for
30 parameters (medians of four in a noisy spell, 2026-12-25): eight kept."""
HELPER_MIN_BODIES = 5
"""Smaller models are not worth a process's start (a fork costs some 10 ms)."""
FAILURES = (RuntimeError, SingularConstraints, np.linalg.LinAlgError, FloatingPointError)
"""What stops a run (:func:`mbsim.integrate.simulate`) rather than raising out of it."""


class StepRecord(NamedTuple):
    """An accepted radau5 step as the sensitivities need it: its start ``t0`` (s), positions
    ``q0`` (n, 7), global velocities ``v0`` and accelerations ``a0`` (n, 6); the states'
    Jacobian ``(K_x, K_u)`` and factorisations ``((LU, pivots), B)`` of the real and the
    complex system and their ``h``, where they are new since the last record (else None; the
    factorisations' ``K_x`` is the Jacobian's), and whether that Jacobian is at this step
    start; the step size ``h`` (s) and stage increments ``w`` (3, n, 12); the projected end
    ``t1``, ``q1``, ``v1``."""

    t0: float
    q0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    jac_current: bool
    jac: tuple | None
    factors: tuple | None
    h: float
    w: np.ndarray
    t1: float
    q1: np.ndarray
    v1: np.ndarray


class RecordingRadauStepper(RadauStepper):
    """:class:`mbsim.radau.RadauStepper` that hands each accepted step to ``sink`` (a callable
    of a :class:`StepRecord`, called after the step; its failure fails the step)."""

    def __init__(self, eq: Equations, t0, y0, t_bound, sink, **options):
        super().__init__(eq, t0, y0, t_bound, **options)
        self._sink = sink
        self._sent_jac = self._sent_lu = None

    def _advance(self, h, w, iters):
        jac = None if self._jac is self._sent_jac else self._jac
        factors = None
        if self._lu is not self._sent_lu:            # K_x of the factors is the Jacobian's
            ((lu_r, piv_r), _, b_r), ((lu_c, piv_c), _, b_c) = self._lu, self._lu_c
            factors = ((lu_r, piv_r), b_r, (lu_c, piv_c), b_c, self._lu_h)
        self._sent_jac, self._sent_lu = self._jac, self._lu
        start = (self.t, self.q, self.v, self.a0, self._jac_current, jac, factors, h, w)
        super()._advance(h, w, iters)
        self._sink(StepRecord(*start, self.t, self.q, self.v))


def shares(k: int) -> list[slice]:
    """The split of k sensitivity parameters into the first share (the helper's, when there is
    one) and a second one in this process, of the size that gives both processes the same work
    when this one also integrates the states and forms every share's output columns
    (:data:`STATES_WORTH`, :data:`COLUMNS_WORTH`), or none where that share would be smaller
    than :data:`SECOND_SHARE_MIN` (up to 19 parameters: the seven groups replay as one; 30:
    25 + 5)."""
    second = int(np.floor(max(0.0, (1.0 - COLUMNS_WORTH) * k - STATES_WORTH) / 2 + 0.5))
    second = second if second >= SECOND_SHARE_MIN else 0
    return [slice(0, k - second)] + ([slice(k - second, k)] if second else [])


def helper_wanted(eq: Equations) -> bool:
    """Whether a run of ``eq`` replays its first share in a helper process (module docstring)."""
    setting = os.environ.get("MBSIM_SENSITIVITY_HELPER", "")
    if setting == "0" or "fork" not in multiprocessing.get_all_start_methods():
        return False
    if setting == "1":
        return True
    if multiprocessing.parent_process() is not None or threading.active_count() > 1:
        return False
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return cpus >= 2 and eq.n >= HELPER_MIN_BODIES


class SensitivityRun:
    """The sensitivities of one run (:func:`mbsim.integrate.simulate`) to ``params`` from
    ``(xi0, eta0)`` (k, n, 6; None: zero) at its start ``(t0, y0)``, at the output times
    ``t_out``, of the output ``columns`` (:func:`mbsim.sensitivity.column_sensitivities`, in
    batches of ``batch`` output states). Call it with each :class:`StepRecord`; then
    :meth:`finish`; :meth:`close` always.

    The output columns of every share are formed in this process, from the helper's
    sensitivities at the output times, which it sends batch by batch as it goes, and by the
    helper too once it has replayed every step (:meth:`finish`)."""

    def __init__(self, eq: Equations, params: SensitivityParameters, t0, y0, xi0, eta0, t_out,
                 rtol, atol, columns, batch: int):
        k, n = len(params.names), eq.n
        xi0 = np.zeros((k, n, 6)) if xi0 is None else np.asarray(xi0, dtype=float).reshape(k, n, 6)
        eta0 = np.zeros((k, n, 6)) if eta0 is None else np.asarray(eta0, dtype=float).reshape(k, n, 6)
        self.names = params.names
        self._columns, self._batch = columns, batch
        self._replays = [SensitivityReplay(eq, t0, y0, params.subset(rows), xi0[rows], eta0[rows], t_out,
                                           rtol=rtol, atol=atol) for rows in shares(k)]
        self._helper = _Helper(self._replays[0], columns, batch) if helper_wanted(eq) else None
        self._local = self._replays[1:] if self._helper else self._replays

    def __call__(self, step: StepRecord):
        if self._helper:
            self._helper.send(step)
        for replay in self._local:
            replay.advance(step)

    @property
    def failure(self) -> tuple[int | None, str] | None:
        """``(steps replayed, why)`` once the helper's share has failed (steps None: the helper
        died, its output times received say how far it came), else None."""
        return self._helper.failure if self._helper else None

    def finish(self, times, q, u, complete: bool):
        """The :class:`mbsim.sensitivity.Sensitivities` of the output columns at the run's
        output states ``q`` (m, n, 7), ``u`` (m, n, 6), or at the first of them the helper's
        share reached where it failed (its ``final`` only if the run is ``complete`` and
        nothing failed); the sensitivities' own counts (``nfev``, ``njev``, ``nlu``); and
        :attr:`failure`.

        Batch by batch from the first, this process forms the columns of every share as the
        helper's sensitivities come; the helper, once it has replayed every step, forms its
        share's from the last batch down until it meets the batches this process has taken."""
        m, helper = len(times), self._helper
        if helper:
            helper.send(("finish", times, q, u))
        shares = [r.rates for r in self._replays]
        parts = [{} for _ in shares]                 # per share: first output time → values
        names = None

        def form(share, rows, xi, eta):
            nonlocal names
            sens = column_sensitivities(shares[share], self._columns, times[rows], q[rows], u[rows], xi, eta)
            parts[share][rows.start] = sens.values
            names = sens.columns
        first = 1 if helper else 0                   # the shares this process replayed

        def form_local(rows):
            for share in range(first, len(shares)):
                form(share, rows, *self._replays[share].output_rows(rows))
        lo = 0
        while lo < m:
            rows = slice(lo, min(m, lo + self._batch))
            if helper:
                if helper.formed(lo):                # the helper has the rest of its share's
                    break
                got = helper.rows(lo)                # None: the helper stopped before these
                if got is None and lo == 0:          # (it died): its start is known here
                    got = self._replays[0].output_rows(slice(0, 1))
                elif got is None:
                    break
                helper.send(("taken", lo))
                rows = slice(lo, lo + got[0].shape[1])
                form(0, rows, *got)
            form_local(rows)
            lo = rows.stop
        counts = [_counts(r) for r in self._local]
        finals = [(r.xi, r.eta) for r in self._local]
        if helper:
            reached, final, helper_counts = helper.result()
            for start in range(lo, reached, self._batch):        # the batches the helper formed
                rows = slice(start, min(reached, start + self._batch))
                form_local(rows)
                formed = helper.formed(start)
                if formed is None:                   # the helper ended before it
                    form(0, rows, *helper.rows(start))
                else:
                    parts[0][start], names = formed
            counts.append(helper_counts)
            finals.insert(0, final)
        failure = self.failure
        values = np.concatenate([np.concatenate([part[start] for start in sorted(part)]) for part in parts],
                                axis=2)
        final = (tuple(np.concatenate([f[i] for f in finals]) for i in range(2))
                 if complete and failure is None and all(f is not None for f in finals) else None)
        total = {key: sum(c[key] for c in counts) for key in ("nfev", "njev", "nlu")}
        return Sensitivities(self.names, names, values, final), total, failure

    def close(self):
        if self._helper:
            self._helper.close()


def _counts(replay: SensitivityReplay) -> dict:
    return {"nfev": replay.nfev, "njev": replay.njev, "nlu": replay.nlu}


class _Helper:
    """A forked process replaying one share (:class:`mbsim.sensitivity.SensitivityReplay`):
    records go to it, and its sensitivities at the output times (a batch of ``batch`` at a time)
    come back, then the output columns of the batches it forms at the end
    (:meth:`SensitivityRun.finish`), through a pair of pipes (:mod:`mbsim.channel`: neither
    process waits for the other to send)."""

    def __init__(self, replay: SensitivityReplay, columns, batch: int):
        context = multiprocessing.get_context("fork")
        self._link, child = channel.pair()
        self._process = context.Process(target=_serve, args=(replay, child, columns, batch),
                                        daemon=True, name="mbsim-sensitivities")
        gc.freeze()            # until the helper ends, the collector leaves the shared pages alone
        try:
            with warnings.catch_warnings():  # Python ≥ 3.12 warns of any fork with threads (BLAS')
                warnings.simplefilter("ignore", DeprecationWarning)
                self._process.start()
        except BaseException:
            gc.unfreeze()
            self._link.close()
            child.close()
            raise
        self._link.keep()
        self.failure = None
        self._held = []                      # records not sent yet
        self._rows = {}                      # first output time → (ξ, η) of the batch from it
        self._formed = {}                    # first output time → (columns' values, names)
        self._replayed = None                # (output times reached, final (ξ, η) or None, counts)
        self._ended = False

    def send(self, message):
        """A :class:`StepRecord` (sent with the next ones, :data:`RECORDS_PER_MESSAGE` at a
        time), or a control message (sent at once, after the records held)."""
        if isinstance(message, StepRecord):
            self._held.append(message)
            if len(self._held) < RECORDS_PER_MESSAGE:
                return
            message = None
        if self._held:
            self._link.put(("steps", self._held))
            self._held = []
        if message is not None:
            self._link.put(message)
        self._drain()

    def _drain(self):
        """Take the replies that have come, without waiting."""
        try:
            replies = self._link.poll()
        except channel.Closed:
            replies = []
        for reply in replies:
            self._handle(reply)

    def _receive(self):
        """Wait for the next reply and take it; if the helper has ended, note how."""
        while True:
            try:
                reply = self._link.get(timeout=1.0)
            except channel.Closed:
                self._process.join(timeout=5.0)
                reply = None
            if reply is None:
                if self._process.is_alive():
                    continue
                if self._replayed is None:       # (after it, the columns it formed are extra)
                    self.failure = self.failure or (None, "the sensitivities' helper process ended "
                                                    f"unexpectedly (exit code {self._process.exitcode})")
                    self._replayed = (0, None, {"nfev": 0, "njev": 0, "nlu": 0})
                self._ended = True
                return
            self._handle(reply)
            return

    def _handle(self, reply):
        if reply[0] == "rows":
            self._rows[reply[1]] = reply[2:]
        elif reply[0] == "formed":
            self._formed[reply[1]] = reply[2:]
        elif reply[0] == "failed":
            self.failure = self.failure or reply[1:]
        elif reply[0] == "replayed":
            self._replayed = reply[1:]
        elif reply[0] == "end":
            self._ended = True
        elif reply[0] == "error":
            raise RuntimeError(f"the sensitivities' helper process failed:\n{reply[1]}")

    def rows(self, lo: int):
        """``(ξ, η)`` (k, m, n, 6) of the batch of output times from ``lo`` once it comes, or
        None if the helper ended without it."""
        while lo not in self._rows and self._replayed is None:
            self._receive()
        return self._rows.pop(lo, None)

    def formed(self, lo: int):
        """The helper's output columns of the batch from ``lo`` (values, names), if they came."""
        self._drain()
        return self._formed.get(lo)

    def result(self):
        """``(output times reached, final (ξ, η) or None, counts)`` once the helper has ended,
        after ``("finish", …)``; its batches' columns are then :meth:`formed`."""
        while not self._ended:
            self._receive()
        self._process.join()
        return self._replayed

    def close(self):
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        gc.unfreeze()
        self._link.close()


def _serve(replay: SensitivityReplay, link: channel.Link, columns, batch):
    """The helper process: replay each record and send the sensitivities of each full batch
    of output times; at ``("finish", times, q, u)`` those of the rest of them (as far as it
    came), then the output columns of its share from the last batch down until it reaches a
    batch the run's process has ``taken``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)        # the run's process stops it
    link.keep()
    failed = False
    sent = 0                                            # output times sent

    def send_rows(m, whole):
        nonlocal sent
        while sent < m and (whole or sent + batch <= m):
            rows = slice(sent, min(m, sent + batch))
            link.put(("rows", rows.start) + replay.output_rows(rows))
            sent = rows.stop
    parent = os.getppid()

    def received():
        while True:
            try:
                message = link.get(timeout=1.0)
            except channel.Closed:                      # the run's process is gone
                raise SystemExit(1) from None
            if message is not None:
                return message
            if os.getppid() != parent:
                raise SystemExit(1)
    try:
        while True:
            message = received()
            if message[0] == "steps":
                for step in message[1]:
                    if not failed:
                        try:
                            replay.advance(step)
                        except FAILURES as exc:
                            failed = True
                            link.put(("failed", replay.steps, str(exc) or type(exc).__name__))
                        send_rows(replay.rows_kept, whole=False)
                continue
            _, times, q, u = message
            reached = min(len(times), replay.rows_kept)
            send_rows(reached, whole=True)
            link.put(("replayed", reached, None if failed else (replay.xi, replay.eta), _counts(replay)))
            taken = -1
            for lo in reversed(range(0, reached, batch)):
                taken = max([taken] + [m[1] for m in link.poll()])
                if lo <= taken:
                    break
                rows = slice(lo, min(reached, lo + batch))
                sens = column_sensitivities(replay.rates, columns, times[rows], q[rows], u[rows],
                                            *replay.output_rows(rows))
                link.put(("formed", lo, sens.values, sens.columns))
            link.put(("end",))
            break
    except Exception:                                   # noqa: BLE001 - reported to the run
        link.put(("error", traceback.format_exc()))
    link.finish_sending()                               # everything written before the exit
