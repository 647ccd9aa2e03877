"""LU factorisation and solves for the integrators' iteration matrices, from SciPy's LAPACK
wrappers.

The integrators need only ``?getrf`` and ``?getrs`` (the compiled kernels do the triangular
solves of one right-hand side; :func:`getrs` those of many at once), and the sensitivities'
compiled stage iteration calls ``dgetrs``, ``zgetrs`` and BLAS's ``dgemm`` itself, through
their addresses (:func:`addresses`, :mod:`mbsim.kernels.foreign`). Importing
``scipy.linalg`` for it costs 0.2–0.3 s of every command's start-up on this machine (its array-API
layer imports ``numpy.f2py``, ``numpy.ma``, ``numpy.testing`` and ``numpy.random``), more than a
short simulation. So :func:`getrf` loads SciPy's Fortran LAPACK extension module
(``scipy.linalg._flapack``, the one ``scipy.linalg.lapack`` re-exports) on its own, under its
own name (and its BLAS extension ``_fblas`` likewise), and falls back to ``scipy.linalg.lapack``
(``scipy.linalg.blas``) wherever that extension is not where SciPy keeps it. Later imports of
``scipy.linalg`` reuse the same modules.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import numpy as np

_modules: dict[str, object] = {}
_addresses = None


def load() -> None:
    """Load SciPy's LAPACK and BLAS extensions now (and with them SciPy's own OpenBLAS, a
    library apart from NumPy's), so that a thread limit set next covers it too
    (:func:`mbsim.threads.blas_single_thread`)."""
    _flapack()
    _fblas()


def _flapack():
    """SciPy's ``_flapack`` extension module, loaded without ``scipy.linalg``'s package import
    (or through it, if the extension cannot be found on its own)."""
    return _extension("_flapack", "scipy.linalg.lapack")


def _fblas():
    """SciPy's ``_fblas`` extension module, loaded as :func:`_flapack` is."""
    return _extension("_fblas", "scipy.linalg.blas")


def _extension(name: str, public: str):
    if name not in _modules:
        full = "scipy.linalg." + name
        _modules[name] = sys.modules.get(full) or _load_alone(name) or importlib.import_module(public)
    return _modules[name]


def _load_alone(name: str):
    """The extension ``scipy.linalg.<name>`` loaded from its file on its own, or None."""
    package = importlib.util.find_spec("scipy")         # finds the package without importing it
    origin = package.origin if package else None
    full = "scipy.linalg." + name
    for suffix in importlib.machinery.EXTENSION_SUFFIXES if origin else ():
        path = Path(origin).parent / "linalg" / (name + suffix)
        if path.is_file():
            loader = importlib.machinery.ExtensionFileLoader(full, str(path))
            spec = importlib.util.spec_from_file_location(full, path, loader=loader)
            module = importlib.util.module_from_spec(spec)
            loader.exec_module(module)
            sys.modules[full] = module
            return module
    return None


def addresses() -> np.ndarray:
    """The entry addresses of ``dgetrs``, ``zgetrs`` (LAPACK) and ``dgemm`` (BLAS) behind SciPy's
    wrappers, in that order (int64 (3,)), for compiled kernels that call them
    (:mod:`mbsim.kernels.foreign`): the Fortran-convention routines (every argument by address,
    32-bit integers, ``ipiv`` 1-based) that the wrappers themselves call."""
    global _addresses
    if _addresses is None:
        pointer = ctypes.pythonapi.PyCapsule_GetPointer
        pointer.restype, pointer.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
        routines = (_flapack().dgetrs, _flapack().zgetrs, _fblas().dgemm)
        _addresses = np.array([pointer(r._cpointer, None) for r in routines], dtype=np.int64)
    return _addresses


def getrf(matrix):
    """``(lu, piv, info)`` of the square ``matrix`` (float64 or complex128; overwritten when in
    Fortran order, else first copied into it: 79 against 137 µs for a complex 78 × 78 here):
    LAPACK's ``dgetrf``/``zgetrf`` (row interchanges ``piv``, 0-based, int32; ``lu`` in Fortran
    order; ``info > 0`` for a zero pivot)."""
    module = _flapack()
    factor = module.zgetrf if matrix.dtype.kind == "c" else module.dgetrf
    return factor(matrix, overwrite_a=True)


def getrs(lu, piv, b):
    """``A⁻¹ b`` for ``A`` factored by :func:`getrf` and ``b`` (m,) or (m, k) of ``lu``'s type
    (LAPACK's ``dgetrs``/``zgetrs``, all right-hand sides in one call)."""
    module = _flapack()
    solve = module.zgetrs if lu.dtype.kind == "c" else module.dgetrs
    return solve(lu, piv, b)[0]
