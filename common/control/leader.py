"""The leader's controller: ZMP preview control of Eq. 13, open or closed loop."""

from __future__ import annotations

from common.control.controller import ControlOutput, LeaderSample, PreviewController
from common.control.preview import Measurement


class LeaderController(PreviewController):
    """Tracks the task's ZMP reference with Eq. 13 (baseline or improved gains). The follower
    runs one too once it stops: its own walk to a stand."""

    def step(self, k: int, measured: Measurement | None = None) -> ControlOutput:
        """Control for tick k: e = p − p_ref at the tick the measured ZMP belongs to."""
        state, zmp, zmp_tick = self._observe(k, measured)
        reference = self.reference.at(zmp_tick)
        preview = self._preview(k, self.reference.window(k))
        return self._act(state, zmp - reference, reference, preview)

    def control(
        self, k: int, measured: Measurement | None, leader: LeaderSample | None
    ) -> ControlOutput:
        return self.step(k, measured)
