"""Starting real processes for integration tests (the run's topology from deploy/topology.py)
and reading their JSON-line events."""

from __future__ import annotations

import asyncio
import json
import sys
import uuid
from collections.abc import AsyncIterator, Callable
from contextlib import AsyncExitStack, asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from common.protocol.auth import write_run_key
from deploy.supervisor import Child, free_port
from deploy.topology import RunSpec, processes

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.toml"

__all__ = ["PAPER", "ROOT", "PeerProcess", "RunProcesses", "free_port", "started_run"]


def run_processes(run: str) -> list[tuple[int, list[bytes]]]:
    """The live processes of a run (its id is in their argv), the demo supervising them left
    out: each one's pid and argv."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if run.encode() in argv and b"demo" not in argv:
            found.append((int(entry.name), argv))
    return found


class PeerProcess(Child):
    """`python -m MODULE ARGS` from the repository root, as an async context manager."""

    def __init__(self, module: str, *args: str, name: str | None = None) -> None:
        super().__init__(name or module, [sys.executable, "-m", module, *args], cwd=ROOT)

    async def __aenter__(self) -> PeerProcess:
        await self.start()
        return self

    async def __aexit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.stop()


@dataclass
class RunProcesses:
    """A run's processes (by name: simhost, follower, leader, and router when there is one)."""

    run: str
    metrics_path: Path
    key_file: Path  # the run key its processes share
    endpoint: str  # where the world (or the router) listens
    processes: dict[str, PeerProcess] = field(default_factory=dict)

    def __getitem__(self, name: str) -> PeerProcess:
        return self.processes[name]

    async def wait_all(self, timeout_s: float = 120.0) -> dict[str, int]:
        """Every process's exit status (the router, if any, is stopped after the others)."""
        codes = {}
        async with asyncio.timeout(timeout_s):
            for name, process in self.processes.items():
                if name != "router":
                    codes[name] = await process.wait()
        return codes

    def metrics(self) -> dict[str, Any]:
        return json.loads(self.metrics_path.read_text())

    def summary(self, name: str) -> dict[str, Any]:
        return self.processes[name].of_kind("summary")[0]


@asynccontextmanager
async def started_run(
    tmp_path: Path,
    scenario: Path = PAPER,
    world: str = "lipm",
    rerun: str = "off",
    extra: dict[str, tuple[str, ...]] | None = None,
    on_world_ready: Callable[[str, str], None] | None = None,
    **spec: Any,
) -> AsyncIterator[RunProcesses]:
    """Start a run's processes in the topology's order (each waiting for the one before where
    it says so); stop whatever is left at the end. `on_world_ready(run, endpoint)` is called
    once the world is up, before the robots start (a listener then hears the whole run)."""
    run = f"t{uuid.uuid4().hex[:8]}"
    metrics = tmp_path / f"{run}.json"
    key_file = tmp_path / f"{run}.key"
    write_run_key(key_file)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run_spec = RunSpec(
        scenario=str(scenario),
        run=run,
        endpoint=endpoint,
        world=world,
        rerun=rerun,
        rerun_dir=str(tmp_path),
        metrics_out=str(metrics),
        key_file=str(key_file),
        extra=extra or {},
        **spec,
    )
    started = RunProcesses(run, metrics, key_file, endpoint)
    async with AsyncExitStack() as stack:
        for process in processes(run_spec):
            peer = PeerProcess("deploy.cli", *process.args, name=process.name)
            started.processes[process.name] = await stack.enter_async_context(peer)
            if process.ready:
                await peer.wait_for("ready", 60)
            if process.name == "simhost" and on_world_ready is not None:
                on_world_ready(run, endpoint)
        yield started
