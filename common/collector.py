"""Python's cyclic garbage collector set for tick loops.

A tick allocates thousands of short-lived, acyclic objects (messages, floats, small arrays), so
with the default threshold (700) a young-generation collection runs several times a tick, and
each older collection walks every object the imports and the set-up left (numpy, MuJoCo,
msgspec's types, the plan). Before its first tick a loop collects once, freezes what is left
(those objects are never scanned again) and collects the young generation every
YOUNG_THRESHOLD allocations instead. Nothing is switched off: cycles are still collected.
Measured (bench/bench_tick.py, the paper run in MuJoCo): 4–7 % less CPU per tick in each
process.
"""

from __future__ import annotations

import gc

YOUNG_THRESHOLD = 20_000  # allocations between young-generation collections (default 700)
OLDER_THRESHOLDS = (50, 100)  # young collections per middle, middle per old (default 10, 10)


def settle_for_ticks() -> None:
    """Collect, freeze what survives, and space the collections out (see the module)."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(YOUNG_THRESHOLD, *OLDER_THRESHOLDS)
