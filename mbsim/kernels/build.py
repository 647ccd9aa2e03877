"""Compile mbsim's kernels ahead of time into the extension module ``mbsim.kernels._aot``.

    python -m mbsim.kernels.build [--if-stale] [--quiet]

Imports every module of :data:`mbsim.kernels.compiled.KERNEL_MODULES` in JIT mode, hands each
declared entry with its signature to numba's AOT compiler (``numba.pycc``, code for this
machine's CPU) and adds ``source_digest()``, the digest of the sources it was built from. The
module is written under a temporary name and renamed into place, so a running command never
sees half of it. ``--if-stale`` does nothing when the extension in place matches the sources.

Exit status 0 also when the compiler is missing or fails: one line on stderr says so, and the
kernels stay just-in-time compiled (same results, slower start-up).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import sysconfig
import tempfile
import time
import warnings
from pathlib import Path


def _fresh() -> bool:
    from mbsim.kernels import compiled
    try:
        from mbsim.kernels import _aot
    except ImportError:
        return False
    return _aot.source_digest() == compiled.source_digest()


def build(quiet: bool = False) -> Path:
    """Compile the extension next to this module; returns its path."""
    os.environ["MBSIM_KERNELS"] = "jit"           # the entries must be numba dispatchers here
    from mbsim.kernels import compiled
    if compiled.EXTENSION is not None:
        raise RuntimeError("mbsim.kernels.compiled was imported in AOT mode before the build")
    for module in compiled.KERNEL_MODULES:
        importlib.import_module(module)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # numba.pycc is pending deprecation
        from numba.pycc import CC
        cc = CC("_aot")
    here = Path(__file__).resolve().parent
    cc.output_dir = tempfile.mkdtemp(prefix=".aot-", dir=here)
    cc.target_cpu = "host"
    cc.verbose = False
    for name, signature, dispatcher in compiled.REGISTRY:
        cc.export(name, signature)(dispatcher.py_func)
    digest = compiled.source_digest()

    def source_digest():
        return digest
    cc.export("source_digest", "i8()")(source_digest)
    start = time.perf_counter()
    if not quiet:
        print(f"mbsim: compiling {len(compiled.REGISTRY)} kernels ahead of time …", file=sys.stderr)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cc.compile()
        built = Path(cc.output_dir) / ("_aot" + sysconfig.get_config_var("EXT_SUFFIX"))
        target = here / built.name
        os.replace(built, target)
    finally:                                       # the build folder goes, built or not
        shutil.rmtree(cc.output_dir, ignore_errors=True)
    if not quiet:
        print(f"mbsim: kernels compiled in {time.perf_counter() - start:.0f} s into {target}",
              file=sys.stderr)
    return target


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m mbsim.kernels.build", description=__doc__.splitlines()[0])
    p.add_argument("--if-stale", action="store_true", help="only if the extension in place is "
                   "missing or was built from other sources")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    args = p.parse_args(argv)
    if args.if_stale and _fresh():
        return 0
    try:
        build(args.quiet)
    except Exception as exc:                       # no compiler, no setuptools, …: stay JIT
        print(f"mbsim: the kernels stay just-in-time compiled (ahead-of-time build failed: "
              f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
