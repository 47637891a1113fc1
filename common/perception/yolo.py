"""A YOLOv8 detector through onnxruntime, for an ONNX file the user trained and exported
(`yolo export model=best.pt format=onnx`; docs/perception.md).

YOLOv8's detection head exports as one output (1, 4 + classes, N): per candidate its box
(centre x, centre y, width, height in the network's input pixels) then one score per class.
The image is letterboxed into the square input (scaled to fit, centred on grey 114), the
candidates kept above a confidence threshold with their best class, suppressed per class (NMS),
and their boxes mapped back to the image. onnxruntime is imported only when a detector is made
(`pip install 'tandem[vision]'`).
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from common.control.lipm import Array
from common.perception.detection import Detection, DetectorError, check_image, nms
from common.perception.grip import CLASS_NAMES

LETTERBOX_GREY = 114
DEFAULT_INPUT_PX = 640


class Letterbox:
    """An image scaled by `scale` to fit a square of `size_px`, offset by (left, top)."""

    def __init__(self, width_px: int, height_px: int, size_px: int) -> None:
        self.size_px = size_px
        self.scale = min(size_px / width_px, size_px / height_px)
        self.new_size = (round(width_px * self.scale), round(height_px * self.scale))
        self.left = round((size_px - self.new_size[0]) / 2 - 0.1)
        self.top = round((size_px - self.new_size[1]) / 2 - 0.1)

    def apply(self, image_rgb: Array) -> Array:
        """(1, 3, size, size) float32 in 0 … 1, as YOLOv8 takes it."""
        resized = np.asarray(
            Image.fromarray(image_rgb).resize(self.new_size, Image.Resampling.BILINEAR)
        )
        canvas = np.full((self.size_px, self.size_px, 3), LETTERBOX_GREY, dtype=np.uint8)
        width, height = self.new_size
        canvas[self.top : self.top + height, self.left : self.left + width] = resized
        return np.ascontiguousarray(canvas.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0

    def to_image(self, boxes_xyxy: Array) -> Array:
        """Boxes (n, 4) in the input's pixels → the image's."""
        offset = np.array([self.left, self.top, self.left, self.top], dtype=float)
        return (np.asarray(boxes_xyxy, dtype=float) - offset) / self.scale


def decode(output: Array, confidence: float, iou_threshold: float) -> tuple[Array, Array, Array]:
    """YOLOv8's (1, 4 + classes, N) output → boxes (m, 4) x_min, y_min, x_max, y_max in the
    input's pixels, scores (m,), class ids (m,), best first, suppressed per class."""
    raw = np.asarray(output, dtype=float)
    if raw.ndim != 3 or raw.shape[0] != 1 or raw.shape[1] < 5:
        raise DetectorError(
            f"expected YOLOv8's detection output (1, 4 + classes, N), got {raw.shape}: "
            "export the detection model (not segment or pose)"
        )
    candidates = raw[0].T  # (N, 4 + classes)
    class_scores = candidates[:, 4:]
    ids = class_scores.argmax(axis=1)
    scores = class_scores[np.arange(len(ids)), ids]
    keep = scores >= confidence
    boxes_cxcywh, scores, ids = candidates[keep, :4], scores[keep], ids[keep]
    half = boxes_cxcywh[:, 2:4] / 2
    boxes = np.concatenate([boxes_cxcywh[:, :2] - half, boxes_cxcywh[:, :2] + half], axis=1)
    kept: list[int] = []
    for class_id in np.unique(ids):
        members = np.flatnonzero(ids == class_id)
        kept.extend(int(members[i]) for i in nms(boxes[members], scores[members], iou_threshold))
    order = sorted(kept, key=lambda i: -scores[i])
    return boxes[order], scores[order], ids[order]


class YoloOnnxDetector:
    """YOLOv8 detection from an ONNX file on the CPU."""

    def __init__(
        self,
        model_path: str | Path,
        confidence: float = 0.25,
        iou_threshold: float = 0.7,
        class_names: tuple[str, ...] | None = None,
    ) -> None:
        path = Path(model_path)
        if not path.is_file():
            raise DetectorError(
                f"no ONNX model at {path}: train and export one (docs/perception.md), or use "
                "the built-in colour detector"
            )
        try:
            import onnxruntime
        except ImportError as exc:
            raise DetectorError(
                "the YOLO detector needs onnxruntime: pip install 'tandem[vision]'"
            ) from exc
        options = onnxruntime.SessionOptions()
        options.log_severity_level = 3  # errors only
        self.session = onnxruntime.InferenceSession(
            str(path), options, providers=["CPUExecutionProvider"]
        )
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or len(inputs[0].shape) != 4:
            raise DetectorError(f"{path}: expected one image input (1, 3, H, W)")
        self.input_name = inputs[0].name
        side = inputs[0].shape[2]
        self.input_px = side if isinstance(side, int) else DEFAULT_INPUT_PX
        self.confidence = confidence
        self.iou_threshold = iou_threshold
        self._names = class_names or _names_in(self.session) or CLASS_NAMES

    @property
    def class_names(self) -> tuple[str, ...]:
        return self._names

    def detect(self, image_rgb: Array) -> list[Detection]:
        image = check_image(image_rgb)
        height, width = image.shape[:2]
        letterbox = Letterbox(width, height, self.input_px)
        (output,) = self.session.run(None, {self.input_name: letterbox.apply(image)})[:1]
        boxes, scores, ids = decode(output, self.confidence, self.iou_threshold)
        boxes = letterbox.to_image(boxes)
        boxes[:, [0, 2]] = boxes[:, [0, 2]].clip(0, width)
        boxes[:, [1, 3]] = boxes[:, [1, 3]].clip(0, height)
        return [
            Detection(
                int(i),
                self._names[int(i)] if int(i) < len(self._names) else str(int(i)),
                (float(b[0]), float(b[1]), float(b[2]), float(b[3])),
                float(s),
            )
            for b, s, i in zip(boxes, scores, ids, strict=True)
        ]


def _names_in(session: Any) -> tuple[str, ...] | None:
    """The class names an ultralytics export writes in its metadata ("{0: 'handle'}")."""
    text = session.get_modelmeta().custom_metadata_map.get("names")
    if not text:
        return None
    try:
        names = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None
    if not isinstance(names, dict):
        return None
    return tuple(str(names[i]) for i in sorted(names))
