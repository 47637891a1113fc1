"""Starting Tandem's processes as children and reading their JSON-line events.

Every Tandem process prints one JSON object per line on stdout for whoever supervises it
(`ready`, `plan`, `action`, `progress`, `stopping`, `standing`, `summary`; docs/robots.md) and
logs on stderr. `Child` starts one, collects its events, and stops it with a signal, killing it
only past a timeout. `tandem demo` and the integration tests both use it.
"""

from __future__ import annotations

import asyncio
import json
import logging
import signal
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

log = logging.getLogger("tandem.supervisor")

EventHandler = Callable[[str, dict[str, Any]], None]
PIPE_DRAIN_S = 2.0  # wall: what an exited child's pipes get to reach their end


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on `host` that nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


class ChildError(Exception):
    """A child process that did not start, or ended before saying what was asked of it."""


class Child:
    """One process; its stdout JSON lines become `events`, its stderr goes to a file or a pipe."""

    def __init__(
        self,
        name: str,
        argv: list[str],
        *,
        cwd: Path | None = None,
        log_path: Path | None = None,
        on_event: EventHandler | None = None,
        own_session: bool = False,
    ) -> None:
        self.name = name
        self.argv = argv
        self.cwd = cwd
        self.log_path = log_path
        self.on_event = on_event
        self.own_session = own_session  # a terminal's Ctrl-C reaches only the supervisor
        self.events: list[dict[str, Any]] = []
        self.stdout_lines: list[str] = []  # everything it printed (the events among it)
        self.process: asyncio.subprocess.Process | None = None
        self.exit_seconds: float | None = None
        self.stderr = b""
        self._arrived = asyncio.Event()
        self._taken: dict[str, int] = {}
        self._reader: asyncio.Task[None] | None = None
        self._log: IO[bytes] | None = None

    async def start(self) -> Child:
        stderr: int | IO[bytes] = asyncio.subprocess.PIPE
        if self.log_path is not None:
            self._log = stderr = self.log_path.open("wb")
        try:
            self.process = await asyncio.create_subprocess_exec(
                *self.argv,
                cwd=self.cwd,
                stdin=asyncio.subprocess.DEVNULL,
                stdout=asyncio.subprocess.PIPE,
                stderr=stderr,
                start_new_session=self.own_session,
            )
        except OSError as exc:
            raise ChildError(f"cannot start {self.name} ({self.argv[0]}): {exc}") from exc
        self._reader = asyncio.create_task(self._read())
        return self

    async def _read(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        async for line in self.process.stdout:
            self.stdout_lines.append(line.decode(errors="replace").rstrip("\n"))
            try:
                event = json.loads(line)
            except json.JSONDecodeError:
                continue
            if not isinstance(event, dict) or not isinstance(event.get("event"), str):
                continue
            self.events.append(event)
            self._arrived.set()
            if self.on_event is not None:
                try:
                    self.on_event(self.name, event)
                except Exception:  # a display bug must not stop the reading of events
                    log.exception("%s: handling the event %s failed", self.name, event)
        self._arrived.set()  # end of output: wake waiters so they see the exit

    @property
    def returncode(self) -> int | None:
        return None if self.process is None else self.process.returncode

    def of_kind(self, kind: str) -> list[dict[str, Any]]:
        return [e for e in self.events if e["event"] == kind]

    async def wait_for(self, kind: str, timeout_s: float = 10.0) -> dict[str, Any]:
        """The next event of a kind not returned before (all events stay in `events`)."""
        async with asyncio.timeout(timeout_s):
            while True:
                seen = self.of_kind(kind)
                taken = self._taken.get(kind, 0)
                if len(seen) > taken:
                    self._taken[kind] = taken + 1
                    return seen[taken]
                if self._reader is not None and self._reader.done():
                    raise ChildError(
                        f"{self.name} ended (status {self.returncode}) before a {kind!r} event"
                    )
                self._arrived.clear()
                await self._arrived.wait()

    async def wait(self) -> int:
        assert self.process is not None
        code = await self.process.wait()
        await self._finish()
        return code

    async def stop(self, sig: signal.Signals = signal.SIGTERM, timeout_s: float = 5.0) -> int:
        """Signal the process; wait for it to exit (killing it past the timeout)."""
        assert self.process is not None
        if self.process.returncode is None:
            started = time.monotonic()
            try:
                self.process.send_signal(sig)
                await asyncio.wait_for(self.process.wait(), timeout_s)
            except ProcessLookupError:
                pass
            except TimeoutError:
                self.process.kill()
                await self.process.wait()
            self.exit_seconds = time.monotonic() - started
        await self._finish()
        assert self.process.returncode is not None
        return self.process.returncode

    async def _finish(self) -> None:
        """After the exit: the rest of its output. A process it left behind holding its
        pipes (a viewer, say) gets PIPE_DRAIN_S, then the pipes are let go."""
        if self._reader is not None:
            try:
                await asyncio.wait_for(self._reader, PIPE_DRAIN_S)
            except TimeoutError:
                log.warning("%s: its stdout stayed open after it exited; let go", self.name)
            self._reader = None
        assert self.process is not None
        if self.process.stderr is not None:
            try:
                self.stderr += await asyncio.wait_for(self.process.stderr.read(), PIPE_DRAIN_S)
            except TimeoutError:
                log.warning("%s: its stderr stayed open after it exited; let go", self.name)
        if self._log is not None:
            self._log.close()
            self._log = None

    def log_tail(self, lines: int = 8) -> str:
        """The last lines of what the child wrote on stderr."""
        text = self.stderr.decode(errors="replace")
        if self.log_path is not None and self.log_path.exists():
            text = self.log_path.read_text(errors="replace")
        return "\n".join(text.strip().splitlines()[-lines:])
