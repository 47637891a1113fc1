"""Loss.in_bursts: the Gilbert–Elliott chain it builds loses the asked share in bursts of the
asked mean length (closed form: rate = p_gb / (p_gb + p_bg), mean burst = 1 / p_bg)."""

from __future__ import annotations

import pytest

from common.transport.impairment import ImpairedLink, ImpairmentConfig, ImpairmentError, Loss


def test_the_chain_has_the_asked_rate_and_burst_length() -> None:
    loss = Loss.in_bursts(0.1, 5.0)
    assert loss.p_good_to_bad / (loss.p_good_to_bad + loss.p_bad_to_good) == pytest.approx(0.1)
    assert 1.0 / loss.p_bad_to_good == pytest.approx(5.0)
    link = ImpairedLink(ImpairmentConfig(loss=loss, seed=3), 0)
    lost = [not link.plan(k * 10_000_000) for k in range(200_000)]
    bursts = [n for n in _runs(lost) if n]
    assert sum(lost) / len(lost) == pytest.approx(0.1, abs=0.005)  # 200 k draws: σ ≈ 0.002
    assert sum(bursts) / len(bursts) == pytest.approx(5.0, rel=0.05)


def _runs(flags: list[bool]) -> list[int]:
    out, n = [], 0
    for flag in flags:
        if flag:
            n += 1
        elif n:
            out.append(n)
            n = 0
    return out


@pytest.mark.parametrize(("rate", "burst"), [(0.1, 0.5), (1.0, 5.0), (-0.1, 2.0)])
def test_impossible_bursts_are_refused(rate: float, burst: float) -> None:
    with pytest.raises(ImpairmentError):
        Loss.in_bursts(rate, burst)
