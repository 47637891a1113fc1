"""Where the world puts things before tick 0: each robot standing where its gait starts, and
the stretcher on its stands with its handles exactly where the robots' hands will be at the
grasp (built once, the hands read, the handles put there; its far stands where the walk ends).

The poses come from simhost's own stance solver (simhost/stance.py), not the robots' IK; what
the world takes from the robots is only what they are known to do: their arms' rest and grasp
poses (common/robot/arm.py) and the scenario's walk.
"""

from __future__ import annotations

import mujoco
import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot
from common.control.lipm import Array
from common.robot.arm import REST, grasp_pose, mirrored
from common.robot.body_mjcf import RobotPlacement
from common.robot.nao import JOINT_ORDER, Side
from common.scenario import Scenario
from simhost.approach import start_pose
from simhost.floor import gravity_in_floor
from simhost.goal import planned_end
from simhost.physics.model import StretcherSpec, WorldSpec, world_xml
from simhost.stance import standing_joints, standing_torso_offset
from simhost.world import ROLES, WorldRefusalError

SIDE_OF = {Foot.LEFT: Side.LEFT, Foot.RIGHT: Side.RIGHT}
GRIPS = (
    ("leader_left_hand", "stretcher_handle_near_left"),
    ("leader_right_hand", "stretcher_handle_near_right"),
    ("follower_left_hand", "stretcher_handle_far_right"),
    ("follower_right_hand", "stretcher_handle_far_left"),
)


def robot_pose(scenario: Scenario, role: str) -> Pose2:
    """A robot's own frame in the world: the leader's frame is the world's."""
    return Pose2(0.0, 0.0, 0.0) if role == "leader" else scenario.follower_pose


def stance(scenario: Scenario, role: str, arms_pose: tuple[float, ...] = REST) -> list[float]:
    """The robot's joints standing at its gait's start, its CoM over the start ZMP at the
    model's height, the arms in `arms_pose`."""
    gait = scenario.gait_of(role)
    feet = gait.feet_at(0.0)
    ankles = {SIDE_OF[foot]: xyz[:2] for foot, xyz in feet.items()}
    arms = {side: mirrored(arms_pose, side) for side in Side}
    return standing_joints(gait.start_zmp_m, scenario.model.com_height_m, ankles, arms)


def torso_placement(
    scenario: Scenario, role: str, joints: list[float], pose: Pose2 | None = None
) -> RobotPlacement:
    """Where a robot's torso stands so that its whole-body CoM (not the torso) is over the
    start ZMP of its frame `pose` (its grasp pose's frame unless said)."""
    pose = robot_pose(scenario, role) if pose is None else pose
    own = np.asarray(scenario.gait_of(role).start_zmp_m) - standing_torso_offset(joints)[:2]
    x, y = pose.to_world(own)
    return RobotPlacement(role, float(x), float(y), pose.theta_rad)


def lower_onto_floor(model: mujoco.MjModel, data: mujoco.MjData, robots: list[str]) -> None:
    """Lower each robot until the bottom of its lower (flat) sole touches the floor: it then
    settles in < 0.5 s without bouncing."""
    mujoco.mj_kinematics(model, data)
    for role in robots:
        soles = [model.geom(f"{role}_{s.value}_sole").id for s in Side]
        lowest = min(data.geom_xpos[g][2] - model.geom_size[g][2] for g in soles)
        data.qpos[model.joint(f"{role}_root").qposadr[0] + 2] -= lowest


def _hands_at_the_grasp(
    scenario: Scenario, placements: tuple[RobotPlacement, ...]
) -> dict[str, Array]:
    """Each hand site's world position at the grasp's end: the arms in the grasp pose, the
    torso moved back by the robot's balance to keep the CoM over the start."""
    model = mujoco.MjModel.from_xml_string(world_xml(WorldSpec(placements)))
    data = mujoco.MjData(model)
    grasp = grasp_pose(scenario.task.lift_height_m)
    for placement in placements:
        role = placement.name
        rest, reach = stance(scenario, role), stance(scenario, role, grasp)
        shift_own = standing_torso_offset(rest)[:2] - standing_torso_offset(reach)[:2]
        heading = placement.yaw_rad
        turn = np.array([[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]])
        root = model.joint(f"{role}_root").qposadr[0]
        data.qpos[root : root + 2] += turn @ shift_own
        for name, value in zip(JOINT_ORDER, reach, strict=True):
            data.qpos[model.joint(f"{role}_{name}").qposadr[0]] = value
    lower_onto_floor(model, data, [p.name for p in placements])  # as the world will put them
    mujoco.mj_kinematics(model, data)
    return {
        f"{p.name}_{s.value}_hand": data.site_xpos[model.site(f"{p.name}_{s.value}_hand").id]
        for p in placements
        for s in Side
    }


