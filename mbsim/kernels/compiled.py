"""How mbsim's kernels are compiled: ahead of time into one extension module, or just in time.

Every compiled function of mbsim is written once, in numba's nopython subset, and declared with
:func:`entry` (a kernel called from Python, with its one numba signature) or :func:`inner` (a
helper called only from other kernels). They run in one of two modes, chosen once at import:

* **ahead of time** (AOT, the default wherever it was built): ``python -m mbsim.kernels.build``
  (run by ``make``) compiles every entry with numba's AOT compiler into the extension module
  ``mbsim.kernels._aot``, which also records a digest of the kernel sources
  (:func:`source_digest`). When that digest matches the sources on disk, each entry *is* the
  extension's function and numba is never imported: a command starts without numba's import
  (about 0.3 s here) or the loading of its cached kernels (0.2–0.4 s for the first, 5–30 ms
  for each other). :func:`inner` helpers stay plain Python functions, since their code lives
  inside the entries that call them.
* **just in time** (JIT): ``numba.njit(cache=True, nogil=True)`` on first call, as before. Used
  when the extension is absent (no C compiler when it was to be built), was built from other
  sources (edited since the last build), or ``MBSIM_KERNELS=jit`` is set. Results are the same
  to round-off: same source, same compiler, host CPU in both.

The extension's functions do not check their arguments' types; every call site passes exactly
the declared ones (C-contiguous float64 or int64 arrays of the stated rank, float scalars, …).
With ``MBSIM_KERNELS_CHECK=1`` (the test suite sets it) every entry checks its arguments against
its signature, the first time it sees each combination of argument types, and raises
``TypeError`` naming the entry and argument on a mismatch.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

JIT = dict(cache=True, nogil=True)
"""Options of every just-in-time compiled function (no fastmath: results equal to round-off)."""

KERNEL_MODULES = (
    "mbsim.kernels.vec3", "mbsim.kernels.foreign", "mbsim.kernels.newton", "mbsim.rotations",
    "mbsim.step_frames", "mbsim.laws", "mbsim.curves", "mbsim.forces", "mbsim.joints.primitives",
    "mbsim.dynamics", "mbsim.bushings", "mbsim.schur", "mbsim.vehicle.road", "mbsim.vehicle.crg",
    "mbsim.vehicle.tire", "mbsim.vehicle.elements", "mbsim.kernels.fused",
)
"""The modules that define kernels: their sources (and this module's) make the digest."""

_PACKAGE = Path(__file__).resolve().parents[1]


def source_digest() -> int:
    """A 60-bit digest of this module and every module of :data:`KERNEL_MODULES` as they are on
    disk (any edit changes it, so a stale extension is never used)."""
    h = hashlib.sha256()
    for path in [Path(__file__).resolve()] + [module_path(m) for m in KERNEL_MODULES]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return int(h.hexdigest()[:15], 16)


def module_path(module: str) -> Path:
    """The source file of ``module`` (one of :data:`KERNEL_MODULES`), without importing it."""
    return _PACKAGE.joinpath(*module.split(".")[1:]).with_suffix(".py")


def export_name(module: str, name: str) -> str:
    """The extension's name for kernel ``name`` of ``module``: ``step_frames___compose``."""
    return module.removeprefix("mbsim.").replace(".", "_") + "__" + name


def _extension():
    """The built extension module if it matches the sources and JIT is not asked for, else None."""
    if os.environ.get("MBSIM_KERNELS", "auto").strip().lower() == "jit":
        return None
    try:
        from mbsim.kernels import _aot
    except ImportError:
        return None
    return _aot if _aot.source_digest() == source_digest() else None


EXTENSION = _extension()
"""The extension module in use (AOT mode), or None (JIT mode)."""

CHECK = os.environ.get("MBSIM_KERNELS_CHECK", "") not in ("", "0")

REGISTRY: list[tuple[str, str, object]] = []
"""JIT mode: ``(export name, signature, dispatcher)`` of every entry imported so far (what
:mod:`mbsim.kernels.build` compiles)."""


def mode() -> str:
    """``"aot"`` or ``"jit"``."""
    return "jit" if EXTENSION is None else "aot"


def _njit(**options):
    from numba import njit
    return njit(**JIT, **options)


def inner(function=None, **options):
    """Declare a helper called only from other kernels (``@inner`` or ``@inner(inline="always")``):
    numba-compiled in JIT mode; in AOT mode the plain Python function."""
    def declare(f):
        return f if EXTENSION is not None else _njit(**options)(f)
    return declare if function is None else declare(function)


def entry(signature: str):
    """Declare a kernel called from Python, with its numba ``signature`` (e.g.
    ``"void(f8[:, ::1], i8[::1])"``): the extension's function in AOT mode (argument-checked
    if :data:`CHECK`), a ``numba.njit`` dispatcher in JIT mode."""
    def declare(f):
        name = export_name(f.__module__, f.__name__)
        if EXTENSION is not None:
            compiled = getattr(EXTENSION, name)
            return _checked(compiled, signature, name) if CHECK else compiled
        dispatcher = _njit()(f)
        REGISTRY.append((name, signature, dispatcher))
        return dispatcher
    return declare


def _key(value):
    """What decides whether an argument fits a signature: array dtype, rank and contiguity."""
    if hasattr(value, "dtype") and hasattr(value, "flags"):
        return (value.dtype.str, value.ndim, value.flags.c_contiguous, value.flags.f_contiguous)
    if isinstance(value, tuple):
        return tuple(_key(v) for v in value)
    return type(value)


def _checked(function, signature: str, name: str):
    """``function`` behind a check of its arguments against ``signature`` (once per new
    combination of argument types)."""
    seen = set()
    parsed = []

    def call(*args):
        key = tuple(_key(a) for a in args)
        if key not in seen:
            if not parsed:
                from numba.core import sigutils
                parsed.append(sigutils.normalize_signature(signature)[0])
            declared = parsed[0]
            if len(args) != len(declared):
                raise TypeError(f"kernel {name}: {len(args)} arguments, declared {len(declared)}")
            for k, (want, value) in enumerate(zip(declared, args)):
                problem = _mismatch(want, value)
                if problem:
                    raise TypeError(f"kernel {name}: argument {k}: {problem} (declared {want})")
            seen.add(key)
        return function(*args)
    call.__name__ = name
    return call


def _mismatch(want, value) -> str | None:
    """Why ``value`` does not fit the numba type ``want`` (None if it does)."""
    import numpy as np
    from numba.core import types
    from numba.np.numpy_support import as_dtype

    if isinstance(want, types.Array):
        if not isinstance(value, np.ndarray):
            return f"{type(value).__name__} given for an array"
        if value.dtype != as_dtype(want.dtype) or value.ndim != want.ndim:
            return f"{value.dtype}[{value.ndim}-d] given"
        if want.layout == "C" and not value.flags.c_contiguous:
            return "a C-contiguous array is declared"
        if want.layout == "F" and not value.flags.f_contiguous:
            return "a Fortran-contiguous array is declared"
        return None
    if isinstance(want, types.BaseTuple):
        if not isinstance(value, tuple) or len(value) != len(want):
            return f"{type(value).__name__} given for a tuple of {len(want)}"
        for w, v in zip(want, value):
            problem = _mismatch(w, v)
            if problem:
                return "in the tuple: " + problem
        return None
    if isinstance(value, (bool, np.bool_)):
        return None if isinstance(want, types.Boolean) else "bool given"
    if isinstance(want, types.Boolean):
        return f"{type(value).__name__} given for a bool"
    if isinstance(want, types.Integer):
        return None if isinstance(value, (int, np.integer)) else f"{type(value).__name__} given"
    if isinstance(want, (types.Float, types.Complex)):
        ok = (int, float, np.integer, np.floating) + ((complex, np.complexfloating)
                                                      if isinstance(want, types.Complex) else ())
        return None if isinstance(value, ok) else f"{type(value).__name__} given"
    return None
