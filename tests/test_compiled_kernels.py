"""The kernels' two modes (mbsim/kernels/compiled.py): the ahead-of-time extension is used only
when it was built from the sources on disk, every entry's arguments are checked against its
signature in the test suite (that a simulation then never imports numba: tests/test_mbsim_cli.py)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mbsim.kernels import compiled

ROOT = Path(__file__).resolve().parents[1]


def _probe(code: str, **env) -> str:
    """The last line printed by ``code`` in a fresh interpreter with the environment ``env``."""
    environ = {k: v for k, v in os.environ.items() if not k.startswith("MBSIM_KERNELS")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env=dict(environ, **env), cwd=ROOT)
    return done.stdout.strip().splitlines()[-1]


def test_an_extension_built_from_other_sources_is_not_used(monkeypatch):
    pytest.importorskip("mbsim.kernels._aot", reason="the kernels were not compiled ahead of time")
    assert compiled._extension() is not None
    monkeypatch.setattr(compiled, "source_digest", lambda: -1)        # the sources were edited
    assert compiled._extension() is None
    monkeypatch.undo()
    monkeypatch.setenv("MBSIM_KERNELS", "jit")
    assert compiled._extension() is None


def test_the_digest_follows_every_kernel_source(tmp_path, monkeypatch):
    before = compiled.source_digest()
    copy = tmp_path / "mbsim"
    for module in compiled.KERNEL_MODULES:
        target = copy.joinpath(*module.split(".")[1:]).with_suffix(".py")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(compiled.module_path(module).read_bytes())
    monkeypatch.setattr(compiled, "_PACKAGE", copy)
    assert compiled.source_digest() == before
    edited = copy / "schur.py"
    edited.write_text(edited.read_text() + "\n")
    assert compiled.source_digest() != before


def test_a_checked_entry_refuses_arguments_that_do_not_fit_its_signature():
    calls = []
    kernel = compiled._checked(lambda *a: calls.append(a) or 7, "i8(f8[:, ::1], i8[::1], f8, b1)", "k")
    a, idx = np.zeros((2, 3)), np.zeros(4, dtype=np.int64)
    assert kernel(a, idx, 1.5, True) == 7 and kernel(a, idx, 2, False) == 7
    bad = [((a.astype(np.float32), idx, 1.0, True), "argument 0: float32[2-d] given"),
           ((a[:, ::2], idx, 1.0, True), "argument 0: a C-contiguous array is declared"),
           ((a, idx.astype(np.int32), 1.0, True), "argument 1: int32[1-d] given"),
           ((a, idx[None], 1.0, True), "argument 1: int64[2-d] given"),
           ((a, idx, "1.0", True), "argument 2: str given"),
           ((a, idx, True, True), "argument 2: bool given"),
           ((a, idx, 1.0, 1), "argument 3: int given for a bool"),
           ((a.tolist(), idx, 1.0, True), "argument 0: list given for an array"),
           ((a, idx, 1.0), "3 arguments, declared 4")]
    for args, message in bad:
        with pytest.raises(TypeError, match="kernel k: " + message.replace("[", r"\[")):
            kernel(*args)
    assert len(calls) == 2                      # nothing wrong reached the kernel


def test_a_tuple_argument_is_checked_element_by_element():
    kernel = compiled._checked(lambda *a: None, "void(Tuple((f8[::1], i8[::1])))", "t")
    kernel((np.zeros(2), np.zeros(2, dtype=np.int64)))
    with pytest.raises(TypeError, match="in the tuple: float64"):
        kernel((np.zeros(2), np.zeros(2)))


def test_every_entry_of_the_sources_is_in_the_extension():
    pytest.importorskip("mbsim.kernels._aot", reason="the kernels were not compiled ahead of time")
    from mbsim.kernels import _aot
    names = _probe("import importlib\nfrom mbsim.kernels import compiled\n"
                   "[importlib.import_module(m) for m in compiled.KERNEL_MODULES]\n"
                   "print(*sorted(n for n, _, _ in compiled.REGISTRY))", MBSIM_KERNELS="jit").split()
    assert len(names) >= 28
    assert [n for n in names if not callable(getattr(_aot, n, None))] == []


def test_jit_is_chosen_by_the_environment():
    assert _probe("from mbsim.kernels.compiled import mode\nprint(mode())", MBSIM_KERNELS="jit") == "jit"
