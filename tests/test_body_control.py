"""One robot tick: IK failures hold the last targets and are reported, not raised."""

from __future__ import annotations

import numpy as np

from common.clock import SIM_EPOCH, from_datetime
from common.control.controller import ControlOutput
from common.control.gains import improved_gains
from common.control.leader import LeaderController
from common.control.lipm import rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.protocol.messages import Sensors
from common.robot.body_control import BodyControl
from common.robot.motion import Motion
from common.robot.nao import Side
from common.scenario import Scenario


def _body(paper: Scenario) -> BodyControl:
    model = paper.model
    gains = improved_gains(model, paper.controller.weights, 20)
    track = ReferenceTrack(np.zeros((10, 2)), 20)
    controller = LeaderController(model, gains, track, LoopMode.CLOSED, rest_state(np.zeros(2)))
    motion = Motion(paper.leader_gait, from_datetime(SIM_EPOCH))
    return BodyControl(model, motion, controller, np.zeros(2))


def _output(com_x: float) -> ControlOutput:
    state = rest_state(np.array([com_x, 0.0]))
    return ControlOutput(np.zeros(2), np.zeros(2), np.zeros(2), state)


def _standing_on(stance: Side, angles: list[float], tick: int) -> Sensors:
    """Sensors of tick `tick`: these joint angles, the weight on the `stance` sole, level."""
    loaded, unloaded = (10.0, 10.0, 10.0, 10.0), (0.0, 0.0, 0.0, 0.0)
    return Sensors(
        sender="test",
        seq=0,
        sent_ns=0,
        tick=tick,
        joint_angles=angles,
        fsr_left=loaded if stance is Side.LEFT else unloaded,
        fsr_right=loaded if stance is Side.RIGHT else unloaded,
        gyro=(0.0, 0.0, 0.0),
        accelerometer=(0.0, 0.0, 9.81),
        torso_angle=(0.0, 0.0),
        sim_ns=0,
        fsr_tick=tick,
    )


def _sensed(body: BodyControl, sensors: Sensors) -> None:
    """What `measure` leaves for the tick's control: the sensors and their pose."""
    body._sensors = sensors
    body.measured.set(sensors.joint_angles)


def test_unreachable_com_target_holds_the_last_targets(paper: Scenario) -> None:
    """A CoM target the legs cannot reach: the last joint targets are sent again and the
    reason is kept for the process, which stops the robot (never a crash mid-walk)."""
    body = _body(paper)
    reachable = body.command(0, _output(0.0))
    assert body.ik_failure is None and len(reachable) == 22
    held = body.command(1, _output(0.5))  # half a metre ahead of both feet
    assert held == reachable
    assert body.ik_failure is not None
    assert "mm from the hip" in body.ik_failure or "outside" in body.ik_failure


def test_the_swing_foot_rides_the_stance_legs_measured_sag(paper: Scenario) -> None:
    """Sensors whose left knee is 0.05 rad more bent than the last targets (the servo giving
    under the body): the left sole sits higher in the torso frame, and the swing foot's
    correction settles (low-pass) on exactly that offset — FK of the measured less FK of the
    commanded leg — and is zero with the compensation off."""
    from common.robot.kinematics import leg_fk
    from common.robot.nao import LEG_JOINTS
    from common.robot.stabiliser import Stabiliser, StabiliserConfig

    body = _body(paper)
    targets = body.command(0, _output(0.0))
    knee = list(LEG_JOINTS).index("KneePitch")  # the left leg leads JOINT_ORDER
    measured = list(targets)
    measured[knee] += 0.05
    _sensed(body, _standing_on(Side.LEFT, measured, 0))
    assert np.allclose(body._stance_error(Side.LEFT), 0.0)  # no stabiliser: nothing
    body.stabiliser = Stabiliser(StabiliserConfig(swing_sag_compensation=1.0), paper.model.ts_s)
    for _ in range(200):
        sag = body._stance_error(Side.LEFT)
    expected = leg_fk(Side.LEFT, measured[:6])[:3, 3] - leg_fk(Side.LEFT, targets[:6])[:3, 3]
    assert expected[2] > 0.001  # a more bent knee lifts the sole towards the torso
    assert np.allclose(sag, expected, atol=1e-9)


