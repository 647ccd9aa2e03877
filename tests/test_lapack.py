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

