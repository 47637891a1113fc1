"""Seeded, netem-like impairments of one directed link, decided per message.

The kernel here has no netem, so latency injection lives in our transport. A link decides, for
each message sent at time t, when its copies arrive (none if lost): fixed delay, jitter
(uniform, normal, Pareto), Bernoulli or Gilbert–Elliott loss, duplication, reordering, a
one-way partition window and a paused-sender window. The decision is pure and seeded, so the
same seed gives the same delivery sequence; the times are in whatever clock the caller uses
(sim time in lockstep runs, wall time otherwise).
"""

from __future__ import annotations

import enum
import math
import random
from dataclasses import dataclass, field

from common.errors import TandemError

_NS = 1_000_000_000
LATENCY_BINS_MS = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)


class ImpairmentError(TandemError):
    """An impairment configuration that makes no sense."""


class JitterKind(enum.StrEnum):
    NONE = "none"
    UNIFORM = "uniform"  # ± scale
    NORMAL = "normal"  # standard deviation scale (delay clipped at 0)
    PARETO = "pareto"  # extra delay: Pareto(shape, minimum = scale) − scale, heavy-tailed, ≥ 0


@dataclass(frozen=True)
class Jitter:
    kind: JitterKind = JitterKind.NONE
    scale_s: float = 0.0
    shape: float = 3.0  # Pareto α

    def __post_init__(self) -> None:
        if self.scale_s < 0 or (self.kind is JitterKind.PARETO and self.shape <= 1):
            raise ImpairmentError("jitter needs scale ≥ 0 (and Pareto shape > 1 for a mean)")

    def sample_s(self, rng: random.Random) -> float:
        if self.kind is JitterKind.UNIFORM:
            return rng.uniform(-self.scale_s, self.scale_s)
        if self.kind is JitterKind.NORMAL:
            return rng.gauss(0.0, self.scale_s)
        if self.kind is JitterKind.PARETO:
            return self.scale_s * (rng.paretovariate(self.shape) - 1.0)
        return 0.0


@dataclass(frozen=True)
class Loss:
    """Bernoulli loss (`rate`), or Gilbert–Elliott when `p_good_to_bad` > 0.

    Gilbert–Elliott: a two-state chain stepped once per message; in the good state a message
    is lost with `loss_good`, in the bad state with `loss_bad`. With loss_good = 0 and
    loss_bad = 1 the mean burst length is 1 / p_bad_to_good and the loss rate
    p_gb / (p_gb + p_bg).
    """

    rate: float = 0.0  # Bernoulli only: with Gilbert–Elliott the chain sets the rate
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("rate", "p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ImpairmentError(
                    f"loss.{name} must be a probability, got {getattr(self, name)}"
                )
        if self.p_good_to_bad > 0 and self.p_bad_to_good == 0:
            raise ImpairmentError("loss.p_bad_to_good must be > 0: the bad state would never end")

    @property
    def gilbert_elliott(self) -> bool:
        return self.p_good_to_bad > 0

    @classmethod
    def in_bursts(cls, rate: float, mean_burst: float) -> Loss:
        """Gilbert–Elliott losing `rate` of the messages in bursts of `mean_burst` on average
        (p_bg = 1 / burst, p_gb = rate · p_bg / (1 − rate))."""
        if mean_burst < 1.0:
            raise ImpairmentError(f"a mean burst is at least one message, got {mean_burst}")
        if not 0.0 <= rate < 1.0:
            raise ImpairmentError(f"a burst loss rate must be in [0, 1), got {rate}")
        leave = 1.0 / mean_burst
        return cls(rate=rate, p_good_to_bad=rate * leave / (1.0 - rate), p_bad_to_good=leave)


