"""deploy/demo.py DemoRun.stop_all: a process still running after its stop failed is killed and
named; a stop cut short by a cancellation (a sweep's SIGTERM) after its process exited is not
reported as a failure."""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass, field
from typing import Any

import pytest

from deploy.demo import DemoRun


@dataclass
class _Process:
    returncode: int | None
    killed: bool = False

    def kill(self) -> None:
        self.killed = True
        self.returncode = -9


@dataclass
class _Child:
    name: str
    process: _Process
    error: BaseException
    calls: list[str] = field(default_factory=list)

    async def stop(self, *args: Any) -> int:
        self.calls.append("stop")
        raise self.error


def _run(children: dict[str, _Child]) -> DemoRun:
    run = DemoRun(None, None, "r", None, None)  # type: ignore[arg-type]
    run.children = children  # type: ignore[assignment]
    return run


def test_a_cancelled_stop_of_an_exited_process_is_not_a_failure(
    caplog: pytest.LogCaptureFixture,
) -> None:
    children = {n: _Child(n, _Process(0), asyncio.CancelledError()) for n in ("leader", "simhost")}
    with caplog.at_level(logging.ERROR, logger="tandem.demo"):
        asyncio.run(_run(children).stop_all())
    assert all(c.calls == ["stop"] and not c.process.killed for c in children.values())
    assert caplog.records == []


def test_a_process_its_stop_left_running_is_killed_and_named(
    caplog: pytest.LogCaptureFixture,
) -> None:
    children = {
        "leader": _Child("leader", _Process(None), asyncio.CancelledError()),
        "follower": _Child("follower", _Process(0), RuntimeError("pipe")),
    }
    with caplog.at_level(logging.ERROR, logger="tandem.demo"):
        asyncio.run(_run(children).stop_all())
    assert children["leader"].process.killed and not children["follower"].process.killed
    messages = [r.getMessage() for r in caplog.records]
    assert any("stopping the leader failed" in m and "killed" in m for m in messages)
    assert any("stopping the follower failed: RuntimeError('pipe')" in m for m in messages)
