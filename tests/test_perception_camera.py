"""NAO's bottom camera: its facts, the pinhole intrinsics, and its pose from the head angles
against MuJoCo's camera in the generated world."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from common.robot import nao
from common.robot.body_mjcf import camera_name
from common.robot.camera import (
    BOTTOM_CAMERA,
    CameraError,
    Intrinsics,
    bottom_camera_intrinsics,
    camera_in_torso,
    check_head_angles,
    optical_in_torso,
)
from common.scenario import load_scenario
from simhost.physics.camera import OPTICAL_IN_MUJOCO_CAMERA
from simhost.physics.model import RobotPlacement, WorldSpec, grip_geom_name, world_xml
from simhost.physics.placement import world_spec

from .conftest import PAPER_SCENARIO


def test_intrinsics_match_naos_field_of_view() -> None:
    """Square pixels from the 47.6° vertical FOV give 60.92° horizontal at 4:3 (NAO: 60.9°,
    to 0.05°); NAO's two FOVs give focal lengths within 0.04 % of each other at 640 × 480."""
    square = bottom_camera_intrinsics(320, 240)
    assert math.degrees(square.vfov_rad) == pytest.approx(47.6, abs=1e-9)
    assert math.degrees(square.hfov_rad) == pytest.approx(60.9, abs=0.05)
    assert (square.cx_px, square.cy_px) == (160.0, 120.0)
    both = Intrinsics.from_fov(640, 480, BOTTOM_CAMERA.hfov_rad, BOTTOM_CAMERA.vfov_rad)
    assert both.fx_px == pytest.approx(both.fy_px, rel=4e-4)


def test_project_and_rays_are_inverse(rng: np.random.Generator) -> None:
    """Random points in front of the camera → pixels → rays parallel to the points (1e-12)."""
    intrinsics = bottom_camera_intrinsics(320, 240)
    points = rng.uniform([-1, -1, 0.2], [1, 1, 3], size=(50, 3))
    rays = intrinsics.rays(intrinsics.project(points))
    unit = points / np.linalg.norm(points, axis=1, keepdims=True)
    assert np.allclose(rays, unit, atol=1e-12)


def test_mounting_is_the_documented_one() -> None:
    """Head level: the camera 0.05071 m ahead of and 0.01774 m above the neck, its optical
    axis 0.6929 rad below the horizon (1e-12)."""
    pose = camera_in_torso(0.0, 0.0)
    assert pose[:3, 3] == pytest.approx([0.05071, 0.0, nao.NECK_OFFSET_Z + 0.01774], abs=1e-12)
    axis = optical_in_torso(0.0, 0.0)[:3, 2]
    assert math.asin(-axis[2]) == pytest.approx(0.6929, abs=1e-12)


def test_head_angles_beyond_the_limits_are_refused() -> None:
    """HeadPitch 0.6 (limit 0.515) raises CameraError naming the joint."""
    check_head_angles(2.0, -0.6)
    with pytest.raises(CameraError, match="HeadPitch"):
        check_head_angles(0.0, 0.6)


def test_camera_pose_from_head_angles_matches_mujocos(rng: np.random.Generator) -> None:
    """For random head angles and a randomly turned torso, the torso's world pose times the
    robot's own camera pose equals MuJoCo's camera (cam_xpos, cam_xmat) to 1e-9."""
    model = mujoco.MjModel.from_xml_string(
        world_xml(WorldSpec((RobotPlacement("leader", 0.0, 0.0, 0.0),), stretcher=None))
    )
    data = mujoco.MjData(model)
    root = model.joint("leader_root").qposadr[0]
    camera = model.camera(camera_name("leader")).id
    torso = model.body("leader_torso").id
    for _ in range(5):
        low = [nao.HEAD_LIMITS["HeadYaw"][0], nao.HEAD_LIMITS["HeadPitch"][0]]
        high = [nao.HEAD_LIMITS["HeadYaw"][1], nao.HEAD_LIMITS["HeadPitch"][1]]
        yaw, pitch = rng.uniform(low, high)
        quat = rng.normal(size=4)
        data.qpos[root : root + 3] = rng.uniform(-1, 1, size=3)
        data.qpos[root + 3 : root + 7] = quat / np.linalg.norm(quat)
        data.qpos[model.joint("leader_HeadYaw").qposadr[0]] = yaw
        data.qpos[model.joint("leader_HeadPitch").qposadr[0]] = pitch
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        torso_world = np.eye(4)
        torso_world[:3, :3] = data.xmat[torso].reshape(3, 3)
        torso_world[:3, 3] = data.xpos[torso]
        ours = torso_world @ optical_in_torso(float(yaw), float(pitch))
        theirs = data.cam_xmat[camera].reshape(3, 3) @ OPTICAL_IN_MUJOCO_CAMERA
        assert np.allclose(ours[:3, :3], theirs, atol=1e-9)
        assert np.allclose(ours[:3, 3], data.cam_xpos[camera], atol=1e-9)
        assert model.cam_fovy[camera] == pytest.approx(math.degrees(BOTTOM_CAMERA.vfov_rad))


def test_the_grip_sleeves_change_no_physics() -> None:
    """The paper's world with and without its massless, non-colliding grip geoms: the same
    masses and inertias, and the same state after 0.5 s of physics, bit for bit."""
    xml = world_xml(world_spec(load_scenario(PAPER_SCENARIO)))
    grip = re.compile(r'<geom name="[^"]*' + re.escape(grip_geom_name("")) + r'"[^>]*/>')
    bare = grip.sub("", xml)
    assert len(grip.findall(xml)) == 4
    states = []
    for document in (xml, bare):
        model = mujoco.MjModel.from_xml_string(document)
        data = mujoco.MjData(model)
        for _ in range(500):
            mujoco.mj_step(model, data)
        states.append((model.body_mass, model.body_inertia, data.qpos, data.qvel))
    for with_grips, without in zip(*states, strict=True):
        assert np.array_equal(with_grips, without)
