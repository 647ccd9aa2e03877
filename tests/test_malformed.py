"""Malformed-input corpus of fecharac and the stiffness-table reader.

Every case is bad input and must end the same way: exit status 2, exactly one line on stderr
naming the file (or option), the key and the value, no traceback, and nothing written or
changed on disk (the names and modification times of every file under the test's folder are
the same before and after).
"""

import json
import os
import shutil

import pytest

from bushride.cli import run
from bushride.table import TableError, read_table
from fecharac.cli import main
from bushing_files import coarse_bushing

CYLINDRICAL = coarse_bushing("corpus", cases=("radial", "torsional"))

SPHERICAL = """\
name = "ball"
[geometry]
kind = "spherical"
inner_radius = 0.015
outer_radius = 0.025
[mesh]
radial = 1
circumferential = 8
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2.0e-9
[cases]
spherical = { max = 0.002, steps = 2 }
"""


TORSIONAL = "torsional = { max = 0.1745, steps = 3 }\n"
NAMED = '[[cases.radial_along]]\nname = "{}"\ndirection = {}\n{}\nsteps = 2\n'
"""A named radial case: name, direction, the max line."""


def snapshot(folder):
    """Relative path → modification time (ns) of everything under ``folder``."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            out[os.path.relpath(path, folder)] = os.lstat(path).st_mtime_ns
    return out


def one_line(capsys, expected):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for text in expected:
        assert text in lines[0], (text, lines[0])


# --- bushing files -------------------------------------------------------------------------

# (id, base text, old, new, expected texts besides the file name)
BUSHING = [
    ("toml-syntax", CYLINDRICAL, 'name = "corpus"', 'name = "corpus"\n[', ["TOML"]),
    ("name-missing", CYLINDRICAL, 'name = "corpus"\n', "", ["'name'", "missing"]),
    ("name-empty", CYLINDRICAL, 'name = "corpus"', 'name = ""', ["'name'", "''"]),
    ("name-number", CYLINDRICAL, 'name = "corpus"', "name = 3", ["'name'", "3"]),
    ("top-unknown", CYLINDRICAL, 'name = "corpus"', 'name = "corpus"\ncolour = "red"',
     ["'colour'", "'red'"]),
    ("geometry-missing", CYLINDRICAL, '[geometry]\nkind = "cylindrical"\ninner_radius = 0.012\n'
     'outer_radius = 0.030\nlength = 0.050\n', "", ["'geometry'", "missing"]),
    ("geometry-kind", CYLINDRICAL, 'kind = "cylindrical"', 'kind = "conical"',
     ["'geometry.kind'", "'conical'", "cylindrical"]),
    ("inner-ge-outer", CYLINDRICAL, "inner_radius = 0.012", "inner_radius = 0.040",
     ["'geometry.inner_radius'", "0.04"]),
    ("inner-zero", CYLINDRICAL, "inner_radius = 0.012", "inner_radius = 0.0",
     ["'geometry.inner_radius'", "0.0"]),
    ("length-negative", CYLINDRICAL, "length = 0.050", "length = -0.05",
     ["'geometry.length'", "-0.05"]),
    ("length-huge", CYLINDRICAL, "length = 0.050", "length = 50.0",
     ["'geometry.length'", "50.0"]),
    ("outer-huge", CYLINDRICAL, "outer_radius = 0.030", "outer_radius = 3e3",
     ["'geometry.outer_radius'", "3000.0"]),
    ("length-string", CYLINDRICAL, "length = 0.050", 'length = "50 mm"',
     ["'geometry.length'", "'50 mm'"]),
    ("length-bool", CYLINDRICAL, "length = 0.050", "length = true",
     ["'geometry.length'", "True"]),
    ("length-nan", CYLINDRICAL, "length = 0.050", "length = nan",
     ["'geometry.length'", "nan"]),
    ("geometry-unknown", CYLINDRICAL, "length = 0.050", "length = 0.05\ncolour = 'red'",
     ["'geometry.colour'", "'red'"]),
    ("outer-missing", CYLINDRICAL, "outer_radius = 0.030\n", "",
     ["'geometry.outer_radius'", "missing"]),
    ("cylinder-without-length", CYLINDRICAL, "length = 0.050\n", "",
     ["'geometry.length'", "missing"]),
    ("sphere-with-length", SPHERICAL, "outer_radius = 0.025", "outer_radius = 0.025\nlength = 0.05",
     ["'geometry.length'", "0.05"]),
    ("mesh-radial-zero", CYLINDRICAL, "radial = 2\n", "radial = 0\n", ["'mesh.radial'", "0"]),
    ("mesh-radial-float", CYLINDRICAL, "radial = 2\n", "radial = 2.5\n",
     ["'mesh.radial'", "2.5"]),
    ("mesh-circ-few", CYLINDRICAL, "circumferential = 10", "circumferential = 4",
     ["'mesh.circumferential'", "4"]),
    ("mesh-huge", CYLINDRICAL, "radial = 2\ncircumferential = 10\naxial = 3",
     "radial = 1000\ncircumferential = 1000\naxial = 100", ["'mesh", "1000"]),
    ("mesh-total", CYLINDRICAL, "radial = 2\ncircumferential = 10\naxial = 3",
     "radial = 60\ncircumferential = 200\naxial = 100", ["'mesh'", "1200000"]),
    ("mesh-unknown", CYLINDRICAL, "axial = 3\n", "axial = 3\nlayers = 2\n",
     ["'mesh.layers'", "2"]),
    ("sphere-circ-not-4n", SPHERICAL, "circumferential = 8", "circumferential = 10",
     ["'mesh.circumferential'", "10"]),
    ("sphere-mesh-axial", SPHERICAL, "circumferential = 8", "circumferential = 8\naxial = 3",
     ["'mesh.axial'", "3"]),
    ("sphere-mesh-grading", SPHERICAL, "circumferential = 8",
     "circumferential = 8\naxial_grading = 0.5", ["'mesh.axial_grading'", "0.5"]),
    ("mesh-grading-one", CYLINDRICAL, "axial = 3\n", "axial = 3\naxial_grading = 1.0\n",
     ["'mesh.axial_grading'", "1.0"]),
    ("cases-missing", CYLINDRICAL, "[cases]\nradial = { max = 0.003, steps = 3 }\n"
     "torsional = { max = 0.1745, steps = 3 }\n", "", ["'cases'", "missing"]),
    ("cases-empty", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }\n"
     "torsional = { max = 0.1745, steps = 3 }\n", "", ["'cases'"]),
    ("case-unknown", CYLINDRICAL, "torsional = {", "twisting = {", ["'cases.twisting'"]),
    ("case-of-other-kind", SPHERICAL, "spherical = {", "radial = {", ["'cases.radial'"]),
    ("steps-negative", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.003, steps = -3 }", ["'cases.radial.steps'", "-3"]),
    ("steps-billion", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.003, steps = 1000000000 }", ["'cases.radial.steps'", "1000000000"]),
    ("steps-float", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.003, steps = 3.0 }", ["'cases.radial.steps'", "3.0"]),
    ("max-zero", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.0, steps = 3 }", ["'cases.radial.max'", "0.0"]),
    ("max-inf", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = inf, steps = 3 }", ["'cases.radial.max'", "inf"]),
    ("radial-beyond-thickness", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.018, steps = 3 }", ["'cases.radial.max'", "0.018", "thickness"]),
    ("sphere-beyond-thickness", SPHERICAL, "spherical = { max = 0.002, steps = 2 }",
     "spherical = { max = 0.0105, steps = 2 }", ["'cases.spherical.max'", "0.0105", "thickness"]),
    ("torsion-huge", CYLINDRICAL, "torsional = { max = 0.1745, steps = 3 }",
     "torsional = { max = 6.5, steps = 3 }", ["'cases.torsional.max'", "6.5"]),
    ("conical-huge", CYLINDRICAL, "torsional = { max = 0.1745, steps = 3 }",
     "conical = { max = 1.2, steps = 3 }", ["'cases.conical.max'", "1.2"]),
    ("case-extra-key", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }",
     "radial = { max = 0.003, steps = 3, unit = 'mm' }", ["'cases.radial.unit'", "'mm'"]),
    ("case-not-table", CYLINDRICAL, "radial = { max = 0.003, steps = 3 }", "radial = 0.003",
     ["'cases.radial'", "0.003"]),
    ("named-duplicate", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format("fore", 0.4, "max = 0.003")
     + NAMED.format("fore", 0.9, "max = 0.003"),
     ["key 'cases.radial_along[\"fore\"].name' = 'fore'", "unique"]),
    ("named-built-in", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format("radial_y", 0.4,
                                                                         "max = 0.003"),
     ["key 'cases.radial_along[\"radial_y\"].name' = 'radial_y'", "built-in"]),
    ("named-bad-name", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format("Fore 1", 0.4,
                                                                         "max = 0.003"),
     ["key 'cases.radial_along[\"Fore 1\"].name' = 'Fore 1'"]),
    ("named-direction", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format("fore", 7.0,
                                                                          "max = 0.003"),
     ["key 'cases.radial_along[\"fore\"].direction' = 7.0"]),
    ("named-max-missing", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format("fore", 0.4, ""),
     ["key 'cases.radial_along[\"fore\"].max' is missing"]),
    ("named-beyond-thickness", CYLINDRICAL, TORSIONAL, TORSIONAL + NAMED.format(
        "fore", 0.4, "max = 0.018"), ["key 'cases.radial_along[\"fore\"].max' = 0.018",
                                      "thickness"]),
    ("named-spherical", SPHERICAL, "steps = 2 }\n", "steps = 2 }\n" + NAMED.format(
        "fore", 0.4, "max = 0.001"), ["key 'cases.radial_along'", "spherical"]),
    ("solver-rtol", CYLINDRICAL, "[cases]", "[solver]\nrtol = -1\n[cases]",
     ["'solver.rtol'", "-1"]),
    ("solver-unknown", CYLINDRICAL, "[cases]", "[solver]\ntolerance = 1e-6\n[cases]",
     ["'solver.tolerance'", "1e-06"]),
    ("solver-iterations", CYLINDRICAL, "[cases]", "[solver]\nmax_iterations = 0\n[cases]",
     ["'solver.max_iterations'", "0"]),
]

# --- the [material] section ----------------------------------------------------------------

MR = 'model = "mooney-rivlin"\nC10 = 0.5e6\nC01 = 0.125e6\nD1 = 2.0e-9\n'
MATERIAL = [
    ("model-unknown", 'model = "arruda-boyce"\nD1 = 1e-9\n',
     ["'material.model'", "'arruda-boyce'", "neo-hookean"]),
    ("model-missing", "C10 = 1e6\nD1 = 1e-9\n", ["'material.model'", "missing"]),
    ("key-of-other-model", 'model = "neo-hookean"\nC10 = 1e6\nC01 = 1e5\nD1 = 1e-9\n',
     ["'material.C01'", "100000.0"]),
    ("mr-without-c01", 'model = "mooney-rivlin"\nC10 = 1e6\nD1 = 1e-9\n',
     ["'material.C01'", "missing"]),
    ("d1-missing", 'model = "neo-hookean"\nC10 = 1e6\n', ["'material.D1'", "missing"]),
    ("d1-zero", 'model = "neo-hookean"\nC10 = 1e6\nD1 = 0.0\n', ["'material.D1'", "0.0"]),
    ("d1-negative", 'model = "neo-hookean"\nC10 = 1e6\nD1 = -1e-9\n',
     ["'material.D1'", "-1e-09"]),
    ("d1-inf", 'model = "neo-hookean"\nC10 = 1e6\nD1 = inf\n', ["'material.D1'", "inf"]),
    ("d3-without-d2", 'model = "neo-hookean"\nC10 = 1e6\nD1 = 1e-9\nD3 = 1e-7\n',
     ["'material.D3'", "1e-07"]),
    ("c10-string", 'model = "neo-hookean"\nC10 = "soft"\nD1 = 1e-9\n',
     ["'material.C10'", "'soft'"]),
    ("c10-negative", 'model = "neo-hookean"\nC10 = -1e6\nD1 = 1e-9\n',
     ["'material.C10'", "-1000000.0"]),
    ("c10-huge", 'model = "neo-hookean"\nC10 = 1e12\nD1 = 1e-9\n',
     ["'material.C10'", "1000000000000.0"]),
    ("mr-negative-mu0", 'model = "mooney-rivlin"\nC10 = 0.2e6\nC01 = -0.3e6\nD1 = 1e-9\n',
     ["'material.C01'", "-300000.0"]),
    ("poly-order-4", 'model = "polynomial"\nC10 = 1e6\nC22 = 5.0\nD1 = 1e-9\n',
     ["'material.C22'", "5.0"]),
    ("ogden-lengths", 'model = "ogden"\nmu = [0.6e6, 1e3]\nalpha = [1.3]\nD1 = 1e-9\n',
     ["'material.alpha'", "[1.3]"]),
    ("ogden-negative-mu", 'model = "ogden"\nmu = [0.6e6, -1e3]\nalpha = [1.3, 2.0]\nD1 = 1e-9\n',
     ["'material.mu", "-1000.0"]),
    ("ogden-alpha-zero", 'model = "ogden"\nmu = [0.6e6]\nalpha = [0.0]\nD1 = 1e-9\n',
     ["'material.alpha", "0.0"]),
    ("ogden-mu-scalar", 'model = "ogden"\nmu = 0.6e6\nalpha = [2.0]\nD1 = 1e-9\n',
     ["'material.mu'", "600000.0"]),
    ("material-not-table", None, ["'material'", "'rubber'"]),
]


def _bad_curves(tmp_path, capsys, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    before = snapshot(tmp_path)
    assert main(["curves", str(path), "--out", str(out)]) == 2
    one_line(capsys, [str(path)] + expected)
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("text, old, new, expected", [c[1:] for c in BUSHING],
                         ids=[c[0] for c in BUSHING])
def test_bad_bushing_file(tmp_path, capsys, text, old, new, expected):
    assert old in text
    _bad_curves(tmp_path, capsys, text.replace(old, new, 1), expected)


@pytest.mark.parametrize("body, expected", [c[1:] for c in MATERIAL], ids=[c[0] for c in MATERIAL])
def test_bad_material_section(tmp_path, capsys, body, expected):
    old = "[material]\n" + MR
    assert old in CYLINDRICAL
    if body is None:   # a value where a table is wanted
        text = 'material = "rubber"\n' + CYLINDRICAL.replace(old, "")
    else:
        text = CYLINDRICAL.replace(old, "[material]\n" + body)
    _bad_curves(tmp_path, capsys, text, expected)


# --- stiffness tables ----------------------------------------------------------------------

def good_table():
    return {"format": "fecharac.stiffness-table", "version": 1, "bushing": "rb1",
            "law": "odd cubic Hermite on knots x >= 0, linear beyond the last knot",
            "provenance": {"input_hash": "0" * 64},
            "cases": {
                "radial": {"unit_x": "m", "unit_f": "N", "x": [0.0, 0.001, 0.002],
                           "f": [0.0, 1000.0, 2100.0], "k": [1.0e6, 1.05e6, 1.1e6],
                           "max_fit_error": 0.0},
                "torsional": {"unit_x": "rad", "unit_f": "N m", "x": [0.0, 0.1, 0.2],
                              "f": [0.0, 2.0, 4.2], "k": [20.0, 21.0, 22.0],
                              "max_fit_error": None}}}


def _set(path, value):
    def edit(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        if value is _DELETE:
            del doc[last]
        else:
            doc[last] = value
    return edit


_DELETE = object()

# (id, edit of the parsed document or raw text, expected texts besides the file name)
TABLE = [
    ("not-json", "{ not json", ["JSON"]),
    ("top-level-list", "[1, 2]", ["the document", "[1, 2]"]),
    ("format", _set(["format"], "mbsim.table"), ["'format'", "'mbsim.table'"]),
    ("version", _set(["version"], 3), ["'version'", "3"]),
    ("format-missing", _set(["format"], _DELETE), ["'format'", "missing"]),
    ("cases-missing", _set(["cases"], _DELETE), ["'cases'", "missing"]),
    ("cases-empty", _set(["cases"], {}), ["'cases'", "{}"]),
    ("case-name", lambda d: d["cases"].update(shear=d["cases"].pop("radial")),
     ["'cases.shear'"]),
    ("unit-x-rotation", _set(["cases", "torsional", "unit_x"], "m"),
     ["'cases.torsional.unit_x'", "'m'"]),
    ("unit-f-translation", _set(["cases", "radial", "unit_f"], "N m"),
     ["'cases.radial.unit_f'", "'N m'"]),
    ("unit-x-missing", _set(["cases", "radial", "unit_x"], _DELETE),
     ["'cases.radial.unit_x'", "missing"]),
    ("x-missing", _set(["cases", "radial", "x"], _DELETE), ["'cases.radial.x'", "missing"]),
    ("x-not-from-zero", _set(["cases", "radial", "x"], [0.0005, 0.001, 0.002]),
     ["'cases.radial.x'", "0.0005"]),
    ("x-not-increasing", _set(["cases", "radial", "x"], [0.0, 0.002, 0.002]),
     ["'cases.radial.x'", "0.002"]),
    ("f0-not-zero", _set(["cases", "radial", "f"], [5.0, 1000.0, 2100.0]),
     ["'cases.radial.f'", "5.0"]),
    ("f-decreasing", _set(["cases", "radial", "f"], [0.0, 1000.0, 900.0]),
     ["'cases.radial.f'", "900.0"]),
    ("k-negative", _set(["cases", "radial", "k"], [1.0e6, -1.0, 1.1e6]),
     ["'cases.radial.k", "-1.0"]),
    ("k-nan", _set(["cases", "radial", "k"], [1.0e6, float("nan"), 1.1e6]),
     ["'cases.radial.k", "nan"]),
    ("x-string", _set(["cases", "radial", "x"], "0, 1, 2"), ["'cases.radial.x'", "'0, 1, 2'"]),
    ("lengths", _set(["cases", "radial", "k"], [1.0e6, 1.1e6]),
     ["'cases.radial.k'", "[1000000.0, 1100000.0]"]),
    ("one-knot", lambda d: d["cases"]["radial"].update(x=[0.0], f=[0.0], k=[1.0e6]),
     ["'cases.radial.x'", "[0.0]"]),
    ("bushing-missing", _set(["bushing"], _DELETE), ["'bushing'", "missing"]),
    ("unknown-key", _set(["colour"], "red"), ["'colour'", "'red'"]),
    ("fit-error-negative", _set(["cases", "radial", "max_fit_error"], -0.1),
     ["'cases.radial.max_fit_error'", "-0.1"]),
]


def good_six_table():
    """A six-component table (version 2): the radial law on x, y, z, the torsional one on
    rx, ry, rz."""
    doc = good_table()
    radial, torsional = doc["cases"].pop("radial"), doc.pop("cases")["torsional"]
    doc["version"] = 2
    doc["components"] = {**{c: dict(radial) for c in ("x", "y", "z")},
                         **{c: dict(torsional) for c in ("rx", "ry", "rz")}}
    return doc


def _torsional_law_on(component):
    def edit(doc):
        doc["components"][component] = dict(good_table()["cases"]["torsional"])
    return edit


SIX_TABLE = [
    ("rotation-law-on-x", _torsional_law_on("x"), ["'components.x.unit_x'", "'rad'"]),
    ("rotation-law-on-z", _torsional_law_on("z"), ["'components.z.unit_x'", "'rad'"]),
    ("translation-unit-on-rz", _set(["components", "rz", "unit_f"], "N"),
     ["'components.rz.unit_f'", "'N'"]),
    ("component-missing", _set(["components", "ry"], _DELETE),
     ["'components.ry'", "missing"]),
    ("component-unknown", _set(["components", "radial"], {}), ["'components.radial'"]),
    ("version-1", _set(["version"], 1), ["'version'", "1"]),
    ("cases-and-components", _set(["cases"], good_table()["cases"]),
     ["'components'", "not both"]),
]


@pytest.mark.parametrize("edit, expected", [c[1:] for c in TABLE], ids=[c[0] for c in TABLE])
def test_bad_stiffness_table(tmp_path, capsys, edit, expected):
    _bad_table(tmp_path, capsys, edit, expected, good_table)


@pytest.mark.parametrize("edit, expected", [c[1:] for c in SIX_TABLE],
                         ids=[c[0] for c in SIX_TABLE])
def test_bad_six_component_table(tmp_path, capsys, edit, expected):
    _bad_table(tmp_path, capsys, edit, expected, good_six_table)


def test_the_good_six_component_table_reads(tmp_path):
    path = tmp_path / "six.table.json"
    path.write_text(json.dumps(good_six_table()))
    table = read_table(path)
    assert table.six_component and list(table.laws) == ["x", "y", "z", "rx", "ry", "rz"]
    assert table.component_law("rz", rotation=True).f[-1] == 4.2


def _bad_table(tmp_path, capsys, edit, expected, good):
    path = tmp_path / "bad.table.json"
    if isinstance(edit, str):
        path.write_text(edit)
    else:
        doc = good()
        edit(doc)
        path.write_text(json.dumps(doc))
    before = snapshot(tmp_path)
    assert run("mbsim", lambda: read_table(path) and 0, (TableError,)) == 2
    one_line(capsys, [str(path)] + expected)
    assert snapshot(tmp_path) == before


def test_good_table_of_the_corpus_reads(tmp_path):
    """The corpus's base table is valid, so each case above fails for its own edit alone."""
    path = tmp_path / "good.table.json"
    path.write_text(json.dumps(good_table()))
    assert read_table(path).law("radial").force(0.001) == pytest.approx(1000.0)


