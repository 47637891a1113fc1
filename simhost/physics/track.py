"""The physical world's books (an observer, simhost/observers.py): each robot's feet, torso
lean, true centre of pressure and soles on the floor; the stretcher. Per tick it keeps what the
snapshot copied; the centres of pressure and the support polygons are derived from the raw
contacts once, at the run's end. Its metrics: the stretcher while held and where it ends; each
robot's ZMP against its true support polygon."""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from common.control.formation import Pose2
from common.control.lipm import Array
from common.control.support import convex_hull, margins_inside
from simhost.observers import Series, States
from simhost.physics.sensing import ContactFrame, ContactReader
from simhost.world import ROLES, TickSnapshot

OUTSIDE_M = 0.001  # a reported ZMP this far outside the true support polygon is counted


class PhysicsTrack:
    """See the module docstring."""

    def __init__(
        self, poses: dict[str, Pose2], destination_xy: tuple[float, float], reader: ContactReader
    ) -> None:
        self.poses = poses
        self.destination_xy = np.asarray(destination_xy)
        self.reader = reader
        self.feet = {role: Series((2, 2)) for role in ROLES}
        self.torso = {role: Series((3,)) for role in ROLES}
        self.tilt = {role: Series(()) for role in ROLES}
        self.contacts: list[ContactFrame] = []
        self.stretcher = Series((10,))  # held, tilt, internal force, 4 hand forces, height, x, y

    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        for role, robot in snapshot.robots.items():
            self.feet[role].append(robot.feet_m)
            self.torso[role].append(robot.torso_z_axis)
            self.tilt[role].append(robot.tilt_rad)
        if snapshot.contacts is not None:
            self.contacts.append(snapshot.contacts)
        s = snapshot.stretcher
        if s is not None:
            self.stretcher.append(
                [
                    float(s.held),
                    s.tilt_rad,
                    s.internal_force_n,
                    *s.hand_forces_n,
                    s.height_m,
                    s.position_m[0],
                    s.position_m[1],
                ]
            )

    @cached_property
    def true_cops_world(self) -> dict[str, Array]:
        """Per robot, (ticks, 2): its true centre of pressure, world frame (NaN: airborne)."""
        cops = self.reader.centres_of_pressure(self.contacts)
        return {role: cops[:, self.reader.roles.index(role)] for role in ROLES}

    def true_cops_own(self, role: str) -> Array:
        """(ticks, 2): the robot's true centre of pressure in its own frame."""
        return self.poses[role].to_local(self.true_cops_world[role])

    def finish(self, states: States) -> dict[str, Any]:
        return {**self._stretcher_metrics(), **self._support_metrics(states)}

    def _stretcher_metrics(self) -> dict[str, Any]:
        """The stretcher while it is held (tilt, internal force, the hands' forces, the lift)
        and where it ends: how far from the place's stands (x, y), above them, and tilted."""
        rows = self.stretcher.values
        held = rows[:, 0] > 0 if len(rows) else np.zeros(0, dtype=bool)
        if not held.any():
            return {"stretcher": {"held_ticks": 0}}
        height = rows[:, 7]
        miss = rows[-1, 8:10] - self.destination_xy
        return {
            "stretcher": {
                "held_ticks": int(held.sum()),
                "final_miss_m": {"x": float(miss[0]), "y": float(miss[1])},
                "final_height_m": float(height[-1] - height[0]),
                "final_tilt_deg": float(np.degrees(rows[-1, 1])),
                "tilt_max_deg": float(np.degrees(rows[held, 1].max())),
                "internal_force_max_n": float(np.abs(rows[held, 2]).max()),
                "hand_force_max_n": float(rows[held, 3:7].max()),
                "lift_max_m": float(height[held].max() - height[0]),
            }
        }

    def _support_metrics(self, states: States) -> dict[str, Any]:
        """Per robot, against the soles' true support polygon: the reported (FSR) ZMP's
        smallest margin inside it and the ticks it lay outside (by > OUTSIDE_M); the true
        centre of pressure's smallest margin (0: on the edge, the foot about to roll)."""
        out: dict[str, Any] = {}
        for role, pose in self.poses.items():
            hulls = [convex_hull(c) for c in self.reader.soles_on_floor(self.contacts, role)]
            if not hulls:
                continue
            reported = list(states[role].values())
            of_tick = np.array([state.zmp_tick - 1 for state in reported], dtype=int)
            zmp = np.array([state.zmp_measured for state in reported], dtype=float)
            margins = margins_inside(
                hulls, np.clip(of_tick, 0, len(hulls) - 1), pose.to_world(zmp.reshape(-1, 2))
            )
            cops = self.true_cops_world[role][: len(hulls)]
            touching = np.flatnonzero(~np.isnan(cops).any(axis=1))
            cop_margins = margins_inside(hulls, touching, cops[touching])
            out[role] = {
                "zmp_min_margin_m": _finite_min(margins),
                "zmp_outside_ticks": int(np.count_nonzero(margins < -OUTSIDE_M)),
                "true_cop_min_margin_m": _finite_min(cop_margins),
            }
        return {"support": out}


def _finite_min(values: Array) -> float | None:
    """The smallest finite value (None: none is)."""
    finite = values[np.isfinite(values)]
    return float(finite.min()) if len(finite) else None
