"""One declarative description per file kind: validation, defaults, key tables and JSON Schema.

Each file kind (bushing, material, stiffness table, model, vehicle, road, pipeline) is described
once as a tree of :class:`msgspec.Struct` types whose fields carry their bounds and their meaning
(``Annotated[float, Meta(gt=0, le=1.0, description="m, ...")]``). From that one description:

* :func:`decode` validates a parsed document in msgspec's strict mode (a number given as a string
  or a boolean is an error; an unknown key is an error; every float is bounded, so NaN and
  infinities are refused) and fills in the defaults; every error becomes one :class:`InputError`
  line naming the file, the key and the value, and listing what is valid;
* :func:`key_table` renders the Markdown key table of ``docs/keys/<kind>.md``;
* :func:`json_schema` gives the JSON Schema of ``docs/schemas/<kind>.schema.json`` (editors use it).

Why msgspec: it validates strictly (no silent coercion of ``"3"`` or ``true`` to numbers), its
constraints are declared next to the field, it produces JSON Schema itself, and it imports in
about 20 ms, which keeps the command-line tools' start-up short.

Checks across fields (``inner_radius < outer_radius``) go into a struct's ``__post_init__``; raise
``ValueError(field_error("inner_radius", "must be less than outer_radius"))`` so that the message
names the key.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import msgspec.inspect as mi

T = TypeVar("T")

_AT = re.compile(r"^(?P<msg>.*?)(?: - at `\$(?P<path>[^`]*)`)?$", re.S)
_FIELD_PREFIX = re.compile(r"^@(?P<field>[A-Za-z0-9_.]+): (?P<msg>.*)$", re.S)
_SEGMENT = re.compile(r"\.([A-Za-z0-9_\-]+)|\[(\d+|\.\.\.)\]")
_HUMAN = {"float": "a number", "int": "an integer", "str": "a string", "bool": "true or false",
          "array": "an array", "object": "a table", "null": "nothing"}


class InputError(ValueError):
    """Bad input: the message is one line naming the file, the key and the value."""


def field_error(field: str, reason: str) -> str:
    """The message a ``__post_init__`` raises (as ``ValueError``) to blame one of its fields.

    ``field`` may be a dotted path into a nested table (``"cases.radial.max"``), for checks
    that need the fields of several nested tables; a segment of digits is the (0-based) index
    of an array item (``"cases.radial_along.1.name"``).
    """
    return f"@{field}: {reason}"


def read_bytes(path: str | Path, what: str = "file",
               error: type[ValueError] = InputError) -> bytes:
    """The bytes of an input file; a missing, unreadable or folder path is one ``error`` line
    naming the path and ``what`` was expected (e.g. ``"stiffness table"``)."""
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not a {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None


def read_toml(path: str | Path) -> tuple[dict, bytes]:
    """Parse a TOML file; return the document and the file's bytes. Errors are InputError."""
    raw = read_bytes(path)
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text (UTF-8) file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not a valid TOML file ({exc})") from None


def decode(doc: Any, schema: type[T], source: str | Path) -> T:
    """Validate ``doc`` (parsed TOML or JSON) against ``schema`` strictly; fill in defaults.

    Raises
    ------
    InputError
        ``"<source>: key 'a.b' = <value>: <reason>[; valid: ...]"``.
    """
    try:
        return msgspec.convert(doc, schema, strict=True)
    except msgspec.ValidationError as exc:
        raise InputError(explain(exc, doc, schema, source)) from None


def load_toml(path: str | Path, schema: type[T]) -> tuple[T, dict, bytes]:
    """Read, parse and validate a TOML file: (validated object, document, file bytes)."""
    doc, raw = read_toml(path)
    return decode(doc, schema, path), doc, raw


# --- error messages -------------------------------------------------------------------------

