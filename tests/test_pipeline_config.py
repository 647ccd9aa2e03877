"""Pipeline file validation: every bad input is caught before any work, naming file and key."""

import json
import shutil

import pytest

from pipeline.cli import main
from pipeline.config import PipelineConfigError, load_config
from pipeline.study import comfort_rides, planned_task_count, sensitivity_rides, used_cases
from pipeline_files import DATA, design_variables_table, study_file


def copy_config(tmp_path, old=None, new=None):
    return study_file(tmp_path, [] if old is None else [(old, new)])


def test_shipped_config_is_valid_and_quick_overrides_apply(tmp_path):
    config = load_config(DATA / "pipeline.toml")
    assert config.speeds == pytest.approx((60 / 3.6, 90 / 3.6, 120 / 3.6))
    paper = ["front_radial", "front_axial", "front_angular", "rear_radial", "rear_axial",
             "rear_angular", "spherical"]
    design = {"rb1_inner_radius": ("rb1", "inner_radius", 0.014, "m"),
              "rb1_outer_radius": ("rb1", "outer_radius", 0.03, "m"),
              "rb1_length": ("rb1", "length", 0.07, "m"), "rb1_C10": ("rb1", "C10", 0.3955e6, "Pa"),
              "sb_inner_radius": ("sb", "inner_radius", 0.015, "m"),
              "sb_outer_radius": ("sb", "outer_radius", 0.025, "m"),
              "sb_C10": ("sb", "C10", 0.3955e6, "Pa")}
    assert [dv.name for dv in config.design_variables] == paper + list(design)
    for dv in config.design_variables[7:]:       # values and units from the bushing files
        assert (dv.bushing, dv.parameter, dv.value, dv.unit) == design[dv.name]
    quick = load_config(DATA / "pipeline.toml", quick=True)
    assert [dv.name for dv in quick.design_variables] == paper + ["rb1_C10"]
    assert quick.quick and quick.mesh_override["radial"] == 2 and quick.ride_duration > 0
    assert quick.rtol > config.rtol and quick.atol > config.atol
    assert config.schemes == quick.schemes == ("direct",)


