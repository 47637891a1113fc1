"""Turning: the yawed whole-body IK (one HipYawPitch, the CoM on target, the soles on their
yawed targets by the FK), the lockstep pair planner within NAO's step limits to its goals,
scenarios with headings and goals, the plan carrying both walks, and the follower's turning
reference against Eq. 17."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.clock import SIM_EPOCH, from_datetime
from common.control.formation import FormationMatrix, Pose2
from common.control.gains import gains_for
from common.control.gait import Foot, GaitPlan
from common.control.lipm import rest_state
from common.control.pair_walk import Route, lockstep_walks
from common.control.preview import LoopMode, ReferenceTrack
from common.control.step_limits import StepLimits, walk_problems
from common.errors import ScenarioError
from common.robot import whole_body
from common.robot.arm import REST, mirrored
from common.robot.model import BodyPose
from common.robot.nao import Side
from common.robot.task import walk_disagreements, walk_of
from common.scenario import Scenario, load_scenario
from common.scenario.load import stance_limits
from follower.controller import FollowerController
from tests.conftest import DEFAULT_TIMING, ROOT

STANCE_M, INSET_M = 0.07, 0.01
LEADER, FOLLOWER = Pose2(0.0, 0.0, 0.0), Pose2(1.0, 0.0, math.pi)
ARMS = {side: list(mirrored(REST, side)) for side in Side}


def _write(tmp_path, text: str):  # type: ignore[no-untyped-def]
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("yaws", [(0.3, 0.1), (-0.2, 0.15), (0.45, 0.45), (0.0, -0.25)])
def test_the_yawed_whole_body_ik_puts_com_and_soles_where_asked(
    yaws: tuple[float, float],
) -> None:
    """Soles turned (rad) in double support: by the legs' FK (MuJoCo's body model), the
    torso turned by the solve's yaw and placed on the left sole, the right sole stands at its
    target to 1e-9 m, each sole is flat and turned by its yaw to 1e-9 rad, and the
    whole-body CoM is on its target to 2 µm (the solve's 1 µm tolerance); both legs carry one
    HipYawPitch."""
    feet = {Side.LEFT: [0.01, 0.045, 0.0], Side.RIGHT: [-0.01, -0.045, 0.0]}
    target = np.array([0.004, 0.002])
    pose = BodyPose()
    turned = whole_body.TorsoYaw()
    yaw = dict(zip((Side.LEFT, Side.RIGHT), yaws, strict=True))
    legs, _ = whole_body.solve(
        pose, target, 0.26, feet, ARMS, yaws=yaw, torso_yaw=turned, iterations=20
    )
    assert legs[Side.LEFT][0] == legs[Side.RIGHT][0]
    pose.set(whole_body.joined(legs, ARMS))
    tau = turned.yaw_rad
    c, s = math.cos(tau), math.sin(tau)
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    com_world = np.array([*target, 0.26])
    torso = np.asarray(feet[Side.LEFT]) - turn @ pose.sole(Side.LEFT)[1]  # the torso placed
    assert np.allclose(turn @ pose.com() + torso, com_world, atol=2e-6)
    for side in (Side.LEFT, Side.RIGHT):
        rotation, origin = pose.sole(side)
        world = turn @ origin + torso
        assert np.allclose(world, feet[side], atol=1e-9)
        sole = turn @ rotation
        assert abs(math.atan2(sole[1, 0], sole[0, 0]) - yaw[side]) < 1e-9
        assert abs(sole[2, 2] - 1.0) < 1e-12  # flat


def _pair_routes(goal: tuple[float, float, float]) -> list[Route]:
    centre = (0.5, 0.0)
    return [Route(b, centre, goal[:2], goal[2], b) for b in (LEADER, FOLLOWER)]


@pytest.mark.slow  # over 5 s: outside the fast set
@settings(max_examples=12, deadline=None)
@given(
    goal=st.tuples(
        st.floats(0.3, 0.7), st.floats(-0.15, 0.15), st.floats(-math.pi / 4, math.pi / 4)
    ),
    alone=st.booleans(),
)
def test_lockstep_walks_keep_every_limit_and_end_at_both_goals(
    goal: tuple[float, float, float], alone: bool
) -> None:
    """Random goals for the pair's centre (within 0.2 m, ±45°) or for each robot alone
    (turning about itself): both walks have the same number of steps, every step and the
    closing step within NAO's limits (and the 0.11 m lateral reach), and each robot ends
    within 5 mm and 1° of the goal its route gives it; hypothesis prints a failing goal."""
    if alone:
        moved = np.array(goal[:2]) - (0.5, 0.0)
        routes = [
            Route(b, tuple(b.origin), tuple(b.origin + moved), goal[2], b)  # type: ignore[arg-type]
            for b in (LEADER, FOLLOWER)
        ]
    else:
        routes = _pair_routes(goal)
    walks = lockstep_walks([routes], stance_width_m=STANCE_M, zmp_inset_m=INSET_M, reach_m=0.11)
    assert len(walks[0]) == len(walks[1])
    for route, steps in zip(routes, walks, strict=True):
        gait = GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, STANCE_M, INSET_M)
        assert walk_problems(gait, StepLimits()) == []
        assert all(s.foot is not t.foot for s, t in itertools.pairwise(steps))
        feet = gait.final_feet_zmp
        end = route.frame.to_world((feet[Foot.LEFT] + feet[Foot.RIGHT]) / 2)
        assert np.linalg.norm(end - route.goal.origin) <= 0.005
        yaw = route.frame.theta_rad + gait.final_feet_yaw[Foot.LEFT]
        assert abs(math.remainder(yaw - route.goal.theta_rad, 2 * math.pi)) <= math.radians(1)


def _first_sides_in_world(scenario: Scenario) -> list[float]:
    """Each robot's first footstep's side of its start ZMP along the leader's lateral axis in
    the shared frame (> 0: the leader's left), from the footsteps' own-frame points."""
    sides = []
    for role, frame in (("leader", LEADER), ("follower", scenario.follower_pose)):
        gait = scenario.gait_of(role)
        first = gait.footsteps[0]
        lateral = np.array([first.x_m, first.y_m]) - np.asarray(gait.start_zmp_m)
        sides.append(float((frame.rotation @ lateral)[1]))
    return sides


@pytest.mark.parametrize(
    ("name", "width_m", "stands_m"),
    [
        ("carry-turn-45", 0.08, 0.08),
        ("carry-s-curve", 0.08, 0.08),
        ("carry-turn-45", 0.07, 0.08),  # no in-phase walk at 0.09 m between the ankles
        ("carry-turn-45", 0.06, 0.08),  # [gait]'s default stance
        ("carry-sideways", 0.07, 0.07),
        ("turn-90", 0.07, 0.07),  # the robots alone, each about itself: in phase too
    ],
)
def test_a_pair_walks_with_both_robots_swaying_to_one_side(
    tmp_path, name: str, width_m: float, stands_m: float
) -> None:  # type: ignore[no-untyped-def]
    """A pair planned to a goal: both robots' first footsteps land on the same side of the
    world (their sways, alternating from there, in phase: the stretcher moves sideways with
    them rather than yawing), at the scenario's stance when such a lockstep walk exists there,
    else at WIDEST_STANCE_M (ankles 0.09 m apart through a turn: a trailing foot has no room to
    lead; 0.10 m has it)."""
    text = (ROOT / "scenarios" / f"{name}.toml").read_text()
    text = re.sub(r"stance_width_m = [0-9.]+", f"stance_width_m = {width_m}", text)
    scenario = load_scenario(_write(tmp_path, text))
    leader, follower = _first_sides_in_world(scenario)
    assert abs(leader) > 0.01 and abs(follower) > 0.01
    assert leader * follower > 0
    for gait in (scenario.leader_gait, scenario.follower_gait):
        assert gait.stance_width_m == pytest.approx(stands_m, abs=1e-9)
    assert len(scenario.leader_gait.footsteps) <= 44


def test_a_pair_with_no_in_phase_walk_keeps_the_mirrored_one(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Where no stance up to WIDEST_STANCE_M gives an in-phase walk the mirrored walk at the
    scenario's own stance is kept, not refused."""
    text = (ROOT / "scenarios" / "carry-turn-45.toml").read_text()
    text = re.sub(r"stance_width_m = [0-9.]+", "stance_width_m = 0.07", text)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("common.scenario.load.WIDEST_STANCE_M", 0.07)
        scenario = load_scenario(_write(tmp_path, text))
    leader, follower = _first_sides_in_world(scenario)
    assert leader * follower < 0
    assert scenario.leader_gait.stance_width_m == 0.07


@pytest.mark.parametrize(
    ("goal", "together"),
    [((0.9, 0.0, 0.0), True), ((0.8, 0.05, 0.0), True), ((0.6, 0.0, 0.5), False)],
)
def test_a_pair_sways_in_phase_when_it_can(
    goal: tuple[float, float, float], together: bool
) -> None:
    """With `sway_together` (the default), facing robots walking ahead lead with opposite
    feet, so that every landing's ZMP target is on the same side of the shared frame for both
    (the stretcher is carried, not swung: as Eq. 17's mirrored footsteps); a turn about the
    pair's centre walks each robot sideways to its own right, which only the same own foot
    leads: kept (the fallback). Without `sway_together` the fewest steps win."""
    routes = _pair_routes(goal)
    walks = lockstep_walks([routes], stance_width_m=STANCE_M, zmp_inset_m=INSET_M, reach_m=0.11)
    leader, follower = walks
    sides = [
        np.sign(LEADER.to_world(a.point)[1] - LEADER.to_world(np.zeros(2))[1])
        * np.sign(FOLLOWER.to_world(b.point)[1] - FOLLOWER.to_world(np.zeros(2))[1])
        for a, b in zip(leader[:-1], follower[:-1], strict=True)
        if abs(a.point[1]) > 0.02  # a landing off the walk's centre line
    ]
    assert sides and all(side == (1 if together else -1) for side in sides)
    fewest = lockstep_walks(
        [routes], stance_width_m=STANCE_M, zmp_inset_m=INSET_M, reach_m=0.11, sway_together=False
    )
    assert len(fewest[0]) <= len(leader)


def test_scenarios_take_headings_and_goals(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """[x, y, heading_deg] footsteps turn the feet; the two-number form is heading 0; a goal
    plans both walks; footsteps and a goal together, a foot on the wrong side, a turning
    walk beyond the step limits and robots turning each about itself while they carry are
    refused naming the field."""
    text = (
        '[gait]\nstance_width_m = 0.07\npivot = "self"\n'
        "footsteps_m = [[0.02, 0.045, 5.0], [0.02, -0.045, 5.0], [0.02, 0.045]]\n"
    )
    with pytest.raises(ScenarioError, match=r'gait\.pivot: "self" turns each robot'):
        load_scenario(_write(tmp_path, text))  # carrying the stretcher: it cannot turn so
    text += "[task]\ncarry = false\n"
    scenario = load_scenario(_write(tmp_path, text))
    headings = [s.heading_rad for s in scenario.leader_gait.given_footsteps]
    assert headings == [math.radians(5.0), math.radians(5.0), 0.0]
    goal = load_scenario(_write(tmp_path, "[gait]\nstance_width_m = 0.07\ngoal = [0.6, 0, 30]\n"))
    assert len(goal.leader_gait.footsteps) == len(goal.follower_gait.footsteps)
    for bad, match in (
        ("footsteps_m = [[0.06, 0.03]]\ngoal = [0.6, 0, 0]", "not both"),
        ("footsteps_m = [[0.06, -0.03, 5.0]]", r"footsteps_m\[0\]: the left foot"),
        ("footsteps_m = [[0.06, 0.05, 60.0]]", "breaks NAO's step limits"),
        ("waypoints = [[0.5, 0, 0]]", "waypoints"),
    ):
        with pytest.raises(ScenarioError, match=match):
            load_scenario(_write(tmp_path, f"[gait]\nstance_width_m = 0.07\n{bad}\n"))


@pytest.mark.parametrize("goal", [(0.95, 0.0, 0.0), (0.8, 0.1, 20.0)])
def test_a_goal_walk_stands_as_wide_as_its_stance(tmp_path, goal) -> None:  # type: ignore[no-untyped-def]
    """A goal with `[gait]`'s default stance (the paper's ankles 0.08 m apart, narrower than
    NAO's 0.088 m minimum) is planned at that stance, as footsteps are: every step keeps the
    limits with the minimum relaxed to 0.08 m, no step narrower, and the stretcher's centre
    ends at the goal (each robot's last stance midway between its feet, within 5 mm)."""
    text = f"[gait]\ngoal = [{goal[0]}, {goal[1]}, {goal[2]}]\n"
    scenario = load_scenario(_write(tmp_path, text))
    limits = StepLimits(min_separation_m=0.08)
    assert stance_limits(scenario.settings.gait) == limits
    for walk in (scenario.leader_gait, scenario.follower_gait):
        assert walk_problems(walk, limits) == []
    leader = np.mean([s.point for s in scenario.leader_gait.footsteps[-2:]], axis=0)
    follower = np.mean([s.point for s in scenario.follower_gait.footsteps[-2:]], axis=0)
    centre = 0.5 * (leader + np.asarray(scenario.follower_pose.to_world(follower)))
    assert np.linalg.norm(centre - goal[:2]) <= 0.005


def test_the_plan_carries_both_walks_and_the_follower_checks_them() -> None:
    """The walk action carries both robots' footsteps; built back they are the scenario's
    walks; a plan whose follower footstep differs is refused naming the step."""
    scenario = load_scenario(ROOT / "scenarios" / "carry-turn-45.toml")
    actions = scenario.task_actions(from_datetime(SIM_EPOCH))
    walks = {"leader": scenario.leader_gait, "follower": scenario.follower_gait}
    assert walk_disagreements(actions, walks) == []
    for role, gait in walks.items():
        rebuilt = walk_of(actions, role, gait)
        assert rebuilt.footsteps == gait.footsteps
    walk = next(a for a in actions if a.command == "walk")
    steps = list(walk.walks["follower"])
    steps[3] = type(steps[3])(steps[3].foot, steps[3].x_m + 0.01, steps[3].y_m, 0.0)
    moved = type(walk)(
        command="walk",
        execute_at=walk.execute_at,
        params=walk.params,
        walks={"leader": walk.walks["leader"], "follower": steps},
    )
    problems = walk_disagreements([moved], walks)
    assert len(problems) == 1 and "follower's footstep 3" in problems[0]


def test_the_turning_reference_is_eq_17_for_a_straight_mirror(paper: Scenario) -> None:
    """Given its own plan as the straight mirror of the leader's (Eq. 17 on the plan) and a
    heading of 0, the turning follower's reference and preview equal Eq. 17 on the leader's
    actual ZMP to 1e-12 m, filters on (an independent derivation of the same law)."""
    model = paper.model
    n = paper.controller.preview_steps(model.ts_s)
    gains = gains_for("improved", model, paper.controller.weights, n)
    times = np.arange(1200) * model.ts_s
    leader = paper.leader_gait.zmp_reference(times)
    formation = FormationMatrix(1.0, 0.0)
    own = paper.follower_pose.to_local(leader + formation.position_offset_m)

    def make(turning: bool) -> FollowerController:
        return FollowerController(
            model,
            gains,
            ReferenceTrack(leader, n),
            paper.follower_pose,
            formation,
            LoopMode.OPEN,
            rest_state(own[0]),
            0.5,
            1.0,
            3.0,
            own_plan=ReferenceTrack(own, n) if turning else None,
            leader_heading_rad=np.zeros(len(times)) if turning else None,
        )

    straight, turning = make(False), make(True)
    rng = np.random.default_rng(3)
    from common.control.controller import LeaderSample

    for k in range(0, 1100, 7):
        sample = LeaderSample(k, leader[k] + rng.normal(0, 0.005, 2))
        assert np.allclose(
            straight.reference_now(k, sample), turning.reference_now(k, sample), atol=1e-12
        )
        a, b = straight.step(k, sample), turning.step(k, sample)
        assert np.allclose(a.jerk, b.jerk, atol=1e-9)


@pytest.mark.slow  # over 5 s: outside the fast set
def test_the_lipm_world_turns_in_place_to_its_goal() -> None:
    """turn-90 in the LIPM world (world and robots as threads): no stop, each robot within
    2 cm and 3° of its walk's end by the world's truth, the pair within 2 mm of the two
    plans' formation."""
    from deploy.inprocess import run_in_process
    from simhost.process import WorldOptions

    scenario = load_scenario(ROOT / "scenarios" / "turn-90.toml")
    result = run_in_process(scenario, world=WorldOptions("lipm", grasp=False))
    metrics = result.metrics
    for role in ("leader", "follower"):
        goal = metrics["goal"][role]
        assert goal["position_error_m"] <= 0.02 and abs(goal["heading_error_deg"]) <= 3.0
    pair = metrics["pair"]["displacement_error_max_m"]
    assert max(pair["x"], pair["y"]) <= 0.002


# What the MuJoCo runs reach (docs/physics.md, Limits), each bound the reached value plus
# about 15 %: pair x / y, then the worse robot's mid-single-support ZMP x / y. turn-90: 2.7 /
# 1.1 and 6.4 / 6.0 mm; carry-turn-45: 2.6 / 2.4 and 3.8 / 5.1; carry-s-curve: 2.6 / 1.4 and
# 3.3 / 5.0.
MUJOCO_TURNS = [
    ("turn-90.toml", (0.0031, 0.0013), (0.0074, 0.0069)),
    ("carry-turn-45.toml", (0.0030, 0.0028), (0.0044, 0.0059)),
    ("carry-s-curve.toml", (0.0030, 0.0016), (0.0039, 0.0058)),
]


@pytest.mark.slow  # a MuJoCo run: 8–30 s
@pytest.mark.parametrize(("name", "pair_max_m", "zmp_max_m"), MUJOCO_TURNS)
def test_the_mujoco_world_turns_to_its_goal(
    name: str, pair_max_m: tuple[float, float], zmp_max_m: tuple[float, float]
) -> None:
    """A turning walk in MuJoCo (world and robots as threads, the three-process run tick for
    tick): no stop or fall, each robot within 2 cm and 3° of its walk's end by the world's
    truth, the ZMP in mid single support within the issue's 1 cm, and the pair's and the ZMP's
    worst errors within what the turn reaches (MUJOCO_TURNS)."""
    from deploy.inprocess import run_in_process
    from simhost.process import WorldOptions

    result = run_in_process(load_scenario(ROOT / "scenarios" / name), world=WorldOptions("mujoco"))
    metrics = result.metrics
    assert result.status == {"follower": 0, "leader": 0}
    for role in ("leader", "follower"):
        goal = metrics["goal"][role]
        assert goal["position_error_m"] <= 0.02 and abs(goal["heading_error_deg"]) <= 3.0
        assert metrics["robots"][role]["fell_at_tick"] is None
        zmp = metrics[role]["zmp_mid_single_support_max_m"]
        assert max(zmp["x"], zmp["y"]) <= 0.01
        assert zmp["x"] <= zmp_max_m[0] and zmp["y"] <= zmp_max_m[1], (role, zmp)
    pair = metrics["pair"]["displacement_error_max_m"]
    assert pair["x"] <= pair_max_m[0] and pair["y"] <= pair_max_m[1], pair