def explain(exc: msgspec.ValidationError, doc: Any, schema: type, source: str | Path) -> str:
    """Turn a msgspec validation error into the one-line message (see :func:`decode`)."""
    match = _AT.match(str(exc))
    msg, segments = match["msg"], _segments(match["path"] or "")
    own = _FIELD_PREFIX.match(msg)
    if own:                                   # a __post_init__ blaming one of its fields
        segments = segments + [int(part) if part.isdigit() else part
                               for part in own["field"].split(".")]
        msg = own["msg"]
    unknown = re.match(r"Object contains unknown field `(.+)`$", msg)
    missing = re.match(r"Object missing required field `(.+)`$", msg)
    if unknown:
        names = _field_names(_type_at(schema, segments))
        segments = segments + [unknown[1]]
        reason = "is not a valid key" + (f"; valid: {', '.join(names)}" if names else "")
    elif missing:
        return f"{source}: key '{_key(doc, segments + [missing[1]])}' is missing"
    elif msg.startswith("Invalid enum value"):
        values = _literal_values(_type_at(schema, segments))
        reason = "is not valid" + (f"; valid: {', '.join(map(str, values))}" if values else "")
    else:
        reason = _reason(msg)
    key = _key(doc, segments)
    where = f"key '{key}'" if key else "the document"
    value = _value_at(doc, segments)
    shown = "" if value is _MISSING else f" = {_short(value)}"
    return f"{source}: {where}{shown}: {reason}"


def _reason(msg: str) -> str:
    got = re.match(r"Expected `([^`]+)`, got `([^`]+)`$", msg)
    if got:
        return f"expected {_human(got[1])}, got {_human(got[2])}"
    bound = re.match(r"Expected `([^`]+)` (.+)$", msg)
    if bound:
        if bound[2].startswith("of length"):           # "Expected `array` of length 3"
            return f"must be {_human(bound[1])} {bound[2]}"
        return f"must be {bound[2]}"
    return msg[0].lower() + msg[1:] if msg else "is not valid"


def _human(type_text: str) -> str:
    parts = [p.strip() for p in type_text.split("|")]
    return " or ".join(_HUMAN.get(p, p) for p in parts)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


_MISSING = object()


def _segments(path: str) -> list:
    out = []
    for name, index in _SEGMENT.findall(path):
        out.append(name if name else (None if index == "..." else int(index)))
    return out


def _value_at(doc: Any, segments: list) -> Any:
    for seg in segments:
        if isinstance(seg, str) and isinstance(doc, dict) and seg in doc:
            doc = doc[seg]
        elif isinstance(seg, int) and isinstance(doc, list) and seg < len(doc):
            doc = doc[seg]
        else:
            return _MISSING
    return doc


def _key(doc: Any, segments: list) -> str:
    """Dotted key; array items as ``[#k]`` (1-based) or ``["name"]`` when the item has a name."""
    text, node = "", doc
    for seg in segments:
        if isinstance(seg, int):
            item = node[seg] if isinstance(node, list) and seg < len(node) else None
            name = item.get("name") if isinstance(item, dict) else None
            text += f'["{name}"]' if isinstance(name, str) else f"[#{seg + 1}]"
            node = item
        elif seg is None:
            text += "[...]"
            node = None
        else:
            text += ("." if text else "") + seg
            node = node.get(seg) if isinstance(node, dict) else None
    return text


def _strip(info):
    while isinstance(info, mi.Metadata):
        info = info.type
    if isinstance(info, mi.UnionType):
        kinds = [t for t in info.types if not isinstance(t, mi.NoneType)]
        if len(kinds) == 1:
            return _strip(kinds[0])
    return info


def _type_at(schema: type, segments: list):
    info = _strip(mi.type_info(schema))
    for seg in segments:
        if isinstance(info, mi.StructType) and isinstance(seg, str):
            field = next((f for f in info.fields if f.encode_name == seg), None)
            if field is None:
                return None
            info = _strip(field.type)
        elif isinstance(info, (mi.ListType, mi.TupleType, mi.VarTupleType, mi.FrozenSetType,
                               mi.SetType)) and not isinstance(seg, str):
            info = _strip(getattr(info, "item_type", None) or info.item_types[seg])
        elif isinstance(info, mi.DictType):
            info = _strip(info.value_type)
        else:
            return None
    return info


def _field_names(info) -> list[str]:
    return [f.encode_name for f in info.fields] if isinstance(info, mi.StructType) else []


