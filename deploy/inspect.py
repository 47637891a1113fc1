"""`tandem topics` and `tandem echo`: a run's traffic seen from outside, as `ros2 topic list`,
`hz` and `echo` show a ROS graph's. A tool session (a Zenoh client of the run's router — the
world of a local run, or `tandem router`) taps every key under `tandem/<run>/**` and decodes
each payload with the wire's own codec (common/protocol/codec.py); it publishes nothing.

`topics`: per key the message type, who sends it, its rate over the last RATE_WINDOW messages,
its mean size, how many came, how many did not decode, and the processes alive (their
liveliness tokens). `echo KEY`: each decoded message on KEY (a key expression) as it comes.
Given the run key (`--key FILE` or $TANDEM_RUN_KEY), each message's tag is checked as its
receivers check it (common/protocol/auth.py): `topics` counts the ones that fail by reason,
`echo` says of each whether it verified; without it a tag is only seen to be there.
"""

from __future__ import annotations

import functools
import json
import operator
import queue
import sys
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any, TextIO

import msgspec

from common.protocol.auth import RunAuth
from common.protocol.codec import Codec, ProtocolError
from common.protocol.messages import ALL_MESSAGES, Message
from common.transport.config import SessionConfig
from common.transport.session import ZenohSession
from common.transport.tap import RawSample, alive_tokens, tap

RATE_WINDOW = 200  # messages: `topics` measures a key's rate over its latest these many
REFRESH_S = 2.0  # wall: how often a live `topics` table is redrawn
ANY_MESSAGE = functools.reduce(operator.or_, ALL_MESSAGES)
_CODEC: Codec[Message] = Codec(ANY_MESSAGE)


def run_key(run: str | None, key: str = "**") -> str:
    """A key expression within a run (`tandem/<run>/<key>`), or across every run; a key that
    starts with `tandem/` is taken as it is."""
    if key.startswith("tandem/"):
        return key
    return f"tandem/{run or '*'}/{key}"


def decode(sample: RawSample) -> Message | str:
    """The sample's message, or why it does not decode."""
    try:
        return _CODEC.decode(sample.key, sample.payload)
    except ProtocolError as error:
        return error.reason


class TagCheck:
    """The receivers' check of a sample's tag, for any run (one RunAuth per run seen)."""

    def __init__(self, run_key: bytes | None) -> None:
        self.run_key = run_key
        self._by_run: dict[str, RunAuth] = {}

    def __call__(self, sample: RawSample) -> str | None:
        """None: the tag verifies; else why not; "unchecked" without the run key."""
        if self.run_key is None:
            return "unchecked"
        run = sample.key.split("/")[1]
        auth = self._by_run.get(run)
        if auth is None:
            auth = self._by_run[run] = RunAuth(self.run_key, run, "tool")
        try:
            auth.verify(sample.key, sample.payload, sample.attachment)
        except ProtocolError as error:
            return error.reason
        return None


@dataclass
class KeyStats:
    """What has come on one key."""

    key: str
    count: int = 0
    size_bytes: int = 0
    undecoded: int = 0
    attached: int = 0  # samples that carried an attachment (a message authentication tag)
    refused: Counter[str] = field(default_factory=Counter)  # tags that failed, by reason
    types: Counter[str] = field(default_factory=Counter)
    senders: Counter[str] = field(default_factory=Counter)
    arrivals_ns: deque[int] = field(default_factory=lambda: deque(maxlen=RATE_WINDOW))

    def add(self, sample: RawSample, message: Message | str, tag: str | None) -> None:
        self.count += 1
        self.size_bytes += len(sample.payload)
        self.attached += sample.attachment is not None
        if tag not in (None, "unchecked"):
            self.refused[str(tag)] += 1
        self.arrivals_ns.append(sample.arrived_ns)
        if isinstance(message, str):
            self.undecoded += 1
        else:
            self.types[type(message).__name__] += 1
            self.senders[message.sender] += 1

    def rate_hz(self, now_ns: int) -> float:
        """Messages per second over the latest RATE_WINDOW (0 once it has gone quiet for as
        long as the window took)."""
        if len(self.arrivals_ns) < 2:
            return 0.0
        span = self.arrivals_ns[-1] - self.arrivals_ns[0]
        if span <= 0 or now_ns - self.arrivals_ns[-1] > span:
            return 0.0
        return (len(self.arrivals_ns) - 1) / (span / 1e9)

    def row(self, now_ns: int) -> dict[str, Any]:
        return {
            "key": self.key,
            "type": ",".join(sorted(self.types)) or "?",
            "senders": sorted(self.senders),
            "rate_hz": round(self.rate_hz(now_ns), 2),
            "mean_bytes": round(self.size_bytes / self.count, 1) if self.count else 0,
            "count": self.count,
            "undecoded": self.undecoded,
            "tagged": self.attached,
            "tag_refused": dict(self.refused),
        }


