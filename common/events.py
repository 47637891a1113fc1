"""What a process tells its supervisor: one JSON object per line on stdout, a tagged union
(`event` names the kind). `tandem demo`, the sweep, the tests and the benchmark read them
through deploy/supervisor.py with the same types (docs/robots.md lists them)."""

from __future__ import annotations

import sys
from typing import Any, TextIO

import msgspec


class Event(msgspec.Struct, kw_only=True, frozen=True, tag_field="event", omit_defaults=True):
    """Every event names the process (its role) that sent it."""

    role: str


class Ready(Event, frozen=True, tag="ready"):
    """The process is up: its session open, its keys declared."""

    zid: str | None = None  # a router's Zenoh id


class PlanAgreed(Event, frozen=True, tag="plan"):
    """The consensus plan both robots execute."""

    plan_id: str
    actions: list[str]


class ActionFired(Event, frozen=True, tag="action"):
    """A plan action ran at its scheduled tick."""

    command: str
    tick: int


class Progress(Event, frozen=True, tag="progress"):
    """The run so far (simhost, twice a second of sim time)."""

    tick: int
    sim_s: float
    task_end_s: float
    pair_error_m: list[float] | None = None
    pair_error_max_m: list[float] | None = None
    zmp_error_m: dict[str, list[float]] = {}


class Stopping(Event, frozen=True, tag="stopping"):
    """A safety stop began: why (`kind` for programs, `reason` for people)."""

    tick: int
    kind: str
    reason: str


class Standing(Event, frozen=True, tag="standing"):
    """The stopped robot stands, its load held."""

    tick: int
    reason: str | None = None


class Summary(Event, frozen=True, tag="summary"):
    """How a process ended: its exit status and, for a robot, its view of the run; for the
    world, the run's metrics."""

    status: int
    tick: int | None = None
    reason: str | None = None
    stop_tick: int | None = None
    standing_tick: int | None = None
    duplicates: int = 0
    stale: int = 0
    refused: int = 0  # the peer's states outside the tick window
    refused_samples: int = 0  # the world's samples of a tick the run cannot reach
    link: dict[str, Any] | None = None
    rejections: dict[str, dict[str, int]] = {}  # key → reason → messages refused
    metrics: dict[str, Any] | None = None
    viewer: dict[str, Any] | None = None  # the live stream: batches sent, dropped


AnyEvent = Ready | PlanAgreed | ActionFired | Progress | Stopping | Standing | Summary

_ENCODER = msgspec.json.Encoder()
DECODER = msgspec.json.Decoder(AnyEvent)


def emit(event: Event, stream: TextIO | None = None) -> None:
    """One event as a JSON line (stdout unless told), flushed."""
    out = sys.stdout if stream is None else stream
    out.write(_ENCODER.encode(event).decode() + "\n")
    out.flush()


def as_dict(event: Event) -> dict[str, Any]:
    """An event as the plain mapping a JSON reader sees (with its `event` tag)."""
    result: dict[str, Any] = msgspec.to_builtins(event)
    return result
