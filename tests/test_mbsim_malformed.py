"""Malformed model files and ``mbsim simulate|describe|modes`` command lines (issue §6).

Every case must end with exit status 2 and exactly one line on stderr that names the file (or
the option), the key and the value; no traceback; the output folder (which already holds an
earlier result) is left exactly as it was.
"""

import json
import os
import textwrap
from pathlib import Path

import pytest

from mbsim.cli import main

BASE = textwrap.dedent("""\
    [model]
    gravity = [0.0, 0.0, -9.81]

    [[body]]
    name = "rod1"
    mass = 1.0
    inertia = [0.0834, 0.0834, 1.0e-4]
    position = [0.5, 0.0, 0.0]

    [[joint]]
    name = "pivot"
    type = "spherical"
    bodies = ["ground", "rod1"]
    point = [0.0, 0.0, 0.0]

    [[bushing]]
    name = "hinge"
    type = "revolute"
    bodies = ["ground", "rod1"]
    point = [0.0, 0.0, 0.0]
    axis = [0.0, 1.0, 0.0]
    radial = { stiffness = 1.0e6 }
    axial = { stiffness = 1.0e6 }
    angular = { stiffness = 1.0e4 }

    [[force]]
    name = "spring"
    type = "spring_damper"
    bodies = ["ground", "rod1"]
    point = [0.0, 0.0, 1.0]
    point_j = [0.5, 0.0, 0.0]
    free_length = 1.0
    stiffness = 100.0
    damping = 2.0

    [simulation]
    t_end = 0.05
    output_step = 0.01
    """)

BODY = '[[body]]\nname = "rod1"\nmass = 1.0\ninertia = [0.0834, 0.0834, 1.0e-4]\nposition = [0.5, 0.0, 0.0]\n'
SIM = ["simulate", "{model}", "--out", "{out}/result.csv", "--quiet"]
JOINT = 'name = "pivot"\ntype = "spherical"\nbodies = ["ground", "rod1"]\npoint = [0.0, 0.0, 0.0]\n'
BUSHING = 'name = "hinge"\ntype = "revolute"\n'
SPRING = 'name = "spring"\ntype = "spring_damper"\n'

