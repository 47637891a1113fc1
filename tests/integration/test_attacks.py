"""Attacks on a real run from a third party's client (tests/integration/attack/wire.py: zenoh
and msgspec only) connected as anyone on a plain TCP network can: each class of attack during
a whole run must leave it as it would have been — every process exits 0, the metrics and every
joint command the bodies took equal the clean run's, bit for bit — and be counted where it
was refused."""

from __future__ import annotations

import asyncio
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from .attack import wire
from .harness import ROOT, RunProcesses, started_run

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

SCENARIO = ROOT / "scenarios" / "sweep-10s.toml"
OTHER_KEY = bytes(range(32))  # another run's key: not this run's
PERIOD_S = 0.005

Attack = Callable[[wire.Client, dict[str, str], int], None]


def _garbage(client: wire.Client, keys: dict[str, str], i: int) -> None:
    for key in keys.values():
        client.put(key, os.urandom(1 + i % 200))


def _ill_formed(client: wire.Client, keys: dict[str, str], i: int) -> None:
    bad = wire.robot_state(i, extra_field=1)
    client.put(keys["leader/state"], wire.encode(bad), os.urandom(18))
    client.put(keys["leader/cmd"], wire.encode({"type": "JointCommand", "tick": i}), b"\x01")
    client.put(keys["plan"], wire.encode(wire.plan("p", [])), bytes(18))


def _other_run(client: wire.Client, keys: dict[str, str], i: int) -> None:
    """Well-formed messages tagged as their true publisher, with another run's key."""
    for name, role, message in (
        ("leader/state", "leader", wire.robot_state(i)),
        ("follower/state", "follower", wire.robot_state(i, sender="follower")),
        ("leader/sensors", "simhost", wire.sensors(i + 1)),
        ("leader/cmd", "leader", wire.joint_command(i, [0.1] * 22)),
    ):
        payload = wire.encode(message)
        client.put(keys[name], payload, wire.tag(OTHER_KEY, role, keys[name], payload))


def _non_role(client: wire.Client, keys: dict[str, str], i: int) -> None:
    """A plan, an amendment, a state and a command from `mallory`, tagged as a tool."""
    release = [{"command": "release", "execute_at": wire.soon(), "params": {}}]
    messages = {
        "plan": wire.plan(f"mallory-{i}", release),
        "leader/state": wire.robot_state(i, sender="mallory"),
        "follower/cmd": wire.joint_command(i, [0.1] * 22, sender="mallory"),
    }
    amendment = wire.plan(f"amend-{i}", release, amends="task", replace_from=wire.soon())
    for name, message in (*messages.items(), ("plan", amendment)):
        payload = wire.encode(message)
        client.put(keys[name], payload, wire.tag(OTHER_KEY, "tool", keys[name], payload))


def _far_future(client: wire.Client, keys: dict[str, str], i: int) -> None:
    for name, role, message in (
        ("leader/state", "leader", wire.robot_state(2**40)),
        ("follower/sensors", "simhost", wire.sensors(2**40)),
    ):
        payload = wire.encode(message)
        client.put(keys[name], payload, wire.tag(OTHER_KEY, role, keys[name], payload))


def _stopping(client: wire.Client, keys: dict[str, str], i: int) -> None:
    for name, role in (("leader/state", "leader"), ("follower/state", "follower")):
        payload = wire.encode(wire.robot_state(i, sender=role, stopping=True))
        client.put(keys[name], payload, wire.tag(OTHER_KEY, role, keys[name], payload))


def _flood(client: wire.Client, keys: dict[str, str], i: int) -> None:
    if i == 20:  # once the run is well under way: 10,000 messages as fast as they go
        payload = wire.encode(wire.robot_state(1))
        for _ in range(10_000):
            client.put(keys["leader/state"], payload)


ATTACKS: dict[str, tuple[Attack, dict[str, set[str]]]] = {
    # attack → (what it does each period, {receiver: the rejection reasons it must count})
    "garbage": (_garbage, {"simhost": {"no tag"}, "leader": {"no tag"}, "follower": {"no tag"}}),
    "ill-formed": (_ill_formed, {"simhost": {"malformed tag"}, "follower": {"malformed tag"}}),
    "other-run": (
        _other_run,
        {"simhost": {"bad tag"}, "leader": {"bad tag"}, "follower": {"bad tag"}},
    ),
    "non-role": (_non_role, {"simhost": {"wrong sender"}, "follower": {"wrong sender"}}),
    "far-future": (_far_future, {"follower": {"bad tag"}}),
    "forged-stopping": (_stopping, {"leader": {"bad tag"}, "follower": {"bad tag"}}),
    "flood": (_flood, {"follower": {"no tag"}, "simhost": {"no tag"}}),
}


