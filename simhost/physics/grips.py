"""The hands on the stretcher in the shared MuJoCo world: the grips (`connect` equalities,
off until the grasp), the handles' compliant mounts, and what they tell — each hand's force
and the stretcher's internal force along its poles (simhost/physics/model.py GripCompliance).
"""

from __future__ import annotations

import mujoco
import numpy as np

from common.control.lipm import Array
from simhost.physics.model import HANDLE_AXES, WorldSpec, grip_name, handle_joint_name


class StretcherGrips:
    """The grips of one world's model and data (their ids read once)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, spec: WorldSpec) -> None:
        m = self.model = model
        self.data = data
        self.grips = [m.equality(grip_name(hand)).id for hand, _ in spec.grips]
        self.grip_sites = [(m.site(h).id, m.site(g).id) for h, g in spec.grips]
        self.stretcher = m.body("stretcher").id
        self.handle_bodies = [m.body(handle).id for _, handle in spec.grips]
        joints = [m.joint(handle_joint_name(h, a)).id for _, h in spec.grips for a in HANDLE_AXES]
        handle_joints = np.array(joints)
        self.handle_qpos = m.jnt_qposadr[handle_joints]
        self.handle_dofs = m.jnt_dofadr[handle_joints]
        self._gains = (m.jnt_stiffness[handle_joints], m.dof_damping[self.handle_dofs])

    def close(self, held: bool) -> None:
        """The hands close on the handles (held) or open."""
        self.data.eq_active[self.grips] = 1 if held else 0

    def to_the_hands(self) -> None:
        """The hands close on the handles where the hands are: the stretcher (resting on its
        stands) is moved by the handles' mean miss (millimetres: the robots sink into the
        floor's soft contact), then each handle's mount is rested where its hand is, so that
        the grips close with no force."""
        m, d = self.model, self.data
        miss = np.mean([d.site_xpos[h] - d.site_xpos[g] for h, g in self.grip_sites], axis=0)
        root = m.joint("stretcher_root").qposadr[0]
        d.qpos[root : root + 3] += miss
        mujoco.mj_forward(m, d)
        frame = d.xmat[self.stretcher].reshape(3, 3)
        for (hand, handle), body in zip(self.grip_sites, self.handle_bodies, strict=True):
            m.body_pos[body] += frame.T @ (d.site_xpos[hand] - d.site_xpos[handle])
        mujoco.mj_forward(m, d)

    def forces(self) -> Array:
        """(4, 3): each hand's force on the stretcher (world frame, N), in grip order: the
        spring–damper force of its handle's mount."""
        d = self.data
        frame = d.xmat[self.stretcher].reshape(3, 3)
        stiffness, damping = self._gains
        local = stiffness * d.qpos[self.handle_qpos] + damping * d.qvel[self.handle_dofs]
        return np.asarray(local.reshape(4, 3) @ frame.T)

    def internal_force_n(self, forces: Array) -> float:
        """The stretcher's internal force along its poles: half the difference of the two
        robots' pushes toward the other end (> 0 compression, < 0 tension)."""
        axis = self.data.xmat[self.stretcher, 0::3]  # near (leader) → far
        push = forces[0] + forces[1] - forces[2] - forces[3]
        return float(push @ axis / 2)
