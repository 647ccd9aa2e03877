"""What the three command lines (fecharac, mbsim, pipeline) share: argument parsing that fails in
one line, bounded number options, output-path checks made before any work, and one exit policy.

Exit status: 0 success; 1 a computation failed (what was done is kept and said); 2 bad input
(one line ``PROG: error: ...`` naming the file or option, the key and the value; nothing written);
130 interrupted (Ctrl-C: one line; earlier results intact, since every result is written
atomically).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

from bushride.schema import InputError

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class ArgumentParser(argparse.ArgumentParser):
    """An argparse parser whose errors are an :class:`InputError` (one line, exit status 2)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        command = self.prog.partition(" ")[2]          # "tool sub" -> "sub"; the tool is named by run()
        raise InputError(f"{command}: {message}" if command else message)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help that shows a default only where there is one (never "(default: None)"), and keeps
    the layout of descriptions and examples as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "%(default)" in text or action.required or action.default in (None, False, argparse.SUPPRESS):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)"
        return text


def bounded(kind: type, *, gt: float | None = None, ge: float | None = None,
            le: float | None = None, unit: str = "") -> Callable[[str], float | int]:
    """An argparse ``type=`` that parses a finite ``kind`` (float or int) within the bounds."""
    unit_text = f" {unit}" if unit else ""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
        for limit, ok, sym in ((gt, lambda v, b: v > b, ">"), (ge, lambda v, b: v >= b, ">="),
                               (le, lambda v, b: v <= b, "<=")):
            if limit is not None and not ok(value, limit):
                raise argparse.ArgumentTypeError(f"{text!r} must be {sym} {limit:g}{unit_text}")
        return value

    parse.__name__ = kind.__name__
    return parse


def _writable_ancestor(path: Path, option: str) -> None:
    """The first existing ancestor of ``path`` must be a writable folder."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{option}: {path}: {parent} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"{option}: {path}: folder {parent} is not writable")
            return


def output_file(path: str | os.PathLike, option: str) -> Path:
    """Check, before any work, that ``path`` can be written as a file; return it."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option}: {path} is a folder; a file is wanted")
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"{option}: {path} is not writable")
    _writable_ancestor(path, option)
    return path


def output_folder(path: str | os.PathLike, option: str) -> Path:
    """Check, before any work, that ``path`` can be written as a folder; return it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option}: {path} is a file; a folder is wanted")
    if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{option}: folder {path} is not writable")
    _writable_ancestor(path, option)
    return path


def distinct_outputs(outputs: dict[str, Path]) -> None:
    """Refuse two outputs that would overwrite each other (``what → path``)."""
    seen: dict[Path, str] = {}
    for what, path in outputs.items():
        key = Path(os.path.abspath(path))
        if key in seen:
            raise InputError(f"{what} and {seen[key]} would both be written to {path}; "
                             f"give another name")
        seen[key] = what


def run(prog: str, body: Callable[[], int], errors: tuple[type[BaseException], ...] = ()) -> int:
    """Run a command's body under the exit policy above; return the exit status.

    ``errors`` are further exception types that mean bad input (their first line is printed).
    File-system errors never show a traceback: they are reported with the path involved.
    """
    try:
        return body()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; results written before the interruption are intact",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except (InputError, *errors) as exc:
        print(f"{prog}: error: {_first_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_INPUT


def exit_process(status: int) -> None:
    """End a command-line process with ``status`` without the interpreter's teardown.

    Tearing down the interpreter after a command (finalising every module of numpy, numba,
    scipy and matplotlib, and collecting their objects) takes about 0.1 s that the user waits
    for and that does nothing: every result has been written atomically and closed by then, and
    the commands start no processes or threads that outlive them. Standard output and error are
    flushed first (a closed pipe is not an error here); atexit handlers do not run.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)


def _first_line(exc: BaseException) -> str:
    text = str(exc)
    return text.splitlines()[0] if text else type(exc).__name__
