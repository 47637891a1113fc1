"""The world's part of the run's recording (an observer, simhost/observers.py).

The 3D world, tick by tick: every body's pose (the scene's shapes ride on them:
simhost/scene.py); each robot's true CoM with a line down to the floor; its measured (FSR) and
reference ZMP as its own state reports them (at the tick the measurement belongs to, beside
the reference of that tick; drawn on top of the soles); its support polygon (in physics the
soles touching the floor, else the soles its plan stands on, where the feet truly are); and
the footsteps it has landed (a foot lands where it is when its plan's double support begins).
The plots: each robot's true CoM in its own frame, the pair's CoM errors (the paper's Figs.
29–31, Eq. 20), and in physics the torsos' and the stretcher's tilt and the stretcher's
internal force.

Saved (`--rerun save`), a tick only appends to the books; the booked ticks are derived and sent
as columns every SEND_EVERY_S of wall time (all but the last LAG_TICKS, whose robot states may
still be on their way) and at the end, so a world killed mid-run keeps all but the last
seconds. Live, each tick's part is also derived from the same functions at once and handed to
the recorder's live stream.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from common.control.gait import Foot
from common.control.lipm import Array
from common.control.metrics import pair_errors, states_from_positions
from common.control.support import convex_hull, support_polygon
from common.protocol.messages import RobotState
from common.robot.links import SOLE_BOX_HALF_Z
from common.viz.columns import Sample
from common.viz.recorder import SEND_EVERY_S, RunRecorder
from common.viz.style import COM_COLOUR, REFERENCE_COLOUR, ROBOT_COLOURS, lighter
from simhost.observers import BodiesTrack, Series, States
from simhost.walk_view import LIFT_M, on_floor, sole_outline
from simhost.world import ROLES, TickSnapshot, World

if TYPE_CHECKING:
    from simhost.physics.track import PhysicsTrack

ZMP_LIFT_M = 2 * SOLE_BOX_HALF_Z + 0.002  # the ZMP drawn on top of the soles, not under them
PAIR_WINDOW = 5  # ticks: the central differences of a tick's acceleration reach two ticks out
LAG_TICKS = 50  # the newest ticks wait for the next send: a robot's state may lag the world
MM = 1000.0


def foot_yaw(quaternion_wxyz: Array) -> float:
    """The yaw (rad) of a body's orientation, about the world's z."""
    w, x, y, z = (float(v) for v in quaternion_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


PAIR_PATHS = ("pair/displacement_error", "pair/velocity_error", "pair/acceleration_error")


class WorldRecording:
    """See the module docstring."""

    def __init__(
        self,
        recorder: RunRecorder,
        world: World,
        bodies: BodiesTrack,
        physics: PhysicsTrack | None,
    ) -> None:
        self.recorder = recorder
        self.world = world
        self.bodies = bodies
        self.physics = physics
        self.ts_s = world.scenario.model.ts_s
        self.names = world.body_names
        self.poses = Series((len(self.names), 7)) if self.names else None
        self.com_height = {role: Series(()) for role in ROLES}
        self.ticks: list[int] = []
        self.feet = {
            role: {
                foot: self.names.index(f"{role}_{foot.value}_foot")
                for foot in Foot
                if f"{role}_{foot.value}_foot" in self.names
            }
            for role in ROLES
        }
        self.landed: dict[str, list[Array]] = {role: [] for role in ROLES}  # (live)
        self.landed_sent: dict[str, list[Array]] = {role: [] for role in ROLES}  # (the file)
        self.sent = 0  # booked ticks sent as columns
        self.finished = False  # the last columns went (once: at the end, or when interrupted)
        self._sent_at = time.monotonic()
        if recorder.enabled:
            self._styles()

    def _styles(self) -> None:
        """How the per-tick things are drawn (static: the ticks carry only positions)."""
        for role, colour in ROBOT_COLOURS.items():
            for path, kind, fill, radius in (
                ("com", "Points3D", COM_COLOUR, 0.012),
                ("com_line", "LineStrips3D", COM_COLOUR, 0.001),
                ("zmp/measured", "Points3D", lighter(colour, 0.8), 0.008),
                ("zmp/reference", "Points3D", REFERENCE_COLOUR, 0.007),
                ("support", "LineStrips3D", lighter(colour, 0.3), 0.0025),
                ("footsteps/landed", "LineStrips3D", colour, 0.003),
            ):
                self.recorder.static(
                    f"world/{role}/{path}", f"{kind}.from_fields", colors=[fill], radii=[radius]
                )

    # --- per tick -------------------------------------------------------------------------
    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        if not self.recorder.enabled:
            return
        self.ticks.append(snapshot.tick)
        if self.poses is not None and snapshot.body_poses is not None:
            self.poses.append(snapshot.body_poses)
        for role, robot in snapshot.robots.items():
            self.com_height[role].append(
                np.nan if robot.com_height_m is None else robot.com_height_m
            )
        if self.recorder.live:
            self._live(snapshot, states)
        if time.monotonic() - self._sent_at >= SEND_EVERY_S:
            self._send(states, len(self.ticks) - LAG_TICKS)
            self.recorder.stream.flush(timeout_sec=0.0)
            self._sent_at = time.monotonic()

    def _live(self, snapshot: TickSnapshot, states: States) -> None:
        """This tick's part of everything `finish` sends, to the live viewer."""
        k, i = snapshot.tick, len(self.ticks) - 1
        out: list[Sample] = []
        if snapshot.body_poses is not None:
            for name, row in zip(self.names, snapshot.body_poses, strict=True):
                out.append(("pose", f"world/bodies/{name}", k, row[:3], row[[4, 5, 6, 3]]))
        for role in ROLES:
            by_tick = states[role]
            com = self._com(role, slice(i, i + 1))
            out.append(("points", f"world/{role}/com", k, com))
            out.append(("strips", f"world/{role}/com_line", k, [self._drop(com[0])]))
            own = self.world.pose(role).to_local(com[:, :2]) * MM
            for j, axis in enumerate("xy"):
                out.append(("scalar", f"{role}/com/{axis}/true", k, float(own[0, j])))
            state = by_tick.get(k)
            if state is not None:
                measured, reference = self._zmp(role, by_tick, state)
                out.append(("points", f"world/{role}/zmp/measured", state.zmp_tick, measured))
                out.append(("points", f"world/{role}/zmp/reference", state.zmp_tick, reference))
            hull = self._support(role, i, state)
            if hull is not None:
                out.append(("strips", f"world/{role}/support", k, [hull]))
            landing = self._landing(role, i, by_tick.get(k - 1), state)
            if landing is not None:
                self.landed[role].append(landing)
                out.append(("strips", f"world/{role}/footsteps/landed", k, list(self.landed[role])))
            if self.physics is not None:
                tilt = math.degrees(float(self.physics.tilt[role].values[-1]))
                out.append(("scalar", f"{role}/tilt_deg", k, tilt))
        if i >= PAIR_WINDOW - 1:
            window = slice(i - PAIR_WINDOW + 1, i + 1)
            centre = k - PAIR_WINDOW // 2
            series = self._pair(window)
            for path, values in zip(PAIR_PATHS, series, strict=True):
                for j, axis in enumerate("xy"):
                    out.append(
                        ("scalar", f"{path}/{axis}", centre, float(values[PAIR_WINDOW // 2, j]))
                    )
        if self.physics is not None:
            row = self.physics.stretcher.values[-1]
            out.append(("scalar", "stretcher/tilt_deg", k, math.degrees(float(row[1]))))
            out.append(("scalar", "stretcher/internal_force_n", k, float(row[2])))
        for sample in out:
            self.recorder.live_sample(k, sample)

    # --- what a tick's books say ----------------------------------------------------------
    def _pair(self, ticks: slice) -> list[Array]:
        """The pair's displacement (mm), velocity (mm/s) and acceleration (m/s²) errors (n, 2)
        over a range of booked ticks, from both bodies' true CoM by central differences
        (Eqs. 19–20), against the formation (a turning pair's as planned, tick by tick)."""
        leader, follower = (self._com(r, ticks)[:, :2] for r in ROLES)
        planned = self.bodies.planned_states(ticks.stop, self.ts_s)
        pair = pair_errors(
            states_from_positions(leader, self.ts_s),
            states_from_positions(follower, self.ts_s),
            self.world.scenario.formation,
            None if planned is None else planned[ticks],
        )
        return [pair.displacement_m * MM, pair.velocity_mps * MM, pair.acceleration_mps2]

    def _com(self, role: str, ticks: slice) -> Array:
        """(n, 3) the robot's true CoM over a range of booked ticks (world frame)."""
        xy = self.bodies.com[role].values[ticks]
        z = self.com_height[role].values[ticks]
        return np.column_stack([xy, np.nan_to_num(z, nan=self.world.scenario.model.com_height_m)])

    @staticmethod
    def _drop(com: Array) -> Array:
        """(2, 3) the line from a CoM down to the floor."""
        return np.array([com, [com[0], com[1], LIFT_M]])

    def _zmp(
        self, role: str, by_tick: dict[int, RobotState], state: RobotState
    ) -> tuple[Array, Array]:
        """(1, 3) each: the state's measured ZMP and the reference of the tick it belongs to
        (as the metrics pair them), on the floor, world frame."""
        pose = self.world.pose(role)
        of_measurement = by_tick.get(state.zmp_tick, state)
        points = pose.to_world(np.array([state.zmp_measured, of_measurement.zmp_reference]))
        on_soles = np.column_stack([points, np.full(2, ZMP_LIFT_M)])
        return on_soles[:1], on_soles[1:]

    def _foot(self, role: str, foot: Foot, i: int) -> tuple[Array, float] | None:
        """The foot's ankle (x, y) and yaw at booked tick i, from the bodies' poses."""
        index = self.feet[role].get(foot)
        if index is None or self.poses is None or i >= self.poses.count:
            return None
        row = self.poses.values[i, index]
        return row[:2], foot_yaw(row[3:])

    def _soles_on_floor(self, role: str, ticks: slice) -> list[Array]:
        """Per booked tick, the corners of the robot's soles touching the floor (physics)."""
        assert self.physics is not None
        return self.physics.reader.soles_on_floor(self.physics.contacts[ticks], role)

    def _support(
        self, role: str, i: int, state: RobotState | None, soles: Array | None = None
    ) -> Array | None:
        """(m, 3) the robot's support polygon at booked tick i, closed, on the floor; in
        physics the hull of `soles` (that tick's soles on the floor, else read here)."""
        if self.physics is not None:
            if soles is None:
                (soles,) = self._soles_on_floor(role, slice(i, i + 1)) or [np.zeros((0, 2))]
            hull = convex_hull(soles)
        else:
            if state is None:
                return None
            down = list(Foot) if state.support == "double" else [Foot(state.support)]
            placed = [(foot, self._foot(role, foot, i)) for foot in down]
            hull = support_polygon([(foot, *pose) for foot, pose in placed if pose is not None])
        if len(hull) < 3:
            return None
        return on_floor(np.vstack([hull, hull[:1]]))

    def _landing(
        self, role: str, i: int, before: RobotState | None, now: RobotState | None
    ) -> Array | None:
        """The sole outline of a foot that lands at booked tick i (its plan's single support
        on the other foot has just given way to double support), where the foot is."""
        if before is None or now is None or before.support == "double" or now.support != "double":
            return None
        swing = Foot(before.support).other
        pose = self._foot(role, swing, i)
        return None if pose is None else on_floor(sole_outline(swing, *pose))

    # --- the columns ---------------------------------------------------------------------
    def finish(self, states: States) -> dict[str, Any]:
        """What is booked and not sent yet, as columns (once: at the end, or when
        interrupted)."""
        if not self.recorder.enabled or self.finished:
            return {}
        self.finished = True
        self._send(states, len(self.ticks))
        report = self.recorder.live_report()
        return {} if report is None else {"recording": {"simhost_live": report}}

    def _send(self, states: States, upto: int) -> None:
        """Booked ticks [sent, upto) as columns."""
        a, b = self.sent, upto
        if b <= a:
            return
        recorder, ticks = self.recorder, np.array(self.ticks[a:b])
        if self.poses is not None and self.poses.count >= b:
            poses = self.poses.values[a:b]
            for i, name in enumerate(self.names):
                wxyz = poses[:, i, 3:]
                recorder.pose_columns(
                    f"world/bodies/{name}", ticks, poses[:, i, :3], wxyz[:, [1, 2, 3, 0]]
                )
        for role in ROLES:
            self._robot_columns(role, a, ticks, states[role])
        # central differences: a window reaching past both ends gives each tick its full value
        start, stop = max(0, a - PAIR_WINDOW), min(len(self.ticks), b + PAIR_WINDOW)
        if stop - start >= 3:
            series = self._pair(slice(start, stop))
            for path, values in zip(PAIR_PATHS, series, strict=True):
                for j, axis in enumerate("xy"):
                    recorder.scalar_columns(
                        f"{path}/{axis}", ticks, values[a - start : b - start, j]
                    )
        if self.physics is not None:
            rows = self.physics.stretcher.values[a:b]
            at = ticks[: len(rows)]
            recorder.scalar_columns("stretcher/tilt_deg", at, np.degrees(rows[:, 1]))
            recorder.scalar_columns("stretcher/internal_force_n", at, rows[:, 2])
        self.sent = b

    def _robot_columns(
        self, role: str, a: int, ticks: Array, by_tick: dict[int, RobotState]
    ) -> None:
        """One robot's 3D series and its plotted true CoM and tilt over the booked ticks from
        a on (`ticks`)."""
        recorder, b = self.recorder, a + len(ticks)
        com = self._com(role, slice(a, b))
        recorder.points_columns(f"world/{role}/com", ticks, list(com[:, None, :]))
        recorder.strips_columns(f"world/{role}/com_line", ticks, [[self._drop(c)] for c in com])
        own = self.world.pose(role).to_local(com[:, :2]) * MM
        for j, axis in enumerate("xy"):
            recorder.scalar_columns(f"{role}/com/{axis}/true", ticks, own[:, j])
        reported = [t for t in sorted(by_tick) if ticks[0] <= t <= ticks[-1]]
        zmp = [self._zmp(role, by_tick, by_tick[t]) for t in reported]
        zmp_ticks = [by_tick[t].zmp_tick for t in reported]
        recorder.points_columns(f"world/{role}/zmp/measured", zmp_ticks, [m for m, _ in zmp])
        recorder.points_columns(f"world/{role}/zmp/reference", zmp_ticks, [r for _, r in zmp])
        support_ticks, hulls, landed_ticks, landed = [], [], [], []
        so_far = self.landed_sent[role]
        soles = self._soles_on_floor(role, slice(a, b)) if self.physics is not None else []
        for j, k in enumerate(ticks):
            state = by_tick.get(int(k))
            hull = self._support(role, a + j, state, soles[j] if j < len(soles) else None)
            if hull is not None:
                support_ticks.append(k)
                hulls.append([hull])
            landing = self._landing(role, a + j, by_tick.get(int(k) - 1), state)
            if landing is not None:
                so_far.append(landing)
                landed_ticks.append(k)
                landed.append(list(so_far))
        recorder.strips_columns(f"world/{role}/support", support_ticks, hulls)
        recorder.strips_columns(f"world/{role}/footsteps/landed", landed_ticks, landed)
        if self.physics is not None:
            tilt = self.physics.tilt[role].values[a:b]
            recorder.scalar_columns(f"{role}/tilt_deg", ticks[: len(tilt)], np.degrees(tilt))
