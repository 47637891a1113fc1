"""Where the world puts a robot's joints before tick 0: standing on flat soles at given ankle
positions, its whole-body CoM at a given point and height, the torso upright, HipYawPitch at
0 and the arms as given. simhost solves it itself, numerically (Gauss–Newton on MuJoCo's
Jacobians of a one-robot model built from the same NAO facts), never with the robot's IK.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import mujoco
import numpy as np

from common.control.lipm import Array
from common.errors import TandemError
from common.robot.body_mjcf import RobotPlacement, robot_xml
from common.robot.nao import ARM_JOINTS, JOINT_ORDER, LEG_JOINTS, Side

NAME = "stance"
KNEES_BENT_RAD = 0.6  # the first guess: hip −0.3, knee 0.6, ankle −0.3 (a crouch)
TOLERANCE_M = 1e-13
MAX_ITERATIONS = 50


class StanceError(TandemError):
    """No standing pose puts the CoM and the feet where asked."""


@lru_cache(maxsize=1)
def _model() -> mujoco.MjModel:
    body = robot_xml(RobotPlacement(NAME, 0.0, 0.0, 0.0), free=False)
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><compiler angle="radian" autolimits="true"/><worldbody>{body}</worldbody>'
        "</mujoco>"
    )


def _rotation_error(xmat: Array) -> Array:
    """The small rotation (3,) taking a sole's frame to level and unturned (its axis-angle)."""
    r = xmat.reshape(3, 3)
    error = np.zeros(3)
    mujoco.mju_mat2Quat(quat := np.zeros(4), r.flatten())
    mujoco.mju_quat2Vel(error, quat, 1.0)
    return error


def standing_joints(
    com_m: Sequence[float] | Array,
    com_height_m: float,
    ankles_m: dict[Side, Array],
    arms: dict[Side, Array],
) -> list[float]:
    """The 22 joint angles (JOINT_ORDER) of the stance (see the module docstring). `ankles_m`
    are the ankles' (x, y) in the robot's frame, the soles on the floor."""
    m = _model()
    d = mujoco.MjData(m)
    addr = {name: m.joint(f"{NAME}_{name}").qposadr[0] for name in JOINT_ORDER}
    dofs = {name: m.joint(f"{NAME}_{name}").dofadr[0] for name in JOINT_ORDER}
    for side in Side:
        prefix = "L" if side is Side.LEFT else "R"
        for name, value in zip(ARM_JOINTS, arms[side], strict=True):
            d.qpos[addr[prefix + name]] = value
        crouch = zip(("HipPitch", "KneePitch", "AnklePitch"), (-0.5, 1.0, -0.5), strict=True)
        for name, value in crouch:
            d.qpos[addr[prefix + name]] = value * KNEES_BENT_RAD
    free = [f"{'L' if s is Side.LEFT else 'R'}{j}" for s in Side for j in LEG_JOINTS[1:]]
    columns = [dofs[name] for name in free]
    torso = m.body(f"{NAME}_torso").id
    soles = {s: m.site(f"{NAME}_{s.value}_sole_frame").id for s in Side}
    target_com = np.array([com_m[0], com_m[1], com_height_m])
    jac_com, jac_p, jac_r = (np.zeros((3, m.nv)) for _ in range(3))
    for _ in range(MAX_ITERATIONS):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        com = d.subtree_com[torso]
        torso_at = target_com - com  # the torso where the CoM lands on target
        residual, rows = [], []
        mujoco.mj_jacSubtreeCom(m, d, jac_com, torso)
        for side in Side:
            site = soles[side]
            ankle = ankles_m[side]
            wanted = np.array([ankle[0], ankle[1], 0.0]) - torso_at
            residual += [d.site_xpos[site] - wanted, _rotation_error(d.site_xmat[site])]
            mujoco.mj_jacSite(m, d, jac_p, jac_r, site)
            rows += [(jac_p - jac_com)[:, columns], jac_r[:, columns]]
        error = np.concatenate(residual)
        if np.abs(error).max() < TOLERANCE_M:
            return [float(d.qpos[addr[name]]) for name in JOINT_ORDER]
        step = np.linalg.lstsq(np.vstack(rows), -error, rcond=None)[0]
        for name, delta in zip(free, step, strict=True):
            d.qpos[addr[name]] += delta
    raise StanceError(
        f"no standing pose with the CoM at {target_com.round(4).tolist()} m over ankles "
        f"{ {s.value: list(a) for s, a in ankles_m.items()} }: the legs cannot reach"
    )


def standing_torso_offset(joints: Sequence[float]) -> Array:
    """The whole-body CoM (3,) in the torso frame for these joints (the world places the torso
    from it)."""
    m = _model()
    d = mujoco.MjData(m)
    for name, value in zip(JOINT_ORDER, joints, strict=True):
        d.qpos[m.joint(f"{NAME}_{name}").qposadr[0]] = value
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    return d.subtree_com[m.body(f"{NAME}_torso").id].copy()
