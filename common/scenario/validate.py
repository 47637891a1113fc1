"""Decoding a TOML document into the scenario schema, naming every problem at once.

msgspec stops at a document's first bad value; a user fixing a file wants them all. So each
field of each table is converted on its own (msgspec checks its type and constraints), tables
recursing, and every problem is collected as `table.field: what is wrong`. A number must be
finite wherever it is read (msgspec takes nan and inf for a float): no field means anything by
them.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Any, TypeVar

import msgspec

from common.scenario.schema import Table

T = TypeVar("T", bound=Table)


def table_type(annotation: Any) -> type[Table] | None:
    """The Table class a field holds (itself, or inside `X | None`), else None."""
    if isinstance(annotation, type) and issubclass(annotation, Table):
        return annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        tables = [a for a in typing.get_args(annotation) if table_type(a) is not None]
        return tables[0] if len(tables) == 1 else None
    return None


def _reason(error: msgspec.ValidationError, annotation: Any) -> str:
    """msgspec's message, its `$` path made relative ("at [0]"); a Literal's options named."""
    text, _, path = str(error).partition(" - at `$")
    text = text.replace("`", "")
    text = text[:1].lower() + text[1:]
    if typing.get_origin(annotation) is typing.Literal:
        text = "must be one of " + ", ".join(str(a) for a in typing.get_args(annotation))
    return f"{text} (at {path.rstrip('`')})" if path else text


def _non_finite(value: Any, at: str = "") -> str | None:
    """Where in a TOML value a nan or an infinity is (" (at [1])", "" for the value itself),
    or None when every number in it is finite."""
    if isinstance(value, float) and not math.isfinite(value):
        return f" (at {at})" if at else ""
    if isinstance(value, dict | list):
        for key, item in value.items() if isinstance(value, dict) else enumerate(value):
            inner = f"{at}[{key}]" if isinstance(key, int) else f"{at}.{key}"
            found = _non_finite(item, inner)
            if found is not None:
                return found
    return None


def decode_table(data: Any, kind: type[T], where: str, problems: list[str]) -> T | None:
    """`data` as a `kind`, or None with every problem appended (`where` prefixes field names)."""
    if not isinstance(data, dict):
        problems.append(f"{where or 'the document'}: must be a table")
        return None
    fields = {f.encode_name: f for f in msgspec.structs.fields(kind)}
    hints = typing.get_type_hints(kind, include_extras=True)
    before = len(problems)
    for key in sorted(set(data) - set(fields)):
        problems.append(f"{where}{key}: unknown field")
    values: dict[str, Any] = {}
    for name, info in fields.items():
        path = f"{where}{name}"
        if name not in data:
            if info.required:
                problems.append(f"{path}: missing")
            continue
        value = data[name]
        table = table_type(hints[info.name])
        if table is not None and isinstance(value, dict):
            values[info.name] = decode_table(value, table, f"{path}.", problems)
            continue
        bad = _non_finite(value)
        if bad is not None:
            problems.append(f"{path}: must be a finite number{bad} (got {value!r})")
            continue
        try:
            values[info.name] = msgspec.convert(value, hints[info.name], strict=True)
        except msgspec.ValidationError as exc:
            problems.append(f"{path}: {_reason(exc, hints[info.name])} (got {value!r})")
    if len(problems) > before:
        return None
    return kind(**values)
