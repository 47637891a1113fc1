"""The support polygon: convex hull and signed margin, against hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest

from simhost.support import convex_hull, margin_inside


def test_the_hull_of_two_soles_and_the_margin_of_points() -> None:
    """Two 0.1 × 0.05 m soles side by side (y ∈ [−0.07, −0.02] and [0.02, 0.07]): the hull is
    the 0.1 × 0.14 rectangle; its centre is 0.05 m inside (the x edges), a point 1 cm beyond
    the outer y edge is −0.01, a corner 0; interior points of the soles are not corners."""
    soles = [(x, y) for x in (-0.05, 0.05) for y in (-0.07, -0.02, 0.02, 0.07)] + [
        (0.0, -0.045),
        (0.0, 0.045),
    ]
    hull = convex_hull(np.array(soles))
    assert len(hull) == 4
    assert {tuple(np.round(c, 9)) for c in hull} == {
        (-0.05, -0.07),
        (0.05, -0.07),
        (0.05, 0.07),
        (-0.05, 0.07),
    }
    assert margin_inside(hull, np.array([0.0, 0.0])) == pytest.approx(0.05)
    assert margin_inside(hull, np.array([0.0, 0.08])) == pytest.approx(-0.01)
    assert margin_inside(hull, np.array([0.05, 0.07])) == pytest.approx(0.0, abs=1e-12)


def test_no_support_has_no_margin() -> None:
    assert margin_inside(convex_hull(np.zeros((0, 2))), np.zeros(2)) == float("-inf")
