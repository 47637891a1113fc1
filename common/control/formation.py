"""Leader-follower geometry and the follower's formation error (Eqs. 11, 17, 19, 20, 21).

Frames: the leader's frame is the world frame of a run (x forward, y left, origin between the
leader's feet at the start). The follower's own frame is a planar pose in it, e.g. (1 m, 0, π)
when it stands 1 m ahead facing the leader.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.control.gains import PreviewWeights
from common.control.lipm import Array
from common.errors import ControlError

NODES = ("controller", "leader", "follower")
"""Nodes of the communication graph of Fig. 6, in the order of the adjacency matrix."""

ADJACENCY = np.array([[0, 0, 0], [1, 0, 1], [0, 1, 0]], dtype=float)
"""Eq. 11: a_ij = 1 when node i receives from node j (Fig. 6). The printed matrix is garbled;
this is the graph the text describes (controller → leader, leader → follower, follower → leader).
Row 3, the only one Eq. 20 uses, reads [0, 1, 0] in every reading of the print."""


def rotation_z(theta_rad: float) -> Array:
    """Planar part of R_z(θ) of Eq. 17."""
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Pose2:
    """A planar frame in the leader's frame: origin (x, y) in m, heading θ in rad."""

    x_m: float
    y_m: float
    theta_rad: float
    rotation: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", rotation_z(self.theta_rad))
        object.__setattr__(self, "_origin", np.array([self.x_m, self.y_m]))
        object.__setattr__(self, "_rows", self.rotation.tolist())

    @property
    def origin(self) -> Array:
        return np.array([self.x_m, self.y_m])

    def to_local(self, points_m: Array) -> Array:
        """Points (…, 2) in the leader's frame → this frame."""
        return (np.asarray(points_m) - self.__dict__["_origin"]) @ self.rotation

    def point_to_local(self, x_m: float, y_m: float) -> tuple[float, float]:
        """to_local of one point on floats (the same products and sums, to the bit)."""
        (r00, r01), (r10, r11) = self.__dict__["_rows"]
        qx, qy = x_m - self.x_m, y_m - self.y_m
        return qx * r00 + qy * r10, qx * r01 + qy * r11

    def to_world(self, points_m: Array) -> Array:
        """Points (…, 2) in this frame → the leader's frame."""
        return np.asarray(points_m) @ self.rotation.T + self.origin

    def vectors_to_world(self, vectors: Array) -> Array:
        """Free vectors (…, 2) (velocities, accelerations) in this frame → the leader's frame."""
        return np.asarray(vectors) @ self.rotation.T


@dataclass(frozen=True)
class FormationMatrix:
    """Eq. 19: D = [[0, Δx], [0, Δy], [0, Δv], [0, Δa]].

    Column 0 is the leader relative to itself (zeros); column 1 the follower relative to the
    leader: longitudinal and lateral offsets (m, leader frame), relative velocity (m/s) and
    acceleration (m/s²). Δ of Eq. 20 is column 1 minus column 0.
    """

    dx_m: float = 1.0
    dy_m: float = 0.0
    dv_mps: float = 0.0
    da_mps2: float = 0.0

    @property
    def matrix(self) -> Array:
        return np.array([[0.0, self.dx_m], [0.0, self.dy_m], [0.0, self.dv_mps], [0, self.da_mps2]])

    @property
    def delta(self) -> Array:
        """Δ = D[:, 1] − D[:, 0]: (Δx, Δy, Δv, Δa)."""
        d = self.matrix
        return d[:, 1] - d[:, 0]

    @property
    def position_offset_m(self) -> Array:
        """(Δx, Δy) (a read-only array, computed once)."""
        cached: Array | None = self.__dict__.get("_offset")
        if cached is None:
            cached = self.delta[:2]
            cached.flags.writeable = False
            object.__setattr__(self, "_offset", cached)
        return cached


def follower_reference(
    leader_points_m: Array, follower_pose: Pose2, formation: FormationMatrix
) -> Array:
    """The follower's reference in its own frame from leader points (Eq. 17 plus the offset).

    P1_ref = R_zᵀ·(P1 + Δ − t_F); with the follower's origin at the formation offset
    (t_F = Δ) this is exactly Eq. 17, P1_ref = P1·R_z.
    """
    return follower_pose.to_local(np.asarray(leader_points_m) + formation.position_offset_m)


def follower_point(
    leader_xy: tuple[float, float], follower_pose: Pose2, formation: FormationMatrix
) -> tuple[float, float]:
    """follower_reference of one point on floats (the tick's reference, to the bit)."""
    dx, dy = formation.position_offset_m.tolist()
    return follower_pose.point_to_local(leader_xy[0] + dx, leader_xy[1] + dy)


def formation_error(own_output: Array, neighbour_references: dict[int, Array], node: int) -> Array:
    """Eq. 20: error(k) = Σ_j a_node,j·[P(k) − P_j,ref(k)].

    `neighbour_references[j]` is neighbour j's output already carried into this robot's frame
    with its formation offset (Eq. 17 + Δ); only neighbours this node hears from (a ≠ 0) count.
    """
    row = ADJACENCY[node]
    missing = [j for j in np.flatnonzero(row) if int(j) not in neighbour_references]
    if missing:
        names = ", ".join(NODES[int(j)] for j in missing)
        raise ControlError(f"formation error of {NODES[node]} needs the output of {names}")
    total = np.zeros_like(np.asarray(own_output, dtype=float))
    for j, reference in neighbour_references.items():
        total += row[j] * (own_output - reference)
    return total


def tracking_cost(errors_m: Array, states: Array, jerks: Array, weights: PreviewWeights) -> float:
    """Eqs. 12 and 21: Σ Qe·e² + ΔXᵀ·Qx·ΔX + R·Δu², both axes, over a sampled run.

    errors_m (n, 2), states (n, 3, 2), jerks (n, 2); increments are taken along the run.
    """
    errors_m, states, jerks = np.asarray(errors_m), np.asarray(states), np.asarray(jerks)
    if states.ndim != 3 or states.shape[1:] != (3, 2):
        raise ControlError(f"states must be (n, 3, 2), got {states.shape}")
    d_state = np.diff(states, axis=0)
    d_jerk = np.diff(jerks, axis=0)
    return float(
        weights.qe * np.sum(errors_m**2)
        + weights.qx * np.sum(d_state**2)
        + weights.r * np.sum(d_jerk**2)
    )
