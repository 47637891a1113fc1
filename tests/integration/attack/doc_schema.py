"""The wire's schema built from docs/protocol.md's tables (its Types table and each message's
field table), not from the project's code: what a third party writing a client would build.
msgspec and the standard library only."""

from __future__ import annotations

import json
import re
from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import msgspec

NIL = type(None)


def _tables(text: str) -> dict[str, list[list[str]]]:
    """Each markdown table under a bold title (`**Name**`) or a `### Types` heading: its rows
    (cells, backticks and escapes kept) without the header and rule."""
    tables: dict[str, list[list[str]]] = {}
    title = None
    for line in text.splitlines():
        if line.startswith("**") and "**" in line[2:]:
            title = line[2 : line.index("**", 2)]
        elif line.startswith("### "):
            title = line[4:].strip()
        elif line.startswith("## "):
            title = None  # a new section: its tables are not message tables
        elif line.startswith("Every message starts with the **header**"):
            title = "header"
        elif line.startswith("|") and title is not None:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if set(cells[0]) <= set("-"):
                continue
            tables.setdefault(title, []).append(cells)
    return {name: rows[1:] for name, rows in tables.items()}  # drop each header row


def _number(text: str) -> float:
    return float(text.replace("−", "-").strip())


def _scalar(row: list[str]) -> Any:
    """A row of the Types table → its Python type with its bounds."""
    name, wire, bounds = row[0].strip("`"), row[1], row[2]
    if wire in ("int", "float"):
        low, high = (_number(b.split("(")[0]) for b in bounds.split("…"))
        base = int if wire == "int" else float
        limits = (int(low), int(high)) if base is int else (low, high)
        return name, Annotated[base, msgspec.Meta(ge=limits[0], le=limits[1])]
    if wire == "bool":
        return name, bool
    if wire == "bin" and (m := re.match(r"at most (\d+) bytes", bounds)) is not None:
        return name, Annotated[bytes, msgspec.Meta(max_length=int(m.group(1)))]
    if name == "datetime":
        return name, Annotated[datetime, msgspec.Meta(tz=True)]
    if (m := re.match(r"(\d+)–(\d+) characters of `([^`]*)`", bounds)) is not None:
        pattern = "^[" + "".join(m.group(3).split()) + "]+$"  # "A-Z a-z 0-9 _ . -" → a class
        return name, Annotated[
            str,
            msgspec.Meta(min_length=int(m.group(1)), max_length=int(m.group(2)), pattern=pattern),
        ]
    if (m := re.match(r"at most (\d+) characters", bounds)) is not None:
        return name, Annotated[str, msgspec.Meta(max_length=int(m.group(1)))]
    if (m := re.match(r"(\d+) lowercase hex digits", bounds)) is not None:
        return name, Annotated[str, msgspec.Meta(pattern=f"^[0-9a-f]{{{m.group(1)}}}$")]
    raise ValueError(f"the Types table's row {row} is not understood")


class Schema:
    """Types and message structs from the doc."""

    def __init__(self, doc: Path) -> None:
        tables = _tables(doc.read_text())
        self.scalars = dict(_scalar(row) for row in tables["Types"])
        self.structs: dict[str, Any] = {}
        header = [row for row in tables["header"] if row[0] != "`type`"]
        self.structs["PlannedStep"] = self._struct(
            "PlannedStep", tables["PlannedStep"], tagged=False, array_like=True
        )
        self.structs["PlanAction"] = self._struct("PlanAction", tables["PlanAction"], tagged=False)
        for name in (
            "Plan",
            "PlanAck",
            "PlanNack",
            "RobotState",
            "JointCommand",
            "Sensors",
            "CameraFrame",
        ):
            self.structs[name] = self._struct(name, header + tables[name], tagged=True)

    def _struct(
        self, name: str, rows: list[list[str]], tagged: bool, array_like: bool = False
    ) -> Any:
        fields = []
        for row in rows:
            field, kind, default = row[0].strip("`"), self.type_of(row[1].strip("`")), row[2]
            if default == "required":
                fields.append((field, kind))
            else:
                fields.append((field, kind, self._default(default)))
        fields.sort(key=lambda f: len(f) == 3)  # required fields first
        options: dict[str, Any] = {"forbid_unknown_fields": True}
        options |= {"array_like": True} if array_like else {"kw_only": True}
        if tagged:
            options |= {"tag_field": "type", "tag": name}
        return msgspec.defstruct(name, fields, **options)

    @staticmethod
    def _default(text: str) -> Any:
        if text == "nil":
            return None
        value = json.loads(text)
        return tuple(value) if isinstance(value, list) else value

    def type_of(self, text: str) -> Any:
        """A field type expression of the doc → a Python type."""
        text = text.replace("\\|", "|").strip().strip("`")
        if "|" in text and not text.startswith("{"):
            options = [self.type_of(part) for part in text.split("|")]
            return Union[tuple(options)]  # noqa: UP007
        if text == "nil":
            return NIL
        if text.startswith('"'):
            return Literal[json.loads(text)]
        if re.fullmatch(r"\d+", text):
            return Literal[int(text)]
        if text.startswith("[") and text.endswith("]"):
            return tuple[tuple(self.type_of(p) for p in text[1:-1].split(","))]  # type: ignore[misc]
        if (m := re.fullmatch(r"\{(\w+): ([^}]+)\}\[≤(\d+)\]", text)) is not None:
            key, value = self.type_of(m.group(1)), self.type_of(m.group(2))
            return Annotated[dict[key, value], msgspec.Meta(max_length=int(m.group(3)))]  # type: ignore[valid-type]
        if (m := re.fullmatch(r"(.+)\[(≤)?(\d+)(?:–(\d+))?\]", text)) is not None:
            item = self.type_of(m.group(1))
            if m.group(2):
                return Annotated[list[item], msgspec.Meta(max_length=int(m.group(3)))]  # type: ignore[valid-type]
            if m.group(4):
                low, high = int(m.group(3)), int(m.group(4))
                return Annotated[list[item], msgspec.Meta(min_length=low, max_length=high)]  # type: ignore[valid-type]
            return tuple[(item,) * int(m.group(3))]  # type: ignore[misc]
        if text in self.scalars:
            return self.scalars[text]
        if text in self.structs:
            return self.structs[text]
        raise ValueError(f"type {text!r} is not one of docs/protocol.md's")

    def decoder(self, *names: str) -> msgspec.msgpack.Decoder[Any]:
        kinds = [self.structs[n] for n in names]
        return msgspec.msgpack.Decoder(Union[tuple(kinds)] if len(kinds) > 1 else kinds[0])  # noqa: UP007
