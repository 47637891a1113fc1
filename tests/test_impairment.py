"""Impairment statistics match their configuration (sim time: pure, seeded decisions)."""

from __future__ import annotations

import statistics

import pytest

from common.transport.impairment import (
    ImpairedLink,
    ImpairmentConfig,
    ImpairmentError,
    Jitter,
    JitterKind,
    Loss,
    Window,
)

N = 10_000
PERIOD_NS = 10_000_000  # one message a tick


def _run(config: ImpairmentConfig, n: int = N) -> tuple[ImpairedLink, list[list[int]]]:
    link = ImpairedLink(config, origin_ns=0)
    return link, [link.plan(k * PERIOD_NS) for k in range(n)]


def _delays_s(plans: list[list[int]]) -> list[float]:
    return [(arrivals[0] - k * PERIOD_NS) / 1e9 for k, arrivals in enumerate(plans) if arrivals]


def test_bernoulli_loss_rate_within_one_point() -> None:
    link, plans = _run(ImpairmentConfig(loss=Loss(rate=0.05), seed=7))
    lost = sum(1 for p in plans if not p) / N
    assert abs(lost - 0.05) < 0.01
    assert link.stats.dropped == sum(1 for p in plans if not p)


@pytest.mark.parametrize(
    ("jitter", "mean_s", "std_s"),
    [
        (Jitter(JitterKind.UNIFORM, 0.020), 0.050, 0.020 / 3**0.5),
        (Jitter(JitterKind.NORMAL, 0.010), 0.050, 0.010),
        # Pareto(α, xm) − xm: mean xm/(α−1), std xm·sqrt(α/((α−1)²(α−2)))
        (
            Jitter(JitterKind.PARETO, 0.010, 4.5),
            0.050 + 0.010 / 3.5,
            0.010 * (4.5 / (3.5**2 * 2.5)) ** 0.5,
        ),
    ],
    ids=["uniform", "normal", "pareto"],
)
def test_delay_mean_and_deviation_within_10_percent(
    jitter: Jitter, mean_s: float, std_s: float
) -> None:
    _, plans = _run(ImpairmentConfig(delay_s=0.050, jitter=jitter, seed=11))
    delays = _delays_s(plans)
    assert statistics.fmean(delays) == pytest.approx(mean_s, rel=0.10)
    assert statistics.pstdev(delays) == pytest.approx(std_s, rel=0.10)
    assert min(delays) >= 0.0


def test_gilbert_elliott_burst_length_and_rate() -> None:
    """p_gb = 0.02, p_bg = 0.25: bursts of 1/p_bg = 4 on average (±10 %), loss 2/27 (±1 pt).

    10⁵ messages (≈ 1 850 bursts) keep the sampling error of the mean burst near 2 %.
    """
    loss = Loss(p_good_to_bad=0.02, p_bad_to_good=0.25)
    _, plans = _run(ImpairmentConfig(loss=loss, seed=3), n=100_000)
    bursts: list[int] = []
    run = 0
    for arrivals in plans:
        if not arrivals:
            run += 1
        elif run:
            bursts.append(run)
            run = 0
    assert statistics.fmean(bursts) == pytest.approx(4.0, rel=0.10)
    lost = sum(bursts) / len(plans)
    assert abs(lost - 0.02 / 0.27) < 0.01


def test_same_seed_same_delivery_sequence_other_seed_differs() -> None:
    config = ImpairmentConfig(
        delay_s=0.02,
        jitter=Jitter(JitterKind.NORMAL, 0.01),
        loss=Loss(rate=0.1),
        duplicate=0.05,
        reorder=0.05,
        reorder_delay_s=0.03,
        seed=5,
    )
    _, first = _run(config)
    _, again = _run(config)
    _, other = _run(ImpairmentConfig(**{**config.__dict__, "seed": 6}))
    assert first == again
    assert first != other


def test_duplicates_and_reordering_are_counted() -> None:
    config = ImpairmentConfig(
        delay_s=0.005, duplicate=0.05, reorder=0.05, reorder_delay_s=0.05, seed=9
    )
    link, plans = _run(config)
    copies = sum(len(p) - 1 for p in plans)
    assert abs(copies / N - 0.05) < 0.01
    assert link.stats.duplicated == copies
    deliveries = sorted((arrive, seq) for seq, arrivals in enumerate(plans) for arrive in arrivals)
    for arrive, seq in deliveries:
        link.on_delivered(seq, seq * PERIOD_NS, arrive)
    # a held-back message arrives after about 5 later ones: ~5 % of messages are overtaken
    assert 0.04 < link.stats.reordered / N < 0.07
    assert link.stats.delivered == len(deliveries)


def test_partition_drops_and_pause_holds() -> None:
    """One-way partition [1, 2) s: everything sent then is lost. Pause [3, 4) s: held and
    released at 4 s plus the link delay."""
    config = ImpairmentConfig(delay_s=0.01, partition=Window(1.0, 2.0), pause=Window(3.0, 4.0))
    _, plans = _run(config, n=500)
    for k, arrivals in enumerate(plans):
        t = k * PERIOD_NS / 1e9
        if 1.0 <= t < 2.0:
            assert arrivals == []
        elif 3.0 <= t < 4.0:
            assert arrivals == [4_010_000_000]
        else:
            assert arrivals == [k * PERIOD_NS + 10_000_000]


def test_nonsense_configurations_are_refused() -> None:
    with pytest.raises(ImpairmentError, match="probability"):
        Loss(rate=1.5)
    with pytest.raises(ImpairmentError, match="never end"):
        Loss(p_good_to_bad=0.1, p_bad_to_good=0.0)
    with pytest.raises(ImpairmentError, match="start < end"):
        Window(2.0, 1.0)
    with pytest.raises(ImpairmentError, match="≥ 0"):
        ImpairmentConfig(delay_s=-1.0)
