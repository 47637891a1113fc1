"""What a detector returns and the interface every detector offers.

Boxes and points are in pixels, continuous coordinates: (0, 0) the image's top-left corner,
pixel (column i, row j) covering [i, i + 1) × [j, j + 1) (common/robot/camera.py Intrinsics).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from common.control.lipm import Array
from common.errors import TandemError


class DetectorError(TandemError):
    """A detector that cannot run (a missing package or model file, an unusable image)."""


@dataclass(frozen=True)
class Detection:
    """One object seen: its class, its box (x_min, y_min, x_max, y_max) in pixels, a score in
    [0, 1], and the pixel that locates it (the box's centre unless the detector knows
    better: the colour detector gives its blob's centroid)."""

    class_id: int
    class_name: str
    box_px: tuple[float, float, float, float]
    score: float
    point_px: tuple[float, float] | None = None

    @property
    def center_px(self) -> tuple[float, float]:
        """The pixel that locates the object: point_px, else the box's centre."""
        if self.point_px is not None:
            return self.point_px
        x0, y0, x1, y1 = self.box_px
        return ((x0 + x1) / 2, (y0 + y1) / 2)

    @property
    def size_px(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.box_px
        return (x1 - x0, y1 - y0)


@runtime_checkable
class Detector(Protocol):
    """Finds objects in an RGB image (height, width, 3) of uint8."""

    @property
    def class_names(self) -> tuple[str, ...]: ...

    def detect(self, image_rgb: Array) -> list[Detection]:
        """The objects in the image, best score first."""
        ...


def check_image(image_rgb: Array) -> Array:
    """The image as a (height, width, 3) uint8 array, or DetectorError saying what it is."""
    image = np.asarray(image_rgb)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise DetectorError(
            f"expected an RGB image of shape (height, width, 3) and dtype uint8, got "
            f"{image.shape} {image.dtype}"
        )
    return image


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """Intersection over union of two (x_min, y_min, x_max, y_max) boxes."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def nms(boxes: Array, scores: Array, iou_threshold: float) -> list[int]:
    """Greedy non-maximum suppression: indices of the kept boxes (n, 4 as x_min, y_min, x_max,
    y_max), best score first."""
    order = np.argsort(-np.asarray(scores), kind="stable")
    b = np.asarray(boxes, dtype=float)
    areas = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    keep: list[int] = []
    while order.size:
        i = int(order[0])
        keep.append(i)
        rest = order[1:]
        w = np.clip(np.minimum(b[i, 2], b[rest, 2]) - np.maximum(b[i, 0], b[rest, 0]), 0, None)
        h = np.clip(np.minimum(b[i, 3], b[rest, 3]) - np.maximum(b[i, 1], b[rest, 1]), 0, None)
        inter = w * h
        union = areas[i] + areas[rest] - inter
        iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
        order = rest[iou <= iou_threshold]
    return keep
