"""Logging a process's view of a run into the run's Rerun recording.

Every process uses application id "tandem" and the run id as recording id, so their files (or
streams) merge into one recording (docs/architecture.md, Recording). Targets:

- `save` (default): buffer in memory and write `<dir>/<role>.rrd` at the end with columnar
  sends — headless, no viewer needed, cheap per tick;
- `connect=URL`: stream to a running viewer (`rerun --serve`, or a desktop viewer) live;
- `spawn`: start a local viewer and stream to it (needs a display);
- `off`.

Timelines: `tick` (sequence) and `sim_time` (duration, s).
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from common.errors import TandemError

log = logging.getLogger("tandem.viz")

APPLICATION_ID = "tandem"


class RerunError(TandemError):
    """A recording target that cannot be used."""


def parse_target(text: str) -> tuple[str, str | None]:
    """'save' | 'spawn' | 'off' | 'connect=URL' → (kind, url)."""
    if text in ("save", "spawn", "off"):
        return text, None
    if text.startswith("connect="):
        return "connect", text.split("=", 1)[1]
    raise RerunError(f"--rerun must be save, spawn, off or connect=URL, got {text!r}")


SEND_EVERY_S = 1.0  # wall: buffered series go out this often (a kill loses at most this)


class RunRecorder:
    """One process's logging into the run's recording."""

    def __init__(self, run: str, role: str, target: str, directory: Path, ts_s: float) -> None:
        self.kind, url = parse_target(target)
        self.role = role
        self.ts_s = ts_s
        self.path = directory / f"{role}.rrd"
        self._scalars: dict[str, list[tuple[int, float]]] = defaultdict(list)
        self._poses: dict[str, list[tuple[int, Any, Any]]] = defaultdict(list)
        self._sent_at = time.monotonic()
        self.stream: Any = None
        if self.kind == "off":
            return
        import rerun as rr

        self._rr = rr
        self.stream = rr.RecordingStream(APPLICATION_ID, recording_id=run)
        if self.kind == "save":
            directory.mkdir(parents=True, exist_ok=True)
            self.stream.save(str(self.path))
        elif self.kind == "connect":
            self.stream.connect_grpc(url)
        else:
            self.stream.spawn()

    @property
    def enabled(self) -> bool:
        return self.stream is not None

    @property
    def live(self) -> bool:
        return self.kind in ("connect", "spawn")

    def _time(self, k: int) -> None:
        self.stream.set_time("tick", sequence=k)
        self.stream.set_time("sim_time", duration=k * self.ts_s)

    def scalar(self, k: int, path: str, value: float) -> None:
        if not self.enabled:
            return
        if self.live:
            self._time(k)
            self.stream.log(path, self._rr.Scalars(float(value)))
        else:
            self._scalars[path].append((k, float(value)))
            self._send_now_and_then()

    def pose(self, k: int, path: str, translation: Any, quaternion_xyzw: Any = None) -> None:
        if not self.enabled:
            return
        if self.live:
            self._time(k)
            self.stream.log(path, self._transform(translation, quaternion_xyzw))
        else:
            self._poses[path].append((k, translation, quaternion_xyzw))
            self._send_now_and_then()

    def _transform(self, translation: Any, quaternion_xyzw: Any) -> Any:
        rr = self._rr
        if quaternion_xyzw is None:
            return rr.Transform3D(translation=translation)
        return rr.Transform3D(
            translation=translation, quaternion=rr.Quaternion(xyzw=quaternion_xyzw)
        )

    def pose_columns(
        self, path: str, ticks: np.ndarray, translations: np.ndarray, quaternions_xyzw: np.ndarray
    ) -> None:
        """A whole series of an entity's poses at once (columnar)."""
        if not self.enabled:
            return
        rr = self._rr
        rr.send_columns(
            path,
            indexes=self._indexes(ticks),
            columns=rr.Transform3D.columns(translation=translations, quaternion=quaternions_xyzw),
            recording=self.stream,
        )

    def scalar_columns(self, path: str, ticks: np.ndarray, values: np.ndarray) -> None:
        """A whole scalar series at once (columnar)."""
        if not self.enabled:
            return
        rr = self._rr
        rr.send_columns(
            path,
            indexes=self._indexes(ticks),
            columns=rr.Scalars.columns(scalars=values),
            recording=self.stream,
        )

    def static(self, path: str, archetype: Any) -> None:
        """Something that does not change over the run (a body's shape, a footstep)."""
        if self.enabled:
            self.stream.log(path, archetype, static=True)

    def blueprint(self, blueprint: Any) -> None:
        """The viewer layout of the run (only one process sends it)."""
        if self.enabled:
            self.stream.send_blueprint(blueprint)

    def text(self, k: int, path: str, message: str, level: str = "INFO") -> None:
        if self.enabled:
            self._time(k)
            self.stream.log(path, self._rr.TextLog(message, level=level))

    def _send_now_and_then(self) -> None:
        """What was buffered goes out as columns every SEND_EVERY_S of wall time (and the file
        is flushed), so a process killed mid-run loses at most that much of its recording."""
        if time.monotonic() - self._sent_at >= SEND_EVERY_S:
            self._send_buffered()
            self.stream.flush(timeout_sec=0.0)
            self._sent_at = time.monotonic()

    def close(self) -> None:
        """Send what was buffered (columnar) and flush."""
        if not self.enabled:
            return
        self._send_buffered()
        self.stream.flush()
        if self.kind == "save":
            log.info("%s: recording saved to %s", self.role, self.path)

    def _send_buffered(self) -> None:
        rr = self._rr
        for path, samples in self._scalars.items():
            ticks = np.array([k for k, _ in samples])
            rr.send_columns(
                path,
                indexes=self._indexes(ticks),
                columns=rr.Scalars.columns(scalars=np.array([v for _, v in samples])),
                recording=self.stream,
            )
        for path, poses in self._poses.items():
            ticks = np.array([k for k, _, _ in poses])
            translation = np.array([t for _, t, _ in poses], dtype=float)
            quaternions = [q for _, _, q in poses]
            columns = (
                rr.Transform3D.columns(translation=translation)
                if quaternions[0] is None
                else rr.Transform3D.columns(
                    translation=translation, quaternion=np.array(quaternions, dtype=float)
                )
            )
            rr.send_columns(
                path, indexes=self._indexes(ticks), columns=columns, recording=self.stream
            )
        self._scalars.clear()
        self._poses.clear()

    def _indexes(self, ticks: np.ndarray) -> list[Any]:
        rr = self._rr
        return [
            rr.TimeColumn("tick", sequence=ticks),
            rr.TimeColumn("sim_time", duration=ticks * self.ts_s),
        ]


def rerun_binary() -> str:
    """The `rerun` command of the installed wheel (beside this interpreter, else on PATH)."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.exists():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise RerunError("the rerun binary is not on PATH: install the viz extra (rerun-sdk)")
    return found


def merge_recordings(parts: list[Path], out: Path) -> Path:
    """`rerun rrd merge` of the processes' files into one recording."""
    present = [p for p in parts if p.exists()]
    if not present:
        raise RerunError(f"no recordings to merge among {', '.join(map(str, parts))}")
    subprocess.run(
        [rerun_binary(), "rrd", "merge", *map(str, present), "-o", str(out)],
        check=True,
        capture_output=True,
    )
    return out
