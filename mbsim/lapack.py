"""LU factorisation and solves for the integrators' iteration matrices, from SciPy's LAPACK
wrappers.

The integrators need only ``?getrf`` and ``?getrs`` (the compiled kernels do the triangular
solves of one right-hand side; :func:`getrs` those of many at once). Importing
``scipy.linalg`` for it costs 0.2–0.3 s of every command's start-up on this machine (its array-API
layer imports ``numpy.f2py``, ``numpy.ma``, ``numpy.testing`` and ``numpy.random``), more than a
short simulation. So :func:`getrf` loads SciPy's Fortran LAPACK extension module
(``scipy.linalg._flapack``, the one ``scipy.linalg.lapack`` re-exports) on its own, under its
own name, and falls back to ``scipy.linalg.lapack`` wherever that extension is not where SciPy
keeps it. Later imports of ``scipy.linalg`` reuse the same module.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

_NAME = "scipy.linalg._flapack"
_module = None


def _flapack():
    """SciPy's ``_flapack`` extension module, loaded without ``scipy.linalg``'s package import
    (or through it, if the extension cannot be found on its own)."""
    global _module
    if _module is None:
        _module = sys.modules.get(_NAME) or _load_alone()
    return _module


def _load_alone():
    package = importlib.util.find_spec("scipy")         # finds the package without importing it
    origin = package.origin if package else None
    for suffix in importlib.machinery.EXTENSION_SUFFIXES if origin else ():
        path = Path(origin).parent / "linalg" / ("_flapack" + suffix)
        if path.is_file():
            loader = importlib.machinery.ExtensionFileLoader(_NAME, str(path))
            spec = importlib.util.spec_from_file_location(_NAME, path, loader=loader)
            module = importlib.util.module_from_spec(spec)
            loader.exec_module(module)
            sys.modules[_NAME] = module
            return module
    from scipy.linalg import lapack                      # the public way, slower to import
    return lapack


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
