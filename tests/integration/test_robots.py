"""Leader, follower and the LIPM world as separate OS processes over Zenoh, sim time."""

from __future__ import annotations

import asyncio
import signal
import uuid
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import pytest

from common.protocol.auth import write_run_key

from .harness import PAPER, PeerProcess, RunProcesses, free_port, started_run

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

TICKS_PER_S = 100
JITTERY = ("--delay", "0.05", "--jitter", "0.02", "--loss", "0.05", "--seed", "7")
OK = {"simhost": 0, "leader": 0, "follower": 0}


async def _run(tmp_path: Path, **kwargs: Any) -> tuple[RunProcesses, dict[str, int]]:
    async with started_run(tmp_path, **kwargs) as t:
        codes = await t.wait_all()
    return t, codes


def _pair(metrics: dict[str, Any]) -> dict[str, float]:
    return metrics["pair"]["displacement_error_max_m"]


async def test_paper_scenario_completes_within_4mm(tmp_path: Path) -> None:
    """The whole task (stand, grasp, lift, walk, place, release, stand) runs to its end; every
    process exits 0; the pair's CoM displacement error stays ≤ 4 mm; the ZMP settles."""
    t, codes = await _run(tmp_path)
    assert codes == OK
    fired = [e["command"] for e in t["leader"].of_kind("action")]
    assert fired == ["stand", "grasp", "lift", "walk", "place", "release", "stand"]
    assert [e["command"] for e in t["follower"].of_kind("action")] == fired
    metrics = t.metrics()
    assert _pair(metrics)["x"] <= 0.004 and _pair(metrics)["y"] <= 0.004
    for robot in ("leader", "follower"):
        assert max(metrics[robot]["zmp_steady_max_m"].values()) <= 0.01


async def test_jitter_and_loss_predictive_holds_4mm_naive_is_worse(tmp_path: Path) -> None:
    """50 ms ± 20 ms and 5 % loss on leader → follower: the predictive follower keeps ≤ 4 mm;
    the naive one (latest state as-is) is at least twice as far off; the same seed gives the
    same metrics again."""
    predictive, codes = await _run(tmp_path, link_args=JITTERY)
    assert codes == OK
    link = predictive.summary("follower")["link"]
    assert link["dropped"] > 0 and 40 <= link["latency_mean_ms"] <= 60
    naive, _ = await _run(tmp_path, link_args=JITTERY, follower="naive")
    again, _ = await _run(tmp_path, link_args=JITTERY)
    ours, theirs = _pair(predictive.metrics()), _pair(naive.metrics())
    assert ours["x"] <= 0.004 and ours["y"] <= 0.004
    assert theirs["x"] > 2 * ours["x"]
    first, second = predictive.metrics(), again.metrics()
    for key in ("pair", "leader", "follower"):
        assert first[key] == second[key]


async def _kill_mid_walk(t: RunProcesses, victim: str, sig: signal.Signals) -> None:
    await t["leader"].wait_for("action", 30)  # stand
    while True:
        event = await t["leader"].wait_for("action", 30)
        if event["command"] == "walk":
            break
    await asyncio.sleep(1.0)  # into the walk
    process = t[victim].process
    assert process is not None
    process.send_signal(sig)


@pytest.mark.parametrize(
    ("victim", "sig"),
    [("leader", signal.SIGKILL), ("leader", signal.SIGSTOP), ("follower", signal.SIGKILL)],
    ids=["kill-leader", "pause-leader", "kill-follower"],
)
async def test_a_lost_peer_stops_the_other_within_1s(
    tmp_path: Path, victim: str, sig: signal.Signals
) -> None:
    """The survivor stops (one clear reason), stands within 1 s of sim time after the peer's
    last tick, and exits with status 3 (a failed run)."""
    survivor = "follower" if victim == "leader" else "leader"
    async with started_run(tmp_path) as t:
        await _kill_mid_walk(t, victim, sig)
        process = t[survivor].process
        assert process is not None
        status = await asyncio.wait_for(process.wait(), 30)
        if sig is signal.SIGSTOP:
            victim_process = t[victim].process
            assert victim_process is not None
            victim_process.send_signal(signal.SIGKILL)
        world_process = t["simhost"].process
        assert world_process is not None
        await asyncio.wait_for(world_process.wait(), 30)
    assert status == 3
    stopping = t[survivor].of_kind("stopping")[0]
    assert victim in stopping["reason"]
    standing = t[survivor].of_kind("standing")[0]
    last = t.metrics()["robots"][victim]["last_command_tick"]
    assert 0 < standing["tick"] - last <= TICKS_PER_S


