"""Key expressions of one run (docs/protocol.md, Key expressions), in one place, with who
publishes on each (what a message's tag is checked against: common/protocol/auth.py)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from common.errors import TandemError

ROBOTS = ("leader", "follower")
ROLES = ("leader", "follower", "simhost", "router", "tool")
_RUN_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
ANY_RUN = "*"  # RunKeys(ANY_RUN): the same keys in every run (access control rules)
WORLD = "simhost"

# leaf → who publishes `tandem/<run>/<robot>/<leaf>` (None: the robot named in the key)
_ROBOT_LEAVES: dict[str, str | None] = {
    "plan": "leader",  # only under leader/
    "ack": "follower",  # only under follower/
    "ready": "follower",  # only under follower/
    "state": None,
    "cmd": None,
    "sensors": WORLD,
    "camera": WORLD,
}


class KeyExprError(TandemError):
    """A run id or role that cannot be part of a key expression."""


@dataclass(frozen=True)
class RunKeys:
    """tandem/<run>/leader/plan, tandem/<run>/follower/{ack,ready}, tandem/<run>/<robot>/{state,
    cmd,sensors,camera}, tandem/<run>/alive/<role>."""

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

    def ready(self, robot: str = "follower") -> str:
        return self._robot(robot, "ready")

    def state(self, robot: str) -> str:
        return self._robot(robot, "state")

    def cmd(self, robot: str) -> str:
        return self._robot(robot, "cmd")

    def sensors(self, robot: str) -> str:
        return self._robot(robot, "sensors")

    def camera(self, robot: str) -> str:
        return self._robot(robot, "camera")

    def alive(self, role: str) -> str:
        if role not in ROLES:
            raise KeyExprError(f"unknown role {role!r}: expected one of {', '.join(ROLES)}")
        return f"{self.root}/alive/{role}"

    @property
    def alive_all(self) -> str:
        return f"{self.root}/alive/*"

    def data_keys(self) -> list[str]:
        """Every key a message is published on in this run."""
        keys = [self.plan("leader"), self.ack("follower"), self.ready("follower")]
        for robot in ROBOTS:
            keys += [self.state(robot), self.cmd(robot), self.sensors(robot), self.camera(robot)]
        return keys

    def publisher_of(self, key: str) -> str | None:
        """The role that publishes on `key` in this run (None: no key of this run)."""
        prefix = self.root + "/"
        if not key.startswith(prefix):
            return None
        parts = key[len(prefix) :].split("/")
        if len(parts) != 2 or parts[0] not in ROBOTS or parts[1] not in _ROBOT_LEAVES:
            return None
        robot, leaf = parts
        owner = _ROBOT_LEAVES[leaf]
        if leaf in ("plan", "ack", "ready"):
            return owner if robot == owner else None
        return robot if owner is None else owner