# id, edit of BASE ((old, new) replaced once, a string appended, or a list of these), command line,
# fragments the error line must contain besides the file or option ("{model}", "{out}" expand).
MODEL_CASES = [
    ("mass-string", ("mass = 1.0", 'mass = "1.0"'), SIM, ["mass", "'1.0'"]),
    ("mass-bool", ("mass = 1.0", "mass = true"), SIM, ["mass", "True"]),
    ("mass-zero", ("mass = 1.0", "mass = 0.0"), SIM, ["mass", "0.0"]),
    ("mass-nan", ("mass = 1.0", "mass = nan"), SIM, ["mass", "nan"]),
    ("mass-missing", ("mass = 1.0\n", ""), SIM, ["mass"]),
    ("inertia-short", ("inertia = [0.0834, 0.0834, 1.0e-4]", "inertia = [0.0834, 0.0834]"), SIM,
     ["inertia"]),
    ("inertia-negative", ("inertia = [0.0834, 0.0834, 1.0e-4]", "inertia = [0.0834, -0.0834, 1.0e-4]"),
     SIM, ["inertia", "-0.0834"]),
    ("inertia-triangle", ("inertia = [0.0834, 0.0834, 1.0e-4]", "inertia = [0.01, 0.01, 1.0]"), SIM,
     ["inertia"]),
    ("position-string", ("position = [0.5, 0.0, 0.0]", 'position = ["0.5", 0.0, 0.0]'), SIM,
     ["position", "'0.5'"]),
    ("orientation-not-unit", ("position = [0.5, 0.0, 0.0]",
                              "position = [0.5, 0.0, 0.0]\norientation = [1.0, 1.0, 0.0, 0.0]"),
     SIM, ["orientation"]),
    ("body-unknown-key", ("position = [0.5, 0.0, 0.0]", 'position = [0.5, 0.0, 0.0]\ncolour = "red"'),
     SIM, ["colour", "'red'"]),
    ("body-duplicate", "\n[[body]]\nname = \"rod1\"\nmass = 1.0\ninertia = [1.0, 1.0, 1.0]\n"
                       "position = [0.0, 0.0, 0.0]\n", SIM, ["rod1", "name"]),
    ("joint-unknown-body", ('bodies = ["ground", "rod1"]\npoint = [0.0, 0.0, 0.0]\n\n[[bushing]]',
                            'bodies = ["ground", "rodX"]\npoint = [0.0, 0.0, 0.0]\n\n[[bushing]]'),
     SIM, ["bodies", "rodX"]),
    ("joint-self", (JOINT, JOINT.replace('["ground", "rod1"]', '["rod1", "rod1"]')), SIM,
     ["bodies", "rod1"]),
    ("joint-one-body", (JOINT, JOINT.replace('["ground", "rod1"]', '["rod1"]')), SIM, ["bodies"]),
    ("joint-type", ('type = "spherical"', 'type = "hinge"'), SIM, ["type", "hinge", "revolute"]),
    ("joint-needs-axis", ('type = "spherical"', 'type = "revolute"'), SIM, ["axis"]),
    ("joint-axis-not-applicable", (JOINT, JOINT + "axis = [0.0, 0.0, 1.0]\n"), SIM, ["axis"]),
    ("joint-axis-zero", (JOINT, JOINT.replace("spherical", "revolute") + "axis = [0.0, 0.0, 0.0]\n"),
     SIM, ["axis"]),
    ("driver-motion-type", (JOINT, JOINT.replace("spherical", "driver") +
                            'axis = [1.0, 0.0, 0.0]\ncoordinate = "rotation"\n'
                            'motion = { type = "sine", amplitude = 1.0 }\n'), SIM, ["motion", "sine"]),
    ("driver-coordinate", (JOINT, JOINT.replace("spherical", "driver") +
                           'axis = [1.0, 0.0, 0.0]\ncoordinate = "angle"\n'
                           'motion = { type = "polynomial", coefficients = [0.0] }\n'), SIM,
     ["coordinate", "angle"]),
    ("driver-no-coefficients", (JOINT, JOINT.replace("spherical", "driver") +
                                'axis = [1.0, 0.0, 0.0]\ncoordinate = "rotation"\n'
                                'motion = { type = "polynomial", coefficients = [] }\n'), SIM,
     ["coefficients"]),
    ("bushing-type", (BUSHING, BUSHING.replace("revolute", "elastic")), SIM, ["type", "elastic"]),
    ("bushing-missing-component", ("angular = { stiffness = 1.0e4 }\n", ""), SIM, ["angular"]),
    ("bushing-extra-component", ("angular = { stiffness = 1.0e4 }\n",
                                 "angular = { stiffness = 1.0e4 }\nrx = { stiffness = 1.0 }\n"), SIM,
     ["rx"]),
    ("component-both", ("radial = { stiffness = 1.0e6 }",
                        'radial = { stiffness = 1.0e6, table = "rb.table.json" }'), SIM, ["radial"]),
    ("component-negative", ("radial = { stiffness = 1.0e6 }", "radial = { stiffness = -1.0e6 }"), SIM,
     ["stiffness", "-1000000.0"]),
    ("component-case", ("radial = { stiffness = 1.0e6 }",
                        'radial = { table = "rb.table.json", case = "shear" }'), SIM, ["case", "shear"]),
    ("component-table-missing", ("radial = { stiffness = 1.0e6 }", 'radial = { table = "none.table.json" }'),
     SIM, ["radial", "none.table.json"]),
    ("component-table-not-json", ("radial = { stiffness = 1.0e6 }", 'radial = { table = "bad.table.json" }'),
     SIM, ["radial", "bad.table.json"]),
    ("bushing-damping-string", ("angular = { stiffness = 1.0e4 }", 'angular = { stiffness = 1.0e4 }\ndamping = "0.01"'),
     SIM, ["damping", "'0.01'"]),
    ("force-type", (SPRING, SPRING.replace("spring_damper", "rope")), SIM, ["type", "rope"]),
    ("spring-no-free-length", ("free_length = 1.0\n", ""), SIM, ["free_length"]),
    ("spring-curve-lengths", ("stiffness = 100.0", "force_curve = { x = [0.0, 0.1, 0.2], f = [0.0, 10.0] }"),
     SIM, ["force_curve"]),
    ("spring-two-laws", ("stiffness = 100.0", "stiffness = 100.0\nforce_curve = { x = [0.0, 0.1], f = [0.0, 10.0] }"),
     SIM, ["force_curve"]),
    ("bump-stop-side", "\n[[force]]\nname = \"stop\"\ntype = \"bump_stop\"\nbodies = [\"ground\", \"rod1\"]\n"
                       "point = [0.0, 0.0, 1.0]\npoint_j = [0.5, 0.0, 0.0]\ncontact_length = 0.5\n"
                       "stiffness = 1.0e4\nside = \"both\"\n", SIM, ["side", "both"]),
    ("load-unknown-body", "\n[[force]]\nname = \"push\"\ntype = \"applied_load\"\nbody = \"nobody\"\n"
                          "force = [0.0, 0.0, 1.0]\n", SIM, ["body", "nobody"]),
    ("t-end-negative", ("t_end = 0.05", "t_end = -1.0"), SIM, ["t_end", "-1.0"]),
    ("t-end-huge", ("t_end = 0.05", "t_end = 1.0e9"), SIM, ["t_end", "1000000000.0"]),
    ("rtol-large", ("t_end = 0.05", "t_end = 0.05\nrtol = 0.5"), SIM, ["rtol", "0.5"]),
    ("atol-zero", ("t_end = 0.05", "t_end = 0.05\natol = 0.0"), SIM, ["atol", "0.0"]),
    ("method", ("t_end = 0.05", 't_end = 0.05\nmethod = "euler"'), SIM, ["method", "euler", "radau5"]),
    ("redundant", ("t_end = 0.05", 't_end = 0.05\nredundant = "ignore"'), SIM, ["redundant", "ignore"]),
    ("output-step-tiny", ("output_step = 0.01", "output_step = 1.0e-12"), SIM, ["output_step", "1e-12"]),
    ("no-t-end", ("t_end = 0.05\n", ""), SIM, ["t_end"]),
    ("top-level-unknown", "\n[output]\nfolder = \"x\"\n", SIM, ["output"]),
    ("gravity-missing", ("gravity = [0.0, 0.0, -9.81]\n", ""), SIM, ["gravity"]),
    ("gravity-string", ("gravity = [0.0, 0.0, -9.81]", 'gravity = [0.0, 0.0, "-9.81"]'), SIM,
     ["gravity", "'-9.81'"]),
    ("body-not-array", [("[model]", "body = 3\n[model]"), (BODY, "")], SIM, ["body", "3"]),
    ("not-toml", "\n[model\n", SIM, ["TOML"]),
    ("unsatisfiable", "\n[[joint]]\nname = \"short\"\ntype = \"distance\"\nbodies = [\"ground\", \"rod1\"]\n"
                      "point = [0.0, 0.0, 0.0]\npoint_j = [0.5, 0.0, 0.0]\nlength = 0.2\n", SIM, ["short"]),
    ("redundant-error", [("t_end = 0.05", 't_end = 0.05\nredundant = "error"'),
                         "\n[[joint]]\nname = \"again\"\ntype = \"spherical\"\nbodies = [\"ground\", \"rod1\"]\n"
                         "point = [0.0, 0.0, 0.0]\n"], SIM, ["again", "redundant"]),
    ("describe-mass-string", ("mass = 1.0", 'mass = "1.0"'), ["describe", "{model}"], ["mass", "'1.0'"]),
    ("modes-joint-type", ('type = "spherical"', 'type = "hinge"'), ["modes", "{model}", "--out", "{out}/modes.json"],
     ["type", "hinge"]),
]