class TrafficWatch:
    """Every key's stats, fed on the zenoh thread."""

    def __init__(self, check: TagCheck) -> None:
        self._lock = threading.Lock()
        self.check = check
        self.keys: dict[str, KeyStats] = {}

    def on_sample(self, sample: RawSample) -> None:
        message, tag = decode(sample), self.check(sample)
        with self._lock:
            stats = self.keys.get(sample.key)
            if stats is None:
                stats = self.keys[sample.key] = KeyStats(sample.key)
            stats.add(sample, message, tag)

    def rows(self) -> list[dict[str, Any]]:
        now = time.time_ns()
        with self._lock:
            return [self.keys[k].row(now) for k in sorted(self.keys)]


def format_topics(rows: list[dict[str, Any]], alive: list[str]) -> str:
    """The table `topics` prints."""
    lines = [f"processes alive: {', '.join(a.rsplit('/', 1)[-1] for a in alive) or 'none'}"]
    header = f"{'key':44s} {'type':12s} {'senders':17s} {'rate Hz':>8s} {'bytes':>7s} {'count':>7s}"
    lines += [header, "-" * len(header)]
    for r in rows:
        bad = f"  ({r['undecoded']} undecoded)" if r["undecoded"] else ""
        if r["tag_refused"]:
            bad += (
                "  (tags refused: "
                + ", ".join(f"{n} {why}" for why, n in r["tag_refused"].items())
                + ")"
            )
        elif r["tagged"] < r["count"]:
            bad += f"  ({r['count'] - r['tagged']} untagged)"
        lines.append(
            f"{r['key']:44s} {r['type']:12s} {','.join(r['senders']):17s} {r['rate_hz']:8.1f} "
            f"{r['mean_bytes']:7.0f} {r['count']:7d}{bad}"
        )
    if not rows:
        lines.append("(nothing heard yet: is the run going, and the endpoint its router's?)")
    return "\n".join(lines)


def run_topics(
    config: SessionConfig,
    key_expr: str,
    duration_s: float | None,
    as_json: bool,
    run_key: bytes | None = None,
    out: TextIO = sys.stdout,
) -> int:
    """Watch key_expr: with a duration, once at its end; else a table every REFRESH_S until
    interrupted (tags checked with the run key when given)."""
    watch = TrafficWatch(TagCheck(run_key))
    alive_expr = key_expr.rsplit("/", 1)[0] + "/alive/*" if key_expr.endswith("/**") else None
    with ZenohSession(config) as session:
        tap(session, key_expr, watch.on_sample)
        started = time.monotonic()
        while True:
            wait = REFRESH_S if duration_s is None else duration_s - (time.monotonic() - started)
            time.sleep(max(wait, 0.0))
            alive = alive_tokens(session, alive_expr) if alive_expr else []
            rows = watch.rows()
            if as_json:
                out.write(json.dumps({"keys": rows, "alive": alive}) + "\n")
            else:
                out.write(format_topics(rows, alive) + "\n\n")
            out.flush()
            if duration_s is not None:
                return 0


def run_echo(
    config: SessionConfig,
    key_expr: str,
    count: int | None,
    timeout_s: float | None,
    as_json: bool,
    run_key: bytes | None = None,
    out: TextIO = sys.stdout,
) -> int:
    """Print each message on key_expr as it comes (`count` of them, or until interrupted);
    status 1 when `timeout_s` passes without one."""
    check = TagCheck(run_key)
    arrived: queue.SimpleQueue[RawSample] = queue.SimpleQueue()
    printed = 0
    with ZenohSession(config) as session:
        tap(session, key_expr, arrived.put)
        while count is None or printed < count:
            try:
                sample = arrived.get(timeout=timeout_s if timeout_s is not None else 3600.0)
            except queue.Empty:
                if timeout_s is not None:
                    print(
                        f"tandem echo: nothing on {key_expr} within {timeout_s} s", file=sys.stderr
                    )
                    return 1
                continue
            out.write(format_message(sample, decode(sample), check(sample), as_json) + "\n")
            out.flush()
            printed += 1
    return 0


def format_message(
    sample: RawSample, message: Message | str, tag: str | None, as_json: bool
) -> str:
    """One message as `echo` prints it: a header line (its tag: verified, refused and why,
    or unchecked) and its fields (JSON), or one JSON object a line."""
    if isinstance(message, str):
        body: Any = {"undecoded": message, "bytes": len(sample.payload)}
        kind = "?"
    else:
        body = msgspec.to_builtins(message)
        kind = type(message).__name__
    verdict = "verified" if tag is None else tag
    if as_json:
        return json.dumps({"key": sample.key, "type": kind, "tag": verdict, "message": body})
    size = len(sample.payload)
    return f"--- {sample.key} ({kind}, {size} B, tag {verdict})\n{json.dumps(body)}"