def _literal_values(info) -> list:
    if isinstance(info, mi.LiteralType):
        return list(info.values)
    if isinstance(info, mi.EnumType):
        return [m.value for m in info.cls]
    return []


# --- documentation ----------------------------------------------------------------------------

def json_schema(schema: type, title: str) -> dict:
    """JSON Schema (draft 2020-12) of a file kind."""
    doc = msgspec.json.schema(schema)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, **doc}


def key_table(schema: type, title: str) -> str:
    """Markdown key table of a file kind: key, type, bounds, default, meaning (units)."""
    rows = []
    _rows(mi.type_info(schema), "", rows)
    lines = [f"# {title}: keys", "",
             "Generated from the schema by `python -m bushride.formats`; do not edit by hand.", "",
             "| key | type | allowed | default | meaning |", "|---|---|---|---|---|"]
    lines += [f"| `{k}` | {t} | {a} | {d} | {m} |" for k, t, a, d, m in rows]
    return "\n".join(lines) + "\n"


def _rows(info, prefix: str, rows: list) -> None:
    info = _strip(info)
    if not isinstance(info, mi.StructType):
        return
    for field in info.fields:
        key = prefix + field.encode_name
        meta, inner = _meta(field.type)
        default = "required" if field.required else _default(field)
        if isinstance(inner, mi.StructType):
            rows.append((key, "table", "", default, meta.get("description", "")))
            _rows(inner, key + ".", rows)
        elif isinstance(inner, (mi.ListType, mi.VarTupleType)) and \
                isinstance(_strip(inner.item_type), mi.StructType):
            rows.append((key, "array of tables", _bounds(meta), default,
                         meta.get("description", "")))
            _rows(_strip(inner.item_type), key + "[].", rows)
        else:
            rows.append((key, _type_name(inner), _bounds(meta, inner), default,
                         meta.get("description", "")))


def _meta(info):
    meta: dict = {}
    while True:
        if isinstance(info, mi.Metadata):
            meta.update({k: v for k, v in (info.extra_json_schema or {}).items()})
            info = info.type
            continue
        if isinstance(info, mi.UnionType):
            kinds = [t for t in info.types if not isinstance(t, mi.NoneType)]
            if len(kinds) == 1:
                info = kinds[0]
                continue
        break
    return meta, info


def _type_name(info) -> str:
    names = {mi.FloatType: "number", mi.IntType: "integer", mi.StrType: "string",
             mi.BoolType: "boolean", mi.LiteralType: "string", mi.EnumType: "string",
             mi.DictType: "table", mi.AnyType: "any"}
    if isinstance(info, mi.LiteralType) and all(isinstance(v, int) for v in info.values):
        return "integer"
    for cls, name in names.items():
        if isinstance(info, cls):
            return name
    if isinstance(info, (mi.ListType, mi.VarTupleType, mi.TupleType)):
        item = getattr(info, "item_type", None)
        return f"array of {_type_name(_strip(item))}" if item is not None else "array"
    if isinstance(info, mi.UnionType):
        return " or ".join(_type_name(_strip(t)) for t in info.types)
    return type(info).__name__


def _bounds(meta: dict, info=None) -> str:
    parts = []
    item = _strip(getattr(info, "item_type", None)) if info is not None else None
    if info is not None:
        for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            value = getattr(info, attr, None)
            if value is not None:
                parts.append(f"{sym} {value:g}")
        for attr, sym in (("min_length", "length ≥"), ("max_length", "length ≤")):
            value = getattr(info, attr, None)
            if value is not None:
                parts.append(f"{sym} {value}")
        values = _literal_values(info)
        if values:
            parts.append(", ".join(f"`{v}`" for v in values))
    if isinstance(item, (mi.FloatType, mi.IntType)):
        each = _bounds({}, item)
        if each:
            parts.append(f"each {each}")
    return "; ".join(parts)


def _default(field) -> str:
    if field.default is not msgspec.NODEFAULT:
        value = field.default
    elif field.default_factory is not msgspec.NODEFAULT:
        value = field.default_factory()
    else:
        return ""
    if isinstance(value, msgspec.Struct):
        return "see below"
    return f"`{value!r}`" if value is not None else "none"
