"""A copy of data/pipeline.toml with absolute paths, optionally edited (for the pipeline tests)."""

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data"


def study_file(folder: Path, edits=()) -> Path:
    """Write ``folder/study.toml``: the shipped study with its paths made absolute and each
    ``(old, new)`` text replacement of ``edits`` applied (``old`` must occur)."""
    text = (DATA / "pipeline.toml").read_text()
    text = text.replace('directory = "bushings"', f'directory = "{DATA / "bushings"}"')
    text = text.replace('"vehicle/small_car.toml"', f'"{DATA / "vehicle/small_car.toml"}"')
    text = text.replace('"roads/ten_bumps.toml"', f'"{DATA / "roads/ten_bumps.toml"}"')
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "study.toml"
    path.write_text(text)
    return path


def design_variables_table(variables: dict) -> tuple[str, str]:
    """An edit replacing the whole design-variable table by ``{name: (group, component)}``."""
    text = (DATA / "pipeline.toml").read_text()
    start = text.index("[sensitivity.design_variables]")
    old = text[start:text.index("\n[", start) + 1]          # up to the next table
    table = "".join(f'{name} = ["{g}", "{c}"]\n' for name, (g, c) in variables.items())
    return old, "[sensitivity.design_variables]\n" + table + "\n"
