"""`tandem demo --rerun spawn` against a viewer that accepts the streams and never reads them:
the run ends as a saved run does, with the same metrics and the whole recording; SIGTERM
mid-run ends it within 5 s and keeps what was recorded. PATH does not hold the venv's bin/
(the viewer and the merge find `rerun` beside the interpreter)."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from .harness import PeerProcess, free_port
from .test_demo import _processes_of

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

BARE_PATH = "/usr/local/bin:/usr/bin:/bin"  # no venv: the README's install, not activated
TS_S = 0.01  # the paper scenario's tick (the schema's default)


class DeafViewer:
    """A TCP listener on a port that accepts every connection and never reads from it."""

    def __init__(self) -> None:
        self.port = free_port()
        self._socket = socket.create_server(("127.0.0.1", self.port))
        self.connections: list[socket.socket] = []
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    def _accept(self) -> None:
        while True:
            try:
                connection, _ = self._socket.accept()
            except OSError:
                return
            self.connections.append(connection)

    def close(self) -> None:
        self._socket.close()
        for connection in self.connections:
            connection.close()


@pytest.fixture
def deaf_viewer() -> Iterator[DeafViewer]:
    viewer = DeafViewer()
    yield viewer
    viewer.close()


def _demo(tmp_path: Path, run: str, *args: str) -> PeerProcess:
    demo = PeerProcess(
        "deploy.cli", "demo", "--world", "lipm", "--json", "--runs-dir", str(tmp_path),
        "--run", run, *args,
    )  # fmt: skip
    return demo


async def _finish(demo: PeerProcess, timeout_s: float = 180.0) -> int:
    os.environ["PATH"], saved = BARE_PATH, os.environ["PATH"]
    try:
        async with demo:
            assert demo.process is not None
            return await asyncio.wait_for(demo.process.wait(), timeout_s)
    finally:
        os.environ["PATH"] = saved


def _results(tmp_path: Path, run: str) -> dict[str, object]:
    metrics = json.loads((tmp_path / run / "metrics.json").read_text())
    return {"results": metrics["results"], "safety": metrics["safety"]}


def _entity_paths(recording: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {chunk.entity_path for chunk in RrdReader(recording).stream()}


async def test_a_deaf_live_viewer_changes_nothing_of_the_run(
    tmp_path: Path, deaf_viewer: DeafViewer
) -> None:
    """The same run saved, and streamed live to a viewer that never reads (each process's
    relay connects; nothing is taken): both exit 0 with the same metrics, the live run's
    metrics count each process's batches for the viewer (a batch a tick), and its merged
    recording holds the world, both robots' series and the event log."""
    assert await _finish(_demo(tmp_path, "saved")) == 0
    live = _demo(tmp_path, "live", "--rerun", f"spawn={deaf_viewer.port}")
    assert await _finish(live) == 0, live.stderr.decode()[-2000:]
    assert len(deaf_viewer.connections) >= 3  # the world and both robots streamed to it
    assert _results(tmp_path, "live") == _results(tmp_path, "saved")
    metrics = json.loads((tmp_path / "live" / "metrics.json").read_text())
    streams, ticks = metrics["viewer"], metrics["sim_s"] / TS_S
    assert set(streams) == {"simhost", "leader", "follower"}
    for name, stream in streams.items():  # a batch a tick, passed on (buffered) or dropped
        assert stream["batches"] + stream["dropped"] > 0.9 * ticks, (name, stream)
    assert "viewer" not in json.loads((tmp_path / "saved" / "metrics.json").read_text())
    paths = _entity_paths(tmp_path / "live" / "run.rrd")
    for expected in (
        "/world/bodies/leader_torso",
        "/world/follower/zmp/measured",
        "/leader/zmp/x/measured",
        "/network/leader_to_follower/latency_ms",
        "/events/follower",
    ):
        assert expected in paths, expected


async def test_sigterm_mid_run_ends_the_live_demo_within_5s_and_keeps_the_recording(
    tmp_path: Path, deaf_viewer: DeafViewer
) -> None:
    """SIGTERM to a live, real-time demo mid-walk: it and every process of the run are gone
    within 5 s, and the partial recording (merged) holds the world's bodies and the robots'
    series up to the stop."""
    demo = _demo(tmp_path, "stopped", "--real-time", "--rerun", f"spawn={deaf_viewer.port}")
    os.environ["PATH"], saved = BARE_PATH, os.environ["PATH"]
    try:
        async with demo:
            assert demo.process is not None and demo.process.stderr is not None
            async with asyncio.timeout(90):
                while b"walk" not in await demo.process.stderr.readline():
                    pass
            started = time.monotonic()
            demo.process.send_signal(signal.SIGTERM)
            status = await asyncio.wait_for(demo.process.wait(), 30)
            took = time.monotonic() - started
    finally:
        os.environ["PATH"] = saved
    assert status == 130
    assert took < 5.0, took
    assert _processes_of("stopped") == []
    paths = _entity_paths(tmp_path / "stopped" / "run.rrd")
    assert {"/world/bodies/leader_torso", "/leader/zmp/x/measured", "/events/leader"} <= paths
