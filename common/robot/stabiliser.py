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

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from common.control.lipm import Array
from common.robot.body import fsr_sites_world
from common.robot.nao import Side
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
            follower_reference_filter_s=fol.reference_filter_s,
            follower_lateral_filter_s=fol.lateral_filter_s,
        )

    def problems(self) -> list[str]:
        """What is wrong with the values (empty when usable)."""
        out = []
        for name in ("com_leak_s", "ankle_leak_s", "force_leak_s"):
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
        default_factory=lambda: {side: np.zeros(2) for side in Side}
    )  # (pitch, roll) per foot
    sole_z_m: dict[Side, float] = field(default_factory=lambda: {side: 0.0 for side in Side})


LOADED_N = 2.0  # a foot carrying less than this is not controlled (in the air)


def foot_cop(side: Side, ankle_xy: Array, forces: Sequence[float]) -> tuple[Array, float]:
    """A foot's centre of pressure (2,) from its FSRs and its load (N); CoP at the ankle when
    unloaded."""
    f = np.clip(np.asarray(forces, dtype=float), 0.0, None)
    total = float(f.sum())
    if total < LOADED_N:
        return np.asarray(ankle_xy[:2], dtype=float), total
    return f @ fsr_sites_world(side, ankle_xy) / total, total


def clip_to_foot(side: Side, ankle_xy: Array, point: Array, margin_m: float) -> Array:
    """The point kept inside the foot's FSR rectangle (bounding box) by a margin."""
    sites = fsr_sites_world(side, ankle_xy)
    low = sites.min(axis=0) + margin_m
    high = sites.max(axis=0) - margin_m
    return np.clip(point, low, np.maximum(low, high))


class Stabiliser:
    """Kajita-style stabiliser state for one robot (see the module docstring)."""

    def __init__(self, config: StabiliserConfig, ts_s: float) -> None:
        self.config = config
        self.ts_s = ts_s
        self.corrections = Corrections()
        self.last_split: float = 0.5
        self._integrated: dict[Side, Array] = {side: np.zeros(2) for side in Side}

    def distribute(
        self, zmp_d: Array, feet_zmp: dict[Side, Array], support: str
    ) -> tuple[dict[Side, float], dict[Side, Array]]:
        """Desired load share and CoP per foot for a desired ZMP (feet's ZMP points given)."""
        if support in ("left", "right"):
            stance = Side(support)
            share = {side: float(side is stance) for side in Side}
            return share, {side: zmp_d.copy() for side in Side}
        left, right = feet_zmp[Side.LEFT], feet_zmp[Side.RIGHT]
        axis = left - right
        length2 = float(axis @ axis)
        alpha = 0.5 if length2 < 1e-9 else float(np.clip((zmp_d - right) @ axis / length2, 0, 1))
        self.last_split = alpha
        along = right + alpha * axis
        residual = zmp_d - along  # across the line between the feet: both feet carry it
        return {Side.LEFT: alpha, Side.RIGHT: 1.0 - alpha}, {
            Side.LEFT: left + residual,
            Side.RIGHT: right + residual,
        }

    def step(
        self,
        zmp_desired: Array,
        zmp_measured: Array,
        support: str,
        ankles: dict[Side, Array],
        feet_zmp: dict[Side, Array],
        forces: dict[Side, Sequence[float]],
        gyro_rps: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> Corrections:
        """Update the corrections from this tick's desired and measured ZMP and FSR forces."""
        c, ts = self.config, self.ts_s
        out = self.corrections
        # CoM–ZMP feedback
        rate = c.com_zmp_gain_per_s * (np.asarray(zmp_measured) - zmp_desired)
        out.com_m = np.clip(
            out.com_m + ts * (rate - out.com_m / c.com_leak_s), -c.com_limit_m, c.com_limit_m
        )
        share, cop_d = self.distribute(np.asarray(zmp_desired), feet_zmp, support)
        loads: dict[Side, float] = {}
        for side in Side:
            ankle = ankles[side]
            cop, load = foot_cop(side, ankle, forces[side])
            loads[side] = load
            if load >= LOADED_N and share[side] > 0.05:
                target = clip_to_foot(side, ankle, cop_d[side], c.foot_margin_m)
                error = target - cop
                weight = min(1.0, load / max(sum(loads.values()), LOADED_N))
                # pitch (about +y) presses the toes down: CoP forward; roll (about +x) lifts
                # the +y edge: CoP towards −y
                gains = np.array([c.ankle_pitch_gain_rad_per_ms, -c.ankle_roll_gain_rad_per_ms])
                drive = gains * weight * error
            else:
                drive = np.zeros(2)
            self._integrated[side] = delta = np.clip(
                self._integrated[side] + ts * (drive - self._integrated[side] / c.ankle_leak_s),
                -c.ankle_limit_rad,
                c.ankle_limit_rad,
            )
            if load >= LOADED_N:
                # the torso rocking about the sole: turn the ankle with it (pitch ← ω_y,
                # roll ← ω_x), a damper on the body's rotation over the foot
                damping = c.gyro_damping_s * np.array([gyro_rps[1], gyro_rps[0]])
                delta = delta + damping
            out.ankle_rad[side] = np.clip(delta, -c.ankle_limit_rad, c.ankle_limit_rad)
        # foot force difference control
        dz = out.sole_z_m[Side.LEFT] - out.sole_z_m[Side.RIGHT]
        total = loads[Side.LEFT] + loads[Side.RIGHT]
        drive_z = 0.0
        if support == "double" and total >= LOADED_N:
            wanted = (share[Side.LEFT] - share[Side.RIGHT]) * total
            measured = loads[Side.LEFT] - loads[Side.RIGHT]
            # a foot loaded less than wanted is lowered (pushed into the ground)
            drive_z = -c.force_gain_m_per_ns * (wanted - measured)
        dz = float(
            np.clip(dz + ts * (drive_z - dz / c.force_leak_s), -c.force_limit_m, c.force_limit_m)
        )
        out.sole_z_m = {Side.LEFT: dz / 2, Side.RIGHT: -dz / 2}
        return out
