"""bushride.schema: strict validation with one-line messages naming file, key and value;
bushride.formats: the generated docs are what the schemas give; bushride.cli helpers."""

import argparse
from pathlib import Path
from typing import Annotated, Literal

import pytest
from msgspec import Meta, Struct

from bushride.cli import ArgumentParser, bounded, distinct_outputs, output_file, output_folder, run
from bushride.formats import FILE_KINDS, generated_files
from bushride.schema import InputError, decode, field_error, json_schema, key_table

ROOT = Path(__file__).resolve().parents[1]
Length = Annotated[float, Meta(gt=0, le=10.0, description="m")]


class Part(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    name: str
    mass: Annotated[float, Meta(gt=0, le=1e5, description="kg")]


class Shape(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    kind: Literal["cylindrical", "spherical"]
    inner_radius: Length
    outer_radius: Length
    count: Annotated[int, Meta(ge=1, le=1000)] = 6

    def __post_init__(self):
        if not self.inner_radius < self.outer_radius:
            raise ValueError(field_error("inner_radius", "must be less than outer_radius"))


class Doc(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    shape: Shape
    part: list[Part] = []


GOOD = {"kind": "cylindrical", "inner_radius": 0.01, "outer_radius": 0.03}


def test_defaults_and_ints_as_floats():
    doc = decode({"shape": {**GOOD, "outer_radius": 2}}, Doc, "f.toml")
    assert doc.shape.count == 6 and doc.shape.outer_radius == 2.0 and type(doc.shape.outer_radius) is float and doc.part == []


@pytest.mark.parametrize("shape, message", [
    ({**GOOD, "inner_radius": "0.01"}, "key 'shape.inner_radius' = '0.01': expected a number, got a string"),
    ({**GOOD, "inner_radius": True}, "key 'shape.inner_radius' = True: expected a number, got true or false"),
    ({**GOOD, "inner_radius": -1.0}, "key 'shape.inner_radius' = -1.0: must be > 0"),
    ({**GOOD, "inner_radius": float("nan")}, "key 'shape.inner_radius' = nan: must be > 0"),
    ({**GOOD, "outer_radius": float("inf")}, "key 'shape.outer_radius' = inf: must be <= 10"),
    ({**GOOD, "count": 2.0}, "key 'shape.count' = 2.0: expected an integer, got a number"),
    ({**GOOD, "kind": "cyl"}, "key 'shape.kind' = 'cyl': is not valid; valid: cylindrical, spherical"),
    ({**GOOD, "colour": 1}, "key 'shape.colour' = 1: is not a valid key; valid: kind, inner_radius, outer_radius, count"),
    ({"kind": "cylindrical", "inner_radius": 0.01}, "key 'shape.outer_radius' is missing"),
    ({**GOOD, "inner_radius": 0.05}, "key 'shape.inner_radius' = 0.05: must be less than outer_radius"),
    (3, "key 'shape' = 3: expected a table, got an integer"),
])
def test_messages_name_file_key_value(shape, message):
    with pytest.raises(InputError) as err:
        decode({"shape": shape}, Doc, "f.toml")
    assert str(err.value).startswith(f"f.toml: {message}")
    assert "\n" not in str(err.value)


def test_array_items_are_named_by_their_name_or_position():
    with pytest.raises(InputError, match=r"""key 'part\["arm"\].mass' = -2: must be > 0"""):
        decode({"shape": GOOD, "part": [{"name": "arm", "mass": -2}]}, Doc, "f.toml")
    with pytest.raises(InputError, match=r"key 'part\[#2\].name' is missing"):
        decode({"shape": GOOD, "part": [{"name": "a", "mass": 1}, {"mass": 1}]}, Doc, "f.toml")


def test_docs_are_derived_from_the_schema():
    table = key_table(Doc, "Test")
    assert "| `shape.inner_radius` | number | > 0; ≤ 10 | required | m |" in table
    assert "| `shape.count` | integer | ≥ 1; ≤ 1000 | `6` |" in table
    schema = json_schema(Doc, "Test")
    shape = schema["$defs"]["Shape"]
    assert shape["additionalProperties"] is False
    assert shape["properties"]["inner_radius"]["exclusiveMinimum"] == 0


def test_committed_format_docs_are_up_to_date():
    stale = [str(p.relative_to(ROOT)) for p, text in generated_files(ROOT).items()
             if not p.is_file() or p.read_text() != text]
    assert not stale, f"run `python -m bushride.formats`: stale {stale}"
    assert len({k.name for k in FILE_KINDS}) == len(FILE_KINDS)


def test_bounded_option_values():
    parse = bounded(float, gt=0, le=100.0, unit="s")
    assert parse("2.5") == 2.5
    for bad in ("abc", "nan", "inf", "0", "-1", "1e9"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse(bad)


def test_parser_errors_are_one_line_input_errors():
    parser = ArgumentParser(prog="tool")
    parser.add_argument("--rtol", type=bounded(float, gt=0, le=1.0), required=True)
    with pytest.raises(InputError, match="argument --rtol: invalid float value: '-3'|'-3' must be > 0"):
        parser.parse_args(["--rtol", "-3"])
    assert "(default: None)" not in parser.format_help()


def test_output_paths_checked_before_work(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="--out: .* is a folder; a file is wanted"):
        output_file(tmp_path, "--out")
    with pytest.raises(InputError, match="is a file, not a folder"):
        output_file(tmp_path / "file" / "res.csv", "--out")
    with pytest.raises(InputError, match="is a file; a folder is wanted"):
        output_folder(tmp_path / "file", "--out")
    with pytest.raises(InputError, match="would both be written to"):
        distinct_outputs({"--out": tmp_path / "r.json", "the summary": tmp_path / "r.json"})
    assert output_folder(tmp_path / "new" / "dir", "--out") == tmp_path / "new" / "dir"


def test_exit_policy(capsys):
    def interrupted():
        raise KeyboardInterrupt

    def missing():
        open("/nonexistent/x")

    assert run("tool", interrupted) == 130
    assert run("tool", missing) == 2
    assert run("tool", lambda: 0) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["tool: interrupted; results written before the interruption are intact",
                   "tool: error: /nonexistent/x: No such file or directory"]
