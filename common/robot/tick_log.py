"""A robot's own view of each tick in the run's recording (common/viz/recorder.py): its
measured ZMP beside the reference of the tick it belongs to (as the metrics pair them), its
CoM estimate, and what arrived of the peer (latency, losses; the follower's prediction
horizon). docs/physics.md lists the entities."""

from __future__ import annotations

from common.clock import Timebase
from common.control.controller import LeaderSample
from common.protocol.messages import RobotState
from common.robot.peer import PeerFeed
from common.viz.recorder import RunRecorder

REFERENCES_KEPT = 64  # ticks of own ZMP references kept to pair a lagging measurement with
MM = 1000.0


class TickLog:
    """One robot's per-tick series (nothing when the recorder is off)."""

    def __init__(self, recorder: RunRecorder, role: str, peer: str, time: Timebase) -> None:
        self.recorder = recorder
        self.role, self.peer = role, peer
        self.time = time
        self._references: dict[int, tuple[float, float]] = {}  # tick → own ZMP reference

    def log(self, k: int, state: RobotState, feed: PeerFeed, sample: LeaderSample | None) -> None:
        """Tick k's state (its ZMP of tick `state.zmp_tick`), the peer's arrivals since the
        last tick (taken from the feed) and the leader sample the follower predicted from."""
        arrivals = feed.take_arrivals()
        recorder = self.recorder
        self._references[k] = state.zmp_reference
        self._references.pop(k - REFERENCES_KEPT, None)
        if not recorder.enabled:
            return
        role, ts_ms = self.role, self.time.ts_s * MM
        zmp_k = state.zmp_tick
        reference = self._references.get(zmp_k, state.zmp_reference)
        for i, axis in enumerate("xy"):
            measured = state.zmp_measured[i] * MM
            recorder.scalar(zmp_k, f"{role}/zmp/{axis}/measured", measured)
            recorder.scalar(zmp_k, f"{role}/zmp/{axis}/reference", reference[i] * MM)
            recorder.scalar(zmp_k, f"{role}/zmp/error/{axis}", measured - reference[i] * MM)
        recorder.scalar(k, f"{role}/com/x/estimate", state.com_x[0] * MM)
        recorder.scalar(k, f"{role}/com/y/estimate", state.com_y[0] * MM)
        link = f"network/{self.peer}_to_{role}"
        for tick, arrived_ns in arrivals:
            recorder.scalar(k, f"{link}/latency_ms", (arrived_ns - self.time.ns(tick)) / 1e6)
        recorder.scalar(k, f"{link}/lost", feed.lost)
        if feed.latest is not None:
            recorder.scalar(k, f"{link}/age_ms", (k - feed.latest.tick) * ts_ms)
        if sample is not None and role == "follower":
            recorder.scalar(k, "network/follower/prediction_horizon_ms", (k - sample.tick) * ts_ms)
