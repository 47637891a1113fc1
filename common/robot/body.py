"""The whole robot as the controllers see it: CoM ↔ torso, both legs' IK, FSR centre of
pressure, and the CoM state reconstructed from positions.

CoM model: the whole-body CoM sits at a constant offset in the torso frame (3.55 cm below the
torso origin: NAO's CoM is 0.2975 m above the sole with straight legs, the torso origin
0.333 m). It is what the LIPM world uses too; simhost's MuJoCo body will measure the real one.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from common.control.lipm import Array, CartTableModel
from common.errors import TandemError
from common.robot import nao
from common.robot.kinematics import (
    arm_frames,
    arm_rotations,
    leg_fk,
    leg_frames,
    leg_rotations,
    rot_x,
    rot_y,
    rot_z,
    transform,
)
from common.robot.leg_ik import REACH_CLAMP_M, SWING_REACH_CLAMP_M, Slack, leg_ik
from common.robot.links import HEAD, NECK, TORSO, Link, arm_links, leg_links, total_mass_kg
from common.robot.nao import ARM_JOINTS, JOINT_ORDER, LEG_JOINTS, Side, fsr_positions

COM_IN_TORSO = np.array([0.0, 0.0, -0.0355])


N_LEG, N_ARM = len(LEG_JOINTS), len(ARM_JOINTS)


class HardwareError(TandemError):
    """Hardware data (joint vectors, samples) the robot cannot use."""


def split_joints(angles: Sequence[float] | Array) -> dict[str, Array]:
    """The 22 angles of JOINT_ORDER as left/right legs and arms."""
    if len(angles) != len(JOINT_ORDER):
        raise HardwareError(f"expected {len(JOINT_ORDER)} joint angles, got {len(angles)}")
    q = np.asarray(angles, dtype=float)
    per_side = N_LEG + N_ARM
    return {
        "left_leg": q[:N_LEG],
        "left_arm": q[N_LEG:per_side],
        "right_leg": q[per_side : per_side + N_LEG],
        "right_arm": q[per_side + N_LEG :],
    }


def join_joints(legs: dict[Side, Array], arms: dict[Side, Array]) -> list[float]:
    return [
        float(v)
        for v in np.concatenate(
            [legs[Side.LEFT], arms[Side.LEFT], legs[Side.RIGHT], arms[Side.RIGHT]]
        )
    ]


def link_coms(joint_angles: Sequence[float] | Array) -> tuple[Array, Array]:
    """Every link's mass (n,) and CoM (n, 3) in the torso frame from the 22 joint angles of
    JOINT_ORDER and the link table (head at rest)."""
    joints = split_joints(joint_angles)
    neck = np.array([0.0, 0.0, nao.NECK_OFFSET_Z])
    masses = [TORSO.mass_kg, NECK.mass_kg, HEAD.mass_kg]
    points = [np.asarray(TORSO.com_m), neck + NECK.com_m, neck + HEAD.com_m]
    for side in Side:
        legs = leg_frames(side, joints[f"{side.value}_leg"])
        arms = arm_frames(side, joints[f"{side.value}_arm"])
        for frame, link in (
            *zip(legs, leg_links(side), strict=True),
            *zip(arms, arm_links(), strict=True),
        ):
            masses.append(link.mass_kg)
            points.append((frame @ np.append(link.com_m, 1.0))[:3])
    return np.array(masses), np.array(points)


def whole_body_com(joint_angles: Sequence[float] | Array) -> Array:
    """The whole-body CoM (3,) in the torso frame: Σ mᵢ·T_i·cᵢ / Σ mᵢ over the link table."""
    joints = split_joints(joint_angles)
    legs = {side: joints[f"{side.value}_leg"] for side in Side}
    arms = {side: joints[f"{side.value}_arm"] for side in Side}
    return (_upper_moment(arms) + _legs_moment(legs)) / total_mass_kg()


def _upper_moment(arms: dict[Side, Array]) -> Array:
    """Torso, neck, head (at rest) and both arms: what the legs do not move."""
    neck = np.array([0.0, 0.0, nao.NECK_OFFSET_Z])
    moment = (
        TORSO.mass_kg * np.asarray(TORSO.com_m)
        + NECK.mass_kg * (neck + NECK.com_m)
        + HEAD.mass_kg * (neck + HEAD.com_m)
    )
    masses, coms = arm_mass_table()
    for side in Side:
        rotations, origins = arm_rotations(side, arms[side])
        moment = moment + masses @ ((rotations @ coms)[:, :, 0] + origins)
    return np.asarray(moment)


def _mass_table(links: Sequence[Link]) -> tuple[Array, Array]:
    """A chain's link masses (n,) and CoMs in their frames (n, 3, 1)."""
    masses = np.array([link.mass_kg for link in links])
    return masses, np.array([link.com_m for link in links])[:, :, None]


