"""Trajectory helpers: least values over time between the grid points."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.physics.trajectory import REFINE, Trajectory


def _uniform_motion() -> Trajectory:
    """The cart at x = t [m] for t in [0, 1] s, everything else still."""
    t = np.linspace(0.0, 1.0, 11)
    states = np.column_stack([t, np.zeros((11, 3))])
    states[:, 2] = 1.0
    return Trajectory(t, states, np.zeros(11))


def test_least_over_finds_a_kink_between_the_samples():
    """``|x - 0.3337|`` is least (0) between grid points 0.05 s apart."""
    trajectory = _uniform_motion()
    times = np.arange(0.0, 1.0001, 0.05)
    coarse = np.min(np.abs(trajectory.state_at(times)[:, 0] - 0.3337))
    least = trajectory.least_over(lambda s: np.abs(s[:, 0] - 0.3337), times)
    assert coarse > 0.01
    assert 0.0 <= least <= 0.05 / REFINE


@pytest.mark.parametrize("target", [0.0, 1.0])
def test_least_over_at_the_ends(target):
    trajectory = _uniform_motion()
    least = trajectory.least_over(lambda s: np.abs(s[:, 0] - target), np.linspace(0, 1, 7))
    assert least == pytest.approx(0.0, abs=1e-15)
