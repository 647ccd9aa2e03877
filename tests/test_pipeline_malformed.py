"""Malformed-input corpus of the pipeline file and the ``pipeline run`` command line.

Every case must end before any work with exit status 2 and exactly one stderr line that names
the file (or option), the key and the value, with no traceback, and must leave the output
folder as it was (an earlier run's files untouched, nothing added).
"""

from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline_files import DATA, study_file

COMFORT_SPEEDS = "speeds = [25.0]                    # m/s (90 km/h); 50-130 km/h: [13.9, 19.4, 25.0, 30.6, 36.1]"

PIPELINE_CASES = [
    # (id, (old, new) edit of the shipped study, words the message must contain)
    ("unknown-top-level", ("[fe]\n", "colour = 1\n[fe]\n"), ["colour", "valid"]),
    ("missing-fe", ("[fe]\n", "[fee]\n"), ["fee"]),
    ("bushings-not-table", ('bushings = { rb1 = "RB1", rb2 = "RB2", rb3 = "RB3", sb = "SB" }', "bushings = 3"),
     ["fe.bushings", "3"]),
    ("bushings-empty", ('bushings = { rb1 = "RB1", rb2 = "RB2", rb3 = "RB3", sb = "SB" }', "bushings = {}"),
     ["fe.bushings"]),
    ("unknown-target", ('rb1 = "RB1"', 'rb1 = "RB9"'), ["fe.bushings", "RB9"]),
    ("missing-bushing-file", ('rb1 = "RB1"', 'rb7 = "RB1"'), ["rb7"]),
    ("vehicle-missing", ('"' + str(DATA / "vehicle/small_car.toml") + '"', '"/nonexistent/car.toml"'),
     ["ride.vehicle", "car.toml"]),
    ("road-missing", ('"' + str(DATA / "roads/ten_bumps.toml") + '"', '"/nonexistent/road.toml"'),
     ["ride.road", "road.toml"]),
    ("vehicle-number", ('"' + str(DATA / "vehicle/small_car.toml") + '"', "3"), ["ride.vehicle", "3"]),
    ("speeds-string", ("speeds = [16.666666666666668, 25.0, 33.333333333333336]", 'speeds = ["90"]'),
     ["ride.speeds", "'90'"]),
    ("speeds-bool", ("speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = [true]"),
     ["ride.speeds", "True"]),
    ("speeds-negative", ("speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = [-25.0]"),
     ["ride.speeds", "-25"]),
    ("speeds-empty", ("speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = []"),
     ["ride.speeds"]),
    ("speeds-km/h", ("speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = [900.0]"),
     ["ride.speeds", "900"]),
    ("joints-unknown", ('joints = ["ideal", "bushing"]', 'joints = ["rubber"]'), ["ride.joints", "rubber"]),
    ("rtol-zero", ("rtol = 1.0e-4 ", "rtol = 0.0 "), ["ride.rtol", "0.0"]),
    ("rtol-string", ("rtol = 1.0e-4 ", 'rtol = "1e-4" '), ["ride.rtol", "'1e-4'"]),
    ("rtol-nan", ("rtol = 1.0e-4 ", "rtol = nan "), ["ride.rtol", "nan"]),
    ("atol-inf", ("atol = 1.0e-6 ", "atol = inf "), ["ride.atol", "inf"]),
    ("output-step-negative", ("output_step = 0.002", "output_step = -0.002"), ["ride.output_step", "-0.002"]),
    ("sensitivity-speed-string", ("speed = 25.0 ", 'speed = "90 km/h" '), ["sensitivity.speed", "90 km/h"]),
    ("perturbation-one", ("perturbation = 0.001", "perturbation = 1.5"), ["sensitivity.perturbation", "1.5"]),
    ("scheme-unknown", ('schemes = ["direct"] ', 'schemes = ["backward"] '),
     ["sensitivity.schemes", "backward"]),
    ("tolerance-factor-big", ("tolerance_factor = 0.1 ", "tolerance_factor = 10.0 "),
     ["sensitivity.tolerance_factor", "10.0"]),
    ("response-unknown", ('responses = ["chassis.z", "chassis.az", "chassis.roll_acc"]',
                          'responses = ["chassis.colour"]'), ["sensitivity.responses", "chassis.colour"]),
    ("design-variable-group", ('front_radial = ["front", "radial"]', 'front_radial = ["middle", "radial"]'),
     ["front_radial", "middle"]),
    ("design-variable-component", ('front_radial = ["front", "radial"]', 'front_radial = ["front", "twist"]'),
     ["front_radial", "twist"]),
    ("design-variable-number", ('front_radial = ["front", "radial"]', "front_radial = 3"),
     ["front_radial", "3"]),
    ("coverage-margin-below-one", ("margin = 1.25", "margin = 0.5"), ["coverage.margin", "0.5"]),
    ("coverage-rounds-float", ("rounds = 4", "rounds = 4.0"), ["coverage.rounds", "4.0"]),
    ("quick-unknown-key", ("steps = 4\n", "steps = 4\ncolour = 1\n"), ["quick.colour"]),
    ("quick-steps-string", ("steps = 4\n", 'steps = "4"\n'), ["quick.steps", "'4'"]),
    ("quick-steps-huge", ("steps = 4\n", "steps = 1000000000\n"), ["quick.steps", "1000000000"]),
    ("quick-mesh-zero", ("mesh = { radial = 2,", "mesh = { radial = 0,"), ["quick.mesh.radial", "0"]),
    ("quick-duration-huge", ("ride_duration = 0.8", "ride_duration = 1e9"), ["quick.ride_duration", "1000000000.0"]),
    ("quick-rtol-bool", ("rtol = 1.0e-3", "rtol = true"), ["quick.rtol", "True"]),
    ("comfort-road-missing", ('"' + str(DATA / "roads/iso_c_100m.toml") + '"', '"/nonexistent/iso.toml"'),
     ["comfort.road", "iso.toml"]),
    ("comfort-road-number", ('"' + str(DATA / "roads/iso_c_100m.toml") + '"', "3"), ["comfort.road", "3"]),
    ("comfort-unknown-key", ("[comfort]\n", "[comfort]\ncolour = 1\n"), ["comfort.colour", "valid"]),
    ("comfort-speed-negative", (COMFORT_SPEEDS, "speeds = [-25.0]"), ["comfort.speeds", "-25"]),
    ("comfort-speed-km/h", (COMFORT_SPEEDS, "speeds = [25.0, 130.0]"), ["comfort.speeds", "130"]),
    ("comfort-speeds-string", (COMFORT_SPEEDS, 'speeds = ["90 km/h"]'), ["comfort.speeds", "90 km/h"]),
    ("comfort-speeds-empty", (COMFORT_SPEEDS, "speeds = []"), ["comfort.speeds"]),
    ("comfort-no-sensitivity-speed", (COMFORT_SPEEDS, "speeds = [30.0]"),
     ["comfort.speeds", "[30.0]", "sensitivity speed 25 m/s"]),
    ("comfort-joints-without-bushing", ('joints = ["ideal", "bushing"]\nsensitivities',
                                        'joints = ["ideal"]\nsensitivities'),
     ["comfort.joints", "ideal", "need the bushing variant"]),
    ("comfort-sensitivities-unknown", ('sensitivities = "sensitivity_speed"', 'sensitivities = "always"'),
     ["comfort.sensitivities", "always"]),
    ("comfort-sensitivities-bool", ('sensitivities = "sensitivity_speed"', "sensitivities = true"),
     ["comfort.sensitivities", "True"]),
    ("quick-comfort-duration-zero", ("comfort = { duration = 0.8 }", "comfort = { duration = 0.0 }"),
     ["quick.comfort.duration", "0.0"]),
    ("quick-comfort-road", ("comfort = { duration = 0.8 }", 'comfort = { road = "x.toml" }'),
     ["quick.comfort.road"]),
    ("not-toml", ("[fe]\n", "[fe\n"), ["TOML"]),
]

