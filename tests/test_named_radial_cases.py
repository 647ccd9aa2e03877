"""Named radial cases (``[[cases.radial_along]]``): radial cases of their own along stated
directions, besides radial and radial_y. On an annulus every direction's curve is the x curve;
on a voided part the six-component table's x and y laws predict the small-load stiffness along
n, k_x cos²φ + k_y sin²φ; the cases go through curves, run.json and fit; bad names and values
are one-line errors (tests/test_malformed.py)."""

import json
import math

import numpy as np
import pytest

from bushing_files import coarse_bushing, voided_bushing
from bushride.table import read_table
from fecharac.cli import main
from fecharac.config import load_bushing
from fecharac.curve import read_curve_csv
from fecharac.directional_check import directional_check
from fecharac.fit import fit_curve
from fecharac.geometry import CylindricalGeometry, Void
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.materials import MooneyRivlin, NearlyIncompressible, Volumetric
from fecharac.mesh import MeshSpec, build_mesh

RUBBER = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
DIRECTIONS = {"along_17deg": 0.3, "along_63deg": 1.1, "along_143deg": 2.5, "along_m115deg": -2.0}


def named(cases: dict[str, float], maximum=0.003, steps=3) -> str:
    """``[[cases.radial_along]]`` tables: name → direction (rad)."""
    return "".join(f'[[cases.radial_along]]\nname = "{name}"\ndirection = {phi!r}\n'
                   f"max = {maximum}\nsteps = {steps}\n" for name, phi in cases.items())


def test_an_annulus_gives_the_x_curve_along_every_named_direction(tmp_path):
    """A mesh with 28-fold symmetry about the axis has a response whose anisotropy is a 28-fold
    harmonic, of high order in the deflection over the element size: along four directions,
    none a symmetry line of the mesh, the curve is the x curve to 1e-7 (measured ≤ 9.4e-9; on
    a 20-fold mesh up to 8.2e-8 at 63°), and the whole force is along the motion; run.json
    lists each with its direction and force vector, and a table by case leaves them out of its
    laws."""
    text = coarse_bushing("ring", cases=("radial",), axial_elements=2).replace(
        "circumferential = 10", "circumferential = 28") + named(DIRECTIONS)
    path = tmp_path / "ring.toml"
    path.write_text(text)
    out = tmp_path / "c"
    assert main(["curves", str(path), "--out", str(out)]) == 0
    x = read_curve_csv(out / "radial.csv")
    assert x.values[-1] > 0
    run = json.loads((out / "run.json").read_text())
    assert list(run["cases"]) == ["radial", *DIRECTIONS]
    for name, phi in DIRECTIONS.items():
        curve = read_curve_csv(out / f"{name}.csv")
        np.testing.assert_allclose(curve.abscissa, x.abscissa, rtol=1e-15)
        np.testing.assert_allclose(curve.values, x.values, rtol=1e-7, atol=1e-9 * x.values[-1])
        entry = run["cases"][name]
        assert entry["direction_rad"] == phi and entry["load_case"] == "radial"
        force = np.array(entry["reaction_force_N"][-1])
        np.testing.assert_allclose(force, x.values[-1] * np.array([math.cos(phi), math.sin(phi),
                                                                   0.0]),
                                   rtol=1e-7, atol=1e-7 * x.values[-1])
    assert main(["fit", str(out), "--out", str(tmp_path / "t.json")]) == 0
    table = read_table(tmp_path / "t.json")
    assert set(table.laws) == {"radial"}
    listed = table.provenance["named_radial_cases"]
    assert set(listed) == set(DIRECTIONS) and "table_check" not in listed["along_17deg"]


VOIDED = CylindricalGeometry(0.012, 0.030, 0.040, voids=(Void(0.017, 0.025, 1.6, 0.0),))


@pytest.mark.parametrize("phi", [0.5236, 1.2, 2.0944, -0.4])
def test_the_small_load_stiffness_of_a_voided_part_is_kx_cos2_plus_ky_sin2(phi):
    """Mirrored voids along x: x and y are principal directions of the small-strain stiffness,
    so along n, k_n = k_x cos²φ + k_y sin²φ. At 2 increments of 50 µm (0.3 % of the 18 mm
    rubber) the table of the x and y laws gives it within 1e-6 (measured ≤ 2.4e-7 over these
    directions) and the curve within 5e-5 of its largest force (measured ≤ 2.3e-5); the voids
    make k_y/k_x = 3.5, so k_x or k_y alone would be off by tens of %."""
    bushing = BondedBushing.build(build_mesh(VOIDED, MeshSpec(3, 16, 2)), RUBBER)
    law_x, law_y = (fit_curve(run_case(bushing, c, 1e-4, 2).curve)[0]
                    for c in (LoadCase.RADIAL, LoadCase.RADIAL_Y))
    assert law_y.initial_stiffness > 3 * law_x.initial_stiffness
    along = run_case(bushing, LoadCase.RADIAL, 1e-4, 2, direction=phi, name="along")
    assert along.curve.case == "along"
    check = directional_check(law_x, law_y, along.curve, phi)
    assert abs(check["stiffness_error"]) < 1e-6, check
    assert check["curve_error"] < 5e-5, check


