"""Logging a process's view of a run into the run's Rerun recording.

Every process uses application id "tandem", the run id as recording id and as the recording's
name, so their files (or streams) merge into one recording named after the run
(docs/architecture.md, Recording). Targets:

- `save` (default): buffer in memory and write `<dir>/<role>.rrd` with columnar sends every
  SEND_EVERY_S and at the end (a process killed mid-run loses at most that) — headless, no
  viewer needed, cheap per tick;
- `connect=URL`: the same file, and the run streamed live to a viewer at URL (`rerun`, or
  `rerun --serve-web` for a browser) through a relay that never makes the process wait
  (common/viz/relay.py);
- `spawn` or `spawn=PORT`: the same, to a viewer on that port (9876), started if none listens
  (common/viz/viewer.py; it needs a display);
- `off`.

Timelines: `sim_time` (duration, s: what the views show) and `tick` (sequence).
"""

from __future__ import annotations

import logging
import subprocess
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from common.errors import TandemError
from common.viz import columns
from common.viz.blueprint import RunLayout, run_blueprint
from common.viz.columns import Sample
from common.viz.relay import LiveRelay
from common.viz.style import SeriesStyle
from common.viz.viewer import DEFAULT_PORT, rerun_binary, spawn_viewer

log = logging.getLogger("tandem.viz")

APPLICATION_ID = "tandem"


class RerunError(TandemError):
    """A recording target that cannot be used."""


@dataclass(frozen=True)
class Target:
    """Where a process's recording goes: kind save | spawn | connect | off; the viewer's URL
    (connect) or port (spawn)."""

    kind: str
    url: str | None = None
    port: int = DEFAULT_PORT

    @property
    def live(self) -> bool:
        return self.kind in ("connect", "spawn")


def parse_target(text: str) -> Target:
    """'save' | 'spawn' | 'spawn=PORT' | 'connect=URL' | 'off' → Target."""
    if text in ("save", "spawn", "off"):
        return Target(text)
    if text.startswith("connect=") and len(text) > len("connect="):
        return Target("connect", url=text.split("=", 1)[1])
    if text.startswith("spawn="):
        port = text.split("=", 1)[1]
        if port.isdigit() and 0 < int(port) < 65536:
            return Target("spawn", port=int(port))
    raise RerunError(f"--rerun must be save, spawn, spawn=PORT, connect=URL or off, got {text!r}")


SEND_EVERY_S = 1.0  # wall: buffered series go out this often (a kill loses at most this)


