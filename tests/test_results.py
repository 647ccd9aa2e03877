"""Named result columns of a simulation, and the short summary of a model (issue #9, task 3)."""

import sys

import numpy as np
import pytest

from mbsim import io, rotations
from mbsim.integrate import simulate
from mbsim.model import ModelBuilder
from mbsim.results import result_columns


def _model():
    """A rod hanging from a pivot on a revolute bushing, plus a free-swinging second rod."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.body("rod", mass=1.0, inertia=(0.02, 0.02, 1e-4), position=(0.25, 0.0, -0.4),
           angular_velocity=(0.3, -0.2, 0.5))
    b.body("tip", mass=0.5, inertia=(0.01, 0.01, 1e-4), position=(0.5, 0.0, -0.8))
    b.bushing("hinge", type="revolute", bodies=("ground", "rod"), point=(0, 0, 0), axis=(0, 1, 0),
              radial={"stiffness": 1e5}, axial={"stiffness": 1e5}, angular={"stiffness": 50.0})
    b.joint("knee", type="spherical", bodies=("rod", "tip"), point=(0.5, 0.0, -0.8))
    b.force("coil", type="spring_damper", bodies=("ground", "tip"), point=(1.0, 0.0, 0.0),
            point_j=(0.5, 0.0, -0.8), free_length=0.9, stiffness=30.0, damping=1.0)
    return b.build()


@pytest.fixture(scope="module")
def run():
    model = _model()
    return model, simulate(model, 0.2, 0.02, method="dop853", rtol=1e-9, atol=1e-11)


def test_columns_are_the_csv_columns_with_their_values(run, tmp_path):
    model, res = run
    assert list(res) == result_columns(model) == io.result_columns(model)
    assert len(res.column_names) == 2 + 2 * 16 + 3
    assert np.array_equal(res["time"], res.times)
    assert np.array_equal(res["tip.z"], res.q[:, 1, 2])
    assert np.array_equal(res["rod.e3"], res.q[:, 0, 6])
    w = (rotations.rotation_matrix(res.q[:, 0, 3:]) @ res.u[:, 0, 3:, None])[:, :, 0]
    assert np.allclose(res.columns["rod.wx"], w[:, 0], rtol=0, atol=1e-15)
    assert np.array_equal(res["tip.az"], res.udot[:, 1, 2])
    assert np.array_equal(res["hinge.angle"], res.outputs["hinge.angle"])
    assert np.array_equal(res["energy"], res.energy)
    assert "hinge.radial" in res and "coil.length" not in res
    csv = io.read_result_csv(io.write_result_csv(tmp_path / "r.csv", model, res))
    assert list(csv) == list(res)
    for name in res:                                   # the CSV holds 10 significant digits
        assert np.allclose(csv[name], res[name], rtol=1e-9, atol=1e-12 * np.max(np.abs(res[name])))


def test_columns_are_read_only_and_a_bad_name_lists_the_valid_ones(run):
    _, res = run
    with pytest.raises(ValueError):
        res["rod.x"][0] = 1.0
    with pytest.raises(TypeError):
        res.columns["rod.x"] = np.zeros(3)
    with pytest.raises(KeyError, match=r"no result column 'rod\.q'; columns: time, rod\.x"):
        res["rod.q"]


def test_dataframe_without_pandas_is_a_clear_import_error(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)       # import pandas now fails
    with pytest.raises(ImportError, match="to_dataframe needs pandas.*result.columns"):
        run[1].to_dataframe()


def test_dataframe_has_the_columns():
    pandas = pytest.importorskip("pandas")
    model = _model()
    res = simulate(model, 0.1, 0.02, method="dop853")
    frame = res.to_dataframe()
    assert isinstance(frame, pandas.DataFrame)
    assert list(frame.columns) == list(res)
    assert np.array_equal(frame["tip.x"].to_numpy(), res["tip.x"])


def test_model_summary_is_short_and_names_the_parts():
    text = repr(_model())
    assert text == str(_model())
    assert text.splitlines() == [
        "Model: 2 bodies, 1 joints, 1 bushings, 2 force elements",
        "  bodies: rod, tip",
        "  joints: knee (spherical ×1)",
        "  constraint equations: 3",
        "  bushings: hinge (revolute ×1)",
        "  force elements: gravity, coil"]
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    for k in range(30):
        b.body(f"b{k}", mass=1.0, inertia=(1.0, 1.0, 1.0), position=(k, 0.0, 0.0))
    lines = repr(b.build()).splitlines()
    assert lines[1] == "  bodies: b0, b1, b2, b3, b4, b5, b6, b7, … (22 more)"
    assert max(len(line) for line in lines) < 100
