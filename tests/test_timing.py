"""The tick profile (common/timing.py): each mark charges the time since the last to its group;
what comes before the first tick is the start-up's."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from common.timing import TickProfile


def _spin(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_start_up_is_its_own_group(tmp_path: Path) -> None:
    profile = TickProfile("robot", str(tmp_path))
    _spin(0.03)  # the start-up: before the first tick
    for _ in range(3):
        profile.tick()
        profile.mark("other")
        _spin(0.002)
        profile.mark("control")
    profile.write()
    report = json.loads((tmp_path / "robot.json").read_text())
    assert report["ticks"] == 3
    cpu = report["cpu_ns"]
    assert cpu["start-up"] >= 0.03e9  # thread CPU spent spinning: at least that
    assert 0.006e9 <= cpu["control"] < 0.03e9  # three 2 ms spins, none of the start-up
    assert cpu["other"] < 0.006e9


def test_a_tick_thread_other_than_the_maker_charges_its_own_cpu(tmp_path: Path) -> None:
    profile = TickProfile("robot", str(tmp_path))
    _spin(0.03)  # the making thread's CPU: not the tick thread's start-up

    def ticks() -> None:
        profile.tick()
        profile.mark("control")

    thread = threading.Thread(target=ticks)
    thread.start()
    thread.join()
    assert 0 <= profile.cpu_ns["start-up"] < 0.03e9


def test_off_it_records_nothing(tmp_path: Path) -> None:
    profile = TickProfile("robot", "")
    profile.tick()
    profile.mark("control")
    profile.write()
    assert profile.ticks == 0 and not profile.cpu_ns and not list(tmp_path.iterdir())
