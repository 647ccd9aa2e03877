"""LAPACK's ``?getrs`` and BLAS's ``dgemm`` called from compiled kernels.

A kernel that solves with an LU factorisation many times in one call (the sensitivities' stage
iteration, :func:`mbsim.kernels.newton.sensitivity_solve`) calls the same routines SciPy's
wrappers call (:func:`mbsim.lapack.getrs`), through their entry addresses
(:func:`mbsim.lapack.addresses`, passed in as integers, so that the ahead-of-time extension holds
no address of this process): the same numbers as the wrappers, without a return to Python per
solve. The routines take every argument by address and 32-bit integers; LU factors in Fortran
order, right-hand sides here as C-order (k, m) arrays, i.e. Fortran (m, k)."""

from __future__ import annotations

import numpy as np

from mbsim.kernels.compiled import EXTENSION, inner

DGETRS, ZGETRS, DGEMM = range(3)
"""Positions of the routines in :func:`mbsim.lapack.addresses`."""

if EXTENSION is None:     # compiled here (JIT, or the AOT build): the calls through an address
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    def _typed_call(arity):
        """The signature and code of ``call(address, a_1, …, a_arity)``: the routine at
        ``address`` called with the addresses ``a_i`` (all int64) as its pointer arguments."""
        def codegen(context, builder, signature, args):
            byte_pointer = ir.IntType(8).as_pointer()
            routine = ir.FunctionType(ir.VoidType(), [byte_pointer] * arity)
            target = builder.inttoptr(args[0], routine.as_pointer())
            builder.call(target, [builder.inttoptr(a, byte_pointer) for a in args[1:]])
            return context.get_dummy_value()
        return types.void(*([types.int64] * (arity + 1))), codegen

    @intrinsic
    def _call9(typingctx, address, a1, a2, a3, a4, a5, a6, a7, a8, a9):
        return _typed_call(9)

    @intrinsic
    def _call13(typingctx, address, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13):
        return _typed_call(13)


@inner
def getrs(address, lu, piv, b):
    """``b ← A⁻¹ b`` in place for the (k, m) right-hand sides ``b`` (C order, float64 or
    complex128 as ``lu``) of ``A`` (m, m) factored by :func:`mbsim.lapack.getrf` (``lu``
    Fortran order, ``piv`` its 0-based int32 interchanges); ``address`` that of ``dgetrs`` or
    ``zgetrs`` accordingly. Returns LAPACK's ``info``."""
    m, k = lu.shape[0], b.shape[0]
    ints = np.empty(4, dtype=np.int32)                  # n, nrhs, lda = ldb, info
    ints[0], ints[1], ints[2], ints[3] = m, k, m, 0
    pivots = np.empty(m, dtype=np.int32)                # 1-based, as the routine counts
    for i in range(m):
        pivots[i] = piv[i] + 1
    trans = np.empty(1, dtype=np.uint8)
    trans[0] = 78                                       # "N"
    _call9(address, trans.ctypes.data, ints[0:].ctypes.data, ints[1:].ctypes.data, lu.ctypes.data,
           ints[2:].ctypes.data, pivots.ctypes.data, b.ctypes.data, ints[2:].ctypes.data,
           ints[3:].ctypes.data)
    return ints[3]


@inner
def add_product_transposed(address, a, b, c):
    """``c += a bᵀ`` (``a`` (r, m), ``b`` (p, m), ``c`` (r, p), float64, C order) by ``dgemm``
    at ``address`` (``c``'s Fortran view (p, r) gets ``b`` · Fortran view of ``a``: the product
    NumPy's ``c += a @ b.T`` forms)."""
    r, m, p = a.shape[0], a.shape[1], b.shape[0]
    ints = np.empty(3, dtype=np.int32)                  # M, N, K
    ints[0], ints[1], ints[2] = p, r, m
    leading = np.empty(3, dtype=np.int32)               # lda, ldb, ldc
    leading[0], leading[1], leading[2] = m, m, p
    scalars = np.ones(2)                                # alpha, beta
    trans = np.empty(2, dtype=np.uint8)
    trans[0], trans[1] = 84, 78                         # "T", "N"
    _call13(address, trans[0:].ctypes.data, trans[1:].ctypes.data, ints[0:].ctypes.data,
            ints[1:].ctypes.data, ints[2:].ctypes.data, scalars[0:].ctypes.data, b.ctypes.data,
            leading[0:].ctypes.data, a.ctypes.data, leading[1:].ctypes.data, scalars[1:].ctypes.data,
            c.ctypes.data, leading[2:].ctypes.data)
