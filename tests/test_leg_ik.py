"""The scalar leg IK (common/robot/leg_ik.py): solve_leg against the numpy reference and the FK,
and solve_leg_pair's shared HipYawPitch and torso yaw for turned soles."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest

from common.robot import nao
from common.robot.kinematics import leg_fk, rot_x, rot_y, rot_z, transform
from common.robot.leg_ik import (
    JointLimitError,
    KinematicsError,
    LegPair,
    Mat3,
    Slack,
    SoleTarget,
    UnreachableError,
    Vec3,
    as_mat3,
    hip_yaw_pitch_for,
    leg_ik,
    sole_in_torso,
    solve_leg,
    solve_leg_pair,
)
from common.robot.nao import LEG_JOINTS, Side, joint_limit
from tests.reference_leg_ik import reference_leg_ik

TORSO_Z_M = 0.26 + 0.0355  # walking: the CoM 0.26 m up, the torso origin 3.55 cm above it
MAX_YAW_RAD = math.radians(25)


def _pose(rotation: np.ndarray, position: tuple[float, float, float]) -> np.ndarray:
    """A 4×4 pose from a rotation and a position."""
    return transform(rotation, np.asarray(position, dtype=float))


def _flat_grid() -> list[tuple[Side, np.ndarray]]:
    """test_robot.py's flat soles: ±8 cm fore-aft, −1…+2 cm lateral, 0.27–0.30 m below."""
    return [
        (side, _pose(np.eye(3), (dx, side.sign * (nao.HIP_OFFSET_Y + dy), dz)))
        for side, dx, dy, dz in itertools.product(
            Side,
            np.linspace(-0.08, 0.08, 5),
            np.linspace(-0.01, 0.02, 4),
            np.linspace(-0.30, -0.27, 5),
        )
    ]


def _joint_grid() -> list[tuple[Side, np.ndarray, float]]:
    """test_robot.py's joint-space grid: soles made by FK, HipYawPitch 0 and −0.3 rad."""
    out = []
    for side, hyp, roll, pitch, knee, tilt, ankle_roll in itertools.product(
        Side, (0.0, -0.3), (-0.1, 0.1), (-0.7, -0.3), (0.5, 1.2), (-0.2, 0.2), (-0.1, 0.1)
    ):
        q = [hyp, roll * side.sign, pitch, knee, -pitch - knee + tilt, ankle_roll * side.sign]
        out.append((side, leg_fk(side, q), hyp))
    return out


def _pose_args(pose: np.ndarray) -> tuple[Mat3, Vec3]:
    """A 4×4 pose as solve_leg's (rotation 9-tuple, position 3-tuple)."""
    x, y, z = pose[:3, 3].tolist()
    return as_mat3(pose[:3, :3]), (x, y, z)


def test_solve_leg_equals_the_numpy_reference_on_test_robots_grids() -> None:
    """leg_ik (through solve_leg) against reference_leg_ik on test_robot.py's flat and
    joint-space grids, unclamped and clamped (0.03 rad, yaw tolerance 1e-2), to 1e-12 rad."""
    cases = [(side, pose, 0.0) for side, pose in _flat_grid()] + _joint_grid()
    for (side, pose, hyp), clamp in itertools.product(cases, (0.0, 0.03)):
        ours = leg_ik(side, pose, hyp, Slack(clamp, 1e-2))
        theirs = reference_leg_ik(side, pose, hyp, clamp, 1e-2)
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12, err_msg=f"{side} {pose}")
    assert len(cases) == 328