OPTION_CASES = [
    ("rtol-negative", SIM + ["--rtol", "-1"], "--rtol", ["-1"]),
    ("rtol-text", SIM + ["--rtol", "abc"], "--rtol", ["abc"]),
    ("rtol-large", SIM + ["--rtol", "0.5"], "--rtol", ["0.5"]),
    ("atol-zero", SIM + ["--atol", "0"], "--atol", ["0"]),
    ("t-end-negative", SIM + ["--t-end", "-5"], "--t-end", ["-5"]),
    ("t-end-nan", SIM + ["--t-end", "nan"], "--t-end", ["nan"]),
    ("output-step-zero", SIM + ["--output-step", "0"], "--output-step", ["0"]),
    ("output-step-tiny", SIM + ["--output-step", "1e-12"], "--output-step", ["1e-12"]),
    ("method", SIM + ["--method", "euler"], "--method", ["euler"]),
    ("out-is-folder", ["simulate", "{model}", "--out", "{out}", "--quiet"], "--out", ["{out}"]),
    ("out-collides-with-summary", ["simulate", "{model}", "--out", "{out}/result.json", "--quiet"], "--out",
     ["{out}/result.json"]),
    ("out-under-a-file", ["simulate", "{model}", "--out", "{out}/previous.csv/result.csv", "--quiet"], "--out",
     ["{out}/previous.csv"]),
    ("out-missing", ["simulate", "{model}", "--quiet"], "--out", []),
    ("unknown-option", SIM + ["--fast"], "--fast", []),
    ("model-not-found", ["simulate", "{out}/../none.toml", "--out", "{out}/result.csv"], "none.toml",
     ["not found"]),
    ("model-is-folder", ["simulate", "{out}", "--out", "{out}/result.csv"], "{out}", ["folder"]),
    ("modes-out-folder", ["modes", "{model}", "--out", "{out}"], "--out", ["{out}"]),
    ("describe-not-found", ["describe", "{out}/../none.toml"], "none.toml", ["not found"]),
]


