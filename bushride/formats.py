"""The registry of file kinds and the generator of their documentation.

Every file kind the tools read is described once, as a schema (:mod:`bushride.schema`), by the
module that reads it. This registry names them; ``python -m bushride.formats`` writes, from the
schemas alone, ``docs/schemas/<kind>.schema.json`` (JSON Schema, for editors) and
``docs/keys/<kind>.md`` (the key table: type, bounds, default, meaning and unit of every key).
A test checks that the committed files are what the schemas give.
"""

from __future__ import annotations

import importlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from bushride.atomic import write_text_atomic
from bushride.schema import json_schema, key_table


@dataclass(frozen=True)
class FileKind:
    """A file kind: its name, a title, and where its schema lives (``module:attribute``)."""

    name: str
    title: str
    schema_ref: str

    def schema(self) -> type:
        module, attr = self.schema_ref.split(":")
        return getattr(importlib.import_module(module), attr)


FILE_KINDS: tuple[FileKind, ...] = (
    FileKind("bushing", "Bushing file (TOML, fecharac curves input)",
             "fecharac.config:BushingFile"),
    FileKind("material", "Material file (TOML, data/materials)", "fecharac.config:MaterialFile"),
    FileKind("stiffness-table", "Stiffness table (JSON, fecharac fit output, mbsim input)",
             "bushride.table:TableFile"),
    FileKind("model", "Model file (TOML, mbsim simulate input)", "mbsim.modelfile:ModelFile"),
    FileKind("vehicle", "Vehicle file (TOML, mbsim ride input)", "mbsim.vehicle.schema:VehicleFile"),
    FileKind("road", "Road file (TOML, mbsim ride input)", "mbsim.vehicle.schema:RoadFile"),
    FileKind("pipeline", "Pipeline file (TOML, pipeline run input)", "pipeline.config:PipelineFile"),
)
"""Every file kind, in the order the docs list them."""


def generated_files(root: Path) -> dict[Path, str]:
    """Path → text of every generated documentation file under ``root``."""
    out = {}
    for kind in FILE_KINDS:
        schema = kind.schema()
        out[root / "docs" / "schemas" / f"{kind.name}.schema.json"] = json.dumps(
            json_schema(schema, kind.title), indent=1, sort_keys=True) + "\n"
        out[root / "docs" / "keys" / f"{kind.name}.md"] = key_table(schema, kind.title)
    return out


def main(argv: list[str] | None = None) -> int:
    """Write the generated documentation files (``python -m bushride.formats [ROOT]``)."""
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parents[1]
    for path, text in generated_files(root).items():
        write_text_atomic(path, text)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