def test_the_clamps_act_as_the_reference_does() -> None:
    """A sole 1 mm beyond the straight leg (reached short) and a hip roll 0.02 rad beyond its
    limit (clamped to it) give the reference's angles to 1e-12 rad; unclamped both raise."""
    straight = nao.THIGH_LENGTH + nao.TIBIA_LENGTH
    hip_z = -nao.HIP_OFFSET_Z
    beyond = _pose(np.eye(3), (0.0, nao.HIP_OFFSET_Y, hip_z - straight - nao.FOOT_HEIGHT - 1e-3))
    low_roll = joint_limit(Side.LEFT, "HipRoll").low
    q = [0.0, low_roll - 0.02, -0.4, 0.9, -0.5, 0.02 - low_roll]
    rolled = leg_fk(Side.LEFT, q)
    for pose in (beyond, rolled):
        np.testing.assert_allclose(
            leg_ik(Side.LEFT, pose, 0.0, Slack(0.03)),
            reference_leg_ik(Side.LEFT, pose, 0.0, 0.03),
            rtol=0,
            atol=1e-12,
        )
    assert leg_ik(Side.LEFT, rolled, 0.0, Slack(0.03))[1] == low_roll
    with pytest.raises(UnreachableError, match="mm from the hip"):
        leg_ik(Side.LEFT, beyond)
    with pytest.raises(JointLimitError, match="LHipRoll"):
        leg_ik(Side.LEFT, rolled)


def _random_leg_angles(rng: np.random.Generator, side: Side) -> list[float]:
    """Six angles drawn within the joints' limits, off the straight knee (κ ≥ 0.1 rad: at κ = 0
    the ankle pitch is ill-conditioned) and with the foot within ~45° of the pelvis' level in
    pitch and roll, on the IK's branch (the hip above the ankle in the foot's axes: about 3% of
    unfiltered draws are not, and come back as the other branch's hip roll beyond ±2.3 rad)."""
    while True:
        q = [rng.uniform(lim.low, lim.high) for lim in (joint_limit(side, j) for j in LEG_JOINTS)]
        q[3] = rng.uniform(0.1, 2.0)
        if abs(q[2] + q[3] + q[4]) < 0.8 and abs(q[1] + q[5]) < 0.5:
            return q


def test_solve_leg_round_trips_random_turned_soles(rng: np.random.Generator) -> None:
    """For 400 random angle sets per side within the limits (HipYawPitch among them: turned
    soles), FK → solve_leg (HipYawPitch given) → FK is the same sole pose to 1e-9 (m and
    rotation entries) and the angles come back to 1e-9 rad; hip_yaw_pitch_for finds the
    HipYawPitch from the pose alone, to 1e-9 rad."""
    for side in Side:
        for _ in range(400):
            q = _random_leg_angles(rng, side)
            pose = leg_fk(side, q)
            angles = solve_leg(side, *_pose_args(pose), q[0])
            np.testing.assert_allclose(leg_fk(side, angles), pose, rtol=0, atol=1e-9)
            np.testing.assert_allclose(angles, q, rtol=0, atol=1e-9)
            assert hip_yaw_pitch_for(side, *_pose_args(pose))[0] == pytest.approx(q[0], abs=1e-9)


def test_the_hip_yaw_pitch_slope_is_the_derivative(rng: np.random.Generator) -> None:
    """hip_yaw_pitch_for's dθ/dτ against central differences of its θ (step 1e-6 rad) for
    random turned, tilted soles and torso yaws: equal to 1e-7."""
    torso = (0.0, 0.0, TORSO_Z_M)
    for _ in range(200):
        tilt = as_mat3(rot_x(rng.uniform(-0.1, 0.1)) @ rot_y(rng.uniform(-0.1, 0.1)))
        for side in Side:
            position = (rng.uniform(-0.06, 0.06), side.sign * rng.uniform(0.04, 0.07), 0.01)
            target = SoleTarget(position, rng.uniform(-0.4, 0.4), tilt)
            yaw = rng.uniform(-0.3, 0.3)
            slope = hip_yaw_pitch_for(side, *sole_in_torso(torso, target, yaw))[1]
            ahead = hip_yaw_pitch_for(side, *sole_in_torso(torso, target, yaw + 1e-6))[0]
            behind = hip_yaw_pitch_for(side, *sole_in_torso(torso, target, yaw - 1e-6))[0]
            assert slope == pytest.approx((ahead - behind) / 2e-6, abs=1e-7)


