"""What the cart-table leaves out: the ZMP of the whole body's links against the ZMP of its CoM.

The preview controller plans the CoM as a cart-table (one point mass at a constant height);
the real body's ZMP also has the links' own motion in it — the swing leg accelerating forward
and back, the torso moving against it to hold the whole-body CoM on the plan. Planned ahead
(the walk's CoM plan through the whole-body IK, tick by tick):

    p_multibody = Σ mᵢ·(xᵢ·(z̈ᵢ + g) − zᵢ·ẍᵢ) / Σ mᵢ·(z̈ᵢ + g),   p_cart = x − (zc/g)·ẍ

and the controller's preview aims at p_ref − (p_multibody − p_cart) (the second stage of
Kajita et al. 2003's two-stage preview control, as a reference correction), so that the body's
own ZMP lands on p_ref. Robot-side only: the link table and the IK, no simulator.
"""

from __future__ import annotations

import numpy as np

from common.control.leader import LeaderController
from common.control.lipm import Array, CartTableModel
from common.control.preview import LoopMode
from common.errors import ControlError
from common.robot import whole_body
from common.robot.leg_ik import KinematicsError
from common.robot.model import BodyPose
from common.robot.motion import Motion

MARGIN_S = 0.1  # computed from this long before the first step to after the walk
IK_ITERATIONS = 3  # enough for an offset (the CoM moves < 0.1 mm more after)


def planned_com(controller: LeaderController, ticks: int) -> Array:
    """(ticks, 2) CoM positions of an open-loop controller run on its own model (a dry run:
    give it a controller of its own)."""
    if controller.mode is not LoopMode.OPEN:
        raise ControlError("the CoM plan comes from an open-loop dry run")
    out = np.zeros((ticks, 2))
    for k in range(ticks):
        out[k] = controller.step(k).next_state(controller.model)[0]
    return out


def multibody_zmp_offset(
    model: CartTableModel,
    motion: Motion,
    com_plan: Array,
    arms_t_s: float | None = None,
    delay_s: float = 0.0,
) -> Array:
    """(n, 2) p_multibody − p_cart along a CoM plan (tick k's CoM at com_plan[k]), `delay_s`
    later than planned (the body follows its targets through servos that lag: in MuJoCo the
    links' ZMP comes ≈ 40 ms after the plan's).

    Only the walk is computed (standing, the cart-table is exact); arms are held as at
    `arms_t_s` (the walk carries the load: they do not move); ticks whose IK fails count as
    no offset.
    """
    ts, zc, g = model.ts_s, model.com_height_m, model.gravity_mps2
    n = len(com_plan)
    span = _walking_span(motion, n, ts)
    if span is None:
        return np.zeros((n, 2))
    first, last = span
    found = _link_positions(motion, com_plan, zc, ts, first, last, arms_t_s)
    if found is None:
        return np.zeros((n, 2))
    masses, points = found
    multibody = _links_zmp(masses, points, ts, g)
    plan = com_plan[first:last]
    com_acc = np.gradient(np.gradient(plan, ts, axis=0), ts, axis=0)
    cart = plan - zc / g * com_acc
    delay = round(delay_s / ts)
    out = np.zeros((n + delay, 2))
    out[first + delay : last + delay] = np.nan_to_num(multibody - cart, nan=0.0)
    return out[:n]


def _walking_span(motion: Motion, n: int, ts: float) -> tuple[int, int] | None:
    """The ticks [first, last) of the walk and a margin about it (None: under 5 ticks)."""
    walking = [
        k
        for k in range(n)
        if -MARGIN_S <= motion.gait_time((k + 1) * ts) <= motion.gait.walk_end_s + MARGIN_S
        and motion.gait_time((k + 1) * ts) >= motion.gait.timing.initial_stand_s - MARGIN_S
    ]
    if len(walking) < 5:
        return None
    return walking[0], walking[-1] + 1


def _link_positions(
    motion: Motion,
    com_plan: Array,
    zc: float,
    ts: float,
    first: int,
    last: int,
    arms_t_s: float | None,
) -> tuple[Array, Array] | None:
    """The links' masses and (ticks, links, 3) CoMs over [first, last) with the whole body
    on the plan (NaN where the IK fails); None when it fails everywhere."""
    masses: Array = np.zeros(0)
    rows: list[Array | None] = []
    pose = BodyPose()
    for k in range(first, last):
        t = (k + 1) * ts
        arms = motion.arm_angles(t if arms_t_s is None else arms_t_s)
        feet = motion.feet(t)
        try:
            whole_body.solve(
                pose,
                com_plan[k],
                zc,
                {side: xyz.tolist() for side, xyz in feet.items()},
                {side: a.tolist() for side, a in arms.items()},
                iterations=IK_ITERATIONS,
            )
        except KinematicsError:
            rows.append(None)
            continue
        masses, local = pose.link_coms()
        com_local = masses @ local / masses.sum()
        torso = np.array([com_plan[k][0], com_plan[k][1], zc]) - com_local
        rows.append(local + torso)
    if masses.size == 0:
        return None
    filled = [r if r is not None else np.full((len(masses), 3), np.nan) for r in rows]
    return masses, np.array(filled)


def _links_zmp(masses: Array, points: Array, ts: float, g: float) -> Array:
    """(ticks, 2) the ZMP of point masses moving along `points` (ticks, links, 3)."""
    acceleration = np.gradient(np.gradient(points, ts, axis=0), ts, axis=0)
    weight = masses[None, :] * (acceleration[..., 2] + g)  # (n, links)
    x = (weight * points[..., 0] - masses * points[..., 2] * acceleration[..., 0]).sum(1)
    y = (weight * points[..., 1] - masses * points[..., 2] * acceleration[..., 1]).sum(1)
    return np.asarray(np.stack([x, y], axis=1) / weight.sum(1)[:, None])
