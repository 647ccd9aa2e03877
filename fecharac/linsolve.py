r"""Sparse direct factorisation of the condensed free–free tangent ``K_ff``.

``K_ff`` of the condensed mixed u–p–J̄ formulation is symmetric (‖K − Kᵀ‖/‖K‖ ~ 1e-16,
measured) and, away from instabilities, positive definite. :func:`factorise` returns
``b ↦ K_ff⁻¹ b``:

* with ``pypardiso`` installed (MKL PARDISO, a dependency on x86-64): a symmetric-indefinite
  LDLᵀ (``mtype = −2``, Bunch–Kaufman pivoting, METIS nested-dissection ordering) of the upper
  triangle. On the issue §6 bushing its factor holds 0.5, 0.5 and 0.35 times the entries of
  SuperLU's below, and it factorises 2.7, 4.8 and 15 times faster at 1404, 4563 and 10 200
  hexahedra (benchmarks/fe_bushing.py);
* otherwise, or if PARDISO fails: SuperLU (``scipy.sparse.linalg.splu``) in its symmetric mode
  (diagonal pivots, minimum-degree ordering of ``K + Kᵀ``), the fastest of SciPy's options on
  these matrices (COLAMD and reverse Cuthill–McKee fill 2.7 and 1.9 times more at 10 200
  hexahedra).

A factor that cannot be computed, or (PARDISO) has pivots below 1e-8 ‖K_ff‖, raises
:class:`SingularTangent`.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:
    import pypardiso
except ImportError:                     # not installed, or MKL not loadable here
    pypardiso = None


class SingularTangent(RuntimeError):
    """The tangent could not be factorised (a zero pivot, or the solver failed)."""


def backend() -> str:
    """Name of the factorisation :func:`factorise` tries first."""
    if pypardiso is None:
        return "SuperLU (scipy.sparse.linalg.splu, symmetric mode)"
    return "MKL PARDISO LDLᵀ (pypardiso), SuperLU as fallback"


def factor_entries(kff: sp.csc_matrix) -> int:
    """Stored entries of the factors :func:`factorise` computes for ``K_ff`` (one extra
    factorisation; for benchmarks): PARDISO's ``L`` of LDLᵀ, or SuperLU's ``L + U``."""
    if pypardiso is not None:
        solver = pypardiso.PyPardisoSolver(mtype=-2)
        solver.factorize(sp.triu(kff, format="csr"))
        entries = int(solver.get_iparm(18))
        solver.free_memory(everything=True)
        return entries
    lu = spla.splu(kff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    return lu.L.nnz + lu.U.nnz


def factorise(kff: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    """``b ↦ K_ff⁻¹ b`` for the symmetric ``K_ff`` (n, n); ``b`` (n,) in the units of forces
    (N), the result in those of the dofs (m)."""
    if pypardiso is not None:
        try:
            return _pardiso(kff)
        except (pypardiso.PyPardisoError, OSError, ImportError):
            pass                       # MKL missing or failing here: SuperLU below
    try:
        lu = spla.splu(kff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError as exc:       # exactly singular factor
        raise SingularTangent(str(exc)) from None
    return lu.solve


def _pardiso(kff: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    """PARDISO's LDLᵀ of ``K_ff``'s upper triangle; its memory is released with the solve."""
    upper = sp.triu(kff, format="csr")
    upper.sort_indices()
    solver = pypardiso.PyPardisoSolver(mtype=-2)
    solver.factorize(upper)
    perturbed = solver.get_iparm(14)   # pivots below 1e-8 ‖K‖ that PARDISO replaced
    if perturbed:
        solver.free_memory(everything=True)
        raise SingularTangent(f"{perturbed} (near-)zero pivots")

    def solve(b: np.ndarray) -> np.ndarray:
        return solver.solve(upper, b)

    weakref.finalize(solve, solver.free_memory, True)
    return solve
