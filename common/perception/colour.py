"""The built-in handle detector: no model weights, the grips' colour and shape.

A pixel is grip-coloured when its hue lies near the grip's (common/perception/grip.py) and it is
saturated and bright enough; the grip-coloured pixels form blobs (8-connected components); a
blob is a handle when it is big enough, fills enough of its box and is no more elongated than a
grip seen from any side. Its point is the centroid of its convex hull: a grip's silhouette is
convex, and the hull restores what the pole in front of it hides (the notch at its near edge)
and specular holes, so the point stays the silhouette's centre (sub-pixel: the ranging needs
it). Its score is its colour's purity times its shape's likeness.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from common.control.lipm import Array
from common.perception.detection import Detection, check_image
from common.perception.grip import CLASS_NAMES, GRIP_RGB, HANDLE_CLASS


def hue_deg(rgb: tuple[float, float, float]) -> float:
    return colorsys.rgb_to_hsv(*rgb)[0] * 360.0


@dataclass(frozen=True)
class ColourThresholds:
    """Which pixels are grip-coloured (HSV: hue in degrees, saturation and value in 0 … 1)."""

    hue_deg: float = field(default_factory=lambda: hue_deg(GRIP_RGB))
    hue_tolerance_deg: float = 14.0
    min_saturation: float = 0.6
    min_value: float = 0.1  # a grip in shadow is dark, but stays saturated


@dataclass(frozen=True)
class BlobLimits:
    """Which blobs are handles."""

    min_area_px: int = 8
    max_area_fraction: float = 0.2  # of the image
    min_fill: float = 0.4  # blob area / box area (a capsule seen askew fills ≈ 0.5 … 0.8)
    max_elongation: float = 5.0  # principal axes' ratio (a grip side on: ≈ 2.8)


def hue_of(rgb: Array) -> Array:
    """Hue in degrees (0 … 360) of (n, 3) float colours."""
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    high = rgb.max(axis=1)
    chroma = high - rgb.min(axis=1)
    safe = np.where(chroma > 0, chroma, 1.0)
    sector = np.where(
        high == r,
        ((g - b) / safe) % 6.0,
        np.where(high == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0),
    )
    return np.where(chroma > 0, sector * 60.0, 0.0)


class ColourDetector:
    """Handles by the grips' colour and shape (numpy and scipy)."""

    def __init__(
        self, colour: ColourThresholds | None = None, blobs: BlobLimits | None = None
    ) -> None:
        self.colour = colour or ColourThresholds()
        self.blobs = blobs or BlobLimits()

    @property
    def class_names(self) -> tuple[str, ...]:
        return CLASS_NAMES

    def hue_closeness(self, image_rgb: Array) -> Array:
        """Per pixel: 1 at the grip's hue falling to 0 at the tolerance; 0 for pixels too grey
        or too dark to be the grip (those are tested first, on integers: most pixels)."""
        image = check_image(image_rgb)
        high = image.max(axis=2).astype(np.int16)
        chroma = high - image.min(axis=2)
        candidates = (chroma >= self.colour.min_saturation * high) & (
            high >= self.colour.min_value * 255
        )
        closeness = np.zeros(image.shape[:2], dtype=np.float32)
        hue = hue_of(image[candidates].astype(np.float32))
        off = np.abs((hue - self.colour.hue_deg + 180.0) % 360.0 - 180.0)
        closeness[candidates] = np.clip(1.0 - off / self.colour.hue_tolerance_deg, 0.0, None)
        return closeness

    def mask(self, image_rgb: Array) -> np.ndarray:
        """The grip-coloured pixels (height, width) of bool."""
        return np.asarray(self.hue_closeness(image_rgb) > 0.0)

    def detect(self, image_rgb: Array) -> list[Detection]:
        closeness = self.hue_closeness(image_rgb)
        labels, _ = ndimage.label(closeness > 0.0, structure=np.ones((3, 3), dtype=bool))
        height, width = labels.shape
        limits = self.blobs
        found = []
        for index, window in enumerate(ndimage.find_objects(labels), start=1):
            if window is None:
                continue
            rows, cols = window
            blob = labels[window] == index
            area = int(blob.sum())
            if area < limits.min_area_px or area > limits.max_area_fraction * height * width:
                continue
            fill = area / blob.size
            ys, xs = np.nonzero(blob)
            points = np.stack([xs + cols.start + 0.5, ys + rows.start + 0.5], axis=1)  # centres
            elongation = _elongation(points)
            if fill < limits.min_fill or elongation > limits.max_elongation:
                continue
            purity = float(closeness[window][blob].mean())
            shape = min(1.0, fill / 0.7) * min(1.0, area / (3.0 * limits.min_area_px))
            box = (float(cols.start), float(rows.start), float(cols.stop), float(rows.stop))
            found.append(
                Detection(0, HANDLE_CLASS, box, purity * shape, point_px=hull_centroid(points))
            )
        return sorted(found, key=lambda d: -d.score)


def _elongation(points: Array) -> float:
    """The ratio of a point set's principal axes (1 for a disc)."""
    if len(points) < 3:
        return 1.0
    eigen = np.linalg.eigvalsh(np.cov(points.T))
    return float(np.sqrt(eigen[1] / max(eigen[0], 1e-6)))


def hull_centroid(points: Array) -> tuple[float, float]:
    """The area centroid of the convex hull of (n, 2) points (their mean when they are too few
    or in a line)."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        mean = points.mean(axis=0)
        return (float(mean[0]), float(mean[1]))
    polygon = points[hull.vertices]  # counter-clockwise
    x, y = polygon[:, 0], polygon[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2
    return (
        float(((x + xn) * cross).sum() / (6 * area)),
        float(((y + yn) * cross).sum() / (6 * area)),
    )
