"""The verification recomputes defects by a separate code path and checks limits densely."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cartpend_ocp.check.verification import verify
from cartpend_ocp.physics.simulation import integrate_interval
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import load_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _simulated(scenario, force, h, n):
    model = scenario.model.to_model()
    states = [np.array([0.0, np.pi - 0.3, 0.0, 0.0])]
    for _ in range(n):
        states.append(integrate_interval(model, states[-1], force, h))
    return Trajectory(np.arange(n + 1) * h, np.array(states), np.full(n + 1, force))


def test_exact_trajectory_has_no_defect():
    scenario = load_scenario(CONFIGS / "no_obstacles.yaml")
    check = verify(scenario, _simulated(scenario, 1.5, 0.02, 20))
    assert check.max_defect < 1e-8
    assert check.interval_defects.shape == (20,)
    assert check.max_abs_force == 1.5


def test_perturbed_node_is_found_in_its_interval():
    scenario = load_scenario(CONFIGS / "no_obstacles.yaml")
    trajectory = _simulated(scenario, 0.0, 0.02, 20)
    states = trajectory.states.copy()
    states[7, 1] += 1e-3
    check = verify(scenario, Trajectory(trajectory.t, states, trajectory.force))
    assert np.argmax(check.interval_defects) in (6, 7)
    assert check.max_defect > 9e-4
    assert not check.passed
    assert any("defect" in p for p in check.problems)


def test_dense_check_sees_rail_and_obstacle_between_nodes():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    t = np.array([0.0, 1.0])
    states = np.array([[-0.4, np.pi, 0.0, 0.0], [0.4, np.pi, 0.0, 0.0]])
    sampler = lambda times: np.column_stack(  # noqa: E731 - a parabola over the rail
        [
            0.8 * times - 0.4 + 2.0 * times * (1 - times),
            np.full_like(times, np.pi),
            0 * times,
            0 * times,
        ]
    )
    check = verify(scenario, Trajectory(t, states, np.zeros(2), sampler=sampler))
    assert check.rail_margin < -0.02
    assert check.min_clearance < 0
    assert len(check.problems) >= 3


def test_check_times_are_even_per_interval_and_never_needlessly_fine():
    from cartpend_ocp.check.verification import Tolerances, check_times

    t = np.array([0.0, 0.1, 0.1005, 0.2005])
    trajectory = Trajectory(t, np.zeros((4, 4)), np.zeros(4))
    times = check_times(trajectory, Tolerances(samples=10, spacing=1e-3))
    np.testing.assert_allclose(times[:10], np.linspace(0.0, 0.1, 10, endpoint=False))
    np.testing.assert_allclose(times[10:12], [0.1, 0.10025])  # a 0.5 ms interval: 2 points
    assert times.size == 10 + 2 + 10 + 1 and times[-1] == t[-1]
    assert np.all(np.diff(times) > 0)
