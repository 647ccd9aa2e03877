"""The radial case along a stated direction (``radial = { direction = φ, … }``): on an annulus the
curve is that along x and the force is along the motion; on a voided part the force follows the
small-strain stiffness matrix, ``F = K n``; the direction goes through curves, run.json and fit.
"""

import json

import numpy as np
import pytest

from bushing_files import coarse_bushing
from bushride.table import read_table
from fecharac.cli import main
from fecharac.geometry import CylindricalGeometry, Void
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import MeshSpec, build_mesh

RUBBER = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
PHI = 0.7                                             # rad, the stated direction
N = np.array([np.cos(PHI), np.sin(PHI)])


def test_an_annulus_along_a_stated_direction_gives_the_x_curve_along_the_motion():
    """A mesh with 20-fold symmetry about the axis has a radial response that is isotropic up
    to terms of order 19 in the deflection, so along 0.7 rad (no symmetry line of the mesh) the
    curve is the one along x far inside 1e-7, and the force has no part normal to the motion."""
    bushing = BondedBushing.build(build_mesh(CylindricalGeometry(0.012, 0.030, 0.040),
                                             MeshSpec(2, 20, 2)), RUBBER)
    along_x = run_case(bushing, LoadCase.RADIAL, 0.003, 3)
    turned = run_case(bushing, LoadCase.RADIAL, 0.003, 3, direction=PHI)
    assert along_x.success and turned.success and along_x.curve.values[-1] > 0
    np.testing.assert_allclose(turned.curve.values, along_x.curve.values, rtol=1e-7, atol=1e-9)
    force = turned.reactions[-1, :2]
    np.testing.assert_allclose(force, turned.curve.values[-1] * N, rtol=1e-7)


def test_a_voided_part_along_a_stated_direction_follows_its_stiffness_matrix():
    """At small strain the force is linear in the deflection: the x and y cases give the
    columns of K (in the voids' frame, diagonal: voids along x), and the deflection s n along
    0.7 rad gives F = s K n, turned away from n towards the stiff y (by 0.54 rad here), so
    the test tells a motion along n from one along x."""
    voided = CylindricalGeometry(0.012, 0.030, 0.040, voids=(Void(0.017, 0.025, 1.6, 0.0),))
    bushing = BondedBushing.build(build_mesh(voided, MeshSpec(3, 16, 2)), RUBBER)
    s = 1e-5
    columns = [run_case(bushing, c, s, 1).reactions[1, :2] / s
               for c in (LoadCase.RADIAL, LoadCase.RADIAL_Y)]
    K = np.column_stack(columns)
    assert abs(K[0, 1]) < 1e-6 * K[0, 0] and K[0, 0] < 0.5 * K[1, 1]
    force = run_case(bushing, LoadCase.RADIAL, s, 1, direction=PHI).reactions[1, :2]
    np.testing.assert_allclose(force, s * K @ N, rtol=1e-5)
    assert np.arctan2(force[1], force[0]) - PHI > 0.5


def _file(tmp_path, direction, extra=""):
    text = coarse_bushing("turned", cases=("radial", "axial")).replace(
        "radial = { max = 0.003, steps = 3 }", f"radial = {{ max = 0.003, steps = 3, "
        f"direction = {direction} }}")
    path = tmp_path / "turned.toml"
    path.write_text(text.replace("[material]", extra + "[material]"))
    return path


def test_the_direction_goes_through_curves_run_json_and_fit(tmp_path):
    """run.json records the direction; a table by case takes the curve as its radial law
    and records the direction; a six-component table refuses it as x in one line."""
    path = _file(tmp_path, PHI)
    assert main(["curves", str(path), "--out", str(tmp_path / "c")]) == 0
    run = json.loads((tmp_path / "c" / "run.json").read_text())
    assert run["cases"]["radial"]["direction_rad"] == PHI
    fx, fy = run["cases"]["radial"]["reaction_force_N"][-1][:2]
    assert abs(np.arctan2(fy, fx) - PHI) < 0.01     # the coarse 10-gon: 3e-4 rad off at 3 mm
    assert main(["fit", str(tmp_path / "c"), "--out", str(tmp_path / "t.json")]) == 0
    table = read_table(tmp_path / "t.json")
    assert table.provenance["curves"]["radial"]["direction_rad"] == PHI
    assert main(["fit", str(tmp_path / "c"), "--out", str(tmp_path / "six.json"),
                 "--components", "six"]) == 2


def test_a_six_component_fit_refuses_a_turned_radial_case_in_one_line(tmp_path, capsys):
    six = coarse_bushing("six", cases=("radial", "radial_y", "axial", "torsional", "conical",
                                       "conical_y"), steps=2)
    path = tmp_path / "six.toml"
    path.write_text(six.replace("radial = { max = 0.003, steps = 2 }",
                                "radial = { max = 0.003, steps = 2, direction = 0.7 }"))
    assert main(["curves", str(path), "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    assert main(["fit", str(tmp_path / "c"), "--out", str(tmp_path / "t.json"),
                 "--components", "six"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "direction 0.7 rad, not x" in err, err
    assert not (tmp_path / "t.json").exists()


@pytest.mark.parametrize("direction, expected", [
    ("7.0", "key 'cases.radial.direction' = 7.0"),
    ('"x"', "key 'cases.radial.direction'"),
])
def test_a_bad_direction_is_a_one_line_error(tmp_path, capsys, direction, expected):
    path = _file(tmp_path, direction)
    assert main(["curves", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


def test_only_the_radial_case_has_a_direction(tmp_path, capsys):
    path = tmp_path / "axial.toml"
    path.write_text(coarse_bushing("a", cases=("axial",)).replace(
        "axial = { max = 0.003, steps = 3 }", "axial = { max = 0.003, steps = 3, direction = 1 }"))
    assert main(["curves", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "cases.axial" in err and "direction" in err, err
