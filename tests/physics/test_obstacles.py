"""Exact rod-obstacle distances against hand-worked cases and dense sampling."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.physics.obstacles import Box, Circle, segment_distance

BOX = Box(x=(-0.08, 0.02), y=(-1.0, -0.1))
SAMPLES = 20_001


def _sampled(obstacle, p0, p1) -> np.ndarray:
    """The least signed distance over ``SAMPLES`` points of each segment (K,)."""
    u = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    x = p0[0] + u * (p1[0] - p0[0])
    y = p0[1] + u * (p1[1] - p0[1])
    return obstacle.point_distance(x, y).min(axis=0)


@pytest.mark.parametrize(
    ("p0", "p1", "expected"),
    [
        ((-0.3, 0.0), (0.3, 0.0), 0.1),  # above the box, parallel to its top
        ((-0.2, -0.05), (0.2, -0.15), -0.004),  # cuts the top corner: deepest at x = 0.016
        ((-0.03, -0.5), (-0.03, -0.6), -0.05),  # inside, half the width from both sides
        ((0.05, 0.0), (0.05, -0.3), 0.03),  # beside the right face
        ((0.1, 0.0), (0.06, -0.04), np.hypot(0.04, 0.06)),  # nearest at its end, off the corner
        ((-0.2, 0.0), (0.2, -0.4), -0.05),  # face to face through it: deepest on its axis
    ],
)
def test_box_distance_hand_worked(p0, p1, expected):
    got = segment_distance(
        BOX, (np.array([p0[0]]), np.array([p0[1]])), (np.array([p1[0]]), np.array([p1[1]]))
    )
    assert got[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    "obstacle", [BOX, Box(x=(0.0, 0.4), y=(-0.2, -0.1)), Circle((0.25, 0.2), 0.05)]
)
def test_segment_distance_is_the_least_along_the_segment(obstacle):
    """Never above the sampled minimum, and below it by no more than the sampling step allows
    (a signed distance is 1-Lipschitz)."""
    rng = np.random.default_rng(7)
    p0, p1 = rng.uniform(-0.6, 0.4, size=(2, 2, 400))
    exact = segment_distance(obstacle, tuple(p0), tuple(p1))
    sampled = _sampled(obstacle, p0, p1)
    step = np.hypot(*(p1 - p0)) / (SAMPLES - 1)
    assert np.all(exact <= sampled + 1e-12)
    assert np.all(sampled - exact <= step / 2 + 1e-12)
    assert np.any(exact < 0) and np.any(exact > 0)  # both kinds of segment were drawn