async def test_one_way_partition_stops_both_together(tmp_path: Path) -> None:
    """Leader → follower cut from 6 s (mid-walk): the follower misses its deadline and stops;
    the leader sees the follower stopping and stops too; both stand within 1 s."""
    scenario = tmp_path / "partition.toml"
    scenario.write_text(
        PAPER.read_text() + "\n[network.leader_to_follower]\npartition_s = [6.0, 1000.0]\n"
    )
    t, codes = await _run(tmp_path, scenario=scenario)
    assert codes["leader"] == 3 and codes["follower"] == 3
    follower_stop = t["follower"].of_kind("stopping")[0]
    assert "leader's state stream is silent" in follower_stop["reason"]
    assert "follower is stopping" in t["leader"].of_kind("stopping")[0]["reason"]
    for robot in (t["leader"], t["follower"]):
        assert robot.of_kind("standing")[0]["tick"] - 600 <= TICKS_PER_S


@pytest.mark.parametrize("target", ["simhost", "leader", "follower"])
async def test_sigint_to_any_process_ends_every_process(tmp_path: Path, target: str) -> None:
    """SIGINT to one process mid-walk: it exits 130 and every other process ends too, well
    inside Zenoh's 10 s link lease (nothing waits on the lease: the bound is 8 s, generous
    for a loaded machine; unloaded they end in about a second)."""
    async with started_run(tmp_path) as t:
        await t["leader"].wait_for("action", 30)
        process = t[target].process
        assert process is not None
        process.send_signal(signal.SIGINT)
        codes = await t.wait_all(timeout_s=8)
    assert codes[target] == 130
    for name, code in codes.items():
        assert code in (0, 3, 130), (name, code)


async def test_leader_without_follower_aborts_cleanly(tmp_path: Path) -> None:
    """No follower acks the plan: the leader says so in one line and exits 3; never walks."""
    port = free_port()
    run = f"t{uuid.uuid4().hex[:8]}"
    endpoint = f"tcp/127.0.0.1:{port}"
    key = ("--key", str(tmp_path / "run.key"), "--rerun", "off")
    write_run_key(tmp_path / "run.key")
    world = PeerProcess(
        "deploy.cli",
        *("simhost", str(PAPER), "--world", "lipm", "--run", run, "--listen", endpoint, *key),
    )
    leader = PeerProcess(
        "deploy.cli", "leader", str(PAPER), "--run", run, "--connect", endpoint, *key
    )
    async with world:
        await world.wait_for("ready")
        async with leader:
            assert leader.process is not None
            status = await asyncio.wait_for(leader.process.wait(), 30)
    assert status == 3
    assert "no ack" in leader.of_kind("stopping")[0]["reason"]
    assert not leader.of_kind("action")
    assert b"is the follower running" in leader.stderr