# --- command lines -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def curves_run(tmp_path_factory):
    """A complete, valid ``fecharac curves`` output folder (coarse mesh, two cases)."""
    root = tmp_path_factory.mktemp("run")
    bushing = root / "corpus.toml"
    bushing.write_text(CYLINDRICAL)
    assert main(["curves", str(bushing), "--out", str(root / "curves")]) == 0
    return root / "curves"


@pytest.fixture
def place(tmp_path, curves_run):
    """A fresh copy of the valid bushing file and the valid curves folder in ``tmp_path``."""
    (tmp_path / "ok.toml").write_text(CYLINDRICAL)
    shutil.copytree(curves_run, tmp_path / "curves")
    (tmp_path / "a-file").write_text("not a folder\n")
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "holiday.jpg").write_bytes(b"\xff\xd8")
    return tmp_path


def _rewrite_run(key, value):
    def edit(folder):
        path = folder / "curves" / "run.json"
        doc = json.loads(path.read_text())
        if value is _DELETE:
            del doc[key]
        else:
            doc[key] = value
        path.write_text(json.dumps(doc))
    return edit


def _append_row(folder):
    with open(folder / "curves" / "radial.csv", "a") as fh:
        fh.write("4.0000000000e-03,9.9999999999e+02\n")


def _copy_csv(folder):
    shutil.copy(folder / "curves" / "radial.csv", folder / "curves" / "axial.csv")