@lru_cache(maxsize=1)
def arm_mass_table() -> tuple[Array, Array]:
    """The arm links' masses (5,) and CoMs in their frames (5, 3, 1)."""
    return _mass_table(arm_links())


@lru_cache(maxsize=2)
def _leg_mass_table(side: Side) -> tuple[Array, Array]:
    """The leg links' masses (6,) and CoMs in their frames (6, 3, 1)."""
    return _mass_table(leg_links(side))


def _legs_moment(legs: dict[Side, Array]) -> Array:
    """Σ m·(R c + p) over both legs' links (kg·m, torso frame)."""
    moment = np.zeros(3)
    for side in Side:
        rotations, origins = leg_rotations(side, legs[side])
        masses, coms = _leg_mass_table(side)
        moment += masses @ ((rotations @ coms)[:, :, 0] + origins)
    return moment


_GRIP_IN_WRIST = np.array([nao.HAND_OFFSET_X, 0.0, -nao.HAND_OFFSET_Z])


def hand_point(rotations: Array, origins: Array) -> Array:
    """A hand's grip point (3,) in the torso frame from its arm's arm_rotations (the wrist
    frame's hand offset)."""
    return np.asarray(rotations[-1] @ _GRIP_IN_WRIST + origins[-1])


def hand_positions(arms: dict[Side, Array]) -> dict[Side, Array]:
    """Each hand's grip point (3,) in the torso frame."""
    return {side: hand_point(*arm_rotations(side, arms[side])) for side in Side}


def torso_pose(com_m: Array, com_height_m: float) -> Array:
    """Torso pose (upright) putting the CoM at (x, y) and com_height above the ground."""
    position = np.array([com_m[0], com_m[1], com_height_m]) - COM_IN_TORSO
    return transform(np.eye(3), position)


def sole_pose(ankle_xyz: Array) -> Array:
    """A flat sole at an ankle's (x, y) and the sole's height above the ground (z)."""
    return transform(np.eye(3), np.asarray(ankle_xyz, dtype=float))


def legs_ik(
    com_m: Array, com_height_m: float, feet: dict[Side, Array], hip_yaw_pitch: float = 0.0
) -> dict[Side, Array]:
    """Both legs' six joint angles for a CoM target and both soles (own frame)."""
    torso_inverse = np.linalg.inv(torso_pose(com_m, com_height_m))
    return {
        side: leg_ik(side, torso_inverse @ sole_pose(feet[side]), hip_yaw_pitch) for side in Side
    }


WHOLE_BODY_IK_ITERATIONS = 6  # the CoM moves ≪ 1 µm after this many (test_robot.py)
WHOLE_BODY_IK_TOLERANCE_M = 1e-6  # stop once the CoM in the torso moves less than 1 µm
IK_CLAMP_RAD = 0.03  # joint targets this close beyond a limit are clamped, not refused
IK_YAW_TOLERANCE = 1e-2  # a levelled swing sole may miss this much yaw (sin, ≈ 0.6°)
IK_SLACK = Slack(IK_CLAMP_RAD, IK_YAW_TOLERANCE, REACH_CLAMP_M)
IK_SWING_SLACK = Slack(IK_CLAMP_RAD, IK_YAW_TOLERANCE, SWING_REACH_CLAMP_M)


def solve_whole_body(
    com_m: Array,
    com_height_m: float,
    feet: dict[Side, Array],
    arms: dict[Side, Array],
    hip_yaw_pitch: float = 0.0,
    sole_rotations: dict[Side, Array] | None = None,
    iterations: int = WHOLE_BODY_IK_ITERATIONS,
    start_offset: Array | None = None,
    tolerance_m: float = WHOLE_BODY_IK_TOLERANCE_M,
    swing: Side | None = None,
) -> tuple[dict[Side, Array], Array]:
    """Both legs' angles putting the whole-body CoM (whole_body_com, arms as given) at (x, y)
    and com_height above the ground, torso upright, and the CoM in the torso frame they
    converged to: the torso is moved by the CoM's miss and the legs solved again (the CoM in
    the torso frame depends on the legs only weakly), until the CoM moves less than
    `tolerance_m` or `iterations` are done. A controller warm-starts from the previous tick's
    offset (one or two rounds instead of six); a cold start begins at COM_IN_TORSO.
    `sole_rotations` turns a sole in the torso frame (e.g. to keep a swing foot level while
    the torso tilts). The `swing` leg may fall short of its sole by SWING_REACH_CLAMP_M (at
    lift-off the trailing foot is furthest from the hip; a loaded leg only by
    REACH_CLAMP_M)."""
    offset = COM_IN_TORSO if start_offset is None else np.asarray(start_offset)
    target = np.array([com_m[0], com_m[1], com_height_m])
    upper = _upper_moment(arms)  # the arms do not move while the legs are solved
    legs: dict[Side, Array] = {}
    for _ in range(iterations):
        torso_inverse = np.linalg.inv(transform(np.eye(3), target - offset))
        legs = {}
        for side in Side:
            sole = torso_inverse @ sole_pose(feet[side])
            if sole_rotations is not None and side in sole_rotations:
                sole[:3, :3] = sole_rotations[side] @ sole[:3, :3]
            slack = IK_SWING_SLACK if side is swing else IK_SLACK
            legs[side] = leg_ik(side, sole, hip_yaw_pitch, slack)
        moved = (upper + _legs_moment(legs)) / total_mass_kg()
        converged = bool(np.max(np.abs(moved - offset)) < tolerance_m)
        offset = moved
        if converged:
            break
    return legs, offset


