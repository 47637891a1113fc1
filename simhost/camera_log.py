"""The robots' camera frames in the run's recording, with what the built-in detector finds in
each drawn over it (common/viz/camera.py), at `camera/<robot>`."""

from __future__ import annotations

from common.perception.colour import ColourDetector
from common.perception.detection import Detector
from common.viz.camera import log_camera_frame
from common.viz.recorder import RunRecorder
from simhost.world import Shot


def camera_path(robot: str) -> str:
    return f"camera/{robot}"


class CameraLog:
    """A frame sink of the lockstep loop (simhost/lockstep.py `frame_sinks`)."""

    def __init__(self, recorder: RunRecorder, detector: Detector | None = None) -> None:
        self.recorder = recorder
        self.detector = detector or ColourDetector()
        self.frames = 0

    def __call__(self, robot: str, shot: Shot) -> None:
        if not self.recorder.enabled:
            return
        detections = self.detector.detect(shot.image)
        log_camera_frame(self.recorder, shot.frame.tick, camera_path(robot), shot.image, detections)
        self.frames += 1
