"""The world's exit status, robot by robot: 0 only when both robots finished the task."""

from __future__ import annotations

from typing import Any

import pytest

from simhost.lockstep import world_outcome


def _robot(**fields: Any) -> dict[str, Any]:
    """A robot's report as `LockstepLoop._robots_report` gives it: finished, by default."""
    report = {"finished": True, "responsive": True, "last_command_tick": 1740}
    return {**report, "fell_at_tick": None, **fields}


def test_both_robots_finished_is_status_0() -> None:
    assert world_outcome({"leader": _robot(), "follower": _robot()}) == (0, None)


@pytest.mark.parametrize(
    ("report", "why"),
    [
        (_robot(finished=False, last_command_tick=-1), "the follower never sent a command"),
        (_robot(finished=False, responsive=False, last_command_tick=600),
         "the follower stopped answering after tick 600"),
        (_robot(finished=False), "the follower did not finish the task"),
        (_robot(fell_at_tick=906), "the follower fell at tick 906"),  # even if it 'finished'
    ],
)  # fmt: skip
def test_a_robot_that_did_not_finish_is_status_3_and_named(
    report: dict[str, Any], why: str
) -> None:
    assert world_outcome({"leader": _robot(), "follower": report}) == (3, why)


def test_a_robot_whose_liveliness_went_went_away() -> None:
    """Gone before it finished: 'went away'; gone after it finished (it exits at its end):
    nothing to say."""
    lost = _robot(finished=False, last_command_tick=600)
    assert world_outcome({"leader": _robot(), "follower": lost}, {"follower"}) == (
        3,
        "the follower went away after tick 600",
    )
    assert world_outcome({"leader": _robot(), "follower": _robot()}, {"follower"}) == (0, None)


def test_every_robot_that_did_not_finish_is_named() -> None:
    robots = {"leader": _robot(finished=False), "follower": _robot(fell_at_tick=12)}
    status, why = world_outcome(robots)
    assert status == 3
    assert why == "the leader did not finish the task; the follower fell at tick 12"