def _random_pair(
    rng: np.random.Generator, tilted: bool = False
) -> tuple[tuple[float, float, float], SoleTarget, SoleTarget]:
    """A torso at walking height and two soles (each turned within ±25°, so within 50° of each
    other) about a hip-width apart across the mean of their yaws, up to 6 cm fore-aft and 2.5 cm
    up; `tilted`: one sole also rolled and pitched within ±0.1 rad (a levelled swing sole)."""
    torso = (rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), TORSO_Z_M)
    yaws = rng.uniform(-MAX_YAW_RAD, MAX_YAW_RAD, 2)
    across = rot_z(float(np.mean(yaws)))
    tilted_side = rng.choice(list(Side)) if tilted else None
    soles = []
    for side, yaw in zip(Side, yaws, strict=True):
        offset = [rng.uniform(-0.06, 0.06), side.sign * rng.uniform(0.045, 0.07), 0.0]
        x, y, _ = (across @ offset + torso).tolist()
        tilt = None
        if side is tilted_side:
            tilt = as_mat3(rot_x(rng.uniform(-0.1, 0.1)) @ rot_y(rng.uniform(-0.1, 0.1)))
        soles.append(SoleTarget((x, y, rng.uniform(0.0, 0.025)), float(yaw), tilt))
    return torso, soles[0], soles[1]


def _assert_reaches(
    torso: tuple[float, float, float], soles: list[SoleTarget], pair: LegPair
) -> None:
    """Both legs' FK from the torso (upright, yawed pair.torso_yaw_rad) are their soles' targets
    to 1e-9 (m and rotation entries): R = tilt·Rz(yaw − τ), p = Rz(−τ)·(sole − torso)."""
    tau = pair.torso_yaw_rad
    for side, sole, angles in zip(Side, soles, (pair.left, pair.right), strict=True):
        tilt = np.eye(3) if sole.tilt is None else np.reshape(sole.tilt, (3, 3))
        expected = transform(
            tilt @ rot_z(sole.yaw_rad - tau),
            rot_z(-tau) @ (np.asarray(sole.position_m) - np.asarray(torso)),
        )
        np.testing.assert_allclose(leg_fk(side, angles), expected, rtol=0, atol=1e-9)
        assert angles[0] == pair.hip_yaw_pitch_rad


@pytest.mark.parametrize("tilted", [False, True])
def test_the_pair_reaches_random_turned_soles_with_one_hip_yaw_pitch(
    rng: np.random.Generator, tilted: bool
) -> None:
    """500 random pairs (each sole turned within ±25°; `tilted`: one also tilted within
    ±0.1 rad) all solve: both legs' FK reach their soles to 1e-9 with the same HipYawPitch,
    within its limits; at the returned (θ, τ) both legs' own θ equal θ to 1e-10 rad; and
    untilted soles in the robot frame are the torso's pose (yaw τ) times the FK, to 1e-9."""
    limit = joint_limit(Side.LEFT, "HipYawPitch")
    for _ in range(500):
        torso, left, right = _random_pair(rng, tilted)
        pair = solve_leg_pair(torso, left, right)
        _assert_reaches(torso, [left, right], pair)
        assert limit.low <= pair.hip_yaw_pitch_rad <= limit.high
        for side, sole in zip(Side, (left, right), strict=True):
            own = hip_yaw_pitch_for(side, *sole_in_torso(torso, sole, pair.torso_yaw_rad))[0]
            assert own == pytest.approx(pair.hip_yaw_pitch_rad, abs=1e-10)
            if sole.tilt is None:
                angles = pair.left if side is Side.LEFT else pair.right
                world = _pose(rot_z(pair.torso_yaw_rad), torso) @ leg_fk(side, angles)
                expected = _pose(rot_z(sole.yaw_rad), sole.position_m)
                np.testing.assert_allclose(world, expected, rtol=0, atol=1e-9)


