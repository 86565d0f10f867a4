"""The completed five-phase trajectory: re-simulated with the model by an independent path it
ends at the goal at rest, every phase ends at rest in theta, and it does what its result says.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from conftest import CONFIGS

from cartpend_ocp.check.verification import verify
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import Box, rod_distance
from cartpend_ocp.physics.simulation import simulate
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.complete import CompleteSolution, complete_trajectory
from cartpend_ocp.seed.five import PHASE_NAMES
from cartpend_ocp.seed.method import describe
from cartpend_ocp.seed.transfer import FORMULA, ROOT_FIND

FRICTION = {
    "cart_viscous": 0.8,
    "cart_coulomb": 0.3,
    "pendulum_viscous": 2e-3,
    "pendulum_coulomb": 1e-3,
}
"""The friction of ``friction_model`` (conftest), on the two-posts course."""


def two_posts_with_friction() -> Scenario:
    data = load_scenario(CONFIGS / "two_posts.yaml").to_dict()
    data["name"] = "two-posts-friction"
    data["model"]["friction"].update(FRICTION)
    return parse_scenario(data)


CASES = {
    "two_posts": lambda: load_scenario(CONFIGS / "two_posts.yaml"),
    "wide_limits_rest": lambda: load_scenario(CONFIGS / "wide_limits_rest.yaml"),
    "no_obstacles": lambda: load_scenario(CONFIGS / "no_obstacles.yaml"),
    "two_posts_friction": two_posts_with_friction,
}


@cache
def built(name: str) -> tuple[Scenario, CompleteSolution]:
    """The scenario of ``CASES[name]`` and its completed trajectory, built once."""
    scenario = CASES[name]()
    return scenario, complete_trajectory(scenario)


@pytest.fixture(scope="module", params=list(CASES))
def case(request) -> tuple[Scenario, CompleteSolution]:
    return built(request.param)


def resimulate(scenario: Scenario, solution: CompleteSolution) -> Trajectory:
    """The plan's forces applied to the model from the start, phase after phase.

    By ``simulate`` (CVODES, restarted every 2 ms): the transfers' constant forces, the
    carries' law ``(M+m) g tan(theta) + B_c(dx(t))`` with ``dx(t)`` the plan's (open loop).
    Neither the carries' closed form nor the transfers' own integration is used.
    """
    model = scenario.model.to_model()
    weight = (model.cart_mass + model.pendulum_mass) * model.gravity
    state = np.array(scenario.task.start.values(), dtype=float)
    forces = iter(t.force for t in solution.transfers)
    times, states = [0.0], [state]
    for phase in solution.trajectory.phases:
        law = _carry_law(model, weight, state, phase.start)
        if phase.name not in ("carry", "brake"):
            law = next(forces)
        if phase.end - phase.start <= 0:
            continue
        run = simulate(model, state, law, phase.end, t0=phase.start, dt_out=0.002).trajectory
        times += list(run.t[1:])
        states += list(run.states[1:])
        state = run.final
    return Trajectory(np.array(times), np.array(states), np.zeros(len(times)))


def _carry_law(model: CartPendulum, weight: float, state: np.ndarray, t0: float):
    accel = model.gravity * math.tan(state[1])
    speed, hold = state[2], weight * math.tan(state[1])
    if model.friction.cart_viscous == model.friction.cart_coulomb == 0.0:
        return hold
    return lambda t, s: hold + model.friction.cart(speed + accel * (t - t0))


@pytest.fixture(scope="module")
def rerun(case) -> Trajectory:
    return resimulate(*case)


def test_feasible_with_five_phases(case) -> None:
    _, solution = case
    assert solution.status == "feasible", solution.reason
    assert tuple(p.name for p in solution.trajectory.phases) == PHASE_NAMES
    assert solution.mirror_angle == pytest.approx(2 * math.pi - solution.target_angle)


def test_resimulated_it_ends_at_the_goal_at_rest(case, rerun: Trajectory) -> None:
    scenario, _ = case
    goal = np.array(scenario.task.goal.values(), dtype=float)
    assert np.max(np.abs(rerun.final - goal)) < 1e-6


def test_every_phase_boundary_is_at_rest_in_theta(case, rerun: Trajectory) -> None:
    _, solution = case
    boundaries = [p.end for p in solution.trajectory.phases]
    for t in boundaries:
        k = int(np.argmin(np.abs(rerun.t - t)))
        assert rerun.t[k] == pytest.approx(t, abs=1e-12)
        assert abs(rerun.states[k, 3]) < 1e-6
    ends = solution.trajectory.state_at(np.array(boundaries))
    assert np.max(np.abs(ends[:, 3])) < 1e-9
    theta_t, theta_m = solution.target_angle, solution.mirror_angle
    down = solution.scenario.task.start.theta
    assert ends[:, 1] == pytest.approx([theta_t, theta_t, theta_m, theta_m, down], abs=1e-9)


def test_plan_and_resimulation_agree_throughout(case, rerun: Trajectory) -> None:
    _, solution = case
    planned = solution.trajectory.state_at(rerun.t)
    assert np.max(np.abs(planned - rerun.states)) < 1e-6


def test_on_the_rail_and_clear_where_it_says(case, rerun: Trajectory) -> None:
    """Checked on the re-simulation (every 2 ms) and on 4001 exact samples."""
    scenario, solution = case
    low, high = scenario.limits.rail
    dense = solution.trajectory.state_at(np.linspace(0, solution.trajectory.t[-1], 4001))
    for states in (rerun.states, dense):
        assert np.all(states[:, 0] >= low) and np.all(states[:, 0] <= high)
        for obstacle in scenario.obstacles.shapes():
            distance = rod_distance(obstacle, scenario.model.rod_length, states)
            assert np.min(distance) >= scenario.obstacles.clearance - 1e-6
    figures = solution.figures
    assert figures.within_rail and figures.within_force_limit
    if scenario.obstacles.items:
        assert figures.min_clearance >= scenario.obstacles.clearance


def test_the_verification_passes_it(case) -> None:
    """The check room's verification (its own re-integration, the node forces held)."""
    scenario, solution = case
    check = verify(scenario, solution.trajectory)
    assert check.passed, check.problems


