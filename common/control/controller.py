"""What the leader's and the follower's controllers share: the law, the loop mode, the output."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.gains import PreviewGains
from common.control.lipm import Array, CartTableModel
from common.control.preview import LoopMode, Measurement, PreviewLaw, ReferenceTrack
from common.errors import ControlError


@dataclass(slots=True)
class ControlOutput:
    """One tick of a robot controller, in the robot's own frame."""

    jerk: Array  # (2,) u(k)
    error_m: Array  # (2,) e(k) that entered the cumulative sum
    reference_m: Array  # (2,) p_ref(k)
    state: Array  # (3, 2) X(k) the law acted on

    def next_state(self, model: CartTableModel) -> Array:
        """X(k+1) = A·X(k) + B·u(k) (Eq. 10): the CoM target for the next tick."""
        return model.step(self.state, self.jerk)


class PreviewController:
    """A preview law (Eq. 13 or 22) fed from its own model (open loop) or a measurement."""

    def __init__(
        self,
        model: CartTableModel,
        gains: PreviewGains,
        reference: ReferenceTrack,
        mode: LoopMode,
        initial_state: Array,
    ) -> None:
        if reference.preview_steps != gains.preview_steps:
            raise ControlError(
                f"reference previews {reference.preview_steps} steps, gains {gains.preview_steps}"
            )
        self.model = model
        self.reference = reference
        self.mode = mode
        self.law = PreviewLaw(gains)
        self._model_state = np.array(initial_state, dtype=float)
        self.preview_offset: Array | None = None  # (n, 2) subtracted from the preview
        self.error_share: Array = np.ones(2)  # of e(k) per axis the cumulative term sums

    def offset_window(self, k: int) -> Array:
        """preview_offset(k+1 … k+N_L) (N_L, 2); zero where none is given."""
        steps = self.law.gains.preview_steps
        out = np.zeros((steps, 2))
        if self.preview_offset is not None:
            part = self.preview_offset[k + 1 : k + 1 + steps]
            out[: len(part)] = part
        return out

    def _observe(self, k: int, measured: Measurement | None) -> tuple[Array, Array, int]:
        """(X(k), p, the tick p belongs to): the model's in open loop, measured in closed."""
        if self.mode is LoopMode.OPEN:
            return self._model_state, self.model.zmp(self._model_state), k
        if measured is None:
            raise ControlError("a closed-loop controller needs a measurement every tick")
        zmp_tick = k if measured.zmp_tick is None else measured.zmp_tick
        return measured.com_state, measured.zmp_m, zmp_tick

    def _act(self, state: Array, error: Array, reference: Array, preview: Array) -> ControlOutput:
        """Apply the law (the error weighted per axis by `error_share`); in open loop advance
        the controller's own model."""
        error = error * self.error_share
        jerk = self.law.step(state, error, preview)
        if self.mode is LoopMode.OPEN:
            self._model_state = self.model.step(state, jerk)
        return ControlOutput(jerk, error, reference, state)
