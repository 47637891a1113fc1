"""The run's event log in the recording (`events/<role>`, a text log on sim time): what each
process tells its supervisor (common/events.py) as lines people read, and what the world logs
of its physics (pushes, falls, the grasp and the release, robots that do not answer)."""

from __future__ import annotations

import logging
from collections.abc import Callable

from common.events import ActionFired, Event, PlanAgreed, Standing, Stopping, Summary
from common.viz.recorder import RunRecorder

EXIT_NAMES = {0: "finished the task", 3: "stopped", 130: "interrupted"}


def describe(event: Event) -> tuple[str, str] | None:
    """(text, level) of an event worth a line in the log; None for the others."""
    if isinstance(event, PlanAgreed):
        return f"plan {event.plan_id} agreed: {' → '.join(event.actions)}", "INFO"
    if isinstance(event, ActionFired):
        return f"{event.command} begins", "INFO"
    if isinstance(event, Stopping):
        return f"SAFETY STOP ({event.kind}): {event.reason}", "ERROR"
    if isinstance(event, Standing):
        return "standing after the stop, the load held", "WARN"
    if isinstance(event, Summary):
        outcome = EXIT_NAMES.get(event.status, f"exit status {event.status}")
        reason = f": {event.reason}" if event.reason else ""
        return f"run over ({outcome}){reason}", "INFO" if event.status == 0 else "WARN"
    return None


def record_event(recorder: RunRecorder, k: int, event: Event) -> None:
    """An event as a line of the process's event log at tick k."""
    line = describe(event)
    if line is not None:
        text, level = line
        recorder.text(k, f"events/{event.role}", f"{event.role}: {text}", level)


LEVELS = {logging.DEBUG: "DEBUG", logging.INFO: "INFO", logging.WARNING: "WARN"}


class EventLogHandler(logging.Handler):
    """A logger's records (INFO and up) as lines of a process's event log: at the record's
    own tick (`extra={"tick": k}`: the world's grasps, pushes and falls), else at the tick
    `tick_now()` says."""

    def __init__(self, recorder: RunRecorder, role: str, tick_now: Callable[[], int]) -> None:
        super().__init__(logging.INFO)
        self.recorder = recorder
        self.role = role
        self.path = f"events/{role}"
        self.tick_now = tick_now

    def emit(self, record: logging.LogRecord) -> None:
        try:
            level = LEVELS.get(record.levelno, "ERROR")
            message = f"{self.role}: {record.getMessage()}"
            tick = getattr(record, "tick", None)
            tick = self.tick_now() if tick is None else int(tick)
            self.recorder.text(max(tick, 0), self.path, message, level)
        except Exception:  # the log must never break the run
            self.handleError(record)
