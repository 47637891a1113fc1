"""The safety monitor (common/robot/safety.py), stop reason by stop reason: each fires on its
observation, at its bound and not before; the first reason wins and the monitor then stays
quiet."""

from __future__ import annotations

import dataclasses

import pytest

from common.protocol.messages import RobotState
from common.robot.safety import AIRBORNE_TICKS, Observations, SafetyMonitor, StopKind
from common.scenario.schema import SafetySettings

SETTINGS = SafetySettings()


def _state(tick: int, stopping: bool = False) -> RobotState:
    return RobotState(
        sender="leader",
        seq=tick,
        sent_ns=0,
        tick=tick,
        com_x=(0.0, 0.0, 0.0),
        com_y=(0.0, 0.0, 0.0),
        zmp_measured=(0.0, 0.0),
        zmp_reference=(0.0, 0.0),
        support="double",
        zmp_tick=tick,
        stopping=stopping,
    )


WELL = Observations(tick=100, peer=_state(99), silent_ticks=1, peer_alive=True, world_alive=True)


def _reason(**change: object) -> StopKind | None:
    found = SafetyMonitor(SETTINGS, "leader").check(dataclasses.replace(WELL, **change))
    return None if found is None else found.kind


def test_all_well_is_no_stop() -> None:
    assert _reason() is None


@pytest.mark.parametrize(
    ("change", "kind"),
    [
        ({"ik_failure": "knee beyond its limit"}, StopKind.UNREACHABLE),
        ({"airborne_ticks": AIRBORNE_TICKS + 1}, StopKind.FALLEN),
        ({"world_alive": False}, StopKind.WORLD_GONE),
        ({"peer_alive": False}, StopKind.PEER_GONE),
        ({"held_ticks": 1}, StopKind.STALLED),
        ({"missed_ticks": 1}, StopKind.MISSED_TICKS),
        ({"peer": _state(99, stopping=True)}, StopKind.PEER_STOPPING),
        ({"silent_ticks": SETTINGS.deadline_ticks + 1}, StopKind.PEER_SILENT),
        ({"peer": None, "silent_ticks": SETTINGS.max_age_ticks + 1}, StopKind.PEER_SILENT),
        ({"peer": _state(100 - SETTINGS.max_age_ticks - 1)}, StopKind.PEER_STALE),
    ],
    ids=lambda v: v.value if isinstance(v, StopKind) else None,
)
def test_each_reason_fires_on_its_observation(change: dict[str, object], kind: StopKind) -> None:
    assert _reason(**change) is kind


@pytest.mark.parametrize(
    "change",
    [
        {"airborne_ticks": AIRBORNE_TICKS},
        {"silent_ticks": SETTINGS.deadline_ticks},
        {"peer": None, "silent_ticks": SETTINGS.max_age_ticks},  # before the first state
        {"peer": _state(100 - SETTINGS.max_age_ticks)},
    ],
)
def test_no_reason_fires_at_its_bound(change: dict[str, object]) -> None:
    assert _reason(**change) is None


def test_the_first_reason_wins_and_the_monitor_then_stays_quiet() -> None:
    """The legs' failure outranks everything seen in the same tick; after a stop the monitor
    says nothing more, whatever comes."""
    monitor = SafetyMonitor(SETTINGS, "leader")
    first = monitor.check(dataclasses.replace(WELL, ik_failure="x", world_alive=False))
    assert first is not None and first.kind is StopKind.UNREACHABLE
    assert monitor.check(dataclasses.replace(WELL, peer_alive=False)) is None
    assert monitor.reason is first