def test_the_ik_aims_command_lead_s_ahead_on_the_plan(paper: Scenario) -> None:
    """command_lead_s = 20 ms: the IK's CoM target is the planned state two ticks further on
    with this tick's jerk held (the cart-table's own step twice, exact); 0: the plan's."""
    from common.robot.stabiliser import Stabiliser, StabiliserConfig

    body = _body(paper)
    state = rest_state(np.array([0.01, 0.0]))
    state[1] = [0.1, 0.0]  # moving forward at 0.1 m/s
    jerk = np.array([0.5, 0.0])
    planned = state.copy()
    rows = planned.tolist()
    assert np.array_equal(body._led(rows, 0.5, 0.0), planned)
    body.stabiliser = Stabiliser(StabiliserConfig(command_lead_s=0.02), paper.model.ts_s)
    expected = paper.model.step(paper.model.step(planned, jerk), jerk)
    np.testing.assert_array_equal(body._led(rows, 0.5, 0.0), expected)
    assert expected[0, 0] > planned[0, 0] + 0.0019  # two ticks at 0.1 m/s ahead


def right_hip_roll_off(
    body: BodyControl, k: int, ts: float
) -> tuple[np.ndarray, dict[float, tuple[np.ndarray, dict[Side, np.ndarray], object]]]:
    """Right stance at tick k: targets sent, then sensors whose right HipRoll is 0.02 rad off
    them; the stance sole's error by FK (measured less commanded leg, torso frame) and the
    IK's aims (CoM, feet) once the error's low-pass settled, with `lateral_lag_feedback` 0
    and 0.5 (`swing_sag_compensation` 1)."""
    from common.robot.body import split_joints
    from common.robot.kinematics import leg_fk
    from common.robot.nao import JOINT_ORDER
    from common.robot.stabiliser import Stabiliser, StabiliserConfig

    output = _output(float(body.motion.feet((k + 1) * ts)[Side.RIGHT][0]))
    targets = body.command(k, output)
    assert body.ik_failure is None
    measured = list(targets)
    measured[JOINT_ORDER.index("RHipRoll")] += 0.02
    _sensed(body, _standing_on(Side.RIGHT, measured, k))
    error = (
        leg_fk(Side.RIGHT, split_joints(measured)["right_leg"])[:3, 3]
        - leg_fk(Side.RIGHT, split_joints(targets)["right_leg"])[:3, 3]
    )
    aims = {}
    for share in (0.0, 0.5):
        config = StabiliserConfig(swing_sag_compensation=1.0, lateral_lag_feedback=share)
        body.stabiliser = Stabiliser(config, ts)
        for _ in range(200):  # the error's low-pass settles
            aims[share] = body.ik_targets(k, output)
    return error, aims


def test_in_single_support_the_com_moves_laterally_against_the_stance_legs_error(
    paper: Scenario,
) -> None:
    """Mid single support (right stance), sensors whose right HipRoll is 0.02 rad off the last
    targets: with `lateral_lag_feedback` = 0.5 the IK's CoM target is the one without it less
    half the settled lateral error — FK of the measured less FK of the commanded right leg —
    and nothing else moves (1e-9 m); the swing foot rides the whole error either way."""
    body = _body(paper)
    body.motion.walk_start_s = 0.0  # walking from t = 0
    ts = paper.model.ts_s
    k = next(k for k in range(2000) if body.motion.support((k + 1) * ts) == "right")
    k += 20  # well inside the single support
    error, aims = right_hip_roll_off(body, k, ts)
    assert abs(error[1]) > 0.003
    (com_off, feet_off, _), (com_on, feet_on, _) = aims[0.0], aims[0.5]
    np.testing.assert_allclose(com_on - com_off, [0.0, -0.5 * error[1]], atol=1e-9)
    for side in Side:
        np.testing.assert_allclose(feet_on[side], feet_off[side], atol=1e-9)
    planned_swing = body.motion.feet((k + 1) * ts)[Side.LEFT]
    np.testing.assert_allclose(feet_on[Side.LEFT] - planned_swing, error, atol=1e-9)
