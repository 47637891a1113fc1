"""Where a process's tick goes: wall and CPU time per group (control, kinematics, estimation,
stabiliser, messaging, waits, logging, physics, …), marked along the tick's path.

Off unless the environment names a directory (TANDEM_TICK_PROFILE=DIR): each process then
writes DIR/<role>.json at its end, and bench/bench_tick.py reads them. Off, a mark costs one
attribute lookup and a call that returns. What comes before the first tick (building the
controller, agreeing the plan) is the group "start-up", not the first tick's first group.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections import defaultdict
from pathlib import Path

ENVIRONMENT = "TANDEM_TICK_PROFILE"


class TickProfile:
    """Time since the last mark, charged to the group named now."""

    def __init__(self, role: str, directory: str | None = None) -> None:
        self.role = role
        where = directory if directory is not None else os.environ.get(ENVIRONMENT)
        self.directory = Path(where) if where else None
        self.enabled = self.directory is not None
        self.wall_ns: defaultdict[str, int] = defaultdict(int)
        self.cpu_ns: defaultdict[str, int] = defaultdict(int)
        self.ticks = 0
        self._wall = time.perf_counter_ns()
        self._cpu = time.thread_time_ns()
        self._thread = threading.get_ident()

    def mark(self, group: str) -> None:
        """The time since the last mark was spent on `group`."""
        if not self.enabled:
            return
        wall, cpu = time.perf_counter_ns(), time.thread_time_ns()
        self.wall_ns[group] += wall - self._wall
        self.cpu_ns[group] += cpu - self._cpu
        self._wall, self._cpu = wall, cpu

    def tick(self) -> None:
        """A tick begins (the per-tick figures divide by the count); before the first, the
        time since the profile began is the start-up's (on a thread other than the one that
        made the profile: that thread's CPU so far)."""
        if not self.enabled:
            return
        if self.ticks == 0:
            if threading.get_ident() != self._thread:
                self._cpu = 0
            self.mark("start-up")
        self.ticks += 1

    def write(self) -> None:
        """The profile as DIR/<role>.json (when enabled)."""
        if self.directory is None:
            return
        self.directory.mkdir(parents=True, exist_ok=True)
        report = {
            "role": self.role,
            "ticks": self.ticks,
            "process_cpu_s": time.process_time(),
            "wall_ns": dict(self.wall_ns),
            "cpu_ns": dict(self.cpu_ns),
        }
        (self.directory / f"{self.role}.json").write_text(json.dumps(report, indent=2))
