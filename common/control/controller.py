"""What the leader's and the follower's controllers share: the law, the loop mode, the output,
and the options they are built with (never patched afterwards)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from common.control.gains import PreviewGains
from common.control.lipm import Array, CartTableModel
from common.control.preview import (
    LoopMode,
    Measurement,
    PreviewLaw,
    PreviewSums,
    ReferenceTrack,
)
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


@dataclass(frozen=True)
class LeaderSample:
    """The leader's actual ZMP at one of its ticks, in the leader's frame (what the follower
    receives)."""

    tick: int
    zmp_m: Array  # (2,)


@dataclass(frozen=True)
class LawOptions:
    """How a robot's body bends the paper's law: how much of each axis's error the cumulative
    term sums (1, 1 is Eq. 13) until and after the walk (its final stand; None: as before;
    `Measurement.standing` says which), and the links' own ZMP (n, 2) taken off the preview
    (the multibody feedforward; None: none)."""

    error_share: tuple[float, float] = (1.0, 1.0)
    preview_offset: Array | None = None
    standing_share: tuple[float, float] | None = None


NO_OPTIONS = LawOptions()  # the paper's law as printed


def links_zmp_at(offset: Array | None, k: int) -> Array:
    """Row k (2,) of a links' ZMP table (n, 2); zero where there is none (no table, k outside)."""
    if offset is None or not 0 <= k < len(offset):
        return np.zeros(2)
    return np.asarray(offset[k])


class TickController(Protocol):
    """A robot's controller as its body runs it: one tick, the law with its cumulative sum."""

    law: PreviewLaw
    reference: ReferenceTrack

    def offset_at(self, k: int) -> Array: ...

    def control(
        self, k: int, measured: Measurement | None, leader: LeaderSample | None
    ) -> ControlOutput: ...


class PreviewController:
    """A preview law (Eq. 13 or 22) fed from its own model (open loop) or a measurement."""

    def __init__(
        self,
        model: CartTableModel,
        gains: PreviewGains,
        reference: ReferenceTrack,
        mode: LoopMode,
        initial_state: Array,
        options: LawOptions = NO_OPTIONS,
        preview_track: ReferenceTrack | None = None,
    ) -> None:
        """`preview_track`: what the preview looks ahead on when it is not `reference` (a
        follower's: the leader's plan in its own frame)."""
        if reference.preview_steps != gains.preview_steps:
            raise ControlError(
                f"reference previews {reference.preview_steps} steps, gains {gains.preview_steps}"
            )
        self.model = model
        self.reference = reference
        self.mode = mode
        self.law = PreviewLaw(gains)
        self._model_state = np.array(initial_state, dtype=float)
        self.options = options
        self._walking_share = np.asarray(options.error_share, dtype=float)
        standing = options.standing_share
        self._standing_share = self._walking_share if standing is None else np.asarray(standing)
        self._error_share = self._walking_share  # this tick's (_observe)
        self._offset = options.preview_offset
        ahead = reference if preview_track is None else preview_track
        self.preview_sums = PreviewSums(gains.gp, ahead, options.preview_offset)

    def offset_window(self, k: int) -> Array:
        """preview_offset(k+1 … k+N_L) (N_L, 2); zero where none is given."""
        steps = self.law.gains.preview_steps
        out = np.zeros((steps, 2))
        if self._offset is not None:
            part = self._offset[k + 1 : k + 1 + steps]
            out[: len(part)] = part
        return out

    def offset_at(self, k: int) -> Array:
        """The links' own ZMP (2,) planned for tick k (zero where none is given)."""
        return links_zmp_at(self._offset, k)

    def _observe(self, k: int, measured: Measurement | None) -> tuple[Array, Array, int]:
        """(X(k), p, the tick p belongs to): the model's in open loop, measured in closed
        (which also says the error share _act sums: standing or walking)."""
        if self.mode is LoopMode.OPEN:
            return self._model_state, self.model.zmp(self._model_state), k
        if measured is None:
            raise ControlError("a closed-loop controller needs a measurement every tick")
        self._error_share = self._standing_share if measured.standing else self._walking_share
        zmp_tick = k if measured.zmp_tick is None else measured.zmp_tick
        return measured.com_state, measured.zmp_m, zmp_tick

    def _act(
        self, state: Array, error: Array, reference: Array, preview_sum: Array
    ) -> ControlOutput:
        """Apply the law (the error weighted per axis by the error share) with the preview's
        term (PreviewSums); in open loop advance the controller's own model."""
        (ex, ey), (wx, wy) = error.tolist(), self._error_share.tolist()
        error = np.array([ex * wx, ey * wy])
        jerk = self.law.step_summed(state, error, preview_sum)
        if self.mode is LoopMode.OPEN:
            self._model_state = self.model.step(state, jerk)
        return ControlOutput(jerk, error, reference, state)
