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
        self.version = 0  # counts the changes of its samples (PreviewSums rebuilds on one)
        self._set(samples)

    def _set(self, samples: Array) -> None:
        tail = np.repeat(samples[-1:], self.preview_steps + 1, axis=0)
        self._padded = np.vstack([samples, tail])
        self.length = samples.shape[0]
        self.version += 1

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
        self._gx_floats = [float(g) for g in self._gx]
        self.error_sum = np.zeros(2)

    def step(self, state: Array, error: Array, preview: Array) -> Array:
        """Jerk (2,) for a (3, 2) state, this tick's error (2,) and the (N_L, 2) preview."""
        return self.step_summed(state, error, np.dot(self._gp, preview))

    def step_summed(self, state: Array, error: Array, preview_sum: Array) -> Array:
        """step() given the preview's term Σ_j Gp(j)·p_ref(k+j) (2,) (PreviewSums), on plain
        floats (Gx·X as three products and two sums per axis)."""
        (ex, ey), (px, py) = error.tolist(), preview_sum.tolist()
        total = self.error_sum
        sx, sy = total.tolist()
        sx, sy = sx + ex, sy + ey
        total[0], total[1] = sx, sy
        (x0, y0), (x1, y1), (x2, y2) = state.tolist()
        g0, g1, g2 = self._gx_floats
        gi = self._gi
        return np.array(
            [
                -(gi * sx + (g0 * x0 + g1 * x1 + g2 * x2) + px),
                -(gi * sy + (g0 * y0 + g1 * y1 + g2 * y2) + py),
            ]
        )


class PreviewSums:
    """The preview's term of Eq. 13, Σ_{j=1..N_L} Gp(j)·(p_ref(k+j) − p_links(k+j)) (2,), for
    every tick k of a reference, computed once per reference (and again when its samples
    change): it depends on the plan and k alone. `links` (n, 2): the links' own ZMP from tick 0
    on, taken off the preview (zero beyond its end; None: none). Each row is the dot product
    the law would take of that tick's window, to the bit."""

    def __init__(self, gp: Array, track: ReferenceTrack, links: Array | None = None) -> None:
        self._gp = np.ascontiguousarray(gp)
        self.total = float(np.sum(self._gp))  # Σ Gp(j): what a shift of the whole window adds
        self._track = track
        steps = track.preview_steps
        self._links = None if links is None else np.vstack([links, np.zeros((steps + 1, 2))])
        self._build()

    def _build(self) -> None:
        track, links, steps = self._track, self._links, self._track.preview_steps
        n_links = 0 if links is None else len(links) - steps - 1
        rows = []  # beyond the last row every window is the held tail
        for k in range(track.first_tick, max(track.first_tick + track.length, n_links) + 1):
            window = track.window(k)
            if links is not None:
                start = min(k + 1, len(links) - steps)
                window = window - links[start : start + steps]
            rows.append(np.dot(self._gp, window))
        self._rows = rows
        self._version = track.version

    def at(self, k: int) -> Array:
        """The term (2,) at tick k (a shared array: never change it)."""
        track = self._track
        if track.version != self._version:
            self._build()
        if k < track.first_tick:
            raise ControlError(f"tick {k} is before the reference starts")
        rows = self._rows
        return rows[min(k - track.first_tick, len(rows) - 1)]