async def _run(tmp_path: Path, attack: Attack | None, replay: bool = False) -> dict[str, Any]:
    """A whole LIPM-world run with `attack` repeated every PERIOD_S from its plan to its end."""
    async with started_run(tmp_path, SCENARIO, world="lipm") as run:
        stop = threading.Event()
        client = wire.Client(run.endpoint)
        keys = wire.keys_of(run.run)
        threads = []
        if attack is not None:
            threads.append(
                threading.Thread(
                    target=wire.every, args=(PERIOD_S, stop, lambda i: attack(client, keys, i))
                )
            )
        if replay:
            threads.append(threading.Thread(target=_replaying, args=(client, keys, stop)))
        await run["follower"].wait_for("plan", 60)
        for thread in threads:
            thread.start()
        try:
            codes = await run.wait_all(180)
        finally:
            stop.set()
            for thread in threads:
                thread.join()
            client.close()
        return _outcome(run, codes)


def _replaying(client: wire.Client, keys: dict[str, str], stop: threading.Event) -> None:
    """Record the genuine traffic and send every message heard three times more, a moment
    later, its genuine tag and all (the plan and its ack too). The client hears its own copies
    as well: a message already seen is not sent again."""
    for key in keys.values():
        client.record(key)
    seen: set[bytes] = set()
    taken = {key: 0 for key in keys.values()}
    while not stop.wait(0.05):
        for key in keys.values():
            heard = client.taken(key)
            for payload, attachment in heard[taken[key] :]:
                if payload in seen:
                    continue
                seen.add(payload)
                for _ in range(3):
                    client.put(key, payload, attachment)
            taken[key] = len(heard)


def _outcome(run: RunProcesses, codes: dict[str, int]) -> dict[str, Any]:
    trace = np.load(run.metrics_path.with_suffix(".trace.npz"))
    world = run.metrics()
    return {
        "codes": codes,
        "metrics": {k: world[k] for k in ("pair", "leader", "follower")},
        "targets": {r: trace[f"{r}_joint_targets"] for r in ("leader", "follower")},
        "rejected": {
            "simhost": world["rejected_messages"],
            **{r: run.summary(r).get("rejections", {}) for r in ("leader", "follower")},
        },
        "robots": world["robots"],
        "summaries": {r: run.summary(r) for r in ("leader", "follower")},
    }


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The same run, unattacked (once for the module)."""
    return asyncio.run(_run(tmp_path_factory.mktemp("clean"), None))


def _assert_unchanged(attacked: dict[str, Any], clean: dict[str, Any]) -> None:
    assert attacked["codes"] == {"simhost": 0, "follower": 0, "leader": 0}
    assert attacked["metrics"] == clean["metrics"]
    for role, targets in clean["targets"].items():
        assert np.array_equal(attacked["targets"][role], targets), role


@pytest.mark.parametrize("name", list(ATTACKS))
async def test_an_attack_changes_nothing_and_is_counted(
    name: str, clean: dict[str, Any], tmp_path: Path
) -> None:
    attack, expected = ATTACKS[name]
    attacked = await _run(tmp_path, attack)
    _assert_unchanged(attacked, clean)
    assert clean["rejected"] == {"simhost": {}, "leader": {}, "follower": {}}
    for receiver, reasons in expected.items():
        counted = {
            reason for per_key in attacked["rejected"][receiver].values() for reason in per_key
        }
        assert reasons <= counted, (receiver, attacked["rejected"][receiver])


async def test_replayed_genuine_messages_change_nothing(
    clean: dict[str, Any], tmp_path: Path
) -> None:
    """Every genuine message sent again and again (tags intact): it verifies, and is dropped
    at the door as a replay (its seq already seen on its key), counted by every receiver —
    however many come, none pushes a genuine message out of a bounded queue."""
    attacked = await _run(tmp_path, None, replay=True)
    _assert_unchanged(attacked, clean)
    for receiver in ("simhost", "leader", "follower"):
        counted = {
            reason for per_key in attacked["rejected"][receiver].values() for reason in per_key
        }
        assert counted == {"replayed"}, (receiver, attacked["rejected"][receiver])
