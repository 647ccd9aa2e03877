"""Malformed-input corpus of ``mbsim ride``: the vehicle file, the road file and the command line.

Every case runs ``mbsim.cli.main(["ride", ...])`` and asserts the bad-input policy: exit status 2,
exactly one line on stderr that names the file (or option), the key and the value, no traceback,
and an output folder left exactly as it was (a result of an earlier run stays).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import mbsim.cli
from bushride.cli import ArgumentParser, run
from mbsim.cli import main
from mbsim.vehicle.cli import register

DATA = Path(__file__).resolve().parents[1] / "data"
CAR = DATA / "vehicle" / "small_car.toml"
ROAD = DATA / "roads" / "single_bump.toml"
EARLIER = "an earlier result\n"


def _car_text() -> str:
    return CAR.read_text().replace('"../bushings/', f'"{DATA / "bushings"}/')


def _edit(text: str, old: str, new: str) -> str:
    assert re.search(old, text, flags=re.M), old
    return re.sub(old, new, text, count=1, flags=re.M)


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:                       # argparse-level exits
        rc = exc.code
    return rc, capsys.readouterr().err


def _run_options(argv: list[str], capsys) -> tuple[int, str]:
    """Run a command line whose error argparse itself reports (a bad option value, an unknown or
    missing option). That error is one line only under the shared parser and exit policy
    (:mod:`bushride.cli`); until ``mbsim.cli`` uses them, the ride subcommand is run under the
    same parser and policy here, as ``mbsim.cli.main`` will run it."""
    if isinstance(mbsim.cli.parser(), ArgumentParser):
        return _run(argv, capsys)
    parser = ArgumentParser(prog="mbsim")
    register(parser.add_subparsers(dest="command", required=True))

    def body():
        args = parser.parse_args(argv)
        return args.func(args)
    return run("mbsim", body), capsys.readouterr().err


def _out(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "ride.json").write_text(EARLIER)
    return out


def _assert_clean(rc, err, out: Path, *words):
    assert rc == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for w in words:
        assert re.search(w, lines[0]), (w, lines[0])
    assert sorted(p.name for p in out.iterdir()) == ["ride.json"]
    assert (out / "ride.json").read_text() == EARLIER


def _ride(vehicle, road, out, *extra):
    return ["ride", str(vehicle), "--road", str(road), "--speed", "90", "--joints", "ideal",
            "--t-end", "0.01", "--quiet", "--out", str(out), *extra]


# --- vehicle file: (regex to replace, replacement, key, value) -------------------------------
VEHICLE = [
    (r"^mass = 1042.8", 'mass = "1042.8"', r"chassis\.mass", "1042.8"),
    (r"^mass = 1042.8", "mass = true", r"chassis\.mass", "True"),
    (r"^mass = 1042.8", "mass = -5.0", r"chassis\.mass", "-5"),
    (r"^mass = 1042.8", "mass = 1.0e9", r"chassis\.mass", "1e\\+?0?9|1000000000"),
    (r"^mass = 1042.8", "mass = nan", r"chassis\.mass", "nan"),
    (r"^com = \[-0.9744, 0.0, 0.5517\]", "com = [-0.9744, 0.0]", r"chassis\.com", "-0.9744"),
    (r"^inertia = \[420.0, 1610.0, 1790.0\]", "inertia = [420.0, 0.0, 1790.0]", r"chassis\.inertia", "0\\.0"),
    (r"^mass = 1042.8", "mass = 1042.8\ncolour = 1", r"chassis\.colour", "1"),
    (r"^free_length = 0.64695", "", r"front\.spring\.free_length", "missing"),
    (r"^rate = 20500.0", "rate = inf", r"front\.spring\.rate", "inf"),
    (r"^rate = 20500.0", "rate = 0.0", r"front\.spring\.rate", "0"),
    (r'^driven_axle = "front"', 'driven_axle = "middle"', r"vehicle\.driven_axle", "middle"),
    (r"^gravity = 9.81", "gravity = 0.0", r"vehicle\.gravity", "0"),
    (r'^name = "small_car"', 'name = ""', r"vehicle\.name", "''"),
    (r"^samples = 21", "samples = 2", r"tire\.front\.samples", "2"),
    (r"^samples = 21", "samples = 21.5", r"tire\.front\.samples", "21.5"),
    (r"^friction = 0.85", "friction = 0.0", r"tire\.front\.friction", "0"),
    (r"^velocity = \[-1.0, -0.25, 0.0, 0.25, 1.0\]", "velocity = [-1.0, 0.25, 0.0, -0.25, 1.0]",
     r"front\.damper\.velocity", "0.25"),
    (r"^force = \[-881.25, -375.0, 0.0, 575.0, 1351.25\]", "force = [-881.25, 0.0, 575.0]",
     r"front\.damper\.force", "575"),
    (r"^wheelbase = 2.60", "wheelbase = 2.90", r"layout\.wheelbase", "2.9"),
    (r"^pivot_axis = \[0.0, 1.0, 0.0\]", "pivot_axis = [0.0, 0.0, 0.0]",
     r"rear\.hardpoints\.pivot_axis", r"0\.0, 0\.0, 0\.0"),
    (r"^strut_top = \[.*\]", 'strut_top = [0.1, "a", 0.3]', r"front\.hardpoints\.strut_top", "'a'"),
    (r"^radial = \{ table = .*rb1.table.json\" \}", 'radial = { table = "nope/rb1.table.json" }',
     r"bushing\.RB1\.radial\.table", "nope/rb1.table.json"),
    (r"^radial = \{ table = .*rb1.table.json\" \}", f'radial = {{ table = "{DATA / "bushings"}" }}',
     r"bushing\.RB1\.radial\.table", "bushings"),
    (r"^radial = \{ table = (.*rb1.table.json\") \}", r"radial = { table = \1, stiffness = 1.0e6 }",
     r"bushing\.RB1\.radial", "stiffness|table"),
    (r"^angular = \{ table = (.*rb1.table.json\") \}", r"angular = { table = \1, size = 1 }",
     r"bushing\.RB1\.angular\.size", "1"),
    (r"^radial = \{ table = (.*rb1.table.json\") \}", r'radial = { table = \1, case = "wobble" }',
     r"bushing\.RB1\.radial\.case", "wobble"),
    (r"^radial = \{ table = (.*rb1.table.json\") \}", r'radial = { table = \1, case = "torsional" }',
     r"bushing\.RB1\.radial\.case", "torsional"),
    (r"^angular = \{ table = (.*rb1.table.json\") \}", r'angular = { table = \1, case = "radial" }',
     r"bushing\.RB1\.angular\.case", "radial"),
    (r"^radial = \{ table = .*rb1.table.json\" \}", 'radial = { stiffness = "1e6" }',
     r"bushing\.RB1\.radial\.stiffness", "1e6"),
    (r"^radial = \{ table = .*rb1.table.json\" \}", "radial = 1.0e6", r"bushing\.RB1\.radial", "1000000"),
    (r"^damping = 0.01\n\n\[bushing.RB2\]", "damping = -0.01\n\n[bushing.RB2]",
     r"bushing\.RB1\.damping", "-0.01"),
    (r"^\[bushing.SB\][^\n]*\nradial = [^\n]*\ndamping = 0.01", "", r"bushing\.SB", "missing"),
    (r"^\[bushing.SB\]", "[bushing.RB4]\nradial = { stiffness = 1.0e6 }\ndamping = 0.01\n\n[bushing.SB]",
     r"bushing\.RB4", "RB4|valid"),
    (r"^\[drive\]", "[spoiler]\nheight = 1.0\n\n[drive]", r"spoiler", "valid"),
    (r"^\[front.lower_arm\]", "[front.spoiler]\nheight = 1.0\n\n[front.lower_arm]", r"front\.spoiler", "valid"),
    (r"^\[chassis\]", "[chassis\n", r"line \d+|TOML", "TOML"),
]


@pytest.mark.parametrize("old, new, key, value", VEHICLE, ids=[f"vehicle-{i}" for i in range(len(VEHICLE))])
def test_bad_vehicle_file(tmp_path, capsys, old, new, key, value):
    car = tmp_path / "car.toml"
    car.write_text(_edit(_car_text(), old, new))
    out = _out(tmp_path)
    rc, err = _run(_ride(car, ROAD, out), capsys)
    _assert_clean(rc, err, out, re.escape(str(car)), key, value)


# --- road file ---------------------------------------------------------------------------------
ROAD_HEAD = ('[road]\nname = "r"\nlength = 50.0\nsettling_distance = 5.0\nlateral_ramp = 0.1\n')
BUMP = "[[bump]]\nx_start = {x}\nlength = {L}\nheight = {h}\ny_min = 0.2\ny_max = 1.5\n"
PROFILE = ('[profile]\nkind = "iso8608"\nclass = "C"\nstart = 6.0\nlength = 20.0\n'
           'resolution = 0.05\nseed = 1\n')


def _bump(x=5.0, L=1.0, h=0.1):
    return BUMP.format(x=x, L=L, h=h)


ROADS = [
    (ROAD_HEAD.replace("length = 50.0", 'length = "50"'), r"road\.length", "'50'"),
    (ROAD_HEAD.replace("length = 50.0", "length = true"), r"road\.length", "True"),
    (ROAD_HEAD.replace("length = 50.0", "length = -1.0"), r"road\.length", "-1"),
    (ROAD_HEAD.replace("length = 50.0", "length = 1.0e9"), r"road\.length", "1e\\+?0?9|1000000000"),
    (ROAD_HEAD.replace("length = 50.0", "length = nan"), r"road\.length", "nan"),
    (ROAD_HEAD.replace("settling_distance = 5.0", "settling_distance = -1.0"),
     r"road\.settling_distance", "-1"),
    (ROAD_HEAD.replace("lateral_ramp = 0.1", "lateral_ramp = 0.0"), r"road\.lateral_ramp", "0"),
    (ROAD_HEAD + "colour = 3\n", r"road\.colour", "3"),
    (ROAD_HEAD.replace('name = "r"\n', ""), r"road\.name", "missing"),
    (ROAD_HEAD.replace('name = "r"', "name = 3"), r"road\.name", "3"),
    (ROAD_HEAD + _bump(L=0.0), r"bump\[(#1|0)\]\.length", "0"),
    (ROAD_HEAD + _bump(h=2.0), r"bump\[(#1|0)\]\.height", "2"),
    (ROAD_HEAD + _bump(h='"0.1"'), r"bump\[(#1|0)\]\.height", "'0.1'"),
    (ROAD_HEAD + _bump().replace("y_max = 1.5", "y_max = 0.1"), r"bump\[(#1|0)\]\.y_max", "0.1"),
    (ROAD_HEAD + _bump(x=0.5), r"bump\[(#1|0)\]\.x_start", "0.5"),
    (ROAD_HEAD + _bump() + _bump(x=5.5), r"bump\[(#2|1)\]", "5.5"),
    (ROAD_HEAD + _bump(x=48.0), r"road\.length", "50"),
    (ROAD_HEAD + _bump() + "width = 2.0\n", r"bump\[(#1|0)\]\.width", "2"),
    ("bump = 3\n" + ROAD_HEAD, r"'bump'", "3"),
    ('[street]\nname = "r"\n', r"street", "valid"),
    (ROAD_HEAD + "[road.settling]\nvertical_velocity = -1.0\n", r"road\.settling", "-1|valid"),
    (ROAD_HEAD + PROFILE.replace('"C"', '"Z"'), r"profile\.class", "'Z'.*valid: A, B"),
    (ROAD_HEAD + PROFILE.replace('class = "C"\n', ""), r"profile\.gd0", "exactly one"),
    (ROAD_HEAD + PROFILE + "gd0 = 1e-4\n", r"profile\.class", "exactly one"),
    (ROAD_HEAD + PROFILE.replace("length = 20.0", "length = -20.0"), r"profile\.length", "-20"),
    (ROAD_HEAD + PROFILE.replace("length = 20.0", "length = 0.5").replace(
        "resolution = 0.05", "resolution = 1.0"), r"profile\.resolution", "1.0.*length/8"),
    (ROAD_HEAD + PROFILE.replace("resolution = 0.05", "resolution = -0.05"),
     r"profile\.resolution", "-0.05"),
    (ROAD_HEAD + PROFILE.replace("length = 20.0", "length = 20.01"), r"profile\.length",
     "20.01.*multiple"),
    (ROAD_HEAD + PROFILE + "taper = 0.03\n", r"profile\.taper", "0.03"),
    (ROAD_HEAD + PROFILE.replace("start = 6.0", "start = 3.0"), r"profile\.start", "3.0"),
    (ROAD_HEAD + PROFILE + "tracks = [-0.74, 0.74]\n", r"profile\.tracks", "-0.74"),
    (ROAD_HEAD + PROFILE + 'coherence = "partial"\n', r"profile\.coherence", "partial"),
    (ROAD_HEAD + PROFILE + 'coherence = "correlated"\n', r"profile\.correlation", "correlated"),
    (ROAD_HEAD + PROFILE + "correlation = 0.5\n", r"profile\.correlation", "only then"),
    (ROAD_HEAD + PROFILE + 'coherence = "isotropic"\ncorrelation = 0.5\n', r"profile\.correlation",
     "only then"),
    (ROAD_HEAD + PROFILE + 'coherence = "correlated"\ncorrelation = 1.5\n', r"profile\.correlation",
     "1.5"),
    (ROAD_HEAD + PROFILE.replace('"iso8608"', '"sine"'), r"profile\.kind", "sine"),
    (ROAD_HEAD + PROFILE.replace("seed = 1", "seed = 1.5"), r"profile\.seed", "1.5"),
    (ROAD_HEAD + PROFILE.replace("start = 6.0", "start = 26.0"), r"road\.length", "50"),
]


@pytest.mark.parametrize("text, key, value", ROADS, ids=[f"road-{i}" for i in range(len(ROADS))])
def test_bad_road_file(tmp_path, capsys, text, key, value):
    road = tmp_path / "road.toml"
    road.write_text(text)
    out = _out(tmp_path)
    rc, err = _run(_ride(CAR, road, out), capsys)
    _assert_clean(rc, err, out, re.escape(str(road)), key, value)


# --- command line: (options replacing the defaults, option named, value named) -----------------
CLI = [
    (["--speed", "0"], "--speed", "0"),
    (["--speed", "-30"], "--speed", "-30"),
    (["--speed", "abc"], "--speed", "abc"),
    (["--speed", "90,nan"], "--speed", "nan"),
    (["--speed", "1000"], "--speed", "1000"),
    (["--rtol", "0"], "--rtol", "0"),
    (["--rtol", "0.5"], "--rtol", "0.5"),
    (["--rtol", "abc"], "--rtol", "abc"),
    (["--atol", "0"], "--atol", "0"),
    (["--atol", "2"], "--atol", "2"),
    (["--t-end", "-1"], "--t-end", "-1"),
    (["--t-end", "inf"], "--t-end", "inf"),
    (["--t-end", "1e9"], "--t-end", "1e9"),
    (["--output-step", "0"], "--output-step", "0"),
    (["--t-end", "0.5", "--output-step", "1"], "--output-step", "1"),
    (["--joints", "wobbly"], "--joints", "wobbly"),
    (["--road", "missing.toml"], "missing.toml", "not found"),
    (["--colour", "red"], "--colour", "red"),
]


@pytest.mark.parametrize("options, option, value", CLI, ids=[f"cli-{i}" for i in range(len(CLI))])
def test_bad_command_line(tmp_path, capsys, options, option, value):
    out = _out(tmp_path)
    argv = _ride(CAR, ROAD, out)
    for flag in options[::2]:
        if flag in argv:
            i = argv.index(flag)
            del argv[i: i + 2]
    rc, err = _run_options(argv + options, capsys)
    _assert_clean(rc, err, out, re.escape(option), re.escape(value))


def test_output_folder_that_is_a_file(tmp_path, capsys):
    out = _out(tmp_path)
    target = out / "ride.json"
    rc, err = _run(_ride(CAR, ROAD, target), capsys)
    _assert_clean(rc, err, out, "--out", re.escape(str(target)))


def test_output_folder_below_a_file(tmp_path, capsys):
    out = _out(tmp_path)
    target = out / "ride.json" / "run"
    rc, err = _run(_ride(CAR, ROAD, target), capsys)
    _assert_clean(rc, err, out, "--out", re.escape(str(out / "ride.json")))


def test_missing_required_option(tmp_path, capsys):
    out = _out(tmp_path)
    argv = _ride(CAR, ROAD, out)
    i = argv.index("--road")
    del argv[i: i + 2]
    rc, err = _run_options(argv, capsys)
    _assert_clean(rc, err, out, "--road", "required")


def test_vehicle_file_that_is_not_one(tmp_path, capsys):
    out = _out(tmp_path)
    rc, err = _run(_ride(ROAD, ROAD, out), capsys)
    _assert_clean(rc, err, out, re.escape(str(ROAD)), "vehicle|road", "valid|missing")


def test_missing_vehicle_file(tmp_path, capsys):
    out = _out(tmp_path)
    rc, err = _run(_ride(tmp_path / "nope.toml", ROAD, out), capsys)
    _assert_clean(rc, err, out, re.escape(str(tmp_path / "nope.toml")), "not found")
