"""A robot's RobotState of one tick, from its body control's result (docs/protocol.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from common.control.lipm import Array
from common.protocol.codec import Header
from common.protocol.messages import RobotState

if TYPE_CHECKING:
    from common.robot.body_control import TickResult


def robot_state(
    k: int,
    header: Header,
    result: TickResult,
    com_state: Array,
    support: str,
    stopping: bool,
    done: bool,
) -> RobotState:
    """The state in the robot's own frame: the CoM estimate (3, 2: position, velocity,
    acceleration), the soles' ZMP of its tick and the reference it should meet (the body's
    plus the held load's shift)."""
    x = com_state.tolist()
    shift = result.load_shift.tolist()
    zmp = result.zmp_measured.tolist()
    reference = result.output.reference_m.tolist()
    return RobotState(
        **header,
        tick=k,
        com_x=(x[0][0], x[1][0], x[2][0]),
        com_y=(x[0][1], x[1][1], x[2][1]),
        zmp_measured=(zmp[0], zmp[1]),
        zmp_reference=(reference[0] + shift[0], reference[1] + shift[1]),
        zmp_load_shift=(shift[0], shift[1]),
        support=support,  # type: ignore[arg-type]
        zmp_tick=result.zmp_tick,
        stopping=stopping,
        finished=done,
    )
