"""Test-suite settings: every compiled mbsim entry checks its arguments' types against its
declared signature (:mod:`mbsim.kernels.compiled`), in this process and in the commands the tests
start, since the ahead-of-time compiled kernels do not check them themselves."""

import os

os.environ.setdefault("MBSIM_KERNELS_CHECK", "1")
