"""BLAS held to one thread for the solver's small matrices (mbsim.threads), SciPy's OpenBLAS
included: it is a library apart from NumPy's, loaded lazily by mbsim.lapack, and one loaded
after the limit is set keeps its threads (their workers then spin on the other core after every
call: 25.6 G of the seven sensitivity groups' 34.6 G instructions under callgrind)."""

import os
import subprocess
import sys

import pytest

FRESH_PROCESS = """
import numpy as np
from threadpoolctl import threadpool_info
from mbsim.threads import blas_single_thread
with blas_single_thread():
    from mbsim.lapack import getrf, getrs
    lu, piv, _ = getrf(np.asfortranarray(np.random.default_rng(1).random((200, 200)) + 200 * np.eye(200)))
    getrs(lu, piv, np.ones((200, 40)))
    libraries = [(i["filepath"], i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"]
print(libraries)
assert any("scipy" in path and "openblas64" not in path for path, _ in libraries), libraries
assert all(threads == 1 for _, threads in libraries), libraries
"""


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one CPU: every BLAS runs one thread anyway")
def test_scipys_blas_is_held_to_one_thread_in_a_fresh_process():
    """In a fresh process whose first BLAS work is SciPy's LU inside ``blas_single_thread``,
    every BLAS library loaded (NumPy's and SciPy's OpenBLAS) runs one thread."""
    run = subprocess.run([sys.executable, "-c", FRESH_PROCESS], capture_output=True, text=True,
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "", "OMP_NUM_THREADS": ""})
    assert run.returncode == 0, run.stdout + run.stderr
