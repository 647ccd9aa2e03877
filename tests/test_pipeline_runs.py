"""Runs of the pipeline command against each other and against Ctrl-C: a second run on a folder in
use is refused in one line (the first is a real `pipeline run` process); Ctrl-C ends a run with
one line and status 130, keeps the earlier report and every cache entry completed so far, and
leaves no scratch folder behind."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline import stages
from pipeline.cache import CacheEntry
from pipeline.cli import main
from pipeline.lock import LOCK_NAME
from pipeline_files import study_file

ROOT = Path(__file__).resolve().parents[1]
EARLIER = "# the report of an earlier run\n"


def _interruptible() -> None:
    """In the child before it starts: Ctrl-C's default action, which a job started in the
    background by a non-interactive shell (``make test &``) would otherwise hand down ignored,
    so that the run would not see the SIGINT these tests send."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _complete_entries(out: Path, stage: str) -> list[Path]:
    """The complete entries of a stage in place (a sealed scratch folder, ``.tmp-…``, about to be
    renamed into place, is not one yet: an interruption then discards it)."""
    folder = out / "cache" / stage
    return ([p for p in folder.iterdir() if not p.name.startswith(".") and CacheEntry(p).is_complete()]
            if folder.is_dir() else [])


def _scratch_folders(out: Path) -> list[Path]:
    return [p for p in (out / "cache").glob("*/.*")] if (out / "cache").is_dir() else []


@pytest.mark.e2e
def test_second_run_on_a_folder_in_use_is_refused_and_ctrl_c_keeps_results(tmp_path, capsys):
    config = study_file(tmp_path)
    out = tmp_path / "results"
    out.mkdir()
    (out / "report.md").write_text(EARLIER)
    stderr = tmp_path / "stderr.txt"
    with open(stderr, "w") as err_file:
        first = subprocess.Popen([sys.executable, "-m", "pipeline", "run", str(config), "--out",
                                  str(out), "--quick", "--jobs", "2"], cwd=ROOT, stderr=err_file,
                                 stdout=subprocess.DEVNULL, start_new_session=True,
                                 preexec_fn=_interruptible)
    try:
        lock = out / LOCK_NAME
        while not (lock.is_file() and lock.read_text().startswith("pid")):   # it holds the folder
            assert first.poll() is None, stderr.read_text()
            time.sleep(0.1)
        assert main(["run", str(config), "--out", str(out), "--quick"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "folder in use by another pipeline run" in err
        assert f"pid {first.pid}" in err
        while not _complete_entries(out, "fe"):          # some work done, then Ctrl-C
            assert first.poll() is None, stderr.read_text()
            time.sleep(0.1)
        os.killpg(first.pid, signal.SIGINT)
        assert first.wait(timeout=60) == 130
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    lines = [line for line in stderr.read_text().splitlines() if "|" not in line and line.strip()]
    assert lines[-1] == "pipeline: interrupted; results written before the interruption are intact"
    assert "Traceback" not in "\n".join(lines)
    assert (out / "report.md").read_text() == EARLIER
    assert _complete_entries(out, "fe") and not _scratch_folders(out)


def test_ctrl_c_while_the_workers_start_is_one_line(tmp_path):
    """Ctrl-C as soon as the run holds its folder: the workers' fork server is then still
    importing the tasks' modules (about 2 s), and must not print a traceback of its own."""
    config = study_file(tmp_path)
    out = tmp_path / "results"
    first = subprocess.Popen([sys.executable, "-m", "pipeline", "run", str(config), "--out",
                              str(out), "--quick", "--jobs", "2"], cwd=ROOT, stderr=subprocess.PIPE,
                             stdout=subprocess.DEVNULL, start_new_session=True, text=True,
                             preexec_fn=_interruptible)
    try:
        while not (out / "cache" / "fe").is_dir():           # the first stage is starting
            assert first.poll() is None
            time.sleep(0.02)
        time.sleep(0.3)
        os.killpg(first.pid, signal.SIGINT)
        _, err = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    lines = [line for line in err.splitlines() if "|" not in line and line.strip()]
    assert first.returncode == 130
    assert lines == ["pipeline: interrupted; results written before the interruption are intact"], err


def test_interrupted_stage_keeps_the_tasks_completed_before(tmp_path, monkeypatch, capsys):
    """Ctrl-C during the third FE case (in-process, --jobs 1): the first two are in the cache."""
    calls = []
    fe_case = stages.fe_case

    def interrupted_third(**kwargs):
        calls.append(kwargs["case"])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return fe_case(**kwargs)

    monkeypatch.setattr(stages, "fe_case", interrupted_third)
    config = study_file(tmp_path)
    out = tmp_path / "results"
    out.mkdir()
    (out / "report.md").write_text(EARLIER)
    assert main(["run", str(config), "--out", str(out), "--quick", "--jobs", "1"]) == 130
    assert capsys.readouterr().err.splitlines()[-1].startswith("pipeline: interrupted;")
    assert (out / "report.md").read_text() == EARLIER
    entries = _complete_entries(out, "fe")
    assert len(entries) == 2 and not _scratch_folders(out)
    cases = {json.loads((e / "manifest.json").read_text())["metadata"]["inputs"]["case"]
             for e in entries}
    assert cases == set(calls[:2])


def test_file_system_error_is_one_line(tmp_path, capsys):
    config = study_file(tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", str(config), "--out", str(blocker / "results")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file, not a folder" in err