# (id, setup of the folder, arguments with {d} for the folder, expected texts)
COMMAND = [
    ("no-command", None, [], ["fecharac"]),
    ("unknown-command", None, ["frobnicate"], ["'frobnicate'"]),
    ("curves-no-out", None, ["curves", "{d}/ok.toml"], ["--out"]),
    ("curves-unknown-option", None, ["curves", "{d}/ok.toml", "--out", "{d}/new", "--colour"],
     ["--colour"]),
    ("curves-bad-case", None, ["curves", "{d}/ok.toml", "--out", "{d}/new", "--cases",
                               "radial,bogus"], ["--cases", "'bogus'", "ok.toml"]),
    ("curves-case-not-in-file", None, ["curves", "{d}/ok.toml", "--out", "{d}/new", "--cases",
                                       "axial"], ["--cases", "'axial'"]),
    ("curves-missing-file", None, ["curves", "{d}/missing.toml", "--out", "{d}/new"],
     ["missing.toml"]),
    ("curves-file-is-folder", None, ["curves", "{d}/photos", "--out", "{d}/new"], ["photos"]),
    ("curves-out-is-file", None, ["curves", "{d}/ok.toml", "--out", "{d}/a-file"],
     ["--out", "a-file"]),
    ("curves-out-under-file", None, ["curves", "{d}/ok.toml", "--out", "{d}/a-file/out"],
     ["--out", "a-file"]),
    ("curves-out-foreign", None, ["curves", "{d}/ok.toml", "--out", "{d}/photos"],
     ["--out", "photos"]),
    ("curves-out-holds-bushing", lambda d: shutil.copy(d / "ok.toml", d / "curves" / "ok.toml"),
     ["curves", "{d}/curves/ok.toml", "--out", "{d}/curves"], ["--out", "holds the bushing"]),
    ("fit-no-out", None, ["fit", "{d}/curves"], ["--out"]),
    ("fit-missing-dir", None, ["fit", "{d}/nothing", "--out", "{d}/t.json"], ["nothing"]),
    ("fit-dir-is-file", None, ["fit", "{d}/a-file", "--out", "{d}/t.json"], ["a-file"]),
    ("fit-foreign-dir", None, ["fit", "{d}/photos", "--out", "{d}/t.json"], ["photos"]),
    ("fit-out-is-folder", None, ["fit", "{d}/curves", "--out", "{d}/photos"],
     ["--out", "photos"]),
    ("fit-out-under-file", None, ["fit", "{d}/curves", "--out", "{d}/a-file/t.json"],
     ["--out", "a-file"]),
    ("fit-changed-csv", _append_row, ["fit", "{d}/curves", "--out", "{d}/t.json"],
     ["radial.csv", "sha256"]),
    ("fit-extra-csv", _copy_csv, ["fit", "{d}/curves", "--out", "{d}/t.json"], ["axial.csv"]),
    ("fit-missing-csv", lambda d: (d / "curves" / "torsional.csv").unlink(),
     ["fit", "{d}/curves", "--out", "{d}/t.json"], ["torsional.csv"]),
    ("fit-no-run-json", lambda d: (d / "curves" / "run.json").unlink(),
     ["fit", "{d}/curves", "--out", "{d}/t.json"], ["run.json"]),
    ("fit-no-input-hash", _rewrite_run("input_hash", _DELETE),
     ["fit", "{d}/curves", "--out", "{d}/t.json"], ["run.json", "'input_hash'"]),
    ("fit-bad-run-json", lambda d: (d / "curves" / "run.json").write_text("{"),
     ["fit", "{d}/curves", "--out", "{d}/t.json"], ["run.json"]),
]


@pytest.mark.parametrize("setup, argv, expected", [c[1:] for c in COMMAND],
                         ids=[c[0] for c in COMMAND])
def test_bad_command_line(place, capsys, setup, argv, expected):
    if setup is not None:
        setup(place)
    before = snapshot(place)
    assert main([a.replace("{d}", str(place)) for a in argv]) == 2
    one_line(capsys, expected)
    assert snapshot(place) == before
