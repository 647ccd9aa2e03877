"""A copy of data/pipeline.toml with absolute paths, optionally edited (for the pipeline tests)."""

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data"


def study_file(folder: Path, edits=()) -> Path:
    """Write ``folder/study.toml``: the shipped study with its paths made absolute and each
    ``(old, new)`` text replacement of ``edits`` applied (``old`` must occur)."""
    text = _absolute((DATA / "pipeline.toml").read_text())
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "study.toml"
    path.write_text(text)
    return path


def _absolute(text: str) -> str:
    """The shipped study's text with its paths made absolute."""
    text = text.replace('directory = "bushings"', f'directory = "{DATA / "bushings"}"')
    text = text.replace('"vehicle/small_car.toml"', f'"{DATA / "vehicle/small_car.toml"}"')
    text = text.replace('"roads/ten_bumps.toml"', f'"{DATA / "roads/ten_bumps.toml"}"')
    return text.replace('"roads/iso_c_100m.toml"', f'"{DATA / "roads/iso_c_100m.toml"}"')


def design_variables_table(variables: dict) -> tuple[str, str]:
    """An edit replacing the whole design-variable table by ``{name: (group, component)}`` or
    ``{name: "<FE bushing>.<parameter>"}``."""
    text = (DATA / "pipeline.toml").read_text()
    start = text.index("[sensitivity.design_variables]")
    old = text[start:text.index("\n[", start) + 1]          # up to the next table
    table = "".join(f'{name} = "{value}"\n' if isinstance(value, str) else
                    f'{name} = ["{value[0]}", "{value[1]}"]\n' for name, value in variables.items())
    return old, "[sensitivity.design_variables]\n" + table + "\n"


def quick_variables(names: list[str] | None) -> tuple[str, str]:
    """An edit replacing the ``[quick]`` subset of design variables by ``names`` (None: none, the
    quick study keeps the study's)."""
    text = (DATA / "pipeline.toml").read_text()
    start = text.index("design_variables = [", text.index("[quick]"))
    old = text[start:text.index("]", start) + 1]
    return old, "" if names is None else "design_variables = [" + ", ".join(
        f'"{n}"' for n in names) + "]"


def without_design() -> tuple[str, str]:
    """An edit removing the ``[design]`` table with its comment (its variables must be design
    variables of the study, so it goes with a replaced design-variable table that lacks them)."""
    text = (DATA / "pipeline.toml").read_text()
    start, end = text.index("# Design search:"), text.index("# --quick:")
    assert "[design]" in text[start:end] and text[start:end].count("\n[") == 1
    return text[start:end], ""


def without_comfort() -> tuple[str, str]:
    """An edit removing the ``[comfort]`` table with its comment (for the tests about other
    stages: its rides would only add time)."""
    text = _absolute((DATA / "pipeline.toml").read_text())
    start, end = text.index("# Comfort study:"), text.index("# Design search:")
    assert "[comfort]" in text[start:end] and text[start:end].count("\n[") == 1
    return text[start:end], ""
