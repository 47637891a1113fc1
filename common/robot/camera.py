"""NAO's bottom (lower) camera: its mounting on the head, field of view and image; the pinhole
intrinsics at a chosen image size; its pose in the torso frame from HeadYaw and HeadPitch.

Facts from Aldebaran's NAO hardware documentation, "Video camera": two cameras in the forehead,
the bottom one for close work. Its pose relative to the head chain's end transform (head 4.0):
x 0.05071 m, y 0, z 0.01774 m, pitched down 0.6929 rad (heads 3.2/3.3: x 0.0488, z 0.02381,
40°); rotations in those tables compose as T = rotZ(wz)·rotY(wy)·rotX(wx). Field of view (NAO v4
and later) 60.9° horizontal, 47.6° vertical; images 640×480 at 30 fps.

Frames (lengths in m, angles in rad):
- torso: x forward, y left, z up (common/robot/kinematics.py);
- head: the head chain's end, after HeadYaw (about z) and HeadPitch (about y, positive looks
  down), both at the neck, NECK_OFFSET_Z above the torso origin;
- camera: NAO's camera frame, x along the optical axis, y left, z up;
- optical: the pinhole's frame, x right, y down in the image, z along the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from common.control.lipm import Array
from common.errors import TandemError
from common.robot import nao
from common.robot.kinematics import rot_x, rot_y, rot_z, transform


class CameraError(TandemError):
    """A camera configuration that cannot be used (image size, head angles)."""


@dataclass(frozen=True)
class CameraMount:
    """A camera's pose on the head chain's end: position (m) and rotation (wx, wy, wz) in rad,
    composed as rotZ(wz)·rotY(wy)·rotX(wx)."""

    position_m: tuple[float, float, float]
    rotation_rad: tuple[float, float, float]

    def camera_in_head(self) -> Array:
        """4×4 pose of the camera frame in the head frame."""
        wx, wy, wz = self.rotation_rad
        return transform(rot_z(wz) @ rot_y(wy) @ rot_x(wx), np.asarray(self.position_m))


@dataclass(frozen=True)
class CameraFacts:
    """A NAO head camera: its mounting, field of view and native image."""

    name: str
    mount: CameraMount
    hfov_rad: float
    vfov_rad: float
    native_size_px: tuple[int, int]  # width, height
    fps: float


BOTTOM_CAMERA_HEAD_V4 = CameraFacts(
    name="bottom",
    mount=CameraMount((0.05071, 0.0, 0.01774), (0.0, 0.6929, 0.0)),
    hfov_rad=math.radians(60.9),
    vfov_rad=math.radians(47.6),
    native_size_px=(640, 480),
    fps=30.0,
)
BOTTOM_CAMERA_HEAD_V33 = CameraFacts(
    name="bottom",
    mount=CameraMount((0.0488, 0.0, 0.02381), (0.0, math.radians(40.0), 0.0)),
    hfov_rad=math.radians(60.9),
    vfov_rad=math.radians(47.6),
    native_size_px=(640, 480),
    fps=30.0,
)
BOTTOM_CAMERA = BOTTOM_CAMERA_HEAD_V4

RENDER_SIZE_PX = (320, 240)
"""The image size Tandem renders and detects at: a quarter of NAO's 640×480 pixels, so a
quarter of the software renderer's time, and the handles still ≥ 10 px across at 1 m
(docs/perception.md gives the ranging error it costs)."""


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera in pixels: focal lengths and principal point. Pixel coordinates are
    continuous, (0, 0) the top-left corner of the image and pixel (i, j)'s centre at
    (i + 0.5, j + 0.5)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float

    @classmethod
    def from_fov(
        cls, width_px: int, height_px: int, hfov_rad: float, vfov_rad: float
    ) -> Intrinsics:
        """Each axis's focal length from its field of view, the principal point central."""
        if width_px < 1 or height_px < 1:
            raise CameraError(f"image size must be positive, got {width_px}×{height_px}")
        return cls(
            width_px,
            height_px,
            width_px / 2 / math.tan(hfov_rad / 2),
            height_px / 2 / math.tan(vfov_rad / 2),
            width_px / 2,
            height_px / 2,
        )

    @classmethod
    def square_pixels(cls, width_px: int, height_px: int, vfov_rad: float) -> Intrinsics:
        """Square pixels from the vertical field of view, the principal point central: what
        MuJoCo's camera renders (its `fovy`)."""
        f = cls.from_fov(width_px, height_px, 1.0, vfov_rad).fy_px
        return cls(width_px, height_px, f, f, width_px / 2, height_px / 2)

    @property
    def hfov_rad(self) -> float:
        return 2 * math.atan(self.width_px / 2 / self.fx_px)

    @property
    def vfov_rad(self) -> float:
        return 2 * math.atan(self.height_px / 2 / self.fy_px)

    def project(self, points_optical_m: Array) -> Array:
        """Points (…, 3) in the optical frame (z > 0) → pixels (…, 2)."""
        p = np.asarray(points_optical_m, dtype=float)
        z = p[..., 2]
        return np.stack(
            [self.fx_px * p[..., 0] / z + self.cx_px, self.fy_px * p[..., 1] / z + self.cy_px],
            axis=-1,
        )

    def rays(self, pixels_px: Array) -> Array:
        """Pixels (…, 2) → unit ray directions (…, 3) in the optical frame."""
        uv = np.asarray(pixels_px, dtype=float)
        d = np.stack(
            [
                (uv[..., 0] - self.cx_px) / self.fx_px,
                (uv[..., 1] - self.cy_px) / self.fy_px,
                np.ones(uv.shape[:-1]),
            ],
            axis=-1,
        )
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def bottom_camera_intrinsics(
    width_px: int = RENDER_SIZE_PX[0],
    height_px: int = RENDER_SIZE_PX[1],
    camera: CameraFacts = BOTTOM_CAMERA,
) -> Intrinsics:
    """The bottom camera at an image size: square pixels from its vertical field of view, as
    the simulated camera renders. At 4:3 the horizontal field of view comes out 60.92° (NAO's
    60.9°: the two focal lengths agree to 0.04 %)."""
    return Intrinsics.square_pixels(width_px, height_px, camera.vfov_rad)


