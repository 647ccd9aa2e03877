"""bushride.figures: figures drawn by a forked process arrive whole; failures come back."""

import os
import sys

import pytest

from bushride.figures import FigureError, FigureProcess


def _write(path, text):
    with open(path, "w") as f:
        f.write(text)


def _write_with_pid(path, text):
    _write(path, f"{text} from {os.getpid()}")


def _fail(path):
    raise ValueError(f"cannot draw {path.name}")


def test_figures_are_drawn_by_forked_drawers_and_waited_for(tmp_path):
    """Every figure sent is drawn whole by the time the context ends (by drawers forked from
    the child on Linux, two at a time: in any order)."""
    with FigureProcess() as figures:
        for k in range(3):
            figures.draw(_write_with_pid, tmp_path / f"f{k}.txt", f"figure {k}")
    texts = [(tmp_path / f"f{k}.txt").read_text() for k in range(3)]
    assert [t.split(" from ")[0] for t in texts] == ["figure 0", "figure 1", "figure 2"]
    if sys.platform.startswith("linux"):                  # drawn by forked processes
        assert {t.split(" from ")[1] for t in texts} != {str(os.getpid())}


def test_a_failing_figure_is_reported_with_its_function(tmp_path):
    figures = FigureProcess()
    figures.draw(_fail, tmp_path / "bad.png")
    figures.draw(_write, tmp_path / "good.txt", "drawn after the failure")
    with pytest.raises(FigureError, match="_fail: cannot draw bad.png"):
        figures.finish()
    assert (tmp_path / "good.txt").read_text() == "drawn after the failure"


def test_a_file_system_error_comes_back_as_oserror_naming_the_path(tmp_path):
    figures = FigureProcess()
    figures.draw(_write, tmp_path / "missing" / "f.txt", "x")
    with pytest.raises(OSError) as info:
        figures.finish()
    assert info.value.filename == str(tmp_path / "missing" / "f.txt")


def test_leaving_with_an_error_still_finishes_the_figures_sent(tmp_path):
    with pytest.raises(KeyError):
        with FigureProcess() as figures:
            figures.draw(_write, tmp_path / "kept.txt", "whole")
            raise KeyError("the command failed")
    assert (tmp_path / "kept.txt").read_text() == "whole"


def _wait_for(flag, path):
    import time
    while not flag.exists():
        time.sleep(0.01)
    _write(path, "released")


def _size(path, data):
    _write(path, str(len(data)))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="figures drawn in-process")
def test_sending_a_large_figure_does_not_wait_for_the_busy_child(tmp_path):
    """The child is held inside its first figure until the flag exists; sending 8 MB of
    arguments must return meanwhile (through a pipe it would block once 64 KiB are queued)."""
    import threading
    flag = tmp_path / "flag"
    figures = FigureProcess()
    figures.draw(_wait_for, flag, tmp_path / "first.txt")
    sender = threading.Thread(target=figures.draw, args=(_size, tmp_path / "big.txt", b"x" * 8_000_000))
    sender.start()
    sender.join(timeout=20.0)
    returned = not sender.is_alive()
    flag.touch()
    sender.join()
    figures.finish()
    assert returned
    assert (tmp_path / "first.txt").read_text() == "released"
    assert (tmp_path / "big.txt").read_text() == "8000000"


_PREPARED_BY: list = []


def prepare_marker():
    """A PRELOAD function: leaves the child's pid for the drawers it forks."""
    _PREPARED_BY.append(os.getpid())


def _write_prepared(path):
    _write(path, f"prepared by {_PREPARED_BY}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="figures drawn in-process")
def test_a_preload_function_runs_once_in_the_child_and_its_drawers_inherit_it(tmp_path):
    with FigureProcess(("numpy", f"{__name__}:prepare_marker")) as figures:
        figures.draw(_write_prepared, tmp_path / "a.txt")
        figures.draw(_write_prepared, tmp_path / "b.txt")
    texts = {(tmp_path / n).read_text() for n in ("a.txt", "b.txt")}
    assert len(texts) == 1                               # one child prepared for both drawers
    child = int(texts.pop().removeprefix("prepared by [").removesuffix("]"))
    assert child != os.getpid() and _PREPARED_BY == []


def test_a_prepared_ride_figure_has_the_pixels_of_a_new_one(tmp_path):
    """``prepare_stacked`` makes the figure and its ticks before the data: the PNG must be the
    same bytes as the one drawn from scratch (ticks made ahead and not needed are not drawn)."""
    import numpy as np

    from mbsim.vehicle import output
    t = np.linspace(0.0, 4.8, 2401)
    columns = {"time": t, "chassis.z": 0.3 + 0.02 * np.sin(9.0 * t),
               "chassis.az": 3.0 * np.sin(40.0 * t) * np.exp(-t), "chassis.roll_acc": 20.0 * np.cos(31.0 * t),
               **{f"RB1_{side}.{c}": 1e-3 * np.sin(k * t) for k, (side, c) in enumerate(
                   ((s, c) for s in ("left", "right") for c in ("radial", "axial", "angle")), 1)}}
    summary = {"vehicle": "car", "road": "road", "joints": "bushing", "speed_kmh": 90.0}
    for plot in (output.plot_ride, output.plot_rb1):
        plot(tmp_path / "new.png", columns, summary)
        output.prepare_stacked()
        plot(tmp_path / "prepared.png", columns, summary)
        assert not output._PREPARED                      # the prepared figure was used
        assert (tmp_path / "prepared.png").read_bytes() == (tmp_path / "new.png").read_bytes()
