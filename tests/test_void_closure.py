"""Void closure (fecharac/void_closure.py): a case whose void faces touch is stopped there, the
curve kept up to the state before, and reported in one line like a failed case; a case that stays
open is unaffected."""

import dataclasses
import json

import numpy as np

from bushing_files import voided_bushing
from fecharac.cli import main
from fecharac.geometry import CylindricalGeometry, Void
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import MeshSpec, build_mesh
from fecharac.void_closure import VoidOutline

RUBBER = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
KIDNEY = Void(0.017, 0.025, 1.6, 0.0)
HEIGHT = KIDNEY.outer_radius - KIDNEY.inner_radius          # 8 mm: the geometric closure
GEOMETRY = CylindricalGeometry(0.012, 0.030, 0.040, voids=(KIDNEY,))
SPEC = MeshSpec(3, 16, 2)


def _square(level=0):
    """A unit square outline (0,0)-(1,0)-(1,1)-(0,1), its bottom side in two segments, as a
    VoidOutline of nodes 0..4 (node 4 the bottom's middle)."""
    X = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0, 0]], dtype=float)
    segments = np.array([[0, 4], [4, 1], [1, 2], [2, 3], [3, 0]])
    n = len(segments)
    return X, VoidOutline.build(segments, np.zeros(n, int), np.zeros(n, int),
                                np.full(n, level), X)


def test_the_outline_is_closed_exactly_when_two_of_its_sides_cross_or_touch():
    """The square is open (its two bottom segments are collinear and apart: no false alarm);
    the top pushed down to y = 1e-3 is open, onto the bottom (y = 0) touches, below it
    crosses; only segments that share no node are paired."""
    X, outline = _square()
    assert outline.scale == 0.5 and len(outline.pairs) == 5 * 4 // 2 - 5
    assert outline.closed(X) is None
    for top, closed in ((1e-3, None), (0.0, 0), (-1e-3, 0)):
        x = X.copy()
        x[[2, 3], 1] = top
        assert outline.closed(x) == closed, top
    x = X.copy()
    x[4, 1] = 1.5                                  # the bottom's middle through the top side
    assert outline.closed(x) == 0


def _bushing(check=True):
    mesh = build_mesh(GEOMETRY, SPEC)
    assert mesh.void_outline is not None
    return BondedBushing.build(mesh if check else dataclasses.replace(mesh, void_outline=None),
                               RUBBER)


def test_a_void_pressed_shut_stops_near_its_height():
    """The sleeve moved along x into the kidney at −x, beyond the void's 8 mm height: the case
    stops where its faces touch, between 7.0 and 7.5 mm on this coarse mesh (7.5–8.0 mm on
    6 × 26 × 2), keeping the curve to 7.0 mm, within 0.75–1 of the height; without the check the
    FE runs on through the closed void, its outline crossed."""
    result = run_case(_bushing(), LoadCase.RADIAL, 0.0125, 25)
    assert not result.success and result.path.stopped
    kept = result.curve.abscissa[-1]
    assert 0.75 * HEIGHT <= kept < HEIGHT and result.curve.abscissa.size == 15
    assert result.path.message == ("void 1 faces touch at 0.0075 m (load factor 0.6); contact "
                                   "is not modelled; reduce cases.radial.max")
    unchecked = run_case(_bushing(check=False), LoadCase.RADIAL, kept + 0.0005, 15)
    assert unchecked.success
    np.testing.assert_allclose(unchecked.curve.values[:15], result.curve.values, rtol=1e-9)
    outline = build_mesh(GEOMETRY, SPEC).void_outline
    X = build_mesh(GEOMETRY, SPEC).mesh.p.T
    assert outline.closed(X + result.path.u) is None
    assert outline.closed(X + unchecked.path.u) == 0


def test_a_case_that_stays_open_is_unaffected():
    """Radial to 3 mm (into the void and across it) and torsion to 0.3 rad keep the void open:
    the same curves, to the bit, with and without the check."""
    bushings = _bushing(True), _bushing(False)
    for case, amplitude in ((LoadCase.RADIAL, 0.003), (LoadCase.RADIAL_Y, 0.003),
                            (LoadCase.TORSIONAL, 0.3)):
        checked, unchecked = (run_case(b, case, amplitude, 2) for b in bushings)
        assert checked.success and not checked.path.stopped
        np.testing.assert_array_equal(checked.curve.values, unchecked.curve.values)


def test_a_stopped_case_is_a_partial_run_reported_in_one_line(tmp_path, capsys):
    """curves exits 1 with one line naming the case, the last open deflection and the key to
    reduce; run.json marks the case failed and stopped, the run partial; the CSV holds the
    curve to 7 mm; fit leaves the case out."""
    path = tmp_path / "shut.toml"
    path.write_text(voided_bushing(
        "shut", "radial = { max = 0.0125, steps = 25 }\naxial = { max = 0.002, steps = 2 }\n",
        void=(KIDNEY.inner_radius, KIDNEY.outer_radius, KIDNEY.span)))
    out = tmp_path / "c"
    assert main(["curves", str(path), "--out", str(out)]) == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if "fecharac:" in line]
    assert lines == [f"fecharac: {path}: case 'radial' stopped (last converged motion 0.007 m "
                     f"of 0.0125 m): void 1 faces touch at 0.0075 m (load factor 0.6); contact "
                     f"is not modelled; reduce cases.radial.max"]
    run = json.loads((out / "run.json").read_text())
    assert run["partial"] and not run["cases"]["radial"]["success"]
    assert run["cases"]["radial"]["stopped"] and not run["cases"]["axial"]["stopped"]
    assert run["cases"]["axial"]["success"]
    rows = (out / "radial.csv").read_text().splitlines()
    assert len(rows) == 16 and rows[-1].startswith("7.0000000000e-03")
    assert main(["fit", str(out), "--out", str(tmp_path / "t.json"), "--components",
                 "cases"]) == 0
    assert json.loads((tmp_path / "t.json").read_text())["provenance"]["failed_cases"] == \
        ["radial"]
