"""The robots' bottom cameras in the MuJoCo world (`[world] camera_hz`): frames at the rate, of
the state the tick's sensors read, sent on `<robot>/camera` after the sensors, drawn into the
recording; refused by the worlds that have none."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import msgspec
import mujoco
import numpy as np
import pytest

from common.perception.colour import ColourDetector
from common.protocol.codec import Header
from common.protocol.keys import RunKeys
from common.protocol.messages import CameraFrame
from common.robot.camera import RENDER_SIZE_PX, bottom_camera_intrinsics, optical_in_torso
from common.scenario import Scenario, load_scenario
from common.transport.local import LocalBus
from common.viz.recorder import RunRecorder
from deploy.offline import unplayed
from simhost.camera_log import CameraLog
from simhost.lipm_world import refusals
from simhost.lockstep import LockstepLoop, LockstepOptions
from simhost.perception.scene import handles_of
from simhost.physics.world import MujocoWorld
from simhost.world import Shot

from .conftest import PAPER_SCENARIO

RATE_HZ = 4.0  # every 25 ticks of the paper's 10 ms


def _with_cameras(scenario: Scenario) -> Scenario:
    return scenario.with_settings(world=msgspec.structs.replace(scenario.world, camera_hz=RATE_HZ))


@pytest.fixture(scope="module")
def world() -> Iterator[MujocoWorld]:
    """The world with cameras, its renderers closed at the end (an OpenGL context left to the
    collector is freed later in whatever thread collects it, and fails there: EGL_BAD_ACCESS
    in an unrelated test)."""
    built = MujocoWorld(_with_cameras(load_scenario(PAPER_SCENARIO)))
    yield built
    built.close()


def _stamps() -> Iterator[Header]:
    for seq in itertools.count():
        yield {"sender": "simhost", "seq": seq, "sent_ns": 0}


def test_frames_come_at_the_rate_with_their_pixels(world: MujocoWorld) -> None:
    """4 Hz at 10 ms ticks: a frame of each robot at ticks 0 and 25, none between; each is
    320×240 RGB whose bytes are its image, row by row."""
    stamps = _stamps()
    assert all(world.camera_shots(k, lambda: next(stamps)) == {} for k in range(1, 25))
    for k in (0, 25):
        shots = world.camera_shots(k, lambda: next(stamps))
        assert set(shots) == {"leader", "follower"}
        for shot in shots.values():
            frame = shot.frame
            assert (frame.tick, frame.width, frame.height) == (k, *RENDER_SIZE_PX)
            image = np.frombuffer(frame.pixels, np.uint8).reshape(frame.height, frame.width, 3)
            assert np.array_equal(image, shot.image)


def _torso_in_world(world: MujocoWorld, robot: str) -> np.ndarray:
    body = world.model.body(f"{robot}_torso").id
    pose = np.eye(4)
    pose[:3, :3] = world.data.xmat[body].reshape(3, 3)
    pose[:3, 3] = world.data.xpos[body]
    return pose


def test_each_robot_sees_its_own_grips_where_its_kinematics_put_them(world: MujocoWorld) -> None:
    """At the grasp each robot's grips stand at its image's left and right edges: the colour
    detector finds exactly two handles, one box on each edge, and each of the robot's handle
    sites, projected through the camera pose of the robot's own head kinematics (its torso's
    pose and head angles, not MuJoCo's camera), lies beyond that edge (u < 0, u > 320) at a
    row inside that box."""
    stamps = _stamps()
    shots = world.camera_shots(0, lambda: next(stamps))
    mujoco.mj_kinematics(world.model, world.data)
    intrinsics = bottom_camera_intrinsics(*RENDER_SIZE_PX)
    for robot, shot in shots.items():
        found = sorted(ColourDetector().detect(shot.image), key=lambda d: d.box_px[0])
        assert len(found) == 2
        assert found[0].box_px[0] == 0.0 and found[1].box_px[2] == RENDER_SIZE_PX[0]
        head = [
            world.data.qpos[world.model.joint(f"{robot}_{j}").qposadr[0]]
            for j in ("HeadYaw", "HeadPitch")
        ]
        optical = _torso_in_world(world, robot) @ optical_in_torso(*head)
        to_optical = np.linalg.inv(optical)
        left, right = (world.data.site_xpos[world.model.site(h).id] for h in handles_of(robot))
        for site, detection, beyond in ((left, found[0], -1), (right, found[1], 1)):
            u, v = intrinsics.project(to_optical[:3, :3] @ site + to_optical[:3, 3])
            edge = 0.0 if beyond < 0 else RENDER_SIZE_PX[0]
            assert (u - edge) * beyond > 0, (robot, u)
            assert detection.box_px[1] <= v <= detection.box_px[3], (robot, v)


def test_the_loop_sends_the_frames_after_the_sensors_and_logs_them(
    world: MujocoWorld, tmp_path: Path
) -> None:
    """Tick 0 through the lockstep loop on the in-process bus: each robot's frame arrives on
    its own camera key (decoded as CameraFrame), the sinks get both, the recording gets both
    frames; tick 1 sends none."""
    bus = LocalBus()
    keys = RunKeys("cameras")
    robot_side = bus.session()
    inboxes = {r: robot_side.inbox(keys.camera(r), CameraFrame) for r in ("leader", "follower")}
    loop = LockstepLoop(world, bus.session(), LockstepOptions("cameras"), [])
    sunk: list[tuple[str, Shot]] = []
    recorder = RunRecorder("cameras", "simhost", "save", tmp_path, world.ts_s)
    log = CameraLog(recorder)
    loop.frame_sinks += [lambda robot, shot: sunk.append((robot, shot)), log]
    loop._sense(0)
    loop._sense(1)
    recorder.close()
    for robot, inbox in inboxes.items():
        (frame,) = inbox.take_all()
        assert frame == dict(sunk)[robot].frame and frame.tick == 0
    assert sorted(r for r, _ in sunk) == ["follower", "leader"]
    assert log.frames == 2 and (tmp_path / "simhost.rrd").stat().st_size > 10_000


def test_worlds_without_cameras_refuse_or_name_the_field(paper: Scenario) -> None:
    """The LIPM world refuses `world.camera_hz`; offline names it as not played; 0 is the
    default and neither refuses nor names it."""
    assert not any("camera_hz" in r for r in refusals(paper))
    assert not any("camera_hz" in field for field in unplayed(paper))
    cameras = _with_cameras(paper)
    assert any(r.startswith("world.camera_hz") for r in refusals(cameras))
    assert unplayed(cameras) == ["world.camera_hz = 4.0"]
