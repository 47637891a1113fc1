"""The leader's controller: ZMP preview control of Eq. 13, open or closed loop."""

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


def resolve_measurement(
    mode: LoopMode, model: CartTableModel, model_state: Array, measured: Measurement | None
) -> tuple[Array, Array]:
    """(X(k), p(k)) the law acts on: the model's in open loop, the measured ones in closed."""
    if mode is LoopMode.OPEN:
        return model_state, model.zmp(model_state)
    if measured is None:
        raise ControlError("a closed-loop controller needs a measurement every tick")
    return measured.com_state, measured.zmp_m


class LeaderController:
    """Tracks the task's ZMP reference with Eq. 13 (baseline or improved gains)."""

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

    def step(self, k: int, measured: Measurement | None = None) -> ControlOutput:
        """Control for tick k."""
        state, zmp = resolve_measurement(self.mode, self.model, self._model_state, measured)
        reference = self.reference.at(k)
        error = zmp - reference
        jerk = self.law.step(state, error, self.reference.window(k))
        if self.mode is LoopMode.OPEN:
            self._model_state = self.model.step(state, jerk)
        return ControlOutput(jerk, error, reference, state)
