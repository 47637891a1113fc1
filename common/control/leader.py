"""The leader's controller: ZMP preview control of Eq. 13, open or closed loop."""

from __future__ import annotations

import numpy as np

from common.control.controller import (
    ControlOutput,
    LawOptions,
    LeaderSample,
    PreviewController,
    TickController,
)
from common.control.lipm import Array, CartTableModel
from common.control.preview import LoopMode, Measurement, ReferenceTrack


class LeaderController(PreviewController):
    """Tracks the task's ZMP reference with Eq. 13 (baseline or improved gains). The follower
    runs one too once it stops: its own walk to a stand."""

    def step(self, k: int, measured: Measurement | None = None) -> ControlOutput:
        """Control for tick k: e = p − p_ref at the tick the measured ZMP belongs to."""
        state, zmp, zmp_tick = self._observe(k, measured)
        reference = self.reference.at(zmp_tick)
        return self._act(state, zmp - reference, reference, self.preview_sums.at(k))

    def control(
        self, k: int, measured: Measurement | None, leader: LeaderSample | None
    ) -> ControlOutput:
        return self.step(k, measured)


def after_stop_tracker(
    controller: TickController,
    model: CartTableModel,
    samples: Array,
    first_tick: int,
    state: Array,
) -> TickController:
    """After a safety stop: Eq. 13 on the robot's own (stopped) walk's ZMP `samples` from
    `first_tick` on, the cumulative error kept (bumpless). A leader's controller takes them as
    its reference's tail; a follower's is replaced by a leader's controller that shares its
    law and error share (no multibody offset: that was planned for the walk that stopped)."""
    law = controller.law
    if isinstance(controller, LeaderController):
        controller.reference.replace_from(first_tick, samples)
        return controller
    own = ReferenceTrack(np.asarray(samples), law.gains.preview_steps, first_tick=first_tick)
    options = getattr(controller, "options", LawOptions())
    shares = LawOptions(options.error_share, standing_share=options.standing_share)
    replacement = LeaderController(model, law.gains, own, LoopMode.CLOSED, state, shares)
    replacement.law = law  # the cumulative sum carries on (bumpless)
    return replacement
