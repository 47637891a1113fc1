"""A live progress line for a run: the plan's actions, sim time and the errors so far.

Fed with the processes' JSON events (`plan`, `action`, `progress`, `stopping`): on a terminal
one line is redrawn in place; elsewhere (CI logs, pipes) a line is printed per action.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, TextIO

BAR_WIDTH = 24


class ProgressView:
    """What a supervisor shows while a run goes."""

    def __init__(self, stream: TextIO = sys.stderr, interactive: bool | None = None) -> None:
        self.stream = stream
        self.interactive = stream.isatty() if interactive is None else interactive
        self.actions: list[str] = []
        self.done = 0
        self.current = "waiting for the plan"
        self.sim_s = 0.0
        self.end_s: float | None = None
        self.pair_m: list[float] | None = None
        self.pair_max_m: list[float] | None = None
        self.zmp_m: dict[str, list[float]] = {}
        self.notes: list[str] = []

    def on_event(self, source: str, event: dict[str, Any]) -> None:
        kind = event["event"]
        if kind == "plan" and source == "leader":
            self.actions = list(event.get("actions", []))
            self.current = "plan agreed"
        elif kind == "action" and source == "leader":
            self.done += 1
            self.current = str(event.get("command"))
            if not self.interactive:
                self._print_line()
        elif kind == "progress":
            self.sim_s = float(event.get("sim_s", self.sim_s))
            self.end_s = event.get("task_end_s", self.end_s)
            self.pair_m = event.get("pair_error_m") or self.pair_m
            self.pair_max_m = event.get("pair_error_max_m") or self.pair_max_m
            self.zmp_m = event.get("zmp_error_m") or self.zmp_m
        elif kind == "stopping":
            note = f"{source} STOPPING at tick {event.get('tick')}: {event.get('reason')}"
            self.notes.append(note)
            self._clear()
            print(note, file=self.stream, flush=True)
        if self.interactive:
            self._redraw()

    def line(self) -> str:
        fraction = min(1.0, self.sim_s / self.end_s) if self.end_s else 0.0
        filled = round(fraction * BAR_WIDTH)
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        total = len(self.actions) or "?"
        parts = [f"[{bar}] {self.done}/{total} {self.current:<8}"]
        parts.append(f"t {self.sim_s:5.1f}/{self.end_s or 0:.1f} s")
        for role, error in sorted(self.zmp_m.items(), reverse=True):  # leader first
            parts.append(f"ZMP err {role[0].upper()} {1e3 * max(error):5.2f} mm")
        if self.pair_m and self.pair_max_m:
            parts.append(
                f"pair {1e3 * max(self.pair_m):5.2f} mm (max {1e3 * max(self.pair_max_m):.2f})"
            )
        return "  ".join(parts)

    def note(self, text: str) -> None:
        """A line of its own above the live line."""
        self._clear()
        print(text, file=self.stream, flush=True)
        if self.interactive:
            self._redraw()

    def _print_line(self) -> None:
        print(self.line(), file=self.stream, flush=True)

    def _redraw(self) -> None:
        self.stream.write("\r\x1b[2K" + self.line())
        self.stream.flush()

    def _clear(self) -> None:
        if self.interactive:
            self.stream.write("\r\x1b[2K")

    def interrupted(self, directory: Path, merged: Path | None) -> None:
        """Ctrl-C: where what was left went."""
        self._clear()
        print(
            f"\ntandem: interrupted; processes stopped; logs in {directory}/"
            + (f", partial recording {merged}" if merged else ""),
            file=self.stream,
            flush=True,
        )

    def finish(self) -> None:
        """End the live line (the table follows)."""
        if self.interactive:
            self._redraw()
            self.stream.write("\n")
        else:
            self._print_line()
        self.stream.flush()