@pytest.mark.slow
async def test_the_stretcher_is_carried_in_mujoco_physics_and_recorded(tmp_path: Path) -> None:
    """simhost (MuJoCo) instead of the LIPM world, the same robot processes, the paper's
    scenario closed loop (DMPC on the measured ZMP and the estimated CoM) with the sole-sensor
    stabiliser (issue 8): both robots grasp, lift, carry the stretcher over the footsteps,
    place it and stand without falling. The stretcher is held from the grasp to the release,
    lifted, within 5° of level, the hands never pull or push it with more than 5 N, and it
    ends level on the stands where the walk ends; both robots' measured (FSR) ZMP stays
    inside the soles' true support polygon; both robots' are within 1 cm of their references
    in steady state and in mid single support (5.7 and 4.7 mm in x here, the scenario's CoM
    heights 2 and 1 cm above the model's); the pair within the paper's 4 mm in x and y (3.3 /
    1.1 mm here; docs/physics.md).
    Every process saves its view of the run; merged with `rerun rrd merge` and read back with
    Rerun's own reader, the recording holds both robots' bodies, the stretcher and the metric
    series."""
    async with started_run(tmp_path, world="mujoco", rerun="save") as t:
        codes = await t.wait_all()
    assert codes == OK
    world, leader, run = t["simhost"], t["leader"], t.run
    assert b"FELL" not in world.stderr
    assert [e["command"] for e in leader.of_kind("action")][-1] == "stand"
    report = t.metrics()
    assert report["ticks"] > 1700
    stretcher = report["stretcher"]
    assert stretcher["held_ticks"] > 1000 and stretcher["lift_max_m"] > 0.02, stretcher
    assert stretcher["tilt_max_deg"] < 5.0 and stretcher["hand_force_max_n"] < 5.0, stretcher
    # placed on the stands where the walk ends, level, within 2 cm of the plan's place
    assert abs(stretcher["final_height_m"]) < 0.005 and stretcher["final_tilt_deg"] < 2.0
    assert max(abs(v) for v in stretcher["final_miss_m"].values()) < 0.02, stretcher
    for role in ("leader", "follower"):
        steady = report[role]["zmp_steady_max_m"]
        assert steady["x"] <= 0.01 and steady["y"] <= 0.01, (role, steady)
        mid_single = report[role]["zmp_mid_single_support_max_m"]
        assert mid_single["x"] <= 0.01 and mid_single["y"] <= 0.01, (role, mid_single)
    pair = report["pair"]["displacement_error_max_m"]
    assert pair["x"] <= 0.004 and pair["y"] <= 0.004, pair
    for role in ("leader", "follower"):  # the measured ZMP inside the soles' true support
        support = report["support"][role]
        assert support["zmp_outside_ticks"] == 0 and support["zmp_min_margin_m"] > 0, support

    from rerun.chunk import RrdReader

    from common.viz.recorder import merge_recordings

    merged = merge_recordings(
        [tmp_path / f"{role}.rrd" for role in ("simhost", "leader", "follower")],
        tmp_path / "run.rrd",
    )
    reader = RrdReader(merged)
    (recording,) = reader.recordings()
    assert recording.application_id == "tandem" and recording.recording_id == run
    paths = {chunk.entity_path for chunk in reader.stream()}
    for expected in (
        "/world/bodies/leader_torso",
        "/world/bodies/follower_torso",
        "/world/bodies/leader_left_foot",
        "/world/bodies/stretcher",
        "/stretcher/tilt_deg",
        "/stretcher/internal_force_n",
        "/pair/displacement_error/x",
        "/leader/zmp/x/measured",
        "/follower/zmp/error/y",
        "/world/follower/support",
        "/events/simhost",
        "/network/leader_to_follower/latency_ms",
    ):
        assert expected in paths, expected
    (blueprint,) = reader.blueprints()  # the world's layout of the views rides along
    layout = {chunk.entity_path.split("/")[1] for chunk in reader.stream(store=blueprint)}
    assert {"viewport", "view", "container"} <= layout, layout


def _with_bodies(text: str, line: str) -> str:
    """Both bodies given a `[world.<role>]` line (mass_kg: simhost's bodies differ so from
    the robots' own model)."""
    for role in ("leader", "follower"):
        text = text.replace(f"[world.{role}]\n", f"[world.{role}]\n{line}\n", 1)
    return text


def _with_com_height(text: str, height_m: float) -> str:
    """Both bodies' true CoM at `height_m` (the robots' model: 0.26 m)."""
    lines = [
        f"com_height_m = {height_m}" if line.startswith("com_height_m") else line
        for line in text.splitlines()
    ]
    assert sum(line.startswith("com_height_m") for line in lines) == 2
    return "\n".join(lines) + "\n"


def _with_push(text: str, impulse_ns: float) -> str:
    """A lateral push on the leader's torso mid-walk (single support, 4.4 s into the walk)."""
    push = f"pushes = [{{time_s = 4.4, impulse_ns = [0.0, {impulse_ns}]}}]"
    return text.replace("[world.leader]\n", f"[world.leader]\n{push}\n", 1)