OPTICAL_IN_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""The optical frame's axes (columns: right, down, forward) in NAO's camera frame."""


def check_head_angles(head_yaw_rad: float, head_pitch_rad: float) -> None:
    """Raise CameraError when an angle lies beyond its joint's limits."""
    for name, value in (("HeadYaw", head_yaw_rad), ("HeadPitch", head_pitch_rad)):
        low, high = nao.HEAD_LIMITS[name]
        if not low - 1e-9 <= value <= high + 1e-9:
            raise CameraError(f"{name} {value:.4f} rad is beyond its limits [{low}, {high}]")


def head_in_torso(head_yaw_rad: float, head_pitch_rad: float) -> Array:
    """4×4 pose of the head chain's end in the torso frame: the neck, then HeadYaw, HeadPitch."""
    rotation = rot_z(head_yaw_rad) @ rot_y(head_pitch_rad)
    return transform(rotation, np.array([0.0, 0.0, nao.NECK_OFFSET_Z]))


def camera_in_torso(
    head_yaw_rad: float, head_pitch_rad: float, camera: CameraFacts = BOTTOM_CAMERA
) -> Array:
    """4×4 pose of the camera frame (x along the optical axis) in the torso frame."""
    return head_in_torso(head_yaw_rad, head_pitch_rad) @ camera.mount.camera_in_head()


def optical_in_torso(
    head_yaw_rad: float, head_pitch_rad: float, camera: CameraFacts = BOTTOM_CAMERA
) -> Array:
    """4×4 pose of the optical frame (x right, y down, z forward) in the torso frame."""
    pose = camera_in_torso(head_yaw_rad, head_pitch_rad, camera)
    pose[:3, :3] = pose[:3, :3] @ OPTICAL_IN_CAMERA
    return pose
