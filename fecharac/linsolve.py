r"""Sparse direct factorisation of the condensed free–free tangent ``K_ff``.

``K_ff`` of the condensed mixed u–p–J̄ formulation is symmetric (‖K − Kᵀ‖/‖K‖ ~ 1e-16,
measured) but not always positive definite (PARDISO counted 235 negative pivots of 3900 with
the sleeve moved and the rubber not yet relaxed), so Cholesky (CHOLMOD) is no option; nor is a
Krylov solver (conjugate gradients with smoothed-aggregation AMG from pyamg took 988
iterations at 1404 hexahedra and did not converge in 2000 at 10 200: near-incompressibility).
:class:`Factoriser` returns ``b ↦ K_ff⁻¹ b``:

* with ``pypardiso`` installed (MKL PARDISO, a dependency on x86-64): a symmetric-indefinite
  LDLᵀ (``mtype = −2``, Bunch–Kaufman pivoting, METIS nested-dissection ordering) of the upper
  triangle, the ordering and symbolic analysis done once per sparsity pattern. On the issue §6
  bushing its factor holds 0.50, 0.49 and 0.35 times the entries of SuperLU's below, and a
  Newton factorisation takes 0.020, 0.084 and 0.32 s against 0.074, 0.70 and 7.4 s at 1404,
  4563 and 10 200 hexahedra (benchmarks/fe_bushing.py, radial case);
* otherwise, or if PARDISO fails: SuperLU (``scipy.sparse.linalg.splu``) in its symmetric mode
  (diagonal pivots, minimum-degree ordering of ``K + Kᵀ``), the fastest of SciPy's options on
  these matrices (COLAMD and reverse Cuthill–McKee fill 2.7 and 1.9 times more at 10 200
  hexahedra).

A factor that cannot be computed, or (PARDISO) has pivots below 1e-8 ‖K_ff‖, raises
:class:`SingularTangent`. PARDISO is called through pypardiso's solver object with explicit
phases (analysis 11 once per pattern, numerical factorisation 22, solve 33).
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

# Intel OpenMP threads otherwise spin 200 ms after each PARDISO call, burning a core while
# Python assembles the next tangent (same wall time, twice the CPU time, measured)
os.environ.setdefault("KMP_BLOCKTIME", "0")
try:
    import pypardiso
    from pypardiso.pardiso_wrapper import PyPardisoError
except ImportError:                     # not installed, or MKL not loadable here
    pypardiso = None


class SingularTangent(RuntimeError):
    """The tangent could not be factorised (a zero pivot, or the solver failed)."""


def backend() -> str:
    """Name of the factorisation :class:`Factoriser` tries first."""
    if pypardiso is None:
        return "SuperLU (scipy.sparse.linalg.splu, symmetric mode)"
    return "MKL PARDISO LDLᵀ (pypardiso), SuperLU as fallback"


class Factoriser:
    """Factorise a sequence of tangents ``K_ff`` (n, n) that share one sparsity pattern.

    With PARDISO the pattern's ordering and symbolic analysis are done once (at the first call,
    or again when the pattern changes) and each call only factorises numerically; the factors
    of successive calls share one PARDISO handle, so a solve whose factor was replaced by a
    later call factorises its own matrix again first (after a Newton cut-back, say).
    """

    def __init__(self):
        self._handle = None

    def __call__(self, kff: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
        """``b ↦ K_ff⁻¹ b``; ``b`` (n,) in the units of forces (N), the result in those of
        the dofs (m)."""
        if pypardiso is not None:
            try:
                return self._pardiso(sp.triu(kff, format="csr"))
            except (PyPardisoError, OSError, ImportError, AttributeError):
                self._handle = None    # MKL missing or failing here: SuperLU below
        try:
            lu = spla.splu(kff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
        except RuntimeError as exc:   # exactly singular factor
            raise SingularTangent(str(exc)) from None
        return lu.solve

    def _pardiso(self, upper: sp.csr_matrix) -> Callable[[np.ndarray], np.ndarray]:
        upper.sort_indices()
        if self._handle is None or not self._handle.analysed_for(upper):
            self._handle = _PardisoHandle(upper)
        handle, token = self._handle, object()
        handle.factorise(upper, token)

        def solve(b: np.ndarray) -> np.ndarray:
            if handle.owner is not token:
                handle.factorise(upper, token)
            return handle.solve(upper, b)

        return solve


class _PardisoHandle:
    """One PARDISO instance: the analysis of a pattern and the factor of one matrix."""

    def __init__(self, upper: sp.csr_matrix):
        self.solver = _pardiso_solver()
        weakref.finalize(self, self.solver.free_memory, True)
        self.indptr, self.indices = upper.indptr.copy(), upper.indices.copy()
        self.owner = None
        self._call(11, upper, np.zeros(upper.shape[0]))

    def analysed_for(self, upper: sp.csr_matrix) -> bool:
        return (np.array_equal(upper.indptr, self.indptr)
                and np.array_equal(upper.indices, self.indices))

    def factorise(self, upper: sp.csr_matrix, owner) -> None:
        self.owner = None
        self._call(22, upper, np.zeros(upper.shape[0]))
        perturbed = self.solver.get_iparm(14)   # pivots below 1e-8 ‖K‖ that PARDISO replaced
        if perturbed:
            raise SingularTangent(f"{perturbed} (near-)zero pivots")
        self.owner = owner

    def solve(self, upper: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        return self._call(33, upper, np.asarray(b, dtype=float))

    def _call(self, phase: int, upper: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        self.solver.set_phase(phase)
        return self.solver._call_pardiso(upper, b)


def _pardiso_solver():
    """A PARDISO solver object for real symmetric indefinite matrices. pypardiso looks for MKL's
    runtime library at every construction (``ctypes.util.find_library``, then a recursive glob
    under ``sys.prefix``: 0.30 s here, a sixth of an FE load case); the library it found goes
    into ``PYPARDISO_MKL_RT``, pypardiso's own setting for that path, so that the later solvers
    of this process and of its children load it at once (0.3 ms). A path the user set is kept."""
    solver = pypardiso.PyPardisoSolver(mtype=-2)
    name = getattr(solver.libmkl, "_name", None)
    if name:
        os.environ.setdefault("PYPARDISO_MKL_RT", name)
    return solver


def factorise(kff: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    """``b ↦ K_ff⁻¹ b`` for one symmetric ``K_ff`` (see :class:`Factoriser`)."""
    return Factoriser()(kff)


def factor_entries(kff: sp.csc_matrix) -> int:
    """Stored entries of the factors :class:`Factoriser` computes for ``K_ff`` (one extra
    factorisation; for benchmarks): PARDISO's ``L`` of LDLᵀ, or SuperLU's ``L + U``."""
    if pypardiso is not None:
        upper = sp.triu(kff, format="csr")
        upper.sort_indices()
        handle = _PardisoHandle(upper)
        return int(handle.solver.get_iparm(18))
    lu = spla.splu(kff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    return lu.L.nnz + lu.U.nnz