def _placements(scenario: Scenario) -> tuple[RobotPlacement, ...]:
    return tuple(torso_placement(scenario, r, stance(scenario, r)) for r in ROLES)


def _starts(scenario: Scenario) -> tuple[RobotPlacement, ...]:
    """Where the robots stand at tick 0: at their grasp poses, or (`[approach]`) away from
    them (simhost/approach.py)."""
    if not scenario.approach.enabled:
        return _placements(scenario)
    return tuple(
        torso_placement(
            scenario, r, stance(scenario, r), start_pose(robot_pose(scenario, r), scenario, r)
        )
        for r in ROLES
    )


def _grip_span(hands: dict[str, Array]) -> tuple[float, float]:
    """The leader's and the follower's hands' mean x at the grasp (world frame)."""
    near = float(np.mean([hands[f"leader_{s.value}_hand"][0] for s in Side]))
    far = float(np.mean([hands[f"follower_{s.value}_hand"][0] for s in Side]))
    return near, far


def stretcher_refusals(scenario: Scenario, hands: dict[str, Array] | None = None) -> list[str]:
    """The stretcher must reach both robots' hands: its handles sit where the hands grasp, on
    its poles (each field at fault named)."""
    if hands is None:
        hands = _hands_at_the_grasp(scenario, _placements(scenario))
    near, far = _grip_span(hands)
    length = scenario.world.stretcher_length_m
    if length < far - near:
        return [
            f"world.stretcher_length_m: {length} m is shorter than the {far - near:.3f} m "
            "between the robots' hands at the grasp (formation.follower_pose): its handles "
            "would lie beyond its poles"
        ]
    return []


def world_spec(scenario: Scenario, friction: float | None = None) -> WorldSpec:
    """The whole world: both robots standing at their starts, the stretcher at their hands
    (WorldRefusalError for a stretcher that cannot reach them)."""
    placements = _placements(scenario)
    hands = _hands_at_the_grasp(scenario, placements)
    refused = stretcher_refusals(scenario, hands)
    if refused:
        raise WorldRefusalError(f"{scenario.source}: " + "; ".join(refused))
    leader = [hands["leader_left_hand"], hands["leader_right_hand"]]
    follower = [hands["follower_left_hand"], hands["follower_right_hand"]]
    near_x, far_x = _grip_span(hands)
    width = float(np.mean([abs(a[1] - b[1]) for a, b in (leader, follower)]))
    height = float(np.mean([h[2] for h in hands.values()]))
    length = scenario.world.stretcher_length_m
    center = np.array([(near_x + far_x) / 2, 0.0])
    gait = scenario.leader_gait  # the leader's frame is the world's
    walked = np.mean(list(gait.final_feet_zmp.values()), axis=0) - np.asarray(gait.start_zmp_m)
    if scenario.turns:  # the pair's centre moves as the two robots' stances' midpoint does
        starts = [robot_pose(scenario, r).to_world(scenario.gait_of(r).start_zmp_m) for r in ROLES]
        walked = np.mean(
            [planned_end(scenario.gait_of(r), robot_pose(scenario, r))[0] for r in ROLES], axis=0
        ) - np.mean(starts, axis=0)
    stretcher = StretcherSpec(
        length_m=length,
        mass_kg=scenario.world.stretcher_mass_kg,
        width_m=width,
        center_xy=(float(center[0]), float(center[1])),
        height_m=height,
        handle_inset_m=(length - (far_x - near_x)) / 2,
        destination_xy=(float(center[0] + walked[0]), float(center[1] + walked[1])),
    )
    return WorldSpec(
        _starts(scenario),
        stretcher,
        friction=scenario.world.friction if friction is None else friction,
        grips=GRIPS,
        gravity_mps2=tuple(gravity_in_floor(scenario.world.floor_slope_deg)),
    )