def test_forces_from_says_which(case) -> None:
    scenario, solution = case
    friction = scenario.model.friction.cart_viscous > 0
    assert solution.forces_from == (ROOT_FIND if friction else FORMULA)
    raised, swing, lower = solution.transfers
    if friction:
        assert swing.force > 1.0  # the swing over pays the cart's friction
        assert solution.carry_durations[0] != pytest.approx(solution.carry_durations[1])
    else:
        assert abs(swing.force) < 1e-9 and lower.force == pytest.approx(-raised.force)
        assert solution.carry_durations[0] == pytest.approx(solution.carry_durations[1], abs=1e-9)


def test_the_summary_facts_with_friction() -> None:
    body = describe(built("two_posts_friction")[1])
    assert body["status"] == "feasible" and body["forces_from"] == "friction root find"
    assert list(body["phase_forces"]) == ["raise", "carry", "swing", "brake", "lower"]
    assert body["phase_forces"]["swing"] > 0  # the swing pays the cart's friction
    assert len(body["carry_durations"]) == 2


# --- where the posts are passed --------------------------------------------------------------
def overlaps(scenario: Scenario, states: np.ndarray, box: Box) -> bool:
    """Whether the rod's horizontal extent comes within the clearance of the box's."""
    reach = scenario.model.rod_length * np.sin(states[:, 1])
    left, right = states[:, 0] + np.minimum(reach, 0), states[:, 0] + np.maximum(reach, 0)
    gap = scenario.obstacles.clearance
    return bool(np.any((right >= box.x[0] - gap) & (left <= box.x[1] + gap)))


@pytest.mark.parametrize("name", ["two_posts", "two_posts_friction"])
def test_posts_are_passed_in_the_tilted_carries_never_in_the_swing(name: str) -> None:
    scenario, solution = built(name)
    posts = [o for o in scenario.obstacles.shapes() if isinstance(o, Box)]
    over = {}
    for phase in solution.trajectory.phases:
        states = solution.trajectory.state_at(np.linspace(phase.start, phase.end, 401))
        over[phase.name] = [overlaps(scenario, states, post) for post in posts]
    assert over["swing"] == [False, False]
    assert over["carry"] == [True, False] and over["brake"] == [False, True]
    assert min(solution.carry_durations) > 0.1


# --- where it does not apply, or no angle works ----------------------------------------------
def test_default_course_has_no_angle_and_says_why(default_scenario: Scenario) -> None:
    solution = complete_trajectory(default_scenario)
    assert solution.status == "no_angle" and solution.trajectory is None
    reason = solution.reason
    assert "leave the rail" in reason and "need more force" in reason
    assert "too near an obstacle" in reason
    assert "at least 1.301 rad" in reason and "covers 3.81 m" in reason and "42.5 N" in reason


def test_swing_up_does_not_apply() -> None:
    solution = complete_trajectory(load_scenario(CONFIGS / "kelly_swingup.yaml"))
    assert solution.status == "not_applicable" and solution.trajectory is None
    assert "swing-up" in solution.reason and solution.reason.startswith("task.goal.theta")


def test_the_seed_angle_of_wide_limits_cannot_stop_at_its_goal() -> None:
    data = load_scenario(CONFIGS / "wide_limits.yaml").to_dict()  # target angle 4.15 fixed
    data["analytic"]["method"] = "complete"
    solution = complete_trajectory(parse_scenario(data))
    assert solution.status == "no_angle"
    assert "analytic.target_angle 4.15" in solution.reason and "covers 2.78 m" in solution.reason


def test_a_given_angle_is_built_and_judged() -> None:
    """A fixed target angle that reaches the goal is built even when it fails a check."""
    data = load_scenario(CONFIGS / "two_posts.yaml").to_dict()
    data["analytic"]["target_angle"] = math.pi + 0.5  # too low for the posts
    solution = complete_trajectory(parse_scenario(data))
    assert solution.status == "infeasible" and solution.trajectory is not None
    assert "an obstacle" in solution.reason
    assert solution.figures.final_state[0] == pytest.approx(3.15, abs=1e-6)


def test_held_forces_resimulate_to_the_goal_too(case) -> None:
    """The node forces held between nodes (the CSV's meaning) drive the model to the goal:
    exactly without friction, to ~1e-6 with (a carry's force varies with the cart's speed;
    its nodes are 0.625 ms apart and hold the mid-interval value)."""
    scenario, solution = case
    trajectory = solution.trajectory
    run = simulate(scenario.model.to_model(), trajectory.initial, trajectory, trajectory.t[-1])
    goal = np.array(scenario.task.goal.values(), dtype=float)
    friction = scenario.model.friction.cart_viscous > 0
    assert np.max(np.abs(run.trajectory.final - goal)) < (1e-5 if friction else 1e-6)
