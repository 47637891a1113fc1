"""Robot side: D-H forward kinematics, analytic leg IK, arm profile, FSR ZMP, CoM estimator."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from common.control.lipm import CartTableModel, rest_state
from common.robot import nao
from common.robot.arm import REST, grasp_pose, lifted, mirrored, trapezoid
from common.robot.body import (
    CoMObserver,
    centre_of_pressure,
    com_from_stance,
    distribute_weight,
    hand_positions,
    legs_ik,
    sole_pose,
)
from common.robot.kinematics import (
    dh_transform,
    leg_fk,
    paper_right_arm,
    rot_x,
    rot_y,
    rot_z,
    transform,
)
from common.robot.leg_ik import JointLimitError, UnreachableError, leg_ik
from common.robot.nao import Side
from common.scenario import Scenario


def test_dh_transform_is_rotz_transz_transx_rotx(rng: np.random.Generator) -> None:
    """Eq. 1 against the product of its four elementary transforms (1e-12)."""
    for a, alpha, d, theta in rng.uniform(-2, 2, size=(20, 4)):
        elementary = (
            transform(rot_z(theta), np.zeros(3))
            @ transform(np.eye(3), [0, 0, d])
            @ transform(np.eye(3), [a, 0, 0])
            @ transform(rot_x(alpha), np.zeros(3))
        )
        np.testing.assert_allclose(dh_transform(a, alpha, d, theta), elementary, atol=1e-12)


def test_paper_arm_keeps_its_link_lengths(rng: np.random.Generator) -> None:
    """Table 2's arm: shoulder-hand distance is d3 + d5 with the elbow straight, and the law of
    cosines otherwise, whatever the other joints (1e-12 m)."""
    d3, d5 = nao.PAPER_D3, nao.PAPER_D5
    for q in rng.uniform(-1.5, 1.5, size=(20, 5)):
        q[3] = 0.0
        assert np.linalg.norm(paper_right_arm(q)[:3, 3]) == pytest.approx(d3 + d5, abs=1e-12)
        q[3] = 1.0
        expected = np.sqrt(d3**2 + d5**2 + 2 * d3 * d5 * np.cos(1.0))
        assert np.linalg.norm(paper_right_arm(q)[:3, 3]) == pytest.approx(expected, abs=1e-12)


def _flat_sole_targets() -> list[tuple[Side, np.ndarray]]:
    """Flat soles over the walking workspace, torso frame: ±8 cm fore-aft, −1…+2 cm lateral,
    sole 0.27-0.30 m below the torso (CoM height 0.26 m, swing apex 2.5 cm)."""
    out = []
    for side, dx, dy, dz in itertools.product(
        Side,
        np.linspace(-0.08, 0.08, 5),
        np.linspace(-0.01, 0.02, 4),
        np.linspace(-0.30, -0.27, 5),
    ):
        position = np.array([dx, side.sign * (nao.HIP_OFFSET_Y + dy), dz])
        out.append((side, transform(np.eye(3), position)))
    return out


def test_leg_ik_round_trips_flat_soles_over_a_grid() -> None:
    """Every flat sole of the grid solves; FK of the solution is the target within 1e-6 m."""
    targets = _flat_sole_targets()
    for side, pose in targets:
        result = leg_fk(side, leg_ik(side, pose))
        assert np.abs(result[:3, 3] - pose[:3, 3]).max() < 1e-6
        assert np.abs(result[:3, :3] - pose[:3, :3]).max() < 1e-6
    assert len(targets) == 200


def test_leg_ik_round_trips_a_joint_space_grid() -> None:
    """Soles made by FK over a joint grid of walking postures (HipYawPitch 0 and −0.3 rad,
    sole pitched within ±0.2 rad) are solved back: FK(IK(target)) within 1e-6 m. Tilted soles
    need the 5-joint orientation family, so these targets are reachable by construction."""
    count = 0
    for side, hyp, roll, pitch, knee, tilt, ankle_roll in itertools.product(
        Side,
        (0.0, -0.3),
        (-0.1, 0.1),
        (-0.7, -0.3),
        (0.5, 1.2),
        (-0.2, 0.2),
        (-0.1, 0.1),
    ):
        ankle_pitch = -pitch - knee + tilt
        q = np.array([hyp, roll * side.sign, pitch, knee, ankle_pitch, ankle_roll * side.sign])
        pose = leg_fk(side, q)
        result = leg_fk(side, leg_ik(side, pose, hyp))
        assert np.abs(result[:3, 3] - pose[:3, 3]).max() < 1e-6
        count += 1
    assert count == 128


def test_a_sole_orientation_the_leg_cannot_take_is_refused() -> None:
    """A sole both rolled and pitched at an arbitrary place needs hip yaw: refused."""
    pose = transform(rot_x(-0.05) @ rot_y(0.1), [0.06, 0.05, -0.27])
    with pytest.raises(UnreachableError, match="hip yaw"):
        leg_ik(Side.LEFT, pose)


def test_leg_ik_with_hip_yaw_pitch_reaches_what_it_turns() -> None:
    """With HipYawPitch ≠ 0 the reachable soles are the FK images: solved back exactly."""
    for side in Side:
        q = np.array([-0.3, 0.1 * side.sign, -0.5, 1.0, -0.45, -0.08 * side.sign])
        np.testing.assert_allclose(leg_ik(side, leg_fk(side, q), q[0]), q, atol=1e-7)


def test_unreachable_targets_and_joint_limits_raise_clear_errors() -> None:
    far = transform(np.eye(3), [0.0, 0.05, -0.40])
    with pytest.raises(UnreachableError, match=r"left ankle .* mm from the hip"):
        leg_ik(Side.LEFT, far)
    wide = transform(np.eye(3), [0.0, -0.08, -0.24])  # left foot far inside: hip roll < limit
    with pytest.raises(JointLimitError, match=r"LHipRoll = .* outside \[-0.3794, 0.7905\]"):
        leg_ik(Side.LEFT, wide)


def test_legs_ik_and_stance_fk_agree_on_the_com() -> None:
    """The CoM put by legs_ik is where com_from_stance finds it from either stance foot."""
    feet = {Side.LEFT: np.array([0.05, 0.05, 0.0]), Side.RIGHT: np.array([0.0, -0.05, 0.02])}
    com = np.array([0.03, 0.01])
    q = legs_ik(com, 0.26, feet)
    found = com_from_stance(sole_pose(feet[Side.LEFT]), Side.LEFT, q[Side.LEFT])
    np.testing.assert_allclose(found, [0.03, 0.01, 0.26], atol=1e-9)


@pytest.mark.parametrize("height_m", [0.0, 0.05, 0.1])
def test_the_lift_from_the_grasp_pose_raises_the_hands_straight_up(height_m: float) -> None:
    """From grasp_pose(h) a lift of h (lifted) moves each hand h up (arm FK, 1e-9) and not
    along x or y (1e-9): the stretcher's grips are not squeezed."""
    grasp, carry = grasp_pose(height_m), lifted(grasp_pose(height_m), height_m)
    low = hand_positions({side: mirrored(grasp, side) for side in Side})
    high = hand_positions({side: mirrored(carry, side) for side in Side})
    for side in Side:
        np.testing.assert_allclose(high[side] - low[side], [0.0, 0.0, height_m], atol=1e-9)
    assert hand_positions({s: mirrored(REST, s) for s in Side})[Side.LEFT][0] < low[Side.LEFT][0]