def torso_rotation(roll_rad: float, pitch_rad: float, yaw_rad: float = 0.0) -> Array:
    """The torso's world rotation from an IMU's roll and pitch (Rz·Ry·Rx)."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


BOTH_SOLES_SHARE = 0.25  # both soles lie flat when each carries at least this share


def both_soles_loaded(loads_n: dict[Side, float], share: float = BOTH_SOLES_SHARE) -> bool:
    """Each sole carries at least `share` of the weight on the two (FSR loads, N): both lie
    flat on the floor."""
    total = loads_n[Side.LEFT] + loads_n[Side.RIGHT]
    return total > 0 and min(loads_n.values()) >= share * total


def roll_pitch(rotation: Array) -> tuple[float, float]:
    """Roll and pitch (rad) of a rotation against the vertical, as an IMU reads them: the
    inverse of torso_rotation's (Rz·Ry·Rx)."""
    roll = float(np.arctan2(rotation[2, 1], rotation[2, 2]))
    pitch = float(np.arcsin(np.clip(-rotation[2, 0], -1.0, 1.0)))
    return roll, pitch


def com_from_stance(
    stance_sole_world: Array,
    side: Side,
    leg_angles: Sequence[float] | Array,
    com_in_torso: Array = COM_IN_TORSO,
    torso_world_rotation: Array | None = None,
) -> Array:
    """CoM position (3,) in the world from a stance sole's world pose and that leg's angles.

    With `torso_world_rotation` (from the IMU) the torso's orientation is measured, not
    assumed from a flat sole: the CoM is placed from the sole along the measured torso, which
    catches a foot rolling on its edge.
    """
    sole_in_torso = leg_fk(side, leg_angles)
    if torso_world_rotation is None:
        torso_world = stance_sole_world @ np.linalg.inv(sole_in_torso)
        return (torso_world @ np.append(com_in_torso, 1.0))[:3]
    lever = np.asarray(com_in_torso) - sole_in_torso[:3, 3]
    return np.asarray(stance_sole_world[:3, 3] + torso_world_rotation @ lever)


class SensorError(TandemError):
    """Sensor readings that cannot give a measurement (e.g. nobody on the ground)."""


def fsr_sites_world(side: Side, ankle_xy: Array, yaw_rad: float = 0.0) -> Array:
    """(4, 2) FSR positions of a flat foot in the world, turned `yaw_rad` about its ankle."""
    sites = np.asarray(fsr_positions(side))
    if yaw_rad:
        sites = sites @ rot_z(yaw_rad)[:2, :2].T
    return sites + np.asarray(ankle_xy)[:2]


def centre_of_pressure(forces: dict[Side, Sequence[float]], ankles: dict[Side, Array]) -> Array:
    """The ZMP measured by the soles: Σ fᵢ·rᵢ / Σ fᵢ over every FSR in contact."""
    total = 0.0
    moment = np.zeros(2)
    for side, values in forces.items():
        f = np.clip(np.asarray(values, dtype=float), 0.0, None)
        total += f.sum()
        moment += f @ fsr_sites_world(side, ankles[side])
    if total < 1.0:  # N: less than a tenth of the robot's weight
        raise SensorError(f"soles carry {total:.2f} N: the robot is not on the ground")
    return moment / total


def distribute_weight(
    zmp_m: Array,
    contacts: dict[Side, Array],
    weight_n: float,
    yaws: dict[Side, float] | None = None,
) -> tuple[dict[Side, Array], bool]:
    """FSR forces (N, ≥ 0) whose centre of pressure is the ZMP, and whether it was reachable;
    `yaws` turn the feet (rad) about their ankles.

    Non-negative least squares on [sites; 1]·f = [zmp; 1]·W over the feet in contact; a ZMP
    outside the support polygon gets the closest achievable one (and False).
    """
    sides = list(contacts)
    if not sides:
        return {side: np.zeros(4) for side in Side}, False
    turned = yaws or {}
    sites = np.vstack(
        [fsr_sites_world(side, contacts[side], turned.get(side, 0.0)) for side in sides]
    )
    weights, reachable = _shares(_site_matrix(sites), zmp_m)
    forces: dict[Side, Array] = {side: np.zeros(4) for side in Side}
    for i, side in enumerate(sides):
        forces[side] = weights[4 * i : 4 * i + 4] * weight_n
    return forces, reachable