@dataclass(frozen=True)
class Window:
    """[start, end) in seconds since the link's origin."""

    start_s: float
    end_s: float

    def __post_init__(self) -> None:
        if not self.end_s > self.start_s >= 0:
            raise ImpairmentError(f"window needs 0 ≤ start < end, got {self.start_s}, {self.end_s}")

    def contains(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


@dataclass(frozen=True)
class ImpairmentConfig:
    """Everything one directed link does to its messages."""

    delay_s: float = 0.0
    jitter: Jitter = field(default_factory=Jitter)
    loss: Loss = field(default_factory=Loss)
    duplicate: float = 0.0  # probability of a second copy (with its own jitter)
    reorder: float = 0.0  # probability of holding a message back by reorder_delay_s
    reorder_delay_s: float = 0.0
    partition: Window | None = None  # messages sent inside are dropped (one way)
    pause: Window | None = None  # messages sent inside are held until its end (a stopped sender)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.delay_s < 0 or self.reorder_delay_s < 0:
            raise ImpairmentError("delays must be ≥ 0 s")
        if not (0 <= self.duplicate <= 1 and 0 <= self.reorder <= 1):
            raise ImpairmentError("duplicate and reorder are probabilities")

    @property
    def is_clean(self) -> bool:
        return self == ImpairmentConfig(seed=self.seed)


@dataclass
class LinkStats:
    """Per-link counters and a latency histogram, readable at the end of a run."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    histogram: list[int] = field(default_factory=lambda: [0] * len(LATENCY_BINS_MS))
    latency_sum_s: float = 0.0
    latency_max_s: float = 0.0

    def record_delivery(self, latency_s: float) -> None:
        self.delivered += 1
        self.latency_sum_s += latency_s
        self.latency_max_s = max(self.latency_max_s, latency_s)
        ms = latency_s * 1e3
        index = max(i for i, edge in enumerate(LATENCY_BINS_MS) if ms >= edge) if ms >= 0 else 0
        self.histogram[index] += 1

    def as_dict(self) -> dict[str, object]:
        mean = self.latency_sum_s / self.delivered if self.delivered else 0.0
        return {
            "sent": self.sent,
            "delivered": self.delivered,
            "dropped": self.dropped,
            "duplicated": self.duplicated,
            "reordered": self.reordered,
            "latency_mean_ms": mean * 1e3,
            "latency_max_ms": self.latency_max_s * 1e3,
            "latency_histogram_ms": {
                f">={edge:g}": count
                for edge, count in zip(LATENCY_BINS_MS, self.histogram, strict=True)
            },
        }


class ImpairedLink:
    """Decides each message's fate on one directed link; counts what happened."""

    def __init__(self, config: ImpairmentConfig, origin_ns: int) -> None:
        self.config = config
        self.origin_ns = origin_ns
        self.stats = LinkStats()
        self._rng = random.Random(config.seed)
        self._bad = False
        self._highest_delivered_seq = -1

    def _lost(self) -> bool:
        loss, rng = self.config.loss, self._rng
        if not loss.gilbert_elliott:
            return loss.rate > 0 and rng.random() < loss.rate
        if self._bad:
            self._bad = rng.random() >= loss.p_bad_to_good
        else:
            self._bad = rng.random() < loss.p_good_to_bad
        return rng.random() < (loss.loss_bad if self._bad else loss.loss_good)

    def _one_delay_s(self) -> float:
        cfg = self.config
        delay = max(0.0, cfg.delay_s + cfg.jitter.sample_s(self._rng))
        if cfg.reorder > 0 and self._rng.random() < cfg.reorder:
            delay += cfg.reorder_delay_s
        return delay

    def plan(self, send_ns: int) -> list[int]:
        """Arrival times (ns, same clock as send_ns) of a message's copies; [] if it is lost."""
        cfg = self.config
        self.stats.sent += 1
        since_s = (send_ns - self.origin_ns) / _NS
        if (cfg.partition is not None and cfg.partition.contains(since_s)) or self._lost():
            self.stats.dropped += 1
            return []
        release_ns = send_ns
        if cfg.pause is not None and cfg.pause.contains(since_s):
            release_ns = self.origin_ns + math.ceil(cfg.pause.end_s * _NS)
        arrivals = [release_ns + round(self._one_delay_s() * _NS)]
        if cfg.duplicate > 0 and self._rng.random() < cfg.duplicate:
            self.stats.duplicated += 1
            arrivals.append(release_ns + round(self._one_delay_s() * _NS))
        return arrivals

    def on_delivered(self, seq: int, send_ns: int, arrive_ns: int) -> None:
        """Account for a copy handed to the receiver (reordering is seen here)."""
        if seq < self._highest_delivered_seq:
            self.stats.reordered += 1
        self._highest_delivered_seq = max(self._highest_delivered_seq, seq)
        self.stats.record_delivery((arrive_ns - send_ns) / _NS)