def test_trapezoid_profile_accelerates_cruises_decelerates() -> None:
    """s(0) = 0, s(1) = 1, symmetric, constant speed in the middle third (1e-12)."""
    assert trapezoid(0.0) == 0.0 and trapezoid(1.0) == pytest.approx(1.0)
    assert trapezoid(0.5) == pytest.approx(0.5)
    speeds = np.diff([trapezoid(t) for t in np.linspace(0.3, 0.7, 9)])
    np.testing.assert_allclose(speeds, speeds[0], atol=1e-12)
    assert trapezoid(0.1) + trapezoid(0.9) == pytest.approx(1.0)


@pytest.mark.parametrize("zmp", [(0.01, 0.0), (0.05, -0.02), (-0.01, 0.03)])
def test_fsr_forces_reproduce_the_zmp(zmp: tuple[float, float]) -> None:
    """Forces from distribute_weight give back the ZMP through centre_of_pressure (1e-9 m)
    and sum to the weight."""
    feet = {Side.LEFT: np.array([0.0, 0.05]), Side.RIGHT: np.array([0.04, -0.05])}
    forces, reachable = distribute_weight(np.array(zmp), feet, 52.0)
    assert reachable
    np.testing.assert_allclose(centre_of_pressure(forces, feet), zmp, atol=1e-9)
    assert sum(f.sum() for f in forces.values()) == pytest.approx(52.0)