def test_mirrored_soles_turn_the_torso_by_their_mean_yaw() -> None:
    """Soles mirrored about a torso yawed 0.2 rad, flat, each turned α from it: τ is their mean
    yaw (1e-12 rad); splayed (α > 0) HipYawPitch is negative, toed in positive, and
    yaw_offset_rad = τ − mean yaw = 0 (1e-12)."""
    tau = 0.2
    torso = np.array([0.01, -0.02, TORSO_Z_M])
    for alpha in (0.3, -0.3):
        soles = []
        for side in Side:
            x, y, _ = (rot_z(tau) @ [0.02, side.sign * 0.055, 0.0] + torso).tolist()
            soles.append(SoleTarget((x, y, 0.01), tau + side.sign * alpha))
        pair = solve_leg_pair(tuple(torso.tolist()), soles[0], soles[1])
        assert pair.torso_yaw_rad == pytest.approx(tau, abs=1e-12)
        assert pair.yaw_offset_rad == pytest.approx(0.0, abs=1e-12)
        assert np.sign(pair.hip_yaw_pitch_rad) == -np.sign(alpha)
        _assert_reaches(tuple(torso.tolist()), soles, pair)


def test_unturned_soles_need_no_hip_yaw_pitch_and_no_torso_yaw() -> None:
    """Every pair of test_robot.py's flat soles (torso at the origin, soles unturned): θ = τ = 0
    exactly, no Newton step, and both legs' angles exactly (==) solve_leg's and leg_ik's with
    HipYawPitch 0, and the numpy reference's to 1e-12; soles turned alike by 0.3 rad turn the
    torso by exactly 0.3 rad with θ = 0 and the same angles."""
    grid = _flat_grid()
    lefts = [pose for side, pose in grid if side is Side.LEFT]
    rights = [pose for side, pose in grid if side is Side.RIGHT]
    for left, right in zip(lefts, rights[::-1], strict=True):
        targets = [SoleTarget(tuple(p[:3, 3].tolist())) for p in (left, right)]
        pair = solve_leg_pair((0.0, 0.0, 0.0), targets[0], targets[1])
        assert pair.hip_yaw_pitch_rad == 0.0 and pair.torso_yaw_rad == 0.0
        assert pair.iterations == 0
        for side, pose, angles in ((Side.LEFT, left, pair.left), (Side.RIGHT, right, pair.right)):
            assert angles == solve_leg(side, *_pose_args(pose))
            assert list(angles) == leg_ik(side, pose, 0.0).tolist()
            np.testing.assert_allclose(angles, reference_leg_ik(side, pose), rtol=0, atol=1e-12)
        turned = [SoleTarget(tuple((rot_z(0.3) @ t.position_m).tolist()), 0.3) for t in targets]
        again = solve_leg_pair((0.0, 0.0, 0.0), turned[0], turned[1])
        assert again.torso_yaw_rad == 0.3 and again.hip_yaw_pitch_rad == 0.0
        np.testing.assert_allclose(again.left, pair.left, rtol=0, atol=1e-12)


def _moved(rng: np.random.Generator, sole: SoleTarget, scale: float) -> SoleTarget:
    """The sole moved by up to `scale` × (3 mm per axis, 0.005 rad of yaw): at scale 1, a tick
    (10 ms at 0.3 m/s and 0.5 rad/s)."""
    shift = scale * rng.uniform(-3e-3, 3e-3, 3)
    x, y, z = (np.asarray(sole.position_m) + shift).tolist()
    return sole._replace(
        position_m=(x, y, z), yaw_rad=sole.yaw_rad + scale * rng.uniform(-5e-3, 5e-3)
    )


