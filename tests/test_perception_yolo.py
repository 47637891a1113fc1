"""The YOLOv8 ONNX detector: letterbox, threshold, class, NMS and boxes mapped back, on a model
the test builds (its output a fixed YOLO-shaped tensor); clear errors without a model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from common.perception.detection import DetectorError, nms
from common.perception.yolo import Letterbox, YoloOnnxDetector, decode

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
from onnx import TensorProto, helper  # noqa: E402

INPUT_PX = 320
IMAGE_W, IMAGE_H = 320, 240  # letterboxed: scale 1, 40 px of grey above and below


def _candidates() -> np.ndarray:
    """(1, 4 + 2, 5): two overlapping class-0 boxes (NMS keeps the 0.9), one class-1 box, one
    below the threshold, one class-0 box apart from the others (cx, cy, w, h in the input's
    pixels)."""
    rows = [  # cx, cy, w, h, score class 0, score class 1
        (100.0, 140.0, 40.0, 20.0, 0.9, 0.05),
        (102.0, 141.0, 40.0, 20.0, 0.6, 0.05),
        (250.0, 200.0, 30.0, 30.0, 0.1, 0.8),
        (60.0, 60.0, 10.0, 10.0, 0.2, 0.1),
        (300.0, 80.0, 20.0, 10.0, 0.3, 0.0),
    ]
    return np.array(rows, dtype=np.float32).T[None]


def _model(path: Path, output: np.ndarray, names: str | None = "{0: 'handle', 1: 'other'}"):
    """An ONNX graph: images (1, 3, S, S) → output = constant + 0 · mean(images)."""
    constant = helper.make_tensor("fixed", TensorProto.FLOAT, output.shape, output.ravel())
    nodes = [
        helper.make_node("Constant", [], ["fixed_out"], value=constant),
        helper.make_node("ReduceMean", ["images"], ["mean"], keepdims=0),
        helper.make_node(
            "Constant", [], ["zero"], value=helper.make_tensor("z", TensorProto.FLOAT, [], [0.0])
        ),
        helper.make_node("Mul", ["mean", "zero"], ["nothing"]),
        helper.make_node("Add", ["fixed_out", "nothing"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "yolo_shaped",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, INPUT_PX, INPUT_PX])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(output.shape))],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    if names is not None:
        helper.set_model_props(model, {"names": names})
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def test_detector_thresholds_classes_suppresses_and_maps_boxes_back(tmp_path: Path) -> None:
    """Kept: the 0.9 handle, the 0.8 'other' and the lone 0.3 handle (class names from the
    metadata); boxes in the image's pixels exact to 1e-4 px (the letterbox's 40 px top offset
    taken off)."""
    detector = YoloOnnxDetector(_model(tmp_path / "m.onnx", _candidates()), confidence=0.25)
    found = detector.detect(np.zeros((IMAGE_H, IMAGE_W, 3), dtype=np.uint8))
    assert [(d.class_name, round(d.score, 4)) for d in found] == [
        ("handle", 0.9),
        ("other", 0.8),
        ("handle", 0.3),
    ]
    assert found[0].box_px == pytest.approx((80.0, 90.0, 120.0, 110.0), abs=1e-4)
    assert found[1].box_px == pytest.approx((235.0, 145.0, 265.0, 175.0), abs=1e-4)
    assert found[0].center_px == pytest.approx((100.0, 100.0), abs=1e-4)


def test_detector_without_metadata_uses_tandem_classes_and_scales(tmp_path: Path) -> None:
    """A 640 × 480 image into a 320 input: scale 0.5, boxes doubled back (1e-4 px); names
    default to Tandem's classes."""
    detector = YoloOnnxDetector(_model(tmp_path / "m.onnx", _candidates(), names=None))
    found = detector.detect(np.zeros((480, 640, 3), dtype=np.uint8))
    assert found[0].class_name == "handle"
    assert found[0].box_px == pytest.approx((160.0, 180.0, 240.0, 220.0), abs=1e-4)


def test_letterbox_centres_the_image_on_grey() -> None:
    """320 × 240 into 320: rows 0-39 and 280-319 grey 114/255, the image between (exact)."""
    image = np.full((240, 320, 3), 255, dtype=np.uint8)
    letterbox = Letterbox(320, 240, 320)
    tensor = letterbox.apply(image)
    assert tensor.shape == (1, 3, 320, 320)
    assert (letterbox.left, letterbox.top) == (0, 40)
    assert np.all(tensor[0, :, :40] == np.float32(114 / 255))
    assert np.all(tensor[0, :, 40:280] == 1.0)


def test_decode_refuses_other_outputs() -> None:
    """A segmentation-shaped or flat output raises DetectorError naming the expected shape."""
    with pytest.raises(DetectorError, match="4 \\+ classes"):
        decode(np.zeros((1, 4, 10)), 0.25, 0.7)


def test_nms_keeps_the_best_of_overlapping_boxes() -> None:
    """IoU 0.9 pair → the higher; a disjoint box stays."""
    boxes = np.array([[0, 0, 10, 10], [0.2, 0, 10.2, 10], [20, 20, 30, 30]], dtype=float)
    assert nms(boxes, np.array([0.5, 0.9, 0.3]), 0.7) == [1, 2]


def test_missing_model_file_says_what_to_do(tmp_path: Path) -> None:
    """No file → DetectorError pointing at the docs and the built-in detector."""
    with pytest.raises(DetectorError, match="no ONNX model"):
        YoloOnnxDetector(tmp_path / "absent.onnx")


def test_missing_onnxruntime_says_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """onnxruntime not importable → DetectorError naming the vision extra."""
    import builtins

    path = _model(tmp_path / "m.onnx", _candidates())
    real_import = builtins.__import__

    def no_onnxruntime(name: str, *args: object, **kwargs: object) -> object:
        if name == "onnxruntime":
            raise ImportError("no onnxruntime")
        return real_import(name, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", no_onnxruntime)
    with pytest.raises(DetectorError, match="tandem\\[vision\\]"):
        YoloOnnxDetector(path)
