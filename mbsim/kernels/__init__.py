"""Compiled (numba) building blocks shared by the hot kernels of the right-hand side.

:mod:`mbsim.kernels.vec3` holds 3-vector algebra on tuples for use inside ``@njit`` code.
Every compiled function uses ``cache=True`` (the cache lives in ``__pycache__`` next to the
sources) and no ``fastmath``, so results equal the NumPy formulas to round-off.
"""
