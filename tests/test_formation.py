"""Leader-follower geometry: Eqs. 11, 17, 19, 20 and the cost of Eqs. 12/21."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.control.formation import (
    ADJACENCY,
    NODES,
    FormationMatrix,
    Pose2,
    follower_point,
    follower_reference,
    formation_error,
    rotation_z,
    tracking_cost,
)
from common.control.gains import PreviewWeights
from common.errors import ControlError


def test_eq17_for_robots_facing_each_other_is_the_point_rotated_by_pi() -> None:
    """With t_F = Δ = (1, 0) and θ = π, P1_ref = P1·R_z(π) = −P1 (exact to 1e-15)."""
    pose = Pose2(1.0, 0.0, math.pi)
    leader = np.array([[0.08, 0.03], [0.16, -0.03], [0.0, 0.0]])
    ref = follower_reference(leader, pose, FormationMatrix(1.0, 0.0))
    rz = np.eye(3)
    rz[:2, :2] = rotation_z(math.pi)
    by_eq17 = (np.column_stack([leader, np.zeros(3)]) @ rz)[:, :2]
    np.testing.assert_allclose(ref, by_eq17, atol=1e-15)
    np.testing.assert_allclose(ref, -leader, atol=1e-15)


def test_one_point_on_floats_is_follower_reference_to_the_bit(rng: np.random.Generator) -> None:
    """follower_point (the tick's path) gives what follower_reference gives for the point."""
    for _ in range(200):
        pose = Pose2(*rng.normal(size=2).tolist(), float(rng.uniform(-4.0, 4.0)))
        formation = FormationMatrix(*rng.normal(size=2).tolist())
        point = rng.normal(0.0, 0.5, size=2)
        expected = follower_reference(point, pose, formation).tolist()
        assert list(follower_point((point[0], point[1]), pose, formation)) == expected


def test_pose_round_trip(rng: np.random.Generator) -> None:
    pose = Pose2(0.3, -0.2, 0.7)
    points = rng.normal(size=(10, 2))
    np.testing.assert_allclose(pose.to_world(pose.to_local(points)), points, atol=1e-14)


def test_formation_matrix_columns_give_delta() -> None:
    """Eq. 19: the leader's column is zero; Δ is the follower's column."""
    d = FormationMatrix(1.0, 0.1, 0.0, 0.0)
    assert d.matrix.shape == (4, 2)
    np.testing.assert_array_equal(d.matrix[:, 0], 0.0)
    np.testing.assert_array_equal(d.delta, [1.0, 0.1, 0.0, 0.0])


def test_adjacency_follows_the_communication_graph_of_fig6() -> None:
    """The follower hears only the leader (row 3 = [0, 1, 0]); no self loops."""
    follower = NODES.index("follower")
    np.testing.assert_array_equal(ADJACENCY[follower], [0, 1, 0])
    assert np.trace(ADJACENCY) == 0


def test_formation_error_weights_neighbours_by_adjacency() -> None:
    """Eq. 20: only the leader's term counts for the follower; a missing neighbour is an error."""
    follower, leader, controller = (NODES.index(n) for n in ("follower", "leader", "controller"))
    own = np.array([0.1, -0.2])
    reference = np.array([0.05, -0.1])
    error = formation_error(own, {leader: reference, controller: np.array([9.0, 9.0])}, follower)
    np.testing.assert_allclose(error, own - reference)
    with pytest.raises(ControlError, match="needs the output of leader"):
        formation_error(own, {}, follower)


def test_tracking_cost_sums_the_three_terms_of_eq21() -> None:
    """J = Qe·Σe² + Qx·Σ‖ΔX‖² + R·ΣΔu², checked on a hand-computed case."""
    errors = np.array([[1.0, 0.0], [0.0, 2.0]])
    states = np.zeros((2, 3, 2))
    states[1, 0, 0] = 3.0
    jerks = np.array([[0.0, 0.0], [0.0, 4.0]])
    cost = tracking_cost(errors, states, jerks, PreviewWeights(qe=2.0, qx=0.5, r=0.25))
    assert cost == pytest.approx(2.0 * 5.0 + 0.5 * 9.0 + 0.25 * 16.0)
