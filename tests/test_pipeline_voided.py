"""The voided study (data/pipeline_voided.toml): its two production-style bushings
(data/bushings/voided/), its vehicle variant and its pipeline file are valid and say what their
comments say; `[fe] files` errors name file and key. The quick run itself takes about 2 min
here, too long for a test (README: the figures)."""

import hashlib
import tomllib
from pathlib import Path

import numpy as np
import pytest

from bushride.table import read_table
from fecharac.config import load_bushing
from fecharac.geometry_parameters import dimension, geometry_names, with_dimensions
from fecharac.mesh import build_mesh
from fecharac.symmetry import is_axisymmetric
from mbsim.bushings import BushingType
from mbsim.vehicle.data import read_vehicle
from pipeline.cli import main
from pipeline.config import DesignParameter, PipelineConfigError, load_config
from pipeline.study import validate_inputs, vehicle_components

DATA = Path(__file__).resolve().parents[1] / "data"
VOIDED = DATA / "bushings" / "voided"
SIX = ("radial", "radial_y", "axial", "torsional", "conical", "conical_y")


@pytest.mark.parametrize("name", ["rb1_voided", "rb3_sleeved"])
def test_shipped_parts_are_valid_small_and_their_tables_current(name):
    """Each file loads, meshes to at most 2000 hexahedra, and its shipped table was fitted from
    it (input hash) over every case it states."""
    path = VOIDED / f"{name}.toml"
    spec = load_bushing(path)
    assert spec.name == name
    assert build_mesh(spec.geometry, spec.mesh).n_elements <= 2000
    table = read_table(path.with_suffix(".table.json"))
    assert table.provenance["input_hash"] == hashlib.sha256(path.read_bytes()).hexdigest(), \
        f"{path.name} changed since its table was made: rerun fecharac curves + fit"
    assert table.six_component is not is_axisymmetric(spec.geometry)


def test_the_voided_part_is_soft_into_its_voids_and_the_sleeve_stiffens_radially_only():
    """rb1_voided: six cases, x (into the voids) several times softer than y, and softer than
    the plain RB1 it replaces; rb3_sleeved: radial stiffness several times the plain RB3's,
    torsion and axial within 15 % (two layers in series, about the same rubber)."""
    voided = load_bushing(VOIDED / "rb1_voided.toml")
    assert {c.case.value for c in voided.cases} == set(SIX)
    six = read_table(VOIDED / "rb1_voided.table.json").laws
    plain = read_table(DATA / "bushings" / "rb1.table.json").laws
    k = {c: law.initial_stiffness for c, law in six.items()}
    assert k["y"] > 3.0 * k["x"] and k["rx"] > 2.0 * k["ry"]
    assert k["x"] < k["y"] < plain["radial"].initial_stiffness
    sleeved = read_table(VOIDED / "rb3_sleeved.table.json").laws
    rb3 = read_table(DATA / "bushings" / "rb3.table.json").laws
    ratio = {c: sleeved[c].initial_stiffness / rb3[c].initial_stiffness for c in rb3}
    assert ratio["radial"] > 3.0
    assert abs(ratio["torsional"] - 1.0) < 0.15 and abs(ratio["axial"] - 1.0) < 0.15


def test_the_vehicle_variant_is_small_car_but_for_rb1_and_rb3():
    def load(name):
        return tomllib.loads((DATA / "vehicle" / name).read_text())

    base, variant = load("small_car.toml"), load("small_car_voided.toml")
    assert variant["vehicle"].pop("name") == "small_car_voided"
    base["vehicle"].pop("name")
    changed = {"RB1", "RB3"}
    assert {k: v for k, v in variant["bushing"].items() if k not in changed} == \
        {k: v for k, v in base["bushing"].items() if k not in changed}
    variant.pop("bushing"), base.pop("bushing")
    assert variant == base
    car = read_vehicle(DATA / "vehicle" / "small_car_voided.toml")
    rb1 = car.bushings["RB1"]
    assert rb1.kind is BushingType.GENERAL and rb1.orientation == 0.0
    assert car.bushings["RB3"].kind is BushingType.REVOLUTE