def sole_shares(side: Side, cop_m: Array) -> Array:
    """(4,) each FSR's share (FSR_ORDER, ≥ 0; summing to 1 for a centre of pressure inside
    the FSRs) of a sole's load whose centre of pressure is cop_m in its ankle frame:
    distribute_weight for one sole, its matrix kept."""
    return _shares(_sole_matrix(side), cop_m)[0]


_NNLS_SCALE = np.array([10.0, 10.0, 1.0])  # the CoP rows weigh 10× the sum row


def _site_matrix(sites: Array) -> Array:
    return np.vstack([sites.T, np.ones(len(sites))]) * _NNLS_SCALE[:, None]


@lru_cache(maxsize=2)
def _sole_matrix(side: Side) -> Array:
    matrix = _site_matrix(fsr_sites_world(side, np.zeros(2)))
    matrix.setflags(write=False)  # shared by every call
    return matrix


def _shares(matrix: Array, zmp_m: Array) -> tuple[Array, bool]:
    from scipy.optimize import nnls  # worlds only: the robots never import scipy.optimize

    target = np.array([zmp_m[0], zmp_m[1], 1.0]) * _NNLS_SCALE
    shares, residual = nnls(matrix, target)
    return shares, bool(residual < 1e-6)


def observer_gain(a: Array, poles: Sequence[float]) -> Array:
    """L (3,) placing eig(A − L·C) at the poles for C = [1, 0, 0] (the position measured):
    Ackermann's formula, L = φ(A)·O⁻¹·e₃ with φ the poles' polynomial and O = [C; CA; CA²]
    (what scipy.signal.place_poles gives for one output, without importing scipy.signal's
    0.7 s at every robot's start)."""
    c = np.array([1.0, 0.0, 0.0])
    observability = np.array([c, c @ a, c @ a @ a])
    coefficients = np.poly(poles)  # φ(s) = s³ + c₁s² + c₂s + c₃
    phi = sum(coef * np.linalg.matrix_power(a, 3 - i) for i, coef in enumerate(coefficients))
    return np.asarray(phi @ np.linalg.solve(observability, np.array([0.0, 0.0, 1.0])))


class CoMObserver:
    """[x, ẋ, ẍ] per axis from measured CoM positions and the jerk the controller applied: a
    Luenberger observer on the cart-table (Eq. 10), X̂ ← A·X̂ + B·u, then
    X̂ ← X̂ + L·(x_measured − x̂), with L placing the error poles at p, p + s, p + 2s, s =
    min(0.05, (1 − p)/4) (p = 0.5 unless given: slower poles trust the model more than the
    servos' lag and sag, which the measured CoM carries: docs/physics.md).

    (Reconstructing the state from positions alone, assuming constant jerk between samples, is
    exact in theory but numerically unstable: its error map has an eigenvalue −2 − √3.)
    """

    POLE = 0.5  # the error poles are POLE, POLE + 0.05, POLE + 0.1

    def __init__(self, model: CartTableModel, state: Array, pole: float = POLE) -> None:
        self.model = model
        self.state = np.array(state, dtype=float)
        spread = min(0.05, (1.0 - pole) / 4)
        self.gain = observer_gain(model.A, (pole, pole + spread, pole + 2 * spread))  # (3,)
        self._gain = self.gain.tolist()

    def predict(self, jerk: Array) -> Array:
        self.state = self.model.step(self.state, jerk)
        return self.state

    def correct(self, position_m: Array) -> Array:
        self.state = np.array(self._corrected(self.state.tolist(), position_m))
        return self.state

    def update(self, jerk: Array | None, position_m: Array) -> Array:
        """predict (unless `jerk` is None: the first tick) then correct, in one pass."""
        rows = self.state.tolist()
        if jerk is not None:
            rows = self.model.step_rows(rows, float(jerk[0]), float(jerk[1]))
        self.state = np.array(self._corrected(rows, position_m))
        return self.state

    def _corrected(self, rows: list[list[float]], position_m: Array) -> list[list[float]]:
        (x, y), (px, py) = rows[0], (float(position_m[0]), float(position_m[1]))
        ix, iy = px - x, py - y
        return [[r[0] + g * ix, r[1] + g * iy] for r, g in zip(rows, self._gain, strict=True)]
