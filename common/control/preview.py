"""The preview control law of Eqs. 13 and 22 and the reference it looks ahead on."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from common.control.gains import PreviewGains
from common.control.lipm import Array
from common.errors import ControlError


class LoopMode(enum.StrEnum):
    """Where the controller's state and ZMP come from each tick."""

    OPEN = "open"  # its own cart-table model (the model ZMP)
    CLOSED = "closed"  # a measured CoM state and ZMP fed in each tick


@dataclass(frozen=True)
class Measurement:
    """What a robot measures of itself at one tick, in its own frame."""

    com_state: Array  # (3, 2): [x, ẋ, ẍ] per axis
    zmp_m: Array  # (2,)
    zmp_tick: int | None = None  # the tick the ZMP belongs to, when sensing lags (else: now)
    standing: bool = False  # in the final stand after its walk (Motion.walked): the sum's share


class ReferenceTrack:
    """A sampled ZMP reference p_ref(k) (n, 2) from tick `first_tick` on, held at its first
    value before and at its last value beyond its end."""

    def __init__(self, samples: Array, preview_steps: int, first_tick: int = 0) -> None:
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 2 or samples.shape[1] != 2 or samples.shape[0] < 1:
            raise ControlError(f"a reference is (n, 2) samples, got shape {samples.shape}")
        self.preview_steps = preview_steps
        self.first_tick = first_tick
        self._set(samples)

    def _set(self, samples: Array) -> None:
        tail = np.repeat(samples[-1:], self.preview_steps + 1, axis=0)
        self._padded = np.vstack([samples, tail])
        self.length = samples.shape[0]

    def replace_from(self, k: int, samples: Array) -> None:
        """From tick k on, the reference is `samples` (held at its last value after)."""
        head = self._padded[: max(0, min(k - self.first_tick, self.length))]
        self._set(np.vstack([head, np.asarray(samples, dtype=float)]))

    def at(self, k: int) -> Array:
        """p_ref(k) (2,)."""
        return self._padded[min(max(k - self.first_tick, 0), self.length + self.preview_steps)]

    def window(self, k: int) -> Array:
        """p_ref(k+1 … k+N_L) as an (N_L, 2) view."""
        if k < self.first_tick:
            raise ControlError(f"tick {k} is before the reference starts")
        start = min(k - self.first_tick, self.length) + 1
        return self._padded[start : start + self.preview_steps]

    @property
    def samples(self) -> Array:
        """The reference as given, without the held tail."""
        return self._padded[: self.length]


class PreviewLaw:
    """u(k) = −Gi·Σ_{i≤k} e(i) − Gx·X(k) − Σ_{j=1..N_L} Gp(j)·p_ref(k+j), both axes (Eq. 13).

    The follower's law (Eq. 22) is the same with the formation error of Eq. 20 for e.
    The baseline controller has Gi = 0: its accumulated error never acts.
    """

    def __init__(self, gains: PreviewGains) -> None:
        self.gains = gains
        self._gi = gains.gi
        self._gx = np.ascontiguousarray(gains.gx)
        self._gp = np.ascontiguousarray(gains.gp)
        self.error_sum = np.zeros(2)

    def step(self, state: Array, error: Array, preview: Array) -> Array:
        """Jerk (2,) for a (3, 2) state, this tick's error (2,) and the (N_L, 2) preview."""
        self.error_sum += error
        return -(self._gi * self.error_sum + np.dot(self._gx, state) + np.dot(self._gp, preview))
