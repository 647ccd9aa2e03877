"""mbsim.lapack: the integrators' LU factorisation without scipy.linalg's package import (that a
simulation imports no scipy.linalg: tests/test_mbsim_cli.py)."""

import numpy as np
import pytest
import scipy.linalg

from mbsim.lapack import getrf


@pytest.mark.parametrize("dtype", [np.float64, np.complex128])
def test_getrf_factors_the_matrix(dtype):
    rng = np.random.default_rng(3)
    a = rng.standard_normal((9, 9)) + (1j * rng.standard_normal((9, 9)) if dtype is np.complex128 else 0)
    lu, piv, info = getrf(np.array(a, dtype=dtype, order="F"))
    assert info == 0 and piv.dtype == np.int32
    p, l, u = scipy.linalg.lu(a)
    assert np.allclose(np.tril(lu, -1) + np.eye(9), l, atol=1e-12)
    assert np.allclose(np.triu(lu), u, atol=1e-12)
    perm = np.arange(9)
    for i, k in enumerate(piv):                  # LAPACK's row interchanges, in order
        perm[[i, k]] = perm[[k, i]]
    assert np.allclose(a[perm], np.tril(lu, -1) @ np.triu(lu) + np.triu(lu), atol=1e-12)



def test_the_routine_addresses_solve_and_multiply_as_the_wrappers_do():
    """mbsim.lapack.addresses: dgetrs, zgetrs and dgemm behind SciPy's wrappers, called at their
    addresses the Fortran way (every argument by address, 32-bit integers, 1-based pivots), as
    the compiled kernels call them (mbsim.kernels.foreign), give the wrappers' and NumPy's
    numbers bit for bit."""
    import ctypes

    from mbsim.lapack import addresses, getrs
    dgetrs, zgetrs, dgemm = (int(a) for a in addresses())
    rng = np.random.default_rng(4)

    def at(address, arity):
        return ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * arity))(address)

    def ints(*values):
        return np.array(values, dtype=np.int32)

    def drawn(shape, complex_):
        return rng.standard_normal(shape) + (1j * rng.standard_normal(shape) if complex_ else 0.0)

    for address, complex_ in ((dgetrs, False), (zgetrs, True)):
        a = drawn((9, 9), complex_)
        lu, piv, _ = getrf(np.asfortranarray(a))
        b = drawn((3, 9), complex_)                                  # C order (3, 9): Fortran (9, 3)
        x, sizes, info = b.copy(), ints(9, 3), ints(0)
        at(address, 9)(ctypes.cast(ctypes.c_char_p(b"N"), ctypes.c_void_p),
                       sizes.ctypes.data, sizes[1:].ctypes.data, lu.ctypes.data, sizes.ctypes.data,
                       (piv + 1).astype(np.int32).ctypes.data, x.ctypes.data, sizes.ctypes.data,
                       info.ctypes.data)
        assert info[0] == 0 and np.array_equal(x, getrs(lu, piv, b.T).T)
        assert np.allclose(a @ x.T, b.T)
    a, b, c = rng.standard_normal((4, 9)), rng.standard_normal((6, 9)), rng.standard_normal((4, 6))
    out, sizes, alpha_beta = c.copy(), ints(6, 4, 9, 9, 9, 6), np.ones(2)    # M N K lda ldb ldc
    trans, no_trans = ctypes.c_char_p(b"T"), ctypes.c_char_p(b"N")
    at(dgemm, 13)(ctypes.cast(trans, ctypes.c_void_p), ctypes.cast(no_trans, ctypes.c_void_p),
                  sizes.ctypes.data, sizes[1:].ctypes.data, sizes[2:].ctypes.data, alpha_beta.ctypes.data,
                  b.ctypes.data, sizes[3:].ctypes.data, a.ctypes.data, sizes[4:].ctypes.data,
                  alpha_beta[1:].ctypes.data, out.ctypes.data, sizes[5:].ctypes.data)
    expected = c.copy()
    expected += a @ b.T
    assert np.allclose(out, expected, rtol=1e-14, atol=1e-14)
