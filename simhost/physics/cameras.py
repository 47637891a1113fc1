"""The robots' bottom cameras in a MuJoCo run: a frame of each every `1 / camera_hz` s of sim
time (`[world] camera_hz`; 0, the default, renders none), at the state the tick's sensors
read. The frames are rendered from a copy of the world's positions (its kinematics alone), so
the physics and its books are untouched.

The renderers are made when the first frame is due, in the thread that renders (an OpenGL
context belongs to the thread that made it).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco

from common.errors import TandemError
from common.protocol.codec import Header
from common.protocol.messages import CameraFrame
from common.robot.camera import RENDER_SIZE_PX
from simhost.physics.camera import CameraRenderer, RenderOptions
from simhost.world import Shot


class Cameras:
    """Both robots' cameras over a run (see the module docstring)."""

    def __init__(
        self, model: mujoco.MjModel, robots: tuple[str, ...], camera_hz: float, ts_s: float
    ) -> None:
        if camera_hz * ts_s > 1.0:
            raise TandemError(
                f"world.camera_hz: {camera_hz} Hz is more than one frame a tick ({ts_s} s)"
            )
        self.model = model
        self.robots = robots
        self.every = round(1.0 / (camera_hz * ts_s))  # ticks between frames
        self.view = mujoco.MjData(model)  # the positions the cameras see: a copy
        self.renderers: dict[str, CameraRenderer] = {}

    def due(self, k: int) -> bool:
        return k % self.every == 0

    def shots(self, k: int, stamp: Callable[[], Header], data: mujoco.MjData) -> dict[str, Shot]:
        """Each robot's frame of tick k (data: the world's state then; `stamp` gives each
        message its header); {} when none is due."""
        if not self.due(k):
            return {}
        self.view.qpos[:] = data.qpos
        mujoco.mj_kinematics(self.model, self.view)
        mujoco.mj_camlight(self.model, self.view)
        shots = {}
        for robot in self.robots:
            image = self._renderer(robot).render(self.view)
            height, width = image.shape[:2]
            frame = CameraFrame(
                **stamp(), tick=k, width=width, height=height, pixels=image.tobytes()
            )
            shots[robot] = Shot(frame, image)
        return shots

    def _renderer(self, robot: str) -> CameraRenderer:
        renderer = self.renderers.get(robot)
        if renderer is None:
            renderer = CameraRenderer(self.model, robot, RenderOptions(RENDER_SIZE_PX))
            self.renderers[robot] = renderer
        return renderer

    def close(self) -> None:
        for renderer in self.renderers.values():
            renderer.close()
        self.renderers.clear()
