"""The kinematic LIPM world's bodies, drawn as the MuJoCo world draws its own: the same MJCF
world (simhost/physics/model.py: both robots, the stretcher, its stands) with kinematics only,
each robot's torso put where the kinematic world has it and its joints at their angles, every
link's pose read back. The stretcher rests on its stands until the grasp, then moves with the
hands (held as they held it at the grasp) until the release, and stays where they left it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from common.control.lipm import Array
from common.robot.nao import JOINT_ORDER, Side
from common.scenario import Scenario
from simhost.physics.model import world_xml
from simhost.physics.placement import world_spec
from simhost.world import ROLES


def hands_frame(near: Array, far: Array) -> Array:
    """(4, 4) a frame at the middle of the four hands, x from the leader's hands (`near`, the
    middle of two) to the follower's (`far`), z as near the floor's normal as x allows."""
    x = far - near
    x = x / math.sqrt(float(x @ x))
    z = np.array([-x[2] * x[0], -x[2] * x[1], 1.0 - x[2] * x[2]])
    z = z / math.sqrt(float(z @ z))
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2] = x, y, z
    frame[:3, 3] = (near + far) / 2
    return frame


class KinematicBodies:
    """See the module docstring."""

    def __init__(self, scenario: Scenario) -> None:
        self.model = mujoco.MjModel.from_xml_string(world_xml(world_spec(scenario)))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.roots = {r: int(m.joint(f"{r}_root").qposadr[0]) for r in ROLES}
        self.joints = {
            r: np.array([m.joint(f"{r}_{j}").qposadr[0] for j in JOINT_ORDER]) for r in ROLES
        }
        self.hands = {r: [m.site(f"{r}_{s.value}_hand").id for s in Side] for r in ROLES}
        self.stretcher_root = int(m.joint("stretcher_root").qposadr[0])
        self.stretcher = m.body("stretcher").id
        self.body_names = [m.body(b).name for b in range(1, m.nbody)]
        self._grip: Array | None = None  # the stretcher in the hands' frame, from the grasp on
        self._quat = np.zeros(4)

    def poses(self, torsos: dict[str, Array], joints: dict[str, list[float]], held: bool) -> Array:
        """(bodies, 7) every body's position and quaternion (w, x, y, z), world frame, for the
        torsos' poses (4, 4) and the joints' angles (JOINT_ORDER); `held`: the hands hold the
        stretcher now."""
        m, d = self.model, self.data
        for role in ROLES:
            root, torso = self.roots[role], torsos[role]
            d.qpos[root : root + 3] = torso[:3, 3]
            mujoco.mju_mat2Quat(self._quat, torso[:3, :3].flatten())
            d.qpos[root + 3 : root + 7] = self._quat
            d.qpos[self.joints[role]] = joints[role]
        mujoco.mj_kinematics(m, d)
        if held:
            xpos = d.site_xpos
            near, far = ((xpos[h[0]] + xpos[h[1]]) / 2 for h in (self.hands[r] for r in ROLES))
            hands = hands_frame(near, far)
            if self._grip is None:
                stretcher = np.eye(4)
                stretcher[:3, :3] = d.xmat[self.stretcher].reshape(3, 3)
                stretcher[:3, 3] = d.xpos[self.stretcher]
                self._grip = np.linalg.inv(hands) @ stretcher
            pose = hands @ self._grip
            root = self.stretcher_root
            d.qpos[root : root + 3] = pose[:3, 3]
            mujoco.mju_mat2Quat(self._quat, pose[:3, :3].flatten())
            d.qpos[root + 3 : root + 7] = self._quat
            mujoco.mj_kinematics(m, d)
        return np.concatenate((d.xpos[1:], d.xquat[1:]), axis=1)