def test_observer_recovers_the_cart_table_state(rng: np.random.Generator) -> None:
    """From positions and the applied jerk, the observer follows Eq. 10's state (1e-9) and
    forgets a wrong start (its poles are inside the unit circle)."""
    model = CartTableModel(0.01, 0.26)
    state = rest_state(np.zeros(2))
    observer = CoMObserver(model, state + np.array([[0.01, 0.0], [0.1, 0.0], [0.0, 0.5]]))
    for k, jerk in enumerate(rng.normal(0, 3, size=(300, 2))):
        observer.predict(jerk)
        state = model.step(state, jerk)
        estimate = observer.correct(state[0])
        if k > 100:
            np.testing.assert_allclose(estimate, state, atol=1e-9)


def test_the_observers_update_is_predict_then_correct(rng: np.random.Generator) -> None:
    """update(jerk, x) is predict(jerk) then correct(x), to the bit; update(None, x) is
    correct(x) alone (the first tick)."""
    model = CartTableModel(0.01, 0.26)
    start = rng.normal(0, 0.1, size=(3, 2))
    one, two = CoMObserver(model, start), CoMObserver(model, start)
    np.testing.assert_array_equal(one.update(None, start[0] + 0.01), two.correct(start[0] + 0.01))
    for jerk, position in zip(rng.normal(0, 3, (50, 2)), rng.normal(0, 0.05, (50, 2)), strict=True):
        two.predict(jerk)
        np.testing.assert_array_equal(one.update(jerk, position), two.correct(position))


def test_the_observer_gain_places_the_poles_as_scipy_does() -> None:
    """observer_gain (Ackermann) against scipy.signal.place_poles on the dual system, and
    the error matrix's eigenvalues are the poles asked for (1e-9)."""
    from scipy.signal import place_poles

    from common.robot.body import observer_gain

    model = CartTableModel(0.01, 0.26)
    for poles in ((0.5, 0.55, 0.6), (0.85, 0.9, 0.95), (0.2, 0.25, 0.3)):
        gain = observer_gain(model.A, poles)
        c = np.array([[1.0, 0.0, 0.0]])
        expected = place_poles(model.A.T, c.T, poles).gain_matrix.T[:, 0]
        np.testing.assert_allclose(gain, expected, rtol=1e-9, atol=1e-12)
        eigenvalues = np.sort(np.linalg.eigvals(model.A - np.outer(gain, c[0])).real)
        np.testing.assert_allclose(eigenvalues, poles, atol=1e-9)


def test_the_held_load_follows_the_plan_lift_and_place(paper: Scenario) -> None:
    """Motion.load_kg from the plan's actions, replayed after the fact or live: nothing
    before the lift, `load_kg` from its end to the place, nothing after the place; half way
    up the lift, half of it (the trapezoid is symmetric)."""
    from common.clock import from_datetime
    from common.robot.motion import Motion
    from common.robot.task import task_actions

    scenario = paper
    timing = scenario.task
    motion = Motion(scenario.leader_gait, 0)
    actions = task_actions(0, timing, scenario.leader_gait, 0.3)
    for action in actions:
        motion.on_action(action, motion.seconds(from_datetime(action.execute_at)))
    at = {a.command: motion.seconds(from_datetime(a.execute_at)) for a in actions}
    assert motion.load_kg(at["grasp"]) == 0.0
    assert motion.load_kg(at["lift"] + timing.lift_s / 2) == pytest.approx(0.15)
    assert motion.load_kg(at["walk"]) == pytest.approx(0.3)
    assert motion.load_kg(at["place"] - 0.01) == pytest.approx(0.3)
    assert motion.load_kg(at["place"] + timing.place_s) == pytest.approx(0.0)


def test_a_robot_has_walked_from_its_walks_final_stand_on(paper: Scenario) -> None:
    """Motion.walked (what Eq. 13's standing share keys on, docs/decisions/0020): never
    before the walk's action, nor through the walk, nor with no walk scheduled; from the
    final stand's start (the walk's action plus the gait's `walk_end_s`) on."""
    from common.clock import from_datetime
    from common.robot.motion import Motion
    from common.robot.task import task_actions

    motion = Motion(paper.leader_gait, 0)
    assert not motion.walked(0.0) and motion.standing(0.0)  # no walk scheduled yet
    actions = task_actions(0, paper.task, paper.leader_gait, 0.3)
    motion.schedule(actions)
    walk = next(a for a in actions if a.command == "walk")
    start = motion.seconds(from_datetime(walk.execute_at))
    end = start + paper.leader_gait.walk_end_s
    assert motion.standing(start - 0.01) and not motion.walked(start - 0.01)
    assert not motion.walked(start + 0.01) and not motion.walked(end - 0.01)
    assert motion.walked(end + 0.01) and motion.standing(end + 0.01)