class RunRecorder:
    """One process's logging into the run's recording (see the module docstring)."""

    def __init__(self, run: str, role: str, target: str, directory: Path, ts_s: float) -> None:
        self.target = parse_target(target)
        self.kind = self.target.kind
        self.run = run
        self.role = role
        self.ts_s = ts_s
        self.path = directory / f"{role}.rrd"
        self._scalars: dict[str, list[tuple[int, float]]] = defaultdict(list)
        self._poses: dict[str, list[tuple[int, Any, Any]]] = defaultdict(list)
        self._tick: int | None = None
        self._batch: list[Sample] = []
        self._sent_at = time.monotonic()
        self.stream: Any = None
        self.relay: LiveRelay | None = None
        if self.kind == "off":
            return
        import rerun as rr

        self._rr = rr
        self.stream = rr.RecordingStream(APPLICATION_ID, recording_id=run)
        directory.mkdir(parents=True, exist_ok=True)
        self.stream.save(str(self.path))
        self.stream.send_recording_name(run)
        if self.target.live:
            url = self.target.url or spawn_viewer(self.target.port)
            self.relay = LiveRelay(url, run, role, ts_s, directory / f"{role}.relay.log")
            self.relay.put(("name", run))

    @property
    def enabled(self) -> bool:
        return self.stream is not None

    @property
    def live(self) -> bool:
        return self.relay is not None

    # --- per tick: buffered for the file, streamed when live ---------------------------------
    def scalar(self, k: int, path: str, value: float) -> None:
        if not self.enabled:
            return
        self._scalars[path].append((k, float(value)))
        if self.relay is not None:
            self.live_sample(k, ("scalar", path, k, float(value)))
        self._send_now_and_then()

    def pose(self, k: int, path: str, translation: Any, quaternion_xyzw: Any = None) -> None:
        if not self.enabled:
            return
        self._poses[path].append((k, translation, quaternion_xyzw))
        if self.relay is not None:
            self.live_sample(k, ("pose", path, k, translation, quaternion_xyzw))
        self._send_now_and_then()

    def live_sample(self, k: int, sample: Sample) -> None:
        """A sample for the live viewer only (the file gets it as columns at the end); the
        samples of a tick leave together when a later tick's first one comes (a sample of an
        earlier tick, a lagging measurement's, joins the batch)."""
        if self.relay is None:
            return
        if self._tick is not None and k > self._tick and self._batch:
            self.relay.put(self._batch)
            self._batch = []
        self._tick = k if self._tick is None else max(self._tick, k)
        self._batch.append(sample)

    # --- whole series at once (the file; a live viewer had them tick by tick) ----------------
    def scalar_columns(self, path: str, ticks: Any, values: Any) -> None:
        if self.enabled:
            columns.send_scalars(self.stream, path, ticks, values, self.ts_s)

    def pose_columns(self, path: str, ticks: Any, translations: Any, quaternions_xyzw: Any) -> None:
        if self.enabled:
            columns.send_poses(self.stream, path, ticks, translations, quaternions_xyzw, self.ts_s)

    def points_columns(self, path: str, ticks: Any, positions: list[Any]) -> None:
        if self.enabled and len(positions):
            columns.send_points(self.stream, path, ticks, positions, self.ts_s)

    def strips_columns(self, path: str, ticks: Any, strips: list[list[Any]]) -> None:
        if self.enabled and len(strips):
            columns.send_strips(self.stream, path, ticks, strips, self.ts_s)

    # --- both, at once --------------------------------------------------------------------
    def static(self, path: str, kind: str, **fields: Any) -> None:
        """Something that does not change over the run (a body's shape, a footstep): the
        archetype `rr.<kind>(**fields)` (common/viz/columns.py build)."""
        if not self.enabled:
            return
        self.stream.log(path, columns.build(kind, fields), static=True)
        if self.relay is not None:
            self.relay.put([("static", path, None, kind, fields)])

    def styles(self, styles: dict[str, SeriesStyle]) -> None:
        """Each plotted series' legend name and colour (static, on its entity)."""
        if not self.enabled:
            return
        for path, style in styles.items():
            self.static(
                path, "SeriesLines", names=style.name, colors=[style.colour], widths=style.width
            )

    def blueprint(self, layout: RunLayout) -> None:
        """The viewer layout of the run (only one process sends it; a live viewer gets the
        layout's description and builds the same: a blueprint does not survive pickling)."""
        if not self.enabled:
            return
        self.stream.send_blueprint(run_blueprint(layout))
        if self.relay is not None:
            self.relay.put(("blueprint", layout))

    def log(self, k: int, path: str, kind: str, **fields: Any) -> None:
        """The archetype `rr.<kind>(**fields)` at tick k, sent as it comes (a camera frame, its
        detections), to the file and to a live viewer."""
        if not self.enabled:
            return
        sample = ("logged", path, k, kind, fields)
        columns.send_samples(self.stream, [sample], self.ts_s)
        if self.relay is not None:
            self.live_sample(k, sample)

    def text(self, k: int, path: str, message: str, level: str = "INFO") -> None:
        """A line of the run's event log at tick k (from any thread)."""
        if not self.enabled:
            return
        sample = ("text", path, k, message, level)
        columns.send_samples(self.stream, [sample], self.ts_s)
        if self.relay is not None:
            self.relay.put([sample])

    def _send_now_and_then(self) -> None:
        """What was buffered goes out as columns every SEND_EVERY_S of wall time (and the file
        is flushed), so a process killed mid-run loses at most that much of its recording."""
        if time.monotonic() - self._sent_at >= SEND_EVERY_S:
            self._send_buffered()
            self.stream.flush(timeout_sec=0.0)
            self._sent_at = time.monotonic()

    def close(self) -> None:
        """Send what was buffered (columnar), flush the file, end the live stream."""
        if not self.enabled:
            return
        if self.relay is not None:
            if self._batch:
                self.relay.put(self._batch)
                self._batch = []
            self.relay.close()
            if self.relay.dropped:
                log.warning(
                    "%s: %d of %d batches were not streamed to the live viewer (it did not "
                    "keep up); %s has them all",
                    self.role,
                    self.relay.dropped,
                    self.relay.sent + self.relay.dropped,
                    self.path,
                )
        self._send_buffered()
        self.stream.flush()
        log.info("%s: recording saved to %s", self.role, self.path)

    def _send_buffered(self) -> None:
        """The buffered series, as columns."""
        for path, samples in self._scalars.items():
            ticks = np.array([k for k, _ in samples])
            self.scalar_columns(path, ticks, np.array([v for _, v in samples]))
        for path, poses in self._poses.items():
            ticks = np.array([k for k, _, _ in poses])
            quaternions = [q for _, _, q in poses]
            self.pose_columns(
                path,
                ticks,
                np.array([t for _, t, _ in poses], dtype=float),
                None if quaternions[0] is None else np.array(quaternions, dtype=float),
            )
        self._scalars.clear()
        self._poses.clear()

    def live_report(self) -> dict[str, Any] | None:
        """What the live stream passed on and dropped (None when there is none)."""
        if self.relay is None:
            return None
        return {"url": self.relay.url, "batches": self.relay.sent, "dropped": self.relay.dropped}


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
