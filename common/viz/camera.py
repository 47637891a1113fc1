"""A camera frame and its detections in the run's Rerun recording: the image (JPEG: a few kB a
frame) at `<path>`, the detections' boxes at `<path>/detections` and their points at
`<path>/points`, in the image's pixels, so the viewer draws them over it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from common.control.lipm import Array
from common.perception.detection import Detection
from common.viz.recorder import RunRecorder

JPEG_QUALITY = 85


def log_camera_frame(
    recorder: RunRecorder,
    k: int,
    path: str,
    image_rgb: Array,
    detections: Sequence[Detection] = (),
    target_px: Sequence[tuple[float, float]] = (),
) -> None:
    """Log one frame at tick k (nothing when the recorder is off). `target_px`: extra points
    to mark (the pixels of the handles the ranging used, say)."""
    if not recorder.enabled:
        return
    import rerun as rr

    jpeg = rr.Image(image_rgb, color_model="RGB").compress(JPEG_QUALITY)
    recorder.log(k, path, "EncodedImage", contents=_blob(jpeg), media_type="image/jpeg")
    boxes = np.array([d.box_px for d in detections], dtype=float).reshape(-1, 4)
    recorder.log(
        k,
        f"{path}/detections",
        "Boxes2D",
        array=boxes,
        array_format=rr.Box2DFormat.XYXY,
        labels=[f"{d.class_name} {d.score:.2f}" for d in detections],
        class_ids=[d.class_id for d in detections],
    )
    points = [d.center_px for d in detections] + list(target_px)
    colours = [(255, 255, 0)] * len(detections) + [(0, 255, 255)] * len(target_px)
    recorder.log(
        k,
        f"{path}/points",
        "Points2D",
        positions=np.array(points, dtype=float).reshape(-1, 2),
        colors=colours,
        radii=2.0,
    )


def _blob(image: Any) -> bytes:
    """An EncodedImage's bytes (the JPEG file), to travel as a field."""
    return bytes(image.blob.as_arrow_array().to_pylist()[0])
