"""Rendering a robot's bottom camera in the MuJoCo world to RGB images (offscreen, EGL).

MuJoCo's camera looks along its frame's −z with +y up; the optical frame (x right, y down,
z forward) is that frame turned half a turn about x. Sites are hidden (they are markers, not
things a camera sees). Shadows are off by default: on this machine's software renderer they
cost most of a frame (docs/perception.md). The OpenGL platform is EGL unless MUJOCO_GL names
another (simhost/__init__.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from common.control.lipm import Array
from common.robot.body_mjcf import camera_name
from common.robot.camera import RENDER_SIZE_PX, CameraError, Intrinsics, bottom_camera_intrinsics

OPTICAL_IN_MUJOCO_CAMERA = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class RenderOptions:
    size_px: tuple[int, int] = RENDER_SIZE_PX  # width, height
    shadows: bool = False


class CameraRenderer:
    """One robot's bottom camera: RGB images and per-pixel geom ids of a MuJoCo model."""

    def __init__(
        self, model: mujoco.MjModel, robot: str, options: RenderOptions | None = None
    ) -> None:
        self.options = options or RenderOptions()
        width, height = self.options.size_px
        buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
        if width > buffer[0] or height > buffer[1]:
            raise CameraError(
                f"a {width}×{height} image needs an offscreen buffer that big: the model's is "
                f"{buffer[0]}×{buffer[1]} (<visual><global offwidth offheight>)"
            )
        self.camera = camera_name(robot)
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera)
        if self.camera_id < 0:
            raise CameraError(f"the model has no camera {self.camera!r}: is {robot!r} a robot?")
        self.intrinsics: Intrinsics = bottom_camera_intrinsics(width, height)
        self.scene_option = mujoco.MjvOption()
        self.scene_option.sitegroup[:] = 0
        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except mujoco.FatalError as exc:
            raise CameraError(
                f"MuJoCo cannot render offscreen ({exc}): set MUJOCO_GL=egl (or osmesa) before "
                "anything imports mujoco"
            ) from exc

    def _update(self, data: mujoco.MjData) -> None:
        self._renderer.update_scene(data, camera=self.camera_id, scene_option=self.scene_option)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.options.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False  # nothing in the world reflects
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False  # nor has a sky

    def render(self, data: mujoco.MjData) -> Array:
        """The camera's image (height, width, 3) uint8, row 0 at the top, of data's current
        kinematics (a step, mj_forward, or mj_kinematics and mj_camlight must have run)."""
        self._update(data)
        return np.array(self._renderer.render())

    def geom_ids(self, data: mujoco.MjData) -> Array:
        """(height, width) the geom each pixel shows, −1 where none (segmentation)."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._update(data)
            segments = np.array(self._renderer.render())
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = segments[..., 0]
        return np.where(segments[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids, -1)

    def optical_in_world(self, data: mujoco.MjData) -> Array:
        """4×4 pose of the camera's optical frame in the world, from MuJoCo's camera pose."""
        pose = np.eye(4)
        pose[:3, :3] = data.cam_xmat[self.camera_id].reshape(3, 3) @ OPTICAL_IN_MUJOCO_CAMERA
        pose[:3, 3] = data.cam_xpos[self.camera_id]
        return pose

    def project(self, data: mujoco.MjData, points_world_m: Array) -> Array:
        """World points (n, 3) → pixels (n, 2) through MuJoCo's camera pose."""
        world_to_optical = np.linalg.inv(self.optical_in_world(data))
        points = np.asarray(points_world_m, dtype=float) @ world_to_optical[:3, :3].T
        return self.intrinsics.project(points + world_to_optical[:3, 3])

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
