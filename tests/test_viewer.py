"""Where the viewer is found (beside the interpreter, whatever PATH says), how `--rerun` is read,
and the live relay that never makes a process wait for a viewer."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from common.viz.recorder import RerunError, parse_target
from common.viz.relay import QUEUE_BATCHES, LiveRelay
from common.viz.viewer import DEFAULT_PORT, ViewerError, rerun_binary


def _executable(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(0o755)
    return path


def test_the_viewer_beside_the_interpreter_is_found_with_no_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A venv that is not activated: its bin/rerun is found from the interpreter, PATH empty."""
    beside = _executable(tmp_path / "venv" / "bin" / "rerun")
    monkeypatch.setattr(sys, "executable", str(tmp_path / "venv" / "bin" / "python"))
    monkeypatch.setenv("PATH", "")
    assert rerun_binary() == str(beside)


def test_the_installed_viewer_is_the_one_beside_this_interpreter() -> None:
    """The test's own interpreter (the project's venv) has its rerun beside it."""
    assert Path(rerun_binary()) == Path(sys.executable).parent / "rerun"


def test_path_is_the_fallback_and_its_absence_is_explained(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No rerun beside the interpreter: the one on PATH; none there either: an error naming the
    interpreter and the package to install."""
    monkeypatch.setattr(sys, "executable", str(tmp_path / "bare" / "python"))
    on_path = _executable(tmp_path / "elsewhere" / "rerun")
    monkeypatch.setenv("PATH", str(on_path.parent))
    assert rerun_binary() == str(on_path)
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    with pytest.raises(ViewerError, match=r"bare/python.*rerun-sdk"):
        rerun_binary()


@pytest.mark.parametrize(
    ("text", "kind", "url", "port"),
    [
        ("save", "save", None, DEFAULT_PORT),
        ("off", "off", None, DEFAULT_PORT),
        ("spawn", "spawn", None, DEFAULT_PORT),
        ("spawn=9988", "spawn", None, 9988),
        (
            "connect=rerun+http://10.0.0.2:9876/proxy",
            "connect",
            "rerun+http://10.0.0.2:9876/proxy",
            DEFAULT_PORT,
        ),
    ],
)
def test_rerun_targets(text: str, kind: str, url: str | None, port: int) -> None:
    """Every form of --rerun; spawn and connect are the live ones."""
    target = parse_target(text)
    assert (target.kind, target.url, target.port) == (kind, url, port)
    assert target.live == (kind in ("spawn", "connect"))


@pytest.mark.parametrize("text", ["", "spawn=", "spawn=port", "spawn=70000", "connect=", "file"])
def test_bad_rerun_targets_name_the_option(text: str) -> None:
    with pytest.raises(RerunError, match="--rerun must be"):
        parse_target(text)


def test_a_stuck_relay_drops_and_counts_and_is_ended(tmp_path: Path) -> None:
    """The relay's child stopped dead (SIGSTOP: a viewer that takes nothing, and a relay stuck
    behind it): every put returns at once — the queue's overflow dropped and counted, never
    waited for — and close ends the child within its wait (it is killed past it)."""
    relay = LiveRelay("rerun+http://127.0.0.1:9/proxy", "stuck", "test", 0.01)
    pid = relay._process.pid
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)
    batch = [("scalar", "a/b", k, float(k)) for k in range(50)]
    for _ in range(QUEUE_BATCHES + 500):
        relay.put(batch)
    assert relay.dropped >= 500
    assert relay.sent + relay.dropped == QUEUE_BATCHES + 500
    started = time.monotonic()
    relay.close(wait_s=1.0)
    assert not relay._process.is_alive()
    assert time.monotonic() - started < 5.0  # the wait, the kill and the reaping: bounded
    relay.put(batch)  # after the end: ignored, not an error


@pytest.mark.parametrize("target", ["save", "off", "connect=rerun+http://h:1/proxy"])
def test_the_demo_tells_its_processes_the_target_it_was_given(target: str, tmp_path: Path) -> None:
    """Every process of a demo gets its --rerun (spawn is the one the demo turns into the
    URL of the viewer it started)."""
    from deploy.demo import DemoOptions, DemoRun
    from deploy.progress import ProgressView
    from deploy.topology import processes

    options = DemoOptions(scenario=Path("scenarios/paper.toml"), rerun=target)
    run = DemoRun(options, None, "r1", tmp_path, ProgressView())  # type: ignore[arg-type]
    for process in processes(run.spec("tcp/127.0.0.1:7447")):
        if process.name != "router":
            args = list(process.args)
            assert args[args.index("--rerun") + 1] == target, process.name
