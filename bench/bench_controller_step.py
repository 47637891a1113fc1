"""Benchmark: one improved-controller step (both axes, N_L = 100) against a bare numpy dot.

Run by hand: `python bench/bench_controller_step.py [--iterations N]`. Prints median and p99
of each, measured interleaved in one run so machine noise hits both alike; target ≤ 20 µs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from common.control.gains import PreviewWeights, improved_gains
from common.control.leader import LeaderController
from common.control.lipm import CartTableModel, rest_state
from common.control.preview import LoopMode, Measurement, ReferenceTrack

N_PREVIEW = 100


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--iterations", type=int, default=20_000)
    args = parser.parse_args()

    model = CartTableModel(0.01, 0.26)
    gains = improved_gains(model, PreviewWeights(), N_PREVIEW)
    n = args.iterations
    reference = ReferenceTrack(np.random.default_rng(0).normal(0, 0.03, (n + 1, 2)), N_PREVIEW)
    controller = LeaderController(model, gains, reference, LoopMode.CLOSED, rest_state(np.zeros(2)))
    measured = Measurement(rest_state(np.zeros(2)), np.zeros(2))
    gp, window = gains.gp, reference.window(0)

    step_ns = np.empty(n)
    dot_ns = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):  # interleaved: both see the same machine state
        t0 = clock()
        controller.step(k, measured)
        t1 = clock()
        gp @ window
        t2 = clock()
        step_ns[k], dot_ns[k] = t1 - t0, t2 - t1
    warm = n // 10
    print(f"{'what':40}{'median µs':>12}{'p99 µs':>10}")
    for name, samples in (
        ("LeaderController.step (Eq. 13, 2 axes)", step_ns[warm:]),
        (f"numpy dot ({N_PREVIEW},) @ ({N_PREVIEW}, 2)", dot_ns[warm:]),
    ):
        print(f"{name:40}{np.median(samples) / 1e3:12.2f}{np.percentile(samples, 99) / 1e3:10.2f}")
    print(f"ratio of medians: {np.median(step_ns[warm:]) / np.median(dot_ns[warm:]):.1f}×")


if __name__ == "__main__":
    main()
