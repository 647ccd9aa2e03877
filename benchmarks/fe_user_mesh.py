"""Wall time of a load case on a user mesh (issue #11 §6: 10 000 hexahedra, one case of 12
increments ≤ 60 s).

Builds the annulus of a bushing file (default ``data/bushings/rb1.toml``) on the element counts
``--mesh`` (default 12 × 50 × 17: 10 200 hexahedra), writes it in millimetres to an ABAQUS
``.inp`` with meshio (the bonded nodes as ``*NSET`` RUBBER_IN and RUBBER_OUT), writes a bushing
file with ``[geometry] kind = "mesh"`` beside it (the same rubber, cases and solver), and runs
``benchmarks/fe_bushing.py --bushing`` on that file, so that reading the mesh, its set and
quality checks and the case are timed as a user's run would do them; prints the time of writing
and of reading the mesh too.

    .venv/bin/python benchmarks/fe_user_mesh.py [--bushing data/bushings/rb1.toml]
        [--mesh 12 50 17] [--cases radial]
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import meshio
from skfem.io.meshio import HEX_MAPPING

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fe_bushing  # noqa: E402

from fecharac.config import load_bushing, mesh_bushing  # noqa: E402
from fecharac.mesh import MeshSpec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def user_mesh_bushing(source: Path, spec: MeshSpec, folder: Path) -> Path:
    """Write the annulus of ``source`` on ``spec`` as ``part.inp`` (mm) and a ``kind = "mesh"``
    bushing file that reads it; return the bushing file's path."""
    mesh = mesh_bushing(replace(load_bushing(source), mesh=spec))
    part = meshio.Mesh(1e3 * mesh.mesh.p.T, [("hexahedron", mesh.mesh.t[HEX_MAPPING[:8]].T)],
                       point_sets={"RUBBER_IN": mesh.inner, "RUBBER_OUT": mesh.outer})
    meshio.write(folder / "part.inp", part)
    text = source.read_text()
    geometry = ('[geometry]\nkind = "mesh"\nfile = "part.inp"\nunits = "mm"\n'
                'inner_set = "RUBBER_IN"\nouter_set = "RUBBER_OUT"\n'
                'centre = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n\n')
    text = re.sub(r"(?ms)^\[geometry\].*?(?=^\[)", geometry, text)
    text = re.sub(r"(?ms)^\[mesh\].*?(?=^\[)", "", text)
    path = folder / f"{source.stem}_user_mesh.toml"
    path.write_text(text)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bushing", default=str(ROOT / "data" / "bushings" / "rb1.toml"),
                        help="a cylindrical bushing file (its rubber, cases and solver)")
    parser.add_argument("--mesh", type=int, nargs=3, default=(12, 50, 17),
                        metavar=("RADIAL", "CIRC", "AXIAL"), help="element counts of the annulus")
    parser.add_argument("--cases", nargs="+", default=["radial"], help="cases to run")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = user_mesh_bushing(Path(args.bushing), MeshSpec(*args.mesh), Path(tmp))
        t1 = time.perf_counter()
        mesh = mesh_bushing(load_bushing(path))
        t2 = time.perf_counter()
        print(f"user mesh {path.name}: {mesh.n_elements} hexahedra; writing the .inp "
              f"{t1 - t0:.2f} s, reading and checking it {t2 - t1:.2f} s")
        return fe_bushing.main(["--bushing", str(path), "--cases", *args.cases])


if __name__ == "__main__":
    raise SystemExit(main())
