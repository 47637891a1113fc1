"""A robot process: its Zenoh session, its hardware (the world's lockstep link) and its loop.

`run_robot` is what `tandem leader` and `tandem follower` run (their role from leader/ or
follower/); the session is closed however the loop ends (a zenoh-python process with an open
session does not exit).
"""

from __future__ import annotations

from common.protocol.keys import RunKeys
from common.robot.hardware import LockstepHardware
from common.robot.loop import RobotLoop, RobotOptions
from common.robot.role import Role
from common.scenario import Scenario
from common.transport.config import SessionConfig
from common.transport.session import ZenohSession


def run_robot(role: Role, scenario: Scenario, options: RobotOptions, config: SessionConfig) -> int:
    """The robot's whole run over Zenoh; its exit status (common/robot/loop.py)."""
    keys = RunKeys(options.run)
    with ZenohSession(config) as session:
        session.liveliness_token(keys.alive(role.name))
        hardware = LockstepHardware(session, keys, role.name)
        return RobotLoop(role, scenario, options, session, hardware).run()