VOIDED_FILE = voided_bushing("voided", """\
radial = { max = 0.003, steps = 6 }
radial_y = { max = 0.003, steps = 6 }
axial = { max = 0.003, steps = 2 }
torsional = { max = 0.1, steps = 2 }
conical = { max = 0.05, steps = 2 }
conical_y = { max = 0.05, steps = 2 }
""")
"""The voided part of the tests above as a bushing file, with the six cases of a
six-component table."""


def test_a_six_component_fit_reports_how_well_it_predicts_each_named_direction(tmp_path, capsys):
    """The six-component fit's provenance (and its stdout) gives the table's small-load
    stiffness along each named direction against the FE's; at 0.5 mm first increments on the
    voided part within 3e-5 (measured 2.4e-5 and 1.4e-5 at 30° and 120°), the curve to 3 mm
    within 2.5 % of its largest force (measured 1.9 % and 1.1 %: the coupling an uncoupled
    table leaves out grows with the deflection)."""
    path = tmp_path / "voided.toml"
    path.write_text(VOIDED_FILE + named({"along_30deg": math.pi / 6,
                                         "along_120deg": 2 * math.pi / 3}, steps=6))
    assert [c.steps for c in load_bushing(path).cases] == [6, 6, 2, 2, 2, 2, 6, 6]
    assert main(["curves", str(path), "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    assert main(["fit", str(tmp_path / "c"), "--out", str(tmp_path / "six.json")]) == 0
    stdout = capsys.readouterr().out
    table = read_table(tmp_path / "six.json")
    assert table.six_component and set(table.laws) == {"x", "y", "z", "rx", "ry", "rz"}
    for name in ("along_30deg", "along_120deg"):
        check = table.provenance["named_radial_cases"][name]["table_check"]
        assert abs(check["stiffness_error"]) < 3e-5 and check["curve_error"] < 0.025, check
        assert f"{name} (radial along" in stdout and "small-load stiffness" in stdout


def test_a_named_case_has_its_derivatives(tmp_path):
    """--derivatives works for a named case as for radial: on the annulus its derivative
    columns are those of the x curve."""
    text = coarse_bushing("ring", cases=("radial",), axial_elements=2, steps=2).replace(
        "circumferential = 10", "circumferential = 20") + named({"tilted": 0.9}, steps=2)
    path = tmp_path / "ring.toml"
    path.write_text(text)
    out = tmp_path / "c"
    assert main(["curves", str(path), "--out", str(out), "--derivatives", "C10,inner_radius"]) == 0
    from fecharac.curve_derivatives import read_derivatives_csv
    x, turned = (read_derivatives_csv(out / f"{c}.derivatives.csv") for c in ("radial", "tilted"))
    for name in ("C10", "inner_radius"):
        assert np.abs(x.column(name)).max() > 0
        np.testing.assert_allclose(turned.column(name), x.column(name), rtol=1e-6,
                                   atol=1e-6 * np.abs(x.column(name)).max())


def test_the_study_refuses_a_named_case_in_one_line(tmp_path):
    """The pipeline's tables take radial and radial_y; a named case is refused before any
    work, naming the file and key."""
    import shutil
    from pipeline.config import PipelineConfigError, load_config
    from pipeline.study import validate_inputs
    from pipeline_files import DATA, study_file
    bushings = tmp_path / "bushings"
    shutil.copytree(DATA / "bushings", bushings)
    rb1 = bushings / "rb1.toml"
    rb1.write_text(rb1.read_text() + named({"fore": 0.4}))
    study = study_file(tmp_path, [(f'directory = "{DATA / "bushings"}"',
                                   f'directory = "{bushings}"')])
    with pytest.raises(PipelineConfigError) as info:
        validate_inputs(load_config(study, quick=True))
    text = str(info.value)
    assert str(rb1) in text and "cases.radial_along[\"fore\"]" in text and "\n" not in text
