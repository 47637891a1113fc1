"""common/collector.py: the tick loops' garbage collector still collects cycles."""

from __future__ import annotations

import gc
import weakref
from collections.abc import Iterator

import pytest

from common.collector import YOUNG_THRESHOLD, settle_for_ticks


@pytest.fixture
def restored() -> Iterator[None]:
    thresholds = gc.get_threshold()
    yield
    gc.unfreeze()
    gc.set_threshold(*thresholds)


class _Node:
    def __init__(self) -> None:
        self.other: _Node | None = None


def test_a_cycle_made_after_settling_is_collected_without_asking(restored: None) -> None:
    """Set-up objects frozen (never scanned again); a cycle made afterwards goes by the young
    generation's own collections, after YOUNG_THRESHOLD allocations, with no gc.collect()."""
    settle_for_ticks()
    assert gc.get_freeze_count() > 0
    assert gc.get_threshold()[0] == YOUNG_THRESHOLD
    a, b = _Node(), _Node()
    a.other, b.other = b, a
    alive = weakref.ref(a)
    del a, b
    kept = [[] for _ in range(3 * YOUNG_THRESHOLD)]  # allocations that trigger collections
    assert alive() is None
    assert len(kept) == 3 * YOUNG_THRESHOLD
