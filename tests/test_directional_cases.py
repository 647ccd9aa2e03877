"""Load cases along the bushing's y axis (``radial_y``, ``conical_y``): on an annulus whose mesh
is symmetric under a quarter turn they give exactly the curves of ``radial`` and ``conical``."""

import numpy as np

from bushing_files import coarse_bushing
from fecharac.config import load_bushing, mesh_bushing
from fecharac.curve import read_curve_csv
from fecharac.cli import main
from fecharac.loadcases import BondedBushing, run_case


def test_y_cases_of_an_axisymmetric_annulus_equal_the_x_cases(tmp_path):
    text = coarse_bushing("quarter", cases=("radial", "radial_y", "conical", "conical_y"))
    text = text.replace("circumferential = 10", "circumferential = 12")   # a multiple of 4
    path = tmp_path / "quarter.toml"
    path.write_text(text)
    spec = load_bushing(path)
    bushing = BondedBushing.build(mesh_bushing(spec), spec.material)
    curves = {c.case.value: run_case(bushing, c.case, c.maximum, c.steps, spec.solver).curve
              for c in spec.cases}
    for x, y in (("radial", "radial_y"), ("conical", "conical_y")):
        assert np.max(np.abs(curves[x].values)) > 0
        np.testing.assert_allclose(curves[y].values, curves[x].values, rtol=1e-9,
                                   atol=1e-9 * np.max(np.abs(curves[x].values)))


def test_the_y_cases_go_through_curves_and_fit(tmp_path):
    path = tmp_path / "y.toml"
    path.write_text(coarse_bushing("y", cases=("radial_y", "conical_y")))
    assert main(["curves", str(path), "--out", str(tmp_path / "c")]) == 0
    assert read_curve_csv(tmp_path / "c" / "radial_y.csv", "radial_y").values[-1] > 0
    assert main(["fit", str(tmp_path / "c"), "--out", str(tmp_path / "t.json")]) == 0
    from bushride.table import read_table
    table = read_table(tmp_path / "t.json")
    assert set(table.laws) == {"radial_y", "conical_y"}
    assert table.component_law("conical_y", rotation=True).f[-1] > 0
