"""A sole-sensor stabiliser in the manner of Kajita et al. 2010 ("Biped walking stabilization
based on linear inverted pendulum tracking"), for position-controlled legs.

Each tick, from the four FSRs of each sole and the desired ZMP of the controller's CoM plan:

- **CoM–ZMP feedback**: the CoM command is moved by an offset Δx with
  Δẋ = k·(p_measured − p_desired) − Δx/T: a ZMP ahead of its target speeds the CoM forward,
  which moves the ZMP back (p = x − ẍ·zc/g); the leak T brings the offset back to the plan.
- **ZMP distributor**: the desired ZMP is split into a desired load ratio of the two feet (by its
  place along the line between the feet's ZMP points) and a desired centre of pressure per foot,
  kept inside that foot's FSR polygon.
- **Ankle damping control**: each loaded foot's ankle pitch and roll targets move by
  Δθ̇ = g·(c_desired − c_measured)·(load share) − Δθ/T: pressing the side of the sole the
  centre of pressure should move to.
- **Foot force difference control** (double support): the soles' heights move apart by Δz with
  Δż = g_f·((f_L − f_R)_desired − (f_L − f_R)_measured) − Δz/T: with stiff legs the split of
  the weight between two flat feet is otherwise set by millimetres of leg length.

Robot-side only: it reads FSR forces, never a simulator. Gains and limits come from the
scenario's `[stabiliser]` table (docs/scenarios.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from common.control.lipm import Array
from common.robot.body import fsr_sites_world
from common.robot.nao import SIDE_NAMED, SIDES, Side
from common.scenario.schema import ScenarioFile


@dataclass(frozen=True)
class StabiliserConfig:
    """Gains and limits of the stabiliser (scenario `[stabiliser]`)."""

    com_zmp_gain_per_s: float = 4.0  # Δẋ per metre of ZMP error (1/s)
    com_leak_s: float = 1.0  # time constant bringing the CoM offset back to the plan
    com_limit_m: float = 0.02  # |Δx| per axis
    ankle_pitch_gain_rad_per_ms: float = 2.0  # Δθ̇ (rad/s) per metre of a foot's CoP error
    ankle_roll_gain_rad_per_ms: float = 2.0
    ankle_leak_s: float = 0.5
    ankle_limit_rad: float = 0.1
    force_gain_m_per_ns: float = 2e-4  # Δż (m/s) per newton of force-difference error
    force_leak_s: float = 0.5
    force_limit_m: float = 0.01
    gyro_damping_s: float = 0.0  # ankle Δθ per rad/s of torso rate (body posture damping)
    swing_level: float = 0.0  # share of the measured torso tilt the swing sole undoes (0–1)
    multibody_feedforward: float = 0.0  # share of the links' ZMP the preview corrects (0–1)
    multibody_feedforward_delay_s: float = 0.0  # the links' ZMP comes this late (servo lag)
    command_lead_s: float = 0.0  # the IK aims at the CoM plan this far ahead (servo lag)
    foot_margin_m: float = 0.005  # desired CoP stays this far inside a foot's FSR polygon
    swing_sag_compensation: float = 0.0  # the swing foot follows the stance leg's sag (share)
    lateral_lag_feedback: float = 0.0  # the CoM moves laterally against this share of it
    load_sensing: float = 0.0  # > 0: the held load from the arms' servos (0: the plan's ramp)
    leg_odometry: float = 0.0  # > 0: the feet taken where the legs' FK measures them landing
    observer_pole: float = 0.5  # CoM observer: error poles from p per tick (CoMObserver)
    cumulative_error_y_share: float = 1.0  # of the y ZMP error the cumulative term sums
    zmp_bias_filter_s: float = 1.0  # the soles' deviation from the model, low-passed (Eq. 13)
    standing_error_y_share: float = 1.0  # of the y ZMP error summed after the walk
    standing_y_filter_s: float = 1.0  # the soles' y deviation low-passed after the walk
    follower_reference_filter_s: float = 0.0  # low-pass of the leader's deviation (Eq. 17)
    follower_lateral_filter_s: float = 0.0  # the same in y, reference and preview (0: as x)

    @classmethod
    def from_settings(cls, settings: ScenarioFile) -> StabiliserConfig:
        """The config of a scenario's [stabiliser], [estimator], [feedforward], [follower]."""
        st, est, ff, fol = (
            settings.stabiliser,
            settings.estimator,
            settings.feedforward,
            settings.follower,
        )
        return cls(
            com_zmp_gain_per_s=st.com_zmp_gain_per_s,
            com_leak_s=st.com_leak_s,
            com_limit_m=st.com_limit_m,
            ankle_pitch_gain_rad_per_ms=st.ankle_pitch_gain_rad_per_ms,
            ankle_roll_gain_rad_per_ms=st.ankle_roll_gain_rad_per_ms,
            ankle_leak_s=st.ankle_leak_s,
            ankle_limit_rad=st.ankle_limit_rad,
            force_gain_m_per_ns=st.force_gain_m_per_ns,
            force_leak_s=st.force_leak_s,
            force_limit_m=st.force_limit_m,
            gyro_damping_s=st.gyro_damping_s,
            swing_level=ff.swing_level,
            multibody_feedforward=ff.multibody_share,
            multibody_feedforward_delay_s=ff.multibody_delay_s,
            command_lead_s=ff.command_lead_s,
            foot_margin_m=st.foot_margin_m,
            swing_sag_compensation=ff.swing_sag_compensation,
            lateral_lag_feedback=ff.lateral_lag_feedback,
            load_sensing=float(est.load_sensing),
            leg_odometry=float(est.leg_odometry),
            observer_pole=est.observer_pole,
            cumulative_error_y_share=est.cumulative_error_y_share,
            zmp_bias_filter_s=est.zmp_bias_filter_s,
            standing_error_y_share=est.standing_error_y_share,
            standing_y_filter_s=est.standing_y_filter_s,
            follower_reference_filter_s=fol.reference_filter_s,
            follower_lateral_filter_s=fol.lateral_filter_s,
        )

    def problems(self) -> list[str]:
        """What is wrong with the values (empty when usable)."""
        out = []
        for name in (
            "com_leak_s",
            "ankle_leak_s",
            "force_leak_s",
            "zmp_bias_filter_s",
            "standing_y_filter_s",
        ):
            if getattr(self, name) <= 0:
                out.append(f"{name}: must be > 0")
        for name in (
            "com_zmp_gain_per_s",
            "com_limit_m",
            "ankle_pitch_gain_rad_per_ms",
            "ankle_roll_gain_rad_per_ms",
            "ankle_limit_rad",
            "force_gain_m_per_ns",
            "force_limit_m",
            "foot_margin_m",
            "gyro_damping_s",
            "follower_reference_filter_s",
            "follower_lateral_filter_s",
            "multibody_feedforward_delay_s",
            "command_lead_s",
        ):
            if getattr(self, name) < 0:
                out.append(f"{name}: must be ≥ 0")
        for name in (
            "multibody_feedforward",
            "swing_level",
            "swing_sag_compensation",
            "lateral_lag_feedback",
            "load_sensing",
            "leg_odometry",
            "cumulative_error_y_share",
            "standing_error_y_share",
        ):
            if not 0 <= getattr(self, name) <= 1:
                out.append(f"{name}: must lie in [0, 1]")
        if not 0 <= self.observer_pole <= 0.99:
            out.append("observer_pole: must lie in [0, 0.99]")
        return out