@pytest.mark.parametrize("old, new, key", [
    ('rb1 = "RB1"', 'rb9 = "RB1"', "fe.bushings.rb9"),
    ('road = "', 'road = "missing/', "ride.road"),
    ("perturbation = 0.001", "perturbation = -0.01", "sensitivity.perturbation"),
    ("perturbation = 0.001", "perturbation = 0.0", "sensitivity.perturbation"),
    ('front_radial = ["front", "radial"]', 'front_radial = ["front", "torsion"]',
     "sensitivity.design_variables.front_radial"),
    ('joints = ["ideal", "bushing"]', 'joints = ["perfect"]', "ride.joints"),
    ("speeds = [16.666666666666668", "speeds = [0.0", "ride.speeds"),
    ("schemes = [", "shemes = [", "sensitivity.shemes"),
])
def test_bad_config_names_file_and_key(tmp_path, old, new, key):
    path = copy_config(tmp_path, old, new)
    with pytest.raises(PipelineConfigError, match=key.replace(".", r"\.")) as info:
        load_config(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("old, new, message", [
    ("perturbation = 0.001", 'perturbation = "0.01"',
     "key 'sensitivity.perturbation' = '0.01': expected a number, got a string"),
    ("perturbation = 0.001", "perturbation = true",
     "key 'sensitivity.perturbation' = True: expected a number, got true or false"),
    ("steps = 4", 'steps = "4"', "key 'quick.steps' = '4': expected an integer, got a string"),
    ("steps = 4", "steps = 4.0", "key 'quick.steps' = 4.0: expected an integer, got a number"),
    ('rb1 = "RB1"', 'rb1 = "RB7"', "key 'fe.bushings.rb1' = 'RB7': is not a vehicle bushing; "
                                   "valid: RB1, RB2, RB3, SB"),
    ('spherical = ["spherical", "radial"]', 'spherical = ["spherical", "axial"]',
     "key 'sensitivity.design_variables.spherical' = ['spherical', 'axial']: is not a "
     "[group, component] of the vehicle; valid: ['front', 'radial'],"),
    ("[quick]", "[quick]\ncolour = 1", "key 'quick.colour' = 1: is not a valid key; valid: mesh, "
                                       "steps, ride_duration, speeds, rtol, atol, schemes,"),
    ('rb1_C10 = "rb1.C10"', 'rb1_C10 = "rb9.C10"',
     "key 'sensitivity.design_variables.rb1_C10' = 'rb9.C10': 'rb9' is not an FE bushing of the "
     "study; valid: rb1, rb2, rb3, sb"),
    ('rb1_C10 = "rb1.C10"', 'rb1_C10 = "rb1.C20"',
     "key 'sensitivity.design_variables.rb1_C10' = 'rb1.C20': 'C20' is not a constant of the law "
     "or a dimension of "),
    ('sb_C10 = "sb.C10"', 'sb_C10 = "sb.length"',     # a spherical bushing has no length
     "key 'sensitivity.design_variables.sb_C10' = 'sb.length': 'length' is not a constant of the "
     "law or a dimension of "),
    ('rb1_C10 = "rb1.C10"', 'rb1_C10 = "rb1 C10"',
     "key 'sensitivity.design_variables.rb1_C10' = 'rb1 C10': is neither a [group, component] "
     "of the vehicle nor '<FE bushing>.<parameter>'"),
    ('rb1_C10 = "rb1.C10"', 'rb1_C10 = 3',
     "key 'sensitivity.design_variables.rb1_C10' = 3: is neither a [group, component] "),
    ('"spherical", "rb1_C10"]', '"spherical", "rb1_c10"]',
     "key 'quick.design_variables[#8]' = 'rb1_c10': is not a design variable of the study; valid: "
     "front_radial,"),
])
def test_bad_value_is_one_line_naming_file_key_value(tmp_path, old, new, message):
    path = copy_config(tmp_path, old, new)
    with pytest.raises(PipelineConfigError) as info:
        load_config(path)
    assert str(info.value).startswith(f"{path}: {message}") and "\n" not in str(info.value)
    if "is not a constant" in message:          # names the bushing file and lists what is valid
        assert str(DATA / "bushings") in str(info.value)
        assert str(info.value).endswith("valid: C10, C01, D1, inner_radius, outer_radius, length"
                                        if "rb1" in new else "valid: C10, C01, D1, inner_radius, "
                                                             "outer_radius")


# the [quick] settings are checked exactly like the settings they replace, with or without --quick
@pytest.mark.parametrize("key, line, bad, reason", [
    ("rtol", "rtol = 1.0e-4 ", "rtol = 1.5 ", "must be < 1.0"),
    ("atol", "atol = 1.0e-6 ", "atol = -1.0 ", "must be > 0"),
    ("atol", "atol = 1.0e-6 ", 'atol = "1e-6" ', "expected a number, got a string"),
    ("speeds", "speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = []",
     "must be an array of length >= 1"),
    ("speeds", "speeds = [16.666666666666668, 25.0, 33.333333333333336]", "speeds = [true]",
     "expected a number, got true or false"),
    ("schemes", 'schemes = ["direct"] ', 'schemes = ["backward"] ',
     "is not valid; valid: central, direct, forward"),
    ("tolerance_factor", "tolerance_factor = 0.1 ", "tolerance_factor = 1.0 ", "must be < 1.0"),
])
@pytest.mark.parametrize("quick", [False, True])
def test_quick_settings_are_validated_like_the_main_ones(tmp_path, key, line, bad, reason, quick):
    table = {"rtol": "ride", "atol": "ride", "speeds": "ride"}.get(key, "sensitivity")
    main_file = copy_config(tmp_path, line, bad)
    with pytest.raises(PipelineConfigError, match=f"key '{table}\\.{key}(\\[#1\\])?' = .*: "
                                                  f"{reason.replace('[', '.').replace(']', '.')}"):
        load_config(main_file, quick=quick)
    shipped_quick = (DATA / "pipeline.toml").read_text().split("[quick]")[1]
    quick_file = copy_config(tmp_path, "[quick]" + shipped_quick, f"[quick]\n{bad.strip()}\n")
    with pytest.raises(PipelineConfigError, match=f"key 'quick\\.{key}(\\[#1\\])?' = .*: "
                                                  f"{reason.replace('[', '.').replace(']', '.')}"):
        load_config(quick_file, quick=quick)


def test_empty_design_variable_list_is_rejected(tmp_path):
    path = study_file(tmp_path, [design_variables_table({})])
    with pytest.raises(PipelineConfigError, match="design_variables"):
        load_config(path)


def test_cli_bad_input_exits_2_before_any_work(tmp_path, capsys):
    path = copy_config(tmp_path, "perturbation = 0.001", "perturbation = -1.0")
    out = tmp_path / "results"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pipeline: error: ") and "sensitivity.perturbation" in err
    assert err.count("\n") == 1
    assert not out.exists()


def test_cli_bad_bushing_file_exits_2(tmp_path, capsys):
    shutil.copytree(DATA / "bushings", tmp_path / "bushings")
    bad = tmp_path / "bushings" / "rb2.toml"
    bad.write_text(bad.read_text().replace("inner_radius", "inner_radios"))
    path = copy_config(tmp_path, f'directory = "{DATA / "bushings"}"',
                       f'directory = "{tmp_path / "bushings"}"')
    assert main(["run", str(path), "--out", str(tmp_path / "r")]) == 2
    assert "rb2.toml" in capsys.readouterr().err


@pytest.mark.parametrize("road, words", [
    ("not-a-road", ["rb1.toml"]),                          # a bushing file: not a road
    ("too-short", ["short.toml", "road.length", "112.0", "shorter than the ride"]),
])
def test_cli_bad_comfort_road_exits_2_before_any_work(tmp_path, capsys, road, words):
    """The comfort road is read, and checked long enough for every comfort speed, before any
    work: one line naming the road file and its key."""
    if road == "not-a-road":
        file = DATA / "bushings" / "rb1.toml"
    else:
        file = tmp_path / "short.toml"
        file.write_text((DATA / "roads/iso_c_100m.toml").read_text()
                        .replace("length = 125.0 ", "length = 112.0 "))   # > the profile, < + wheelbase
    path = copy_config(tmp_path, f'"{DATA / "roads/iso_c_100m.toml"}"', f'"{file}"')
    out = tmp_path / "results"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pipeline: error: ") and err.count("\n") == 1, err
    assert all(word in err for word in words), err
    assert not out.exists()


def test_study_plans_one_direct_ride_and_frozen_step_reruns():
    """The shipped study (14 design variables, 7 of them bushing design parameters; direct
    differentiation; tolerance study; a validation rerun per design parameter): one ride with
    the direct sensitivities at each tolerance, no finite-difference ride: at the study's
    tolerance on the frozen steps that the validation reruns replay too, at the tightened one
    the adaptive ride itself (nothing replays its steps); every frozen ride replays the steps
    of the adaptive reference at its own tolerance (which is planned as an adaptive ride)."""
    config = load_config(DATA / "pipeline.toml")
    keys = sensitivity_rides(config)
    frozen = [k for k in keys if k.frozen]
    assert len(frozen) == 1 + 7 and len(set(keys)) == len(keys)
    assert [k.tolerance for k in frozen if k.direct] == [1.0]
    assert [(k.tolerance, k.frozen) for k in keys if k.direct] == [(1.0, True), (config.tolerance_factor, False)]
    assert not any(k.variable for k in frozen if not k.rerun)
    assert {k.schedule_source for k in frozen} <= {k for k in keys if not k.frozen}
    assert all(k.schedule_source.tolerance == k.tolerance for k in frozen)
    assert {k.variable for k in frozen if k.rerun} == {dv.name for dv in config.design_variables[7:]}
    main_rides = len(config.speeds) * len(config.joints)        # the 90 km/h reference is one
    reruns_fe = 3 * 4 + 1 * 3        # the cases the car uses, rb1's three (radial, axial,
    assert used_cases(config)["rb1"] == {"radial", "axial", "conical"}    # conical) x 4, sb's x 3
    comfort = 2                      # the ISO road at 90 km/h: ideal, and bushing with the
    #                                  direct sensitivities (in the range rounds too)
    assert planned_task_count(config) == (13 + reruns_fe + 4 + 7 + main_rides + 1 + len(frozen)
                                          + comfort)


@pytest.mark.parametrize("sensitivities, speeds, direct", [
    ("sensitivity_speed", "[13.9, 25.0, 36.1]", [25.0]),
    ("every_speed", "[13.9, 25.0, 36.1]", [13.9, 25.0, 36.1]),
    ("none", "[25.0]", []),
])
def test_comfort_rides_carry_the_direct_sensitivities_where_asked(tmp_path, sensitivities, speeds,
                                                                  direct):
    """One ride per speed and variant over the comfort road; the bushing rides at the chosen
    speeds carry the direct sensitivities (no other ride there), and start first; --quick
    shortens them to its duration, a road of their own in the cache key."""
    path = study_file(tmp_path, [('sensitivities = "sensitivity_speed"', f'sensitivities = "{sensitivities}"'),
                                 ("speeds = [25.0]                    #", f"speeds = {speeds} #")])
    config = load_config(path)
    keys = comfort_rides(config)
    assert len(keys) == 2 * len(json.loads(speeds)) and all(k.comfort and not k.frozen for k in keys)
    assert [k.speed for k in keys if k.direct] == direct
    assert all(k.joints == "bushing" for k in keys if k.direct) and keys[0].direct == bool(direct)
    assert config.comfort.road == DATA / "roads/iso_c_100m.toml" and config.comfort.duration is None
    assert load_config(path, quick=True).comfort.duration == 0.8
    assert load_config(DATA / "pipeline.toml", quick=True).comfort.speeds == (25.0,)


@pytest.mark.parametrize("schemes, per_variable, tight", [
    ('["forward", "central"]', 2, 14),        # no direct: the tolerance study by forward rides
    ('["central"]', 2, 14),                   # central brings the forward rides
    ('["direct", "forward"]', 1, 0),          # the tolerance study by the direct ride
])
def test_finite_difference_schemes_add_their_rides(tmp_path, schemes, per_variable, tight):
    """Forward/central as checks: a ride at 1 + h per design variable (and 1 − h for central)
    on the frozen steps of the reference, which carries the direct sensitivities if listed."""
    config = load_config(copy_config(tmp_path, 'schemes = ["direct"] ', f"schemes = {schemes} "))
    frozen = [k for k in sensitivity_rides(config) if k.frozen]
    assert len([k for k in frozen if k.variable and not k.rerun]) == 14 * per_variable + tight
    direct = "direct" in schemes         # the tight direct ride is adaptive (nothing replays it)
    assert [k.direct for k in frozen if k.variable is None] == [direct] * (1 if direct else 2)


def test_validation_step_zero_plans_no_rerun(tmp_path):
    """validation_step = 0: no FE, fit or ride rerun of the seven design parameters (3 × 4 + 3
    FE cases, 7 fits, 7 rides fewer), their sensitivity rides unchanged."""
    shipped = load_config(DATA / "pipeline.toml")
    config = load_config(copy_config(tmp_path, "validation_step = 0.02", "validation_step = 0.0"))
    assert not any(k.rerun for k in sensitivity_rides(config))
    assert set(sensitivity_rides(config)) == {k for k in sensitivity_rides(shipped) if not k.rerun}
    assert planned_task_count(shipped) - planned_task_count(config) == 15 + 7 + 7


def test_cli_help_states_defaults_and_an_example(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")          # one help line per option
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    text = capsys.readouterr().out
    assert info.value.code == 0
    assert "(default: results)" in text and "(default: data/pipeline.toml)" in text
    assert "(default: None)" not in text and "--scheduler ADDRESS" in text
    assert "python -m pipeline run data/pipeline.toml --out results/" in text