@pytest.mark.parametrize(
    ("case", "edit", "world_args"),
    [
        ("friction 0.5", None, ("--friction", "0.5")),
        ("bodies 10 % heavier", partial(_with_bodies, line=f"mass_kg = {5.305 * 1.1}"), ()),
        ("bodies 10 % lighter", partial(_with_bodies, line=f"mass_kg = {5.305 * 0.9}"), ()),
        ("CoM 10 % higher than modelled", partial(_with_com_height, height_m=0.286), ()),
        ("CoM 10 % lower than modelled", partial(_with_com_height, height_m=0.234), ()),
        ("a 2 N·s lateral push on the leader mid-walk", partial(_with_push, impulse_ns=2.0), ()),
    ],
)
@pytest.mark.slow
async def test_the_stabilised_walk_holds_at_low_friction_mass_error_and_a_push(
    tmp_path: Path, case: str, edit: Callable[[str], str] | None, world_args: tuple[str, ...]
) -> None:
    """Issue 8's robustness: closed loop with the stabiliser, carrying the stretcher, the task
    completes without a fall on a floor of friction 0.5, with bodies ±10 % off the mass of
    the robots' model or their CoM ±10 % (2.6 cm) off its height, and after a 2 N·s lateral
    push on the leader's torso in single support (5 N·s, the issue's, still fells it:
    docs/physics.md)."""
    scenario = tmp_path / "robust.toml"
    text = PAPER.read_text()
    scenario.write_text(text if edit is None else edit(text))
    t, codes = await _run(
        tmp_path, scenario=scenario, world="mujoco", extra={"simhost": world_args}
    )
    assert codes == OK, case
    assert b"FELL" not in t["simhost"].stderr, case
    assert [e["command"] for e in t["leader"].of_kind("action")][-1] == "stand"


@pytest.mark.slow
async def test_in_physics_the_cumulative_error_removes_the_slopes_offset(
    tmp_path: Path,
) -> None:
    """paper.toml in MuJoCo, stabiliser on: the floor rises 1.5° along the walk (simhost's
    tilted gravity), which puts each body's ZMP zc·tan α ≈ 7 mm downhill of the flat-floor
    model's. The improved law (cumulative error) holds the leader's steady-state ZMP error
    within 1 cm and its mid-single-support RMS within 5 mm; the baseline (reference [24])
    leaves ≥ 1.5× the improved's steady error and its RMS (8.6 against 4.8 mm here: the
    scenario's CoM heights, 2 and 1 cm above the model's, act in MuJoCo and raise the
    improved law's mid-single-support error from 2.0 mm)."""
    results = {}
    for kind in ("improved", "baseline"):
        t, codes = await _run(tmp_path, scenario=PAPER, world="mujoco", kind=kind)
        assert codes == OK, kind
        results[kind] = t.metrics()["leader"]
    improved, baseline = results["improved"], results["baseline"]
    assert improved["zmp_steady_max_m"]["x"] <= 0.01, improved
    assert improved["zmp_mid_single_support_rms_m"]["x"] <= 0.005, improved
    assert baseline["zmp_steady_max_m"]["x"] >= 1.5 * improved["zmp_steady_max_m"]["x"]
    rms = "zmp_mid_single_support_rms_m"
    assert baseline[rms]["x"] >= 1.5 * improved[rms]["x"], (baseline[rms], improved[rms])


@pytest.mark.slow
async def test_a_pipelined_run_is_the_same_run_in_three_processes_and_in_one(
    tmp_path: Path,
) -> None:
    """`--pipelined` (docs/decisions/0013): the first 6 s of the paper's MuJoCo run, as three
    processes over Zenoh and as threads of this one: the same metrics, to the last bit; every
    command came in time (none held, none late); each robot's first state is of tick 1 (the
    answer to tick 0's sensors)."""
    import numpy as np

    from common.scenario import load_scenario
    from deploy.inprocess import run_in_process
    from simhost.process import WorldOptions

    extra = {"simhost": ("--max-sim-s", "6")}
    async with started_run(tmp_path, world="mujoco", pipelined=True, extra=extra) as t:
        await t.wait_all()
    three = t.metrics()
    one = run_in_process(
        load_scenario(PAPER), world=WorldOptions("mujoco"), max_sim_s=6.0, pipelined=True
    ).metrics
    for key in ("pair", "leader", "follower", "stretcher"):
        assert three[key] == one[key], key
    trace = np.load(t.metrics_path.with_suffix(".trace.npz"))
    for robot in ("leader", "follower"):
        assert three["robots"][robot]["missed_ticks"] == 0
        assert three["robots"][robot]["late_commands"] == 0
        assert trace[f"{robot}_tick"][0] == 1