@dataclass
class Corrections:
    """What the stabiliser adds to the plan this tick."""

    com_m: Array = field(default_factory=lambda: np.zeros(2))
    ankle_rad: dict[Side, Array] = field(
        default_factory=lambda: {side: np.zeros(2) for side in SIDES}
    )  # (pitch, roll) per foot
    sole_z_m: dict[Side, float] = field(default_factory=lambda: {side: 0.0 for side in SIDES})


LOADED_N = 2.0  # a foot carrying less than this is not controlled (in the air)
FSR_XY = {  # each sole's FSR sites in its ankle frame, as plain floats (the tick's hot path)
    side: tuple((float(x), float(y)) for x, y in fsr_sites_world(side, np.zeros(2)))
    for side in SIDES
}
FSR_BOX = {  # each sole's FSR bounding box in its ankle frame: (x_low, y_low, x_high, y_high)
    side: (
        min(x for x, _ in FSR_XY[side]),
        min(y for _, y in FSR_XY[side]),
        max(x for x, _ in FSR_XY[side]),
        max(y for _, y in FSR_XY[side]),
    )
    for side in SIDES
}


def _clip(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def foot_cop(side: Side, ankle_xy: Array, forces: Sequence[float]) -> tuple[Array, float]:
    """A foot's centre of pressure (2,) from its FSRs and its load (N); CoP at the ankle when
    unloaded."""
    (x, y), load = _foot_cop(side, float(ankle_xy[0]), float(ankle_xy[1]), forces)
    return np.array([x, y]), load


def _foot_cop(
    side: Side, ax: float, ay: float, forces: Sequence[float], yaw_rad: float = 0.0
) -> tuple[tuple[float, float], float]:
    f0, f1, f2, f3 = forces
    f0, f1 = (f0 if f0 > 0.0 else 0.0), (f1 if f1 > 0.0 else 0.0)
    f2, f3 = (f2 if f2 > 0.0 else 0.0), (f3 if f3 > 0.0 else 0.0)
    total = f0 + f1 + f2 + f3
    if total < LOADED_N:
        return (ax, ay), total
    sites = FSR_XY[side]
    if yaw_rad:  # the sites turned with the foot about its ankle
        sites = tuple(_turned(sx, sy, yaw_rad) for sx, sy in sites)
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = sites
    x = (f0 * (x0 + ax) + f1 * (x1 + ax) + f2 * (x2 + ax) + f3 * (x3 + ax)) / total
    y = (f0 * (y0 + ay) + f1 * (y1 + ay) + f2 * (y2 + ay) + f3 * (y3 + ay)) / total
    return (x, y), total


def _turned(x: float, y: float, yaw_rad: float) -> tuple[float, float]:
    """(x, y) turned by yaw_rad about z."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * x - s * y, s * x + c * y


def clip_to_foot(side: Side, ankle_xy: Array, point: Array, margin_m: float) -> Array:
    """The point kept inside the foot's FSR rectangle (bounding box) by a margin."""
    ax, ay = float(ankle_xy[0]), float(ankle_xy[1])
    x, y = _clip_to_foot(side, ax, ay, (float(point[0]), float(point[1])), margin_m)
    return np.array([x, y])


def _clip_to_foot(
    side: Side, ax: float, ay: float, point: Sequence[float], margin_m: float, yaw_rad: float = 0.0
) -> tuple[float, float]:
    if yaw_rad:  # in the foot's own axes, about its ankle
        px, py = _turned(float(point[0]) - ax, float(point[1]) - ay, -yaw_rad)
        x, y = _clip_to_foot(side, 0.0, 0.0, (px, py), margin_m)
        x, y = _turned(x, y, yaw_rad)
        return x + ax, y + ay
    x0, y0, x1, y1 = FSR_BOX[side]
    low_x, low_y = x0 + ax + margin_m, y0 + ay + margin_m
    high_x, high_y = x1 + ax - margin_m, y1 + ay - margin_m
    return (
        _clip(float(point[0]), low_x, max(low_x, high_x)),
        _clip(float(point[1]), low_y, max(low_y, high_y)),
    )


class Stabiliser:
    """Kajita-style stabiliser state for one robot (see the module docstring). Its tick runs
    on plain floats: a few hundred scalar operations, no arrays until the corrections."""

    def __init__(self, config: StabiliserConfig, ts_s: float) -> None:
        self.config = config
        self.ts_s = ts_s
        self.corrections = Corrections()
        self.last_split: float = 0.5
        self._com = [0.0, 0.0]
        self._integrated: dict[Side, list[float]] = {side: [0.0, 0.0] for side in SIDES}
        self._dz = 0.0

    def distribute(
        self, zmp_d: Array, feet_zmp: dict[Side, Array], support: str
    ) -> tuple[dict[Side, float], dict[Side, Array]]:
        """Desired load share and CoP per foot for a desired ZMP (feet's ZMP points given)."""
        share, cops = self._distribute(
            (float(zmp_d[0]), float(zmp_d[1])),
            {side: (float(p[0]), float(p[1])) for side, p in feet_zmp.items()},
            support,
        )
        return share, {side: np.array(cop) for side, cop in cops.items()}

    def _distribute(
        self,
        zmp_d: tuple[float, float],
        feet_zmp: dict[Side, tuple[float, float]],
        support: str,
    ) -> tuple[dict[Side, float], dict[Side, tuple[float, float]]]:
        if support in ("left", "right"):
            stance = SIDE_NAMED[support]
            return {side: float(side is stance) for side in SIDES}, {side: zmp_d for side in SIDES}
        (lx, ly), (rx, ry) = feet_zmp[Side.LEFT], feet_zmp[Side.RIGHT]
        ax, ay = lx - rx, ly - ry
        length2 = ax * ax + ay * ay
        if length2 < 1e-9:
            alpha = 0.5
        else:
            alpha = _clip(((zmp_d[0] - rx) * ax + (zmp_d[1] - ry) * ay) / length2, 0.0, 1.0)
        self.last_split = alpha
        # across the line between the feet: both feet carry the residual
        ex, ey = zmp_d[0] - (rx + alpha * ax), zmp_d[1] - (ry + alpha * ay)
        return {Side.LEFT: alpha, Side.RIGHT: 1.0 - alpha}, {
            Side.LEFT: (lx + ex, ly + ey),
            Side.RIGHT: (rx + ex, ry + ey),
        }

    def step(
        self,
        zmp_desired: Sequence[float],
        zmp_measured: Sequence[float],
        support: str,
        ankles: Mapping[Side, Sequence[float]],
        feet_zmp: Mapping[Side, Sequence[float]],
        forces: dict[Side, Sequence[float]],
        gyro_rps: Sequence[float] = (0.0, 0.0, 0.0),
        yaws: Mapping[Side, float] | None = None,
        lag_ticks: int = 0,
    ) -> Corrections:
        """Update the corrections from this tick's desired and measured ZMP and FSR forces;
        `yaws` turn the feet (rad, robot frame): each foot's centre of pressure is kept and
        corrected in its own axes; `lag_ticks`: how much older the sample is than the
        command (a pipelined world's, 1)."""
        dx, dy = float(zmp_desired[0]), float(zmp_desired[1])
        self._com_feedback(dx, dy, zmp_measured)
        feet = {side: (float(p[0]), float(p[1])) for side, p in feet_zmp.items()}
        share, cop_d = self._distribute((dx, dy), feet, support)
        loads = self._ankles(share, cop_d, ankles, forces, gyro_rps, yaws)
        self._force_difference(support, share, loads, lag_ticks)
        return self.corrections

    def _com_feedback(self, dx: float, dy: float, zmp_measured: Sequence[float]) -> None:
        """CoM–ZMP feedback: the CoM moves against the ZMP's error (leaky, clipped)."""
        c, ts, com = self.config, self.ts_s, self._com
        for i, error in enumerate((float(zmp_measured[0]) - dx, float(zmp_measured[1]) - dy)):
            rate = c.com_zmp_gain_per_s * error
            moved = com[i] + ts * (rate - com[i] / c.com_leak_s)
            com[i] = _clip(moved, -c.com_limit_m, c.com_limit_m)
        self.corrections.com_m = np.array(com)

    def _ankles(
        self,
        share: dict[Side, float],
        cop_d: dict[Side, tuple[float, float]],
        ankles: Mapping[Side, Sequence[float]],
        forces: dict[Side, Sequence[float]],
        gyro_rps: Sequence[float],
        yaws: Mapping[Side, float] | None,
    ) -> dict[Side, float]:
        """Each loaded foot's ankle torque control towards its desired centre of pressure,
        with the gyro's damping; the feet's loads (N)."""
        c, ts, out = self.config, self.ts_s, self.corrections
        loads: dict[Side, float] = {}
        gains = (c.ankle_pitch_gain_rad_per_ms, -c.ankle_roll_gain_rad_per_ms)
        limit = c.ankle_limit_rad
        for side in SIDES:
            ax, ay = float(ankles[side][0]), float(ankles[side][1])
            yaw = 0.0 if yaws is None else float(yaws[side])
            (cx, cy), load = _foot_cop(side, ax, ay, forces[side], yaw)
            loads[side] = load
            drive = [0.0, 0.0]
            if load >= LOADED_N and share[side] > 0.05:
                tx, ty = _clip_to_foot(side, ax, ay, cop_d[side], c.foot_margin_m, yaw)
                weight = min(1.0, load / max(sum(loads.values()), LOADED_N))
                ex, ey = tx - cx, ty - cy
                if yaw:
                    ex, ey = _turned(ex, ey, -yaw)  # in the foot's axes
                # pitch (about +y) presses the toes down: CoP forward; roll (about +x) lifts
                # the +y edge: CoP towards −y
                drive = [gains[0] * weight * ex, gains[1] * weight * ey]
            held = self._integrated[side]
            for i in range(2):
                held[i] = _clip(held[i] + ts * (drive[i] - held[i] / c.ankle_leak_s), -limit, limit)
            delta = list(held)
            if load >= LOADED_N:
                # the torso rocking about the sole: turn the ankle with it (pitch ← ω_y,
                # roll ← ω_x), a damper on the body's rotation over the foot
                delta = [
                    delta[0] + c.gyro_damping_s * float(gyro_rps[1]),
                    delta[1] + c.gyro_damping_s * float(gyro_rps[0]),
                ]
            out.ankle_rad[side] = np.array(
                [_clip(delta[0], -limit, limit), _clip(delta[1], -limit, limit)]
            )
        return loads

    def _force_difference(
        self, support: str, share: dict[Side, float], loads: dict[Side, float], lag_ticks: int
    ) -> None:
        """Foot force difference control: in double support the soles' heights part so that
        each foot carries its share of the load. The stiff legs make it the stabiliser's
        fastest loop: its integral gain is divided by the loop's ticks of delay (1 + lag), as
        a sample a tick older leaves it half the phase at the same crossover."""
        c, ts = self.config, self.ts_s
        total = loads[Side.LEFT] + loads[Side.RIGHT]
        drive_z = 0.0
        if support == "double" and total >= LOADED_N:
            wanted = (share[Side.LEFT] - share[Side.RIGHT]) * total
            measured = loads[Side.LEFT] - loads[Side.RIGHT]
            # a foot loaded less than wanted is lowered (pushed into the ground)
            drive_z = -c.force_gain_m_per_ns / (1 + lag_ticks) * (wanted - measured)
        dz = self._dz
        dz = _clip(dz + ts * (drive_z - dz / c.force_leak_s), -c.force_limit_m, c.force_limit_m)
        self._dz = dz
        self.corrections.sole_z_m = {Side.LEFT: dz / 2, Side.RIGHT: -dz / 2}
