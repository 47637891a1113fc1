"""`tandem dataset`: randomised renders written as a valid YOLO data set."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from deploy.cli import main
from simhost.perception.dataset import yolo_label

from .conftest import PAPER_SCENARIO


def test_dataset_command_writes_images_labels_and_data_yaml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Four 160 × 120 renders (seed 1): images/ and labels/ pair up, each label line is class
    0 and four numbers in (0, 1] with the box inside the image (1e-6), data.yaml names the
    splits and the class, scenes.jsonl has a line per image; seed 1 gives at least one
    handle."""
    out = tmp_path / "set"
    argv = ["dataset", str(out), "--count", "4", "--seed", "1", "--size", "160x120"]
    assert main([*argv, "--scenario", str(PAPER_SCENARIO)]) == 0
    images = sorted((out / "images").rglob("*.png"))
    labels = sorted((out / "labels").rglob("*.txt"))
    assert len(images) == len(labels) == 4
    total = 0
    for image, label in zip(images, labels, strict=True):
        assert image.stem == label.stem and image.parent.name == label.parent.name
        with Image.open(image) as picture:
            assert picture.size == (160, 120)
        for line in label.read_text().splitlines():
            fields = line.split()
            assert fields[0] == "0" and len(fields) == 5
            cx, cy, w, h = map(float, fields[1:])
            assert 0 < w <= 1 and 0 < h <= 1
            assert cx - w / 2 >= -1e-6 and cx + w / 2 <= 1 + 1e-6
            assert cy - h / 2 >= -1e-6 and cy + h / 2 <= 1 + 1e-6
            total += 1
    assert total >= 1
    data = (out / "data.yaml").read_text()
    assert "train: images/train" in data and "val: images/val" in data and "0: handle" in data
    scenes = [json.loads(line) for line in (out / "scenes.jsonl").read_text().splitlines()]
    assert len(scenes) == 4 and "stretcher_handle_near_left" in scenes[0]["handles_in_stance_m"]
    assert "wrote 4 images" in capsys.readouterr().err


def test_dataset_command_refuses_a_used_folder_and_a_bad_size(tmp_path: Path) -> None:
    """An existing data.yaml or a size that is not WxH → exit status 2."""
    (tmp_path / "data.yaml").write_text("")
    assert main(["dataset", str(tmp_path), "--count", "1"]) == 2
    assert main(["dataset", str(tmp_path / "new"), "--size", "320by240"]) == 2


def test_yolo_label_is_normalised_centre_and_size() -> None:
    """Box (10, 20, 50, 40) in 100 × 80 → 0 0.3 0.375 0.4 0.25 (exact at 6 decimals)."""
    assert yolo_label((10.0, 20.0, 50.0, 40.0), 100, 80) == "0 0.300000 0.375000 0.400000 0.250000"
