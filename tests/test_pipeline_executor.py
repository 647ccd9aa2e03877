"""Task runner: local processes give the same outcomes as in-process, failures are isolated."""

import json
import os

from pipeline.executor import Task, close_workers, run_tasks


def tasks():
    good = [Task(f"t{k}", json.dumps, {"obj": {"k": k}, "sort_keys": True}) for k in range(4)]
    bad = Task("bad", json.dumps, {"obj": object()})
    return good[:2] + [bad] + good[2:]


def test_parallel_equals_serial_and_failure_is_isolated():
    serial = run_tasks(tasks(), jobs=1)
    parallel = run_tasks(tasks(), jobs=2)
    assert [o.value for o in serial] == [o.value for o in parallel]
    assert [o.label for o in parallel] == ["t0", "t1", "bad", "t2", "t3"]
    failed = [o for o in parallel if not o.ok]
    assert len(failed) == 1 and failed[0].label == "bad" and "TypeError" in failed[0].error
    assert parallel[3].value == '{"k": 2}'


def _worker_pids() -> set:
    return {o.value for o in run_tasks([Task(f"p{k}", os.getpid, {}) for k in range(6)], jobs=2)}


def test_the_workers_of_one_stage_serve_the_next_until_closed():
    """Three stages of two-worker tasks run on at most two processes in all (a pool per stage
    would need at least three: the second worker may start after the first has served a whole
    stage of quick tasks); after closing, new processes serve."""
    close_workers()
    stages = [_worker_pids() for _ in range(3)]
    kept = set().union(*stages)
    assert 1 <= len(kept) <= 2 and os.getpid() not in kept
    close_workers()
    assert _worker_pids().isdisjoint(kept)