def test_a_warm_start_converges_in_two_steps_for_a_tick(rng: np.random.Generator) -> None:
    """From the previous tick's yaw_offset_rad, soles moved by a tick solve in ≤ 2 Newton
    steps, and soles moved by a thousandth of that in ≤ 1, reaching their targets to 1e-9."""
    for _ in range(300):
        torso, left, right = _random_pair(rng, tilted=bool(rng.integers(2)))
        start = solve_leg_pair(torso, left, right)
        for scale, steps in ((1.0, 2), (1e-3, 1)):
            moved = [_moved(rng, sole, scale) for sole in (left, right)]
            pair = solve_leg_pair(torso, moved[0], moved[1], start.yaw_offset_rad)
            assert pair.iterations <= steps, f"{scale=}: {pair}"
            _assert_reaches(torso, moved, pair)


def test_soles_turned_apart_beyond_hip_yaw_pitch_are_refused() -> None:
    """Flat soles toed in by 80° (HipYawPitch ≈ 0.87 rad > 0.7407) raise a JointLimitError that
    names the shared joint, its value, its limits and the soles turned in."""
    left = SoleTarget((0.0, 0.06, 0.0), math.radians(-40))
    right = SoleTarget((0.0, -0.06, 0.0), math.radians(40))
    with pytest.raises(
        JointLimitError,
        match=r"HipYawPitch \(one motor, both legs\) = 0\.8\d+ rad is outside "
        r"\[-1\.1453, 0\.7407\].*turned in",
    ):
        solve_leg_pair((0.0, 0.0, TORSO_Z_M), left, right)


def test_a_pair_names_the_foot_or_joint_it_cannot_reach() -> None:
    """A left sole 12 cm too low raises UnreachableError naming the left ankle; a right sole 8 cm
    inside its hip raises JointLimitError naming RHipRoll; both with the pair's θ and τ; a pair
    (not mirrored: it needs a step) given no steps raises UnreachableError saying so."""
    torso = (0.0, 0.0, TORSO_Z_M)
    right = SoleTarget((0.0, -0.05, 0.0), 0.1)
    with pytest.raises(UnreachableError, match=r"left ankle .* mm from the hip.*torso yaw"):
        solve_leg_pair(torso, SoleTarget((0.0, 0.05, -0.12), -0.1), right)
    inside = SoleTarget((0.0, 0.03, 0.0), 0.05)  # 8 cm inside its hip
    with pytest.raises(JointLimitError, match=r"RHipRoll = .* outside .*HipYawPitch"):
        solve_leg_pair(torso, SoleTarget((0.0, 0.05, 0.0), -0.05), inside)
    with pytest.raises(UnreachableError, match="no HipYawPitch serves both soles"):
        solve_leg_pair(torso, SoleTarget((0.04, 0.05, 0.0), -0.1), right, max_iterations=0)


@pytest.mark.parametrize(
    ("pose", "hyp"),
    [
        (_pose(np.eye(3), (0.0, 0.05, -0.40)), 0.0),  # too far
        (_pose(np.eye(3), (0.0, -0.08, -0.24)), 0.0),  # hip roll below its limit
        (_pose(rot_x(-0.05) @ rot_y(0.1), (0.06, 0.05, -0.27)), 0.0),  # needs hip yaw
        (_pose(rot_z(0.2), (0.0, 0.05, -0.27)), 0.1),  # turned more than HipYawPitch turns
    ],
)
def test_solve_leg_raises_what_the_reference_raises(pose: np.ndarray, hyp: float) -> None:
    """Unreachable, out-of-limit and needing-yaw soles raise the reference's error type with
    the reference's message (naming the ankle's distance, the joint and its limits, or the
    hip yaw missing)."""
    with pytest.raises(KinematicsError) as theirs:
        reference_leg_ik(Side.LEFT, pose, hyp)
    with pytest.raises(type(theirs.value), match=f"^{re.escape(str(theirs.value))}$"):
        solve_leg(Side.LEFT, *_pose_args(pose), hyp)
