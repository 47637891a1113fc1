"""Benchmark: the leg IK's scalar core (solve_leg), its numpy wrapper (leg_ik) and the pair solve
(solve_leg_pair) against the numpy implementation it replaced (tests/reference_leg_ik.py), side
by side in one run.

Run by hand: `python bench/bench_leg_ik.py [--calls N]`. Each call is timed alone
(perf_counter_ns), all kinds interleaved so machine noise hits them alike, over walking-posture
targets (soles 0.27–0.30 m below the torso, ±6 cm fore-aft, turned within ±25° for the pair);
prints the median and p99 µs per call, then how far the core's angles are from the reference's.
Target: the core ≤ 10 µs per leg.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # tests/ holds the reference implementation

from common.robot import nao  # noqa: E402
from common.robot.kinematics import leg_fk, rot_z, transform  # noqa: E402
from common.robot.leg_ik import (  # noqa: E402
    LegPair,
    SoleTarget,
    as_mat3,
    leg_ik,
    solve_leg,
    solve_leg_pair,
)
from common.robot.nao import Side  # noqa: E402
from tests.reference_leg_ik import reference_leg_ik  # noqa: E402

TORSO_Z_M = 0.2955  # walking: the CoM 0.26 m up, the torso origin 3.55 cm above it
N_TARGETS = 200


def leg_targets(rng: np.random.Generator, hip_yaw_pitch: float) -> list[np.ndarray]:
    """Left-sole poses (4×4, torso frame) made by FK from walking postures."""
    poses = []
    for _ in range(N_TARGETS):
        pitch, knee = rng.uniform(-0.7, -0.3), rng.uniform(0.5, 1.2)
        roll = rng.uniform(-0.1, 0.1)
        q = [hip_yaw_pitch, roll, pitch, knee, -pitch - knee + rng.uniform(-0.1, 0.1), -roll]
        poses.append(leg_fk(Side.LEFT, q))
    return poses


def pair_targets(
    rng: np.random.Generator, max_yaw_rad: float
) -> list[tuple[SoleTarget, SoleTarget]]:
    """Pairs of soles about a hip-width apart across their mean yaw, each turned within
    ±max_yaw_rad, up to 2.5 cm up; the torso at (0, 0, TORSO_Z_M)."""
    pairs = []
    for _ in range(N_TARGETS):
        yaws = rng.uniform(-max_yaw_rad, max_yaw_rad, 2) if max_yaw_rad > 0 else np.zeros(2)
        across = rot_z(float(np.mean(yaws)))
        soles = []
        for side, yaw in zip(Side, yaws, strict=True):
            offset = [rng.uniform(-0.06, 0.06), side.sign * rng.uniform(0.045, 0.07), 0.0]
            x, y, _ = (across @ offset).tolist()
            soles.append(SoleTarget((x, y, rng.uniform(0.0, 0.025)), float(yaw)))
        pairs.append((soles[0], soles[1]))
    return pairs


def ticked(rng: np.random.Generator, sole: SoleTarget) -> SoleTarget:
    """The sole a tick later: moved up to 3 mm per axis and turned up to 0.005 rad."""
    x, y, z = (np.asarray(sole.position_m) + rng.uniform(-3e-3, 3e-3, 3)).tolist()
    return sole._replace(position_m=(x, y, z), yaw_rad=sole.yaw_rad + rng.uniform(-5e-3, 5e-3))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--calls", type=int, default=20_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    torso = (0.0, 0.0, TORSO_Z_M)

    flat_poses, turned_poses = leg_targets(rng, 0.0), leg_targets(rng, -0.3)
    flat_args = [(as_mat3(p[:3, :3]), tuple(p[:3, 3].tolist())) for p in flat_poses]
    turned_args = [(as_mat3(p[:3, :3]), tuple(p[:3, 3].tolist())) for p in turned_poses]
    straight_pairs, turned_pairs = pair_targets(rng, 0.0), pair_targets(rng, math.radians(25))
    previous = [solve_leg_pair(torso, *pair) for pair in turned_pairs]
    next_pairs = [(ticked(rng, left), ticked(rng, right)) for left, right in turned_pairs]
    steps: dict[str, list[int]] = {"cold": [], "warm": [], "straight": []}

    def pair_call(kind: str, pair: tuple[SoleTarget, SoleTarget], start: float) -> LegPair:
        result = solve_leg_pair(torso, pair[0], pair[1], start)
        steps[kind].append(result.iterations)
        return result

    kinds: dict[str, Callable[[int], object]] = {
        "reference_leg_ik (numpy), HipYawPitch -0.3": lambda i: reference_leg_ik(
            Side.LEFT, turned_poses[i], -0.3
        ),
        "leg_ik (numpy in/out), HipYawPitch -0.3": lambda i: leg_ik(
            Side.LEFT, turned_poses[i], -0.3
        ),
        "solve_leg, HipYawPitch -0.3": lambda i: solve_leg(Side.LEFT, *turned_args[i], -0.3),
        "solve_leg, HipYawPitch 0": lambda i: solve_leg(Side.LEFT, *flat_args[i]),
        "solve_leg_pair, unturned (0 steps)": lambda i: pair_call(
            "straight", straight_pairs[i], 0.0
        ),
        "solve_leg_pair, turned, cold": lambda i: pair_call("cold", turned_pairs[i], 0.0),
        "solve_leg_pair, turned, a tick on (warm)": lambda i: pair_call(
            "warm", next_pairs[i], previous[i].yaw_offset_rad
        ),
    }
    samples = {name: np.empty(args.calls) for name in kinds}
    clock = time.perf_counter_ns
    for k in range(args.calls):
        i = k % N_TARGETS
        for name, call in kinds.items():
            t0 = clock()
            call(i)
            samples[name][k] = clock() - t0
    warm = args.calls // 10
    print(f"{'what':46}{'median µs':>11}{'p99 µs':>9}")
    for name, times in samples.items():
        times = times[warm:]
        print(f"{name:46}{np.median(times) / 1e3:11.2f}{np.percentile(times, 99) / 1e3:9.2f}")
    for kind, counts in steps.items():
        print(f"Newton steps, {kind}: {dict(sorted(Counter(counts).items()))}")
    report_agreement(flat_poses, turned_poses)


def flat_soles() -> list[np.ndarray]:
    """Unrotated left soles (test_robot.py's flat grid): ±8 cm fore-aft, −1…+2 cm lateral,
    0.27–0.30 m below the torso."""
    return [
        transform(np.eye(3), np.array([x, nao.HIP_OFFSET_Y + y, z]))
        for x, y, z in itertools.product(
            np.linspace(-0.08, 0.08, 5), np.linspace(-0.01, 0.02, 4), np.linspace(-0.30, -0.27, 5)
        )
    ]


def report_agreement(flat_poses: list[np.ndarray], turned_poses: list[np.ndarray]) -> None:
    """How far the core's angles are from the reference's on the benchmark's targets and on
    unrotated soles."""
    for label, poses, hyp in (
        ("unrotated soles", flat_soles(), 0.0),
        ("HipYawPitch 0", flat_poses, 0.0),
        ("HipYawPitch -0.3", turned_poses, -0.3),
    ):
        diffs = [
            np.abs(leg_ik(Side.LEFT, p, hyp) - reference_leg_ik(Side.LEFT, p, hyp)).max()
            for p in poses
        ]
        exact = sum(d == 0 for d in diffs)
        print(
            f"solve_leg vs reference, {label}: max |Δ| {max(diffs):.1e} rad, "
            f"bit-equal {exact}/{len(poses)}"
        )


if __name__ == "__main__":
    main()
