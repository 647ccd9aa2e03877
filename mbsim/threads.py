"""Single-threaded BLAS for the solver's small dense matrices (≤ a few hundred rows).

Measured on the shared 2-core machine: a 96×96 real-times-complex product takes 1.1 ms with
OpenBLAS threads and 7 µs without; ``lu_factor`` of 96×96, 237 µs versus 52 µs. Every
integration, equilibrium and linearisation therefore runs inside :func:`blas_single_thread`.
"""

from __future__ import annotations

import functools

from threadpoolctl import threadpool_limits


def blas_single_thread():
    """Context manager limiting BLAS to one thread: NumPy's OpenBLAS and SciPy's (loaded first,
    :func:`mbsim.lapack.load`; a library loaded after the limit is set keeps its threads, and
    the solver's LU factorisations and solves are SciPy's). Without SciPy's limited, its
    worker threads spun on the other core after every call in the iteration: 25.6 G of the
    34.6 G instructions of the seven groups' ride to t = 1.5 s under callgrind."""
    from mbsim.lapack import load
    load()
    return threadpool_limits(limits=1, user_api="blas")


def single_threaded(func):
    """Decorator: run ``func`` inside :func:`blas_single_thread`."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with blas_single_thread():
            return func(*args, **kwargs)

    return wrapper
