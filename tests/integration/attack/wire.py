"""A third party's client of a Tandem run, written from docs/protocol.md alone: it imports
zenoh, msgspec and the standard library — nothing of the project. It can listen to a run's
keys (on a plain TCP link anyone on the LAN can), put anything on them, and tag messages the
documented way with whatever key it holds (never the run's own)."""

from __future__ import annotations

import hashlib
import hmac
import json
import threading
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from typing import Any

import msgspec
import zenoh

ROLE_CODES = {"leader": 1, "follower": 2, "simhost": 3, "router": 4, "tool": 5}


def tag(run_key: bytes, role: str, key: str, payload: bytes) -> bytes:
    """The attachment docs/protocol.md describes: 2 ‖ role code ‖ BLAKE2b(key = K_role, digest
    size 16)(key ‖ 0 ‖ payload), K_role = HMAC-SHA256(run key, "tandem/role-key/" + role)."""
    role_key = hmac.new(run_key, f"tandem/role-key/{role}".encode(), hashlib.sha256).digest()
    message = key.encode() + b"\x00" + payload
    mac = hashlib.blake2b(message, key=role_key, digest_size=16).digest()
    return bytes((2, ROLE_CODES[role])) + mac


def keys_of(run: str) -> dict[str, str]:
    """The run's data keys (docs/protocol.md, Key expressions)."""
    root = f"tandem/{run}"
    out = {"plan": f"{root}/leader/plan", "ack": f"{root}/follower/ack"}
    for robot in ("leader", "follower"):
        for leaf in ("state", "cmd", "sensors"):
            out[f"{robot}/{leaf}"] = f"{root}/{robot}/{leaf}"
    return out


SIM_EPOCH = datetime(2024, 5, 30, tzinfo=UTC)  # the sim clock's zero (docs/protocol.md, Time)


def soon(seconds: float = 6.0) -> datetime:
    """A sim time some seconds into a run (an execution datetime for a forged action)."""
    return SIM_EPOCH + timedelta(seconds=seconds)


def header(sender: str, seq: int) -> dict[str, Any]:
    return {"sender": sender, "seq": seq, "sent_ns": 0, "schema": 1}


def robot_state(tick: int, sender: str = "leader", **fields: Any) -> dict[str, Any]:
    state = {
        "type": "RobotState",
        **header(sender, tick),
        "tick": tick,
        "com_x": [0.0, 0.0, 0.0],
        "com_y": [0.0, 0.0, 0.0],
        "zmp_measured": [0.0, 0.0],
        "zmp_reference": [0.0, 0.0],
        "support": "double",
        "zmp_tick": tick,
        "zmp_load_shift": [0.0, 0.0],
        "stopping": False,
        "finished": False,
    }
    return {**state, **fields}


def joint_command(tick: int, positions: list[float], sender: str = "leader") -> dict[str, Any]:
    return {"type": "JointCommand", **header(sender, tick), "tick": tick, "positions": positions}


def sensors(tick: int, sender: str = "simhost") -> dict[str, Any]:
    return {
        "type": "Sensors",
        **header(sender, tick),
        "tick": tick,
        "joint_angles": [0.0] * 22,
        "fsr_left": [1.0, 1.0, 1.0, 1.0],
        "fsr_right": [1.0, 1.0, 1.0, 1.0],
        "gyro": [0.0, 0.0, 0.0],
        "accelerometer": [0.0, 0.0, 9.81],
        "torso_angle": [0.0, 0.0],
        "sim_ns": 0,
        "fsr_tick": tick,
    }


def plan(
    plan_id: str, actions: list[dict[str, Any]], sender: str = "mallory", **extra: Any
) -> dict[str, Any]:
    """A Plan with its digest computed as documented: sha256 hex of the msgpack encoding of
    [plan_id, amends, replace_from, actions] with map keys sorted."""
    amends, replace_from = extra.get("amends"), extra.get("replace_from")
    content = [plan_id, amends, replace_from, actions]
    digest = hashlib.sha256(msgspec.msgpack.Encoder(order="sorted").encode(content)).hexdigest()
    return {
        "type": "Plan",
        **header(sender, 0),
        "plan_id": plan_id,
        "digest": digest,
        "actions": actions,
        "amends": amends,
        "replace_from": replace_from,
    }


def encode(message: dict[str, Any]) -> bytes:
    return msgspec.msgpack.encode(message)


class Client:
    """A Zenoh peer on the run's network: listens, records what it hears, puts anything."""

    def __init__(self, endpoint: str) -> None:
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps("peer"))
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        config.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(config)
        self.heard: dict[str, list[tuple[bytes, bytes | None]]] = {}
        self._lock = threading.Lock()
        self._subscribers: list[Any] = []

    def record(self, key: str) -> None:
        """Keep every sample heard on key, with its attachment (for replaying it later)."""

        def on_sample(sample: zenoh.Sample) -> None:
            attachment = sample.attachment
            with self._lock:
                self.heard.setdefault(key, []).append(
                    (
                        sample.payload.to_bytes(),
                        None if attachment is None else attachment.to_bytes(),
                    )
                )

        self._subscribers.append(self.session.declare_subscriber(key, on_sample))

    def taken(self, key: str) -> list[tuple[bytes, bytes | None]]:
        with self._lock:
            return list(self.heard.get(key, []))

    def put(self, key: str, payload: bytes, attachment: bytes | None = None) -> None:
        self.session.put(key, payload, attachment=attachment)

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()
        self.session.close()


def every(period_s: float, until: threading.Event, action: Callable[[int], None]) -> None:
    """action(i) every period_s until the event is set."""
    i = 0
    while not until.wait(period_s):
        action(i)
        i += 1
