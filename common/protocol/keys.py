"""Key expressions of one run (design.md, Wire), in one place."""

from __future__ import annotations

import re
from dataclasses import dataclass

from common.errors import TandemError

ROBOTS = ("leader", "follower")
ROLES = ("leader", "follower", "simhost", "router", "tool")
_RUN_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
ANY_RUN = "*"  # RunKeys(ANY_RUN): the same keys in every run (access control rules)


class KeyExprError(TandemError):
    """A run id or role that cannot be part of a key expression."""


@dataclass(frozen=True)
class RunKeys:
    """tandem/<run>/<robot>/{plan,ack,state,cmd,sensors,time}, tandem/<run>/sim/{clock,world},
    tandem/<run>/alive/<role>."""

    run: str

    def __post_init__(self) -> None:
        if self.run != ANY_RUN and not _RUN_ID.match(self.run):
            raise KeyExprError(f"run id {self.run!r} must be 1-64 of A-Z a-z 0-9 _ -")

    @property
    def root(self) -> str:
        return f"tandem/{self.run}"

    def _robot(self, robot: str, leaf: str) -> str:
        if robot not in ROBOTS:
            raise KeyExprError(f"unknown robot {robot!r}: expected one of {', '.join(ROBOTS)}")
        return f"{self.root}/{robot}/{leaf}"

    def plan(self, robot: str = "leader") -> str:
        return self._robot(robot, "plan")

    def ack(self, robot: str = "follower") -> str:
        return self._robot(robot, "ack")

    def state(self, robot: str) -> str:
        return self._robot(robot, "state")

    def cmd(self, robot: str) -> str:
        return self._robot(robot, "cmd")

    def sensors(self, robot: str) -> str:
        return self._robot(robot, "sensors")

    def time(self, robot: str) -> str:
        return self._robot(robot, "time")

    def heartbeat(self, role: str) -> str:
        return f"{self.root}/{self._role(role)}/heartbeat"

    @property
    def sim_clock(self) -> str:
        return f"{self.root}/sim/clock"

    @property
    def sim_world(self) -> str:
        return f"{self.root}/sim/world"

    def alive(self, role: str) -> str:
        return f"{self.root}/alive/{self._role(role)}"

    @property
    def alive_all(self) -> str:
        return f"{self.root}/alive/*"

    @staticmethod
    def _role(role: str) -> str:
        if role not in ROLES:
            raise KeyExprError(f"unknown role {role!r}: expected one of {', '.join(ROLES)}")
        return role
