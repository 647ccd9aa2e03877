"""The [design] table: its bounds (span, Shore A by Gent's relation, explicit), off in --quick,
and every bad entry refused in one line naming file, key and value."""

import pytest

from pipeline.cli import main
from pipeline.config import PipelineConfigError, load_config
from pipeline.hardness import young_modulus
from pipeline.study import validate_inputs
from pipeline_files import DATA, study_file

VARIABLES = 'variables = ["rb1_C10", "rb1_length", "rb1_outer_radius"]'
SHORE = "shore_a = [50.0, 60.0]"


def test_shipped_design_search_bounds_and_quick_turns_it_off():
    design = load_config(DATA / "pipeline.toml").design
    names = [v.name for v in design.variables]
    assert names == ["rb1_C10", "rb1_length", "rb1_outer_radius"]
    # C10 (Mooney-Rivlin, C01 kept): 2 (C10 + C01) = E(S)/3 at Shore A 50 and 60
    c01 = 0.0989e6
    for bound, hardness in zip((design.lower[0], design.upper[0]), (50.0, 60.0)):
        assert 2 * (bound + c01) == pytest.approx(young_modulus(hardness) / 3, rel=1e-12)
    assert design.lower[1:] == pytest.approx((0.056, 0.024)) and design.upper[1:] == pytest.approx(
        (0.084, 0.036))
    assert design.constraint == "RB1.angle" and design.peak_limit is None
    assert design.method == "SLSQP" and design.bound_sources[0].startswith("Shore A 50")
    assert load_config(DATA / "pipeline.toml", quick=True).design is None


def test_explicit_bounds_win_and_enabled_false_keeps_it_checked_but_off(tmp_path):
    path = study_file(tmp_path, [(SHORE, SHORE + "\nbounds = { rb1_C10 = [3.5e5, 4.5e5] }"),
                                 ("max_iterations = 10", "max_iterations = 10\nenabled = false")])
    assert load_config(path).design is None
    path.write_text(path.read_text().replace("enabled = false", "enabled = true"))
    design = load_config(path).design
    assert (design.lower[0], design.upper[0]) == (3.5e5, 4.5e5)
    assert design.bound_sources[0] == "design.bounds"


@pytest.mark.parametrize("old, new, message", [
    (VARIABLES, 'variables = ["rb1_C10", "front_radial"]',
     "key 'design.variables[#2]' = 'front_radial': is not a bushing design parameter"),
    (VARIABLES, 'variables = ["rb1_C10", "rb1_C10"]',
     "key 'design.variables[#2]' = 'rb1_C10': is named twice"),
    (VARIABLES, 'variables = ["rb1_C10"]', "key 'design.variables'"),
    (SHORE, "shore_a = [60.0, 50.0]", "key 'design.shore_a' = [60.0, 50.0]: the lowest"),
    (SHORE, "shore_a = [57.0, 60.0]",
     "key 'design.shore_a' = [57.0, 60.0]: the baseline rb1_C10 = 395500 Pa (Shore A 55"),
    (SHORE, "shore_a = [50.0, 99.0]", "key 'design.shore_a"),
    (SHORE, SHORE + "\nbounds = { rb1_length = [0.08, 0.09] }",
     "key 'design.bounds.rb1_length' = [0.08, 0.09]: the baseline rb1_length = 0.07 m lies outside"),
    (SHORE, SHORE + "\nbounds = { rb1_length = [0.0, 0.09] }",
     "key 'design.bounds.rb1_length' = [0.0, 0.09]: gives rb1_length bounds"),
    (SHORE, SHORE + "\nbounds = { sb_C10 = [1e5, 1e6] }", "key 'design.bounds.sb_C10': is not one"),
    # the corner of largest inner and smallest outer radius
    (VARIABLES, 'variables = ["rb1_inner_radius", "rb1_outer_radius"]\n'
                "bounds = { rb1_inner_radius = [0.01, 0.025], rb1_outer_radius = [0.024, 0.036] }",
     "key 'design.bounds' = {'rb1_inner_radius': [0.01, 0.025], 'rb1_outer_radius': [0.024, 0.036]}:"
     " rb1 at the corner (inner_radius = 0.025 m, outer_radius = 0.024 m) of the bounds is no bushing"),
    (VARIABLES, 'variables = ["rb1_inner_radius", "rb1_length"]\n'
                "bounds = { rb1_inner_radius = [0.01, 0.0295] }",
     "key 'design.bounds' = {'rb1_inner_radius': [0.01, 0.0295]}: rb1 at the corner "
     "(inner_radius = 0.0295 m, length = 0.084 m) of the bounds leaves the rubber too thin for "
     "its radial case (0.003 > 0.0005)"),
    ("span = 0.2 ", "span = 0.6 ", "key 'design.span' = 0.6"),
    ('constraint = "RB1.angle"', 'constraint = "RB1.twist"', "key 'design.constraint' = 'RB1.twist'"),
    ('method = "SLSQP"', 'method = "Nelder-Mead"', "key 'design.method' = 'Nelder-Mead'"),
    ("max_iterations = 10", "max_iterations = 0", "key 'design.max_iterations' = 0"),
])
def test_bad_design_table_is_one_line_naming_file_key_value(tmp_path, old, new, message):
    path = study_file(tmp_path, [(old, new)])
    with pytest.raises(PipelineConfigError) as info:
        load_config(path)
    text = str(info.value)
    assert message in text and str(path) in text and "\n" not in text, text


def test_a_constraint_the_ride_does_not_write_exits_2_before_any_work(tmp_path, capsys):
    path = study_file(tmp_path, [('constraint = "RB1.angle"', 'constraint = "SB.axial"')])
    with pytest.raises(Exception, match="key 'design.constraint' = 'SB.axial': is not a "
                                        "deformation of a bushing whose laws the FE gives"):
        validate_inputs(load_config(path))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "design.constraint" in err[0]
    assert not (tmp_path / "out" / "cache").exists()