def _snapshot(folder):
    paths = [Path(d, f) for d, _, files in os.walk(folder) for f in files]
    return {str(p.relative_to(folder)): p.read_bytes() for p in paths}


@pytest.fixture
def place(tmp_path):
    """A folder with the model's stiffness tables and an output folder holding an earlier result."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "previous.csv").write_text("time\n0.0\n")
    (tmp_path / "bad.table.json").write_text("{not json")
    law = {"x": [0.0, 0.01], "f": [0.0, 100.0], "k": [1.0e4, 1.0e4]}
    (tmp_path / "rb.table.json").write_text(json.dumps(
        {"format": "fecharac.stiffness-table", "version": 1, "bushing": "rb",
         "cases": {c: law for c in ("radial", "axial", "torsional", "conical", "spherical")}}))
    return tmp_path


def _run(argv, capsys):
    try:
        code = main(argv)
    except BaseException as exc:          # noqa: BLE001 — an escaping exception is a failed case
        code = f"raised {exc!r}"
    return code, capsys.readouterr().err


def _check(place, argv, names, capsys):
    out = place / "out"
    before = _snapshot(out)
    code, err = _run(argv, capsys)
    lines = err.strip().splitlines()
    assert code == 2, f"exit {code}; stderr {err!r}"
    assert "Traceback" not in err
    assert len(lines) == 1, lines
    missing = [n for n in names if n not in lines[0]]
    assert not missing, f"{missing} not named in {lines[0]!r}"
    assert _snapshot(out) == before


def _expand(items, place, model):
    return [s.format(model=model, out=place / "out") for s in items]


@pytest.mark.parametrize("edit, argv, names", [c[1:] for c in MODEL_CASES], ids=[c[0] for c in MODEL_CASES])
def test_malformed_model_file(place, edit, argv, names, capsys):
    text = BASE
    for step in edit if isinstance(edit, list) else [edit]:
        if isinstance(step, tuple):
            assert text.count(step[0]) == 1, step[0]
            text = text.replace(*step)
        else:
            text += step
    model = place / "model.toml"
    model.write_text(text)
    _check(place, _expand(argv, place, model), [str(model)] + _expand(names, place, model), capsys)


@pytest.mark.parametrize("argv, where, names", [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES])
def test_malformed_command_line(place, argv, where, names, capsys):
    model = place / "model.toml"
    model.write_text(BASE)
    _check(place, _expand(argv, place, model), _expand([where] + names, place, model), capsys)


def test_the_base_model_is_valid(place, capsys):
    model = place / "model.toml"
    model.write_text(BASE)
    out = place / "out" / "result.csv"
    assert main(["simulate", str(model), "--out", str(out), "--quiet"]) == 0
    assert out.is_file() and out.with_suffix(".json").is_file()