def test_voided_study_is_valid_and_carries_the_void_dimensions():
    """The file resolves the voided parts from fe.files and the others from fe.directory; its
    design parameters include the voids' radii and span and the sleeve's radii with their
    units; RB1's y and ry come from radial_y and conical_y; every input file loads."""
    config = load_config(DATA / "pipeline_voided.toml")
    assert config.bushing_files["rb1_voided"] == VOIDED / "rb1_voided.toml"
    assert config.bushing_files["rb3_sleeved"] == VOIDED / "rb3_sleeved.toml"
    assert config.bushing_files["rb2"] == DATA / "bushings" / "rb2.toml"
    found = {(p.bushing, p.parameter): (p.value, p.unit) for p in config.design_variables
             if isinstance(p, DesignParameter)}
    assert found[("rb1_voided", "void1_span")] == (1.745, "rad")
    assert found[("rb1_voided", "void1_inner_radius")] == (0.017, "m")
    assert found[("rb1_voided", "void1_outer_radius")] == (0.027, "m")
    assert found[("rb3_sleeved", "sleeve1_inner_radius")] == (0.0215, "m")
    assert found[("rb3_sleeved", "sleeve1_outer_radius")] == (0.023, "m")
    cases = {(c.bushing, c.component): c.case for c in vehicle_components(config)}
    assert [cases["RB1", c] for c in ("x", "y", "z", "rx", "ry", "rz")] == \
        ["radial", "radial_y", "axial", "conical", "conical_y", "torsional"]
    validate_inputs(config)
    quick = load_config(DATA / "pipeline_voided.toml", quick=True)
    assert {"rb1_void_span", "rb3_sleeve_outer_radius"} <= {dv.name for dv in quick.design_variables}


def _study(tmp_path, old, new):
    text = (DATA / "pipeline_voided.toml").read_text()
    for relative in ("bushings", "vehicle/small_car_voided.toml", "roads/ten_bumps.toml",
                     "bushings/voided/rb1_voided.toml", "bushings/voided/rb3_sleeved.toml"):
        text = text.replace(f'"{relative}"', f'"{DATA / relative}"')
    assert old in text
    path = tmp_path / "study.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, message", [
    ("files = { rb1_voided", "files = { rb9", "key 'fe.files.rb9' = "),
    ("rb1_voided.toml\", rb3", "rb1_missing.toml\", rb3", "key 'fe.files.rb1_voided' = "),
])
def test_bad_fe_files_are_one_line_errors(tmp_path, capsys, old, new, message):
    path = _study(tmp_path, old, new)
    with pytest.raises(PipelineConfigError, match=message):
        load_config(path)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and str(path) in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_the_validation_step_keeps_the_voided_parts_mesh():
    """The pipeline reruns each design parameter at p × 1.02 (validation_step): for every
    dimension of rb1_voided that rerun meshes to the same topology, so that it checks the
    first-order prediction and not a change of discretisation (the counts through the wall are
    rounded from the void's radii, fecharac/mesh.py)."""
    spec = load_bushing(VOIDED / "rb1_voided.toml")
    base = build_mesh(spec.geometry, spec.mesh).mesh.t
    for name in geometry_names(spec.geometry):
        value, _ = dimension(spec.geometry, name)
        moved = with_dimensions(spec.geometry, {name: value * 1.02})
        assert np.array_equal(build_mesh(moved, spec.mesh).mesh.t, base), name


def test_a_void_fillet_is_a_design_variable_when_the_void_has_one(tmp_path):
    """rb1_voided.void1_fillet: refused in one line naming file and key while the shipped void
    has straight ends (fillet 0, where the derivative is one-sided), accepted (value, unit)
    once the copy's void has a fillet."""
    import shutil
    data = tmp_path / "data"
    shutil.copytree(DATA, data)
    study = data / "pipeline_voided.toml"
    text = study.read_text()
    old = 'rb1_void_span = "rb1_voided.void1_span"'
    assert old in text
    study.write_text(text.replace(old, old + '\nrb1_void_fillet = "rb1_voided.void1_fillet"'))
    with pytest.raises(PipelineConfigError) as info:
        load_config(study)
    message = str(info.value)
    assert ("key 'sensitivity.design_variables.rb1_void_fillet' = 'rb1_voided.void1_fillet': "
            "void1_fillet = 0 m (straight ends)") in message and str(study) in message
    assert "\n" not in message
    part = data / "bushings" / "voided" / "rb1_voided.toml"
    part.write_text(part.read_text().replace("mirrored = true", "mirrored = true\nfillet = 0.002"))
    config = load_config(study)
    found = {p.parameter: (p.value, p.unit) for p in config.design_variables
             if isinstance(p, DesignParameter) and p.bushing == "rb1_voided"}
    assert found["void1_fillet"] == (0.002, "m")
