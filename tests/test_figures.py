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


def test_figures_are_drawn_in_order_and_waited_for(tmp_path):
    with FigureProcess() as figures:
        for k in range(3):
            figures.draw(_write_with_pid, tmp_path / f"f{k}.txt", f"figure {k}")
    texts = [(tmp_path / f"f{k}.txt").read_text() for k in range(3)]
    assert [t.split(" from ")[0] for t in texts] == ["figure 0", "figure 1", "figure 2"]
    if sys.platform.startswith("linux"):                  # drawn by the forked child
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