OPTION_CASES = [
    # (id, command line after "run", words the message must contain)
    ("jobs-zero", ["{study}", "--jobs", "0"], ["--jobs", "0"]),
    ("jobs-text", ["{study}", "--jobs", "two"], ["--jobs", "two"]),
    ("jobs-huge", ["{study}", "--jobs", "100000"], ["--jobs", "100000"]),
    ("config-missing", ["{tmp}/absent.toml"], ["absent.toml", "not found"]),
    ("config-folder", ["{tmp}"], ["folder"]),
    ("unknown-option", ["{study}", "--colour", "red"], ["--colour"]),
    ("out-is-file", ["{study}", "--out", "{tmp}/file.txt"], ["--out", "file.txt"]),
    ("out-under-file", ["{study}", "--out", "{tmp}/file.txt/results"], ["--out", "file.txt"]),
]


def _snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _check(tmp_path, capsys, argv, words, out):
    (out / "report.md").write_text("an earlier run's report\n")
    before = _snapshot(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert code == 2, f"exit {code}; stderr {err!r}"
    assert "Traceback" not in err
    assert len(lines) == 1, lines
    assert lines[0].startswith("pipeline: error: ")
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("edit, words", [c[1:] for c in PIPELINE_CASES], ids=[c[0] for c in PIPELINE_CASES])
def test_malformed_pipeline_file(tmp_path, capsys, edit, words):
    study = study_file(tmp_path, [edit])
    out = tmp_path / "results"
    out.mkdir()
    _check(tmp_path, capsys, ["run", str(study), "--out", str(out)], [*words, str(study)], out)


@pytest.mark.parametrize("argv, words", [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES])
def test_malformed_pipeline_command_line(tmp_path, capsys, argv, words):
    study = study_file(tmp_path)
    (tmp_path / "file.txt").write_text("not a folder\n")
    out = tmp_path / "results"
    out.mkdir()
    argv = [a.format(study=study, tmp=tmp_path) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(out)]
    _check(tmp_path, capsys, ["run", *argv], words, out)
