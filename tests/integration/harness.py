"""Starting real peer processes for integration tests and reading their JSON-line reports."""

from __future__ import annotations

import asyncio
import json
import signal
import socket
import sys
import time
from pathlib import Path
from types import TracebackType
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A TCP port on loopback that nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class PeerProcess:
    """`python -m MODULE ARGS` in its own process; its stdout JSON lines become events."""

    def __init__(self, module: str, *args: str) -> None:
        self.argv = [sys.executable, "-m", module, *args]
        self.events: list[dict[str, Any]] = []
        self._arrived = asyncio.Event()
        self._taken: dict[str, int] = {}
        self.process: asyncio.subprocess.Process | None = None
        self._reader: asyncio.Task[None] | None = None
        self.exit_seconds: float | None = None
        self.stderr = b""

    async def __aenter__(self) -> PeerProcess:
        self.process = await asyncio.create_subprocess_exec(
            *self.argv, cwd=ROOT, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE
        )
        self._reader = asyncio.create_task(self._read())
        return self

    async def _read(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        async for line in self.process.stdout:
            try:
                event = json.loads(line)
            except json.JSONDecodeError:
                continue
            self.events.append(event)
            self._arrived.set()

    async def wait_for(self, kind: str, timeout_s: float = 10.0) -> dict[str, Any]:
        """The next event of a kind not returned before (all events stay in .events)."""
        async with asyncio.timeout(timeout_s):
            while True:
                seen = self.of_kind(kind)
                taken = self._taken.get(kind, 0)
                if len(seen) > taken:
                    self._taken[kind] = taken + 1
                    return seen[taken]
                self._arrived.clear()
                await self._arrived.wait()

    def of_kind(self, kind: str) -> list[dict[str, Any]]:
        return [e for e in self.events if e["event"] == kind]

    async def stop(self, sig: signal.Signals = signal.SIGTERM, timeout_s: float = 5.0) -> int:
        """Signal the process; wait for it to exit (killing it past the timeout)."""
        assert self.process is not None
        if self.process.returncode is None:
            started = time.monotonic()
            self.process.send_signal(sig)
            try:
                await asyncio.wait_for(self.process.wait(), timeout_s)
            except TimeoutError:
                self.process.kill()
                await self.process.wait()
            self.exit_seconds = time.monotonic() - started
        if self._reader is not None:
            await self._reader
        assert self.process.stderr is not None
        self.stderr = await self.process.stderr.read()
        assert self.process.returncode is not None
        return self.process.returncode

    async def __aexit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.stop()
