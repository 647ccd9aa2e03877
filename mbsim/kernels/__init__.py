"""Compiled building blocks shared by the hot kernels of the right-hand side.

:mod:`mbsim.kernels.compiled` declares every compiled function of the package and compiles it
ahead of time (:mod:`mbsim.kernels.build`) or just in time; :mod:`mbsim.kernels.vec3` holds
3-vector algebra on tuples for use inside kernels; :mod:`mbsim.kernels.newton` the compiled
passes of the implicit integrators. No ``fastmath``: results equal the NumPy formulas to
round-off.
"""
