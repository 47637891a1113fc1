"""The leader's controller: ZMP preview control of Eq. 13, open or closed loop."""

from __future__ import annotations

from common.control.controller import ControlOutput, PreviewController
from common.control.preview import Measurement


class LeaderController(PreviewController):
    """Tracks the task's ZMP reference with Eq. 13 (baseline or improved gains)."""

    def step(self, k: int, measured: Measurement | None = None) -> ControlOutput:
        """Control for tick k: e = p − p_ref at the tick the measured ZMP belongs to."""
        state, zmp, zmp_tick = self._observe(k, measured)
        reference = self.reference.at(zmp_tick)
        return self._act(state, zmp - reference, reference, self.reference.window(k))
