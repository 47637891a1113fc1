"""The robot's own body in MuJoCo: its nominal model (its belief, built from the same NAO facts
as simhost's bodies, never the world's perturbed one), for forward kinematics, the whole-body
CoM, frames and Jacobians in the torso frame — in C, microseconds a call.

The torso is the model's world (no free joint): every position is in the torso frame. The
paper's D-H chains (Eqs. 1–2, common/robot/kinematics.py) stay the checked reference (tests).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import mujoco
import numpy as np

from common.control.lipm import Array
from common.robot.body_mjcf import RobotPlacement, robot_xml
from common.robot.nao import ARM_JOINTS, JOINT_ORDER, Side

NAME = "self"


@lru_cache(maxsize=1)
def body_model() -> mujoco.MjModel:
    """The robot's nominal body, torso fixed at the origin (built once per process)."""
    body = robot_xml(RobotPlacement(NAME, 0.0, 0.0, 0.0), free=False)
    xml = (
        '<mujoco model="tandem-robot"><compiler angle="radian" autolimits="true"/>'
        f'<option gravity="0 0 0"/><worldbody>{body}</worldbody></mujoco>'
    )
    return mujoco.MjModel.from_xml_string(xml)


class BodyPose:
    """One configuration of the robot's body: its joint angles set, its frames computed.

    `set(angles)` runs MuJoCo's kinematics and CoM pass; the accessors read the results. A
    process keeps one BodyPose per configuration it needs at once (measured, commanded).
    """

    def __init__(self) -> None:
        m = self.model = body_model()
        self.data = mujoco.MjData(m)
        addresses = [int(m.joint(f"{NAME}_{j}").qposadr[0]) for j in JOINT_ORDER]
        first = addresses[0]
        assert addresses == list(range(first, first + len(JOINT_ORDER))), "joints not in a row"
        self._joints = slice(first, first + len(JOINT_ORDER))  # JOINT_ORDER's qpos, in a row
        self._torso = m.body(f"{NAME}_torso").id
        self._sole = {s: m.site(f"{NAME}_{s.value}_sole_frame").id for s in Side}
        self._hand = {s: m.site(f"{NAME}_{s.value}_hand").id for s in Side}
        self._shoulder = {s: m.body(f"{NAME}_{s.value}_shoulder").id for s in Side}
        self._shoulder_mass = {s: float(m.body_subtreemass[b]) for s, b in self._shoulder.items()}
        self._shoulder_pitch_dof = {
            s: m.joint(f"{NAME}_{'L' if s is Side.LEFT else 'R'}{ARM_JOINTS[0]}").dofadr[0]
            for s in Side
        }
        self._dofs = np.array([m.joint(f"{NAME}_{j}").dofadr[0] for j in JOINT_ORDER])
        self.total_mass_kg = float(m.body_subtreemass[self._torso])
        self._sole_floats: dict[Side, tuple[list[float], list[float]]] = {}  # this pose's
        self.set(np.zeros(len(JOINT_ORDER)))

    def set(self, angles: Sequence[float] | Array, com: bool = True) -> None:
        """The 22 joint angles of JOINT_ORDER (head at rest); frames computed, and the CoM
        unless `com` is False (then `com()` and the Jacobians are stale)."""
        self.data.qpos[self._joints] = angles
        self._sole_floats.clear()
        mujoco.mj_kinematics(self.model, self.data)
        if com:
            mujoco.mj_comPos(self.model, self.data)

    def com(self) -> Array:
        """The whole-body CoM (3,) in the torso frame."""
        return self.data.subtree_com[self._torso].copy()

    def sole(self, side: Side) -> tuple[Array, Array]:
        """A sole's frame in the torso frame: rotation (3, 3), origin (3,) (the point FOOT_HEIGHT
        below the ankle along the foot's z). Views into the pose: valid until the next set."""
        site = self._sole[side]
        return self.data.site_xmat[site].reshape(3, 3), self.data.site_xpos[site]

    def sole_floats(self, side: Side) -> tuple[list[float], list[float]]:
        """sole() as plain floats: the rotation row-major (9), the origin (3); read once per
        pose (the lists are shared: never change them)."""
        found = self._sole_floats.get(side)
        if found is None:
            site = self._sole[side]
            found = self._sole_floats[side] = (
                self.data.site_xmat[site].tolist(),
                self.data.site_xpos[site].tolist(),
            )
        return found

    def hand(self, side: Side) -> Array:
        """A hand's grip point (3,) in the torso frame (a view: valid until the next set)."""
        return self.data.site_xpos[self._hand[side]]

    def arm_moment_about_shoulder(self, side: Side) -> tuple[float, float]:
        """(Σ mᵢ·(xᵢ − x_shoulder) over the arm's links (kg·m), x_hand − x_shoulder (m)): what
        gravity's moment on the ShoulderPitch joint and the hand's lever are made of, torso
        upright (common/robot/hand_load.py)."""
        shoulder = self._shoulder[side]
        data = self.data
        x0 = float(data.xpos[shoulder, 0])
        moment = self._shoulder_mass[side] * (float(data.subtree_com[shoulder, 0]) - x0)
        return moment, float(data.site_xpos[self._hand[side], 0]) - x0

    def link_coms(self) -> tuple[Array, Array]:
        """Every link's mass (n,) and CoM (n, 3) in the torso frame."""
        return self.model.body_mass[1:], self.data.xipos[1:].copy()

    def jacobian_com(self) -> Array:
        """∂CoM/∂q (3, 22) in the torso frame, columns in JOINT_ORDER."""
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSubtreeCom(self.model, self.data, jac, self._torso)
        return jac[:, self._dofs]

    def jacobian_sole(self, side: Side) -> Array:
        """∂(position, rotation of the sole)/∂q (6, 22) in the torso frame, JOINT_ORDER columns."""
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self._sole[side])
        return np.vstack([jacp, jacr])[:, self._dofs]
